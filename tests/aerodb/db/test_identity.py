"""Issue 16: a value's method, moment reference and tests are part of what it is.

Acceptance: ``aerodb query --coef Cmα --variant cavity --moment-ref cg --method
surface_integration --as-of TAG`` returns one row per Mach number and source;
re-ingesting a subset of tests adds a new pooled value and changes nothing else
(both back ends).  The database is built as ``aerodb run`` builds it: the sweep
and identification adapters on documents whose numbers are closed-form
(:mod:`.identity_data`).
"""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.db.export import export
from aerodb.db.ingest import ingest_records
from aerodb.db.io import records_from_identify, records_from_sweep
from aerodb.db.io.csv_records import read_csv
from aerodb.db.query import diff, query
from aerodb.db.records import Configuration
from aerodb.db.regress import regress
from aerodb.db.store import open_db
from aerodb.errors import VocabularyError

from .identity_data import (
    CM_ALPHA_CG,
    PROFILE_FACTOR,
    SYNTHETIC_FACILITY,
    TESTS,
    X_CG,
    D,
    cm_alpha_base,
    identify_document,
    sweep_document,
)

CAVITY = Configuration("DREV-ISL", "cavity", X_CG, "base")
MIRO = {"configuration": CAVITY, "moment_ref_x_m": X_CG, "moment_ref_datum": "base"}


@pytest.fixture
def run(db_url):
    runner = CliRunner()

    def invoke(*args: str, code: int = 0):
        res = runner.invoke(cli, ["--db", db_url, *args])
        assert res.exit_code == code, (args, res.output)
        return res

    invoke("init")
    return invoke


def _study(db_url: str) -> None:
    """What `aerodb run` stores: CFD at Mach 2 and 2.5, synthetic MiRo tests at Mach 2."""
    recs = records_from_sweep(sweep_document(2.0)) + records_from_sweep(sweep_document(2.5))
    recs += records_from_identify(identify_document(), **MIRO, facility=SYNTHETIC_FACILITY)
    with open_db(db_url, create=True) as db:
        ingest_records(db, recs, message="study")


def test_one_row_per_mach_and_source_as_of_a_tag(run, db_url):
    _study(db_url)
    run("tag", "TAG")
    # a later commit that the tag must not see: another Mach number
    ingest_records(db_url, records_from_sweep(sweep_document(3.0)), message="Mach 3")
    res = run("query", "--coef", "Cmα", "--variant", "cavity", "--moment-ref", "cg",
              "--method", "surface_integration", "--as-of", "TAG", "--json")
    doc = json.loads(res.output)
    rows = [(r["mach"], r["source_kind"], r["program"], r["test_number"]) for r in doc["records"]]
    assert sorted(rows) == [(2.0, "cfd", "OpenFOAM 11 rhoCentralFoam", ""),
                            (2.5, "cfd", "OpenFOAM 11 rhoCentralFoam", "")]
    # the sweep's slope about the CG, with its Mach dependence 1 + 0.1 (M - 2)
    values = {r["mach"]: r["value"] for r in doc["records"]}
    assert values == pytest.approx({2.0: CM_ALPHA_CG["cavity"], 2.5: 1.05 * CM_ALPHA_CG["cavity"]})
    assert {r["method"] for r in doc["records"]} == {"surface_integration"}
    assert {(r["moment_ref"], r["moment_ref_x_m"]) for r in doc["records"]} == {("cg", X_CG)}


def test_every_table_row_says_what_it_is(run, db_url):
    _study(db_url)
    out = run("query", "--coef", "Cmα", "--variant", "cavity", "--mach-min", "2",
              "--mach-max", "2").output
    lines = out.splitlines()
    header, body = lines[0].split(), lines[1:]
    assert {"method", "test_number", "moment_ref"} <= set(header)
    # CFD surface and profile about cg and base, 3 tests + pooled + joint about cg
    assert len(body) == 2 * 2 + 5
    assert len(set(body)) == len(body)  # no two rows look alike
    text = "\n".join(body)
    for needle in ("surface_integration", "profile_method", "planar_fit", "pooled_mean",
                   "joint_fit", "pooled{#1,#2,#3}", "joint{#1,#2,#3}", "synthetic",
                   f"cg ({X_CG:g} m from base)", "base (0 m from base)"):
        assert needle in text, needle
    # the profile-method slope about the base is the profile factor times the transfer
    df = query(db_url, coefficient="Cmα", variant="cavity", mach_max=2.0,
               method="profile_method", moment_ref="base")
    assert list(df["value"]) == pytest.approx([cm_alpha_base("cavity", PROFILE_FACTOR)])


def test_filters_by_method_moment_ref_and_test(db_url):
    _study(db_url)
    q = {"coefficient": "Cmα", "variant": "cavity", "mach_max": 2.0}
    assert len(query(db_url, **q, method="planar_fit")) == 3
    assert len(query(db_url, **q, method=["pooled", "joint"])) == 2  # aliases
    assert list(query(db_url, **q, test_number="#2")["value"]) == [TESTS["#2"][0]]
    both = query(db_url, **q, test_number="#3,#1,#2")  # a set: the pooled and joint values
    assert sorted(both["method"]) == ["joint_fit", "pooled_mean"]
    assert set(query(db_url, **q, source_kind="synthetic")["facility"]) == {SYNTHETIC_FACILITY}
    assert len(query(db_url, **q, moment_ref="base")) == 2
    with pytest.raises(VocabularyError, match="method: unknown method 'magic'; accepted:"):
        query(db_url, method="magic")


def test_reingesting_a_subset_of_tests_adds_a_pooled_value_and_changes_nothing_else(run, db_url,
                                                                                    tmp_path):
    all3, two = tmp_path / "all.json", tmp_path / "two.json"
    all3.write_text(json.dumps(identify_document(("#1", "#2", "#3"))))
    two.write_text(json.dumps(identify_document(("#2", "#3"))))
    model = ["--model", "DREV-ISL", "--variant", "cavity", "--cg-x", str(X_CG)]
    # 3 tests, pooled and joint, Cmα and Cmq+Cmα̇ each
    assert "10 added, 0 changed, 0 unchanged" in run("ingest", str(all3), *model,
                                                     "-m", "tests 1-3").output
    before = query(db_url)
    out = run("ingest", str(two), *model, "-m", "tests 2 and 3").output
    # the pooled mean and the joint fit of {#2, #3} are new; tests #2 and #3 as stored
    assert "4 added, 0 changed, 4 unchanged" in out
    d = diff(db_url, "HEAD~1", "HEAD")
    assert (d.n_added, d.n_removed, d.n_changed) == (4, 0, 0)
    assert sorted(set(d.table["test_number"])) == ["joint{#2,#3}", "pooled{#2,#3}"]
    after = query(db_url)
    kept = after[after["key"].isin(before["key"])]
    assert len(kept) == len(before) == 10
    assert list(kept.sort_values("key")["value"]) == list(before.sort_values("key")["value"])
    # both pooled means are there, each the mean of its own tests
    pooled = query(db_url, coefficient="Cmα", method="pooled_mean")
    got = dict(zip(pooled["test_number"], pooled["value"], strict=True))
    assert got == pytest.approx({
        "pooled{#1,#2,#3}": (TESTS["#1"][0] + TESTS["#2"][0] + TESTS["#3"][0]) / 3,
        "pooled{#2,#3}": (TESTS["#2"][0] + TESTS["#3"][0]) / 2,
    })


def test_exports_carry_the_identity(db_url, tmp_path):
    _study(db_url)
    flt = {"coefficient": "Cmα", "variant": "cavity", "mach_max": 2.0}
    dml = tmp_path / "cma.dml"
    res = export(db_url, "daveml", dml, **flt)
    ns = {"d": "http://daveml.org/2010/DAVEML"}
    outputs = [v for v in ET.parse(dml).getroot().findall("d:variableDef", ns)
               if v.find("d:isOutput", ns) is not None]
    assert len(outputs) == res.n_tables == 9  # one per value: no two share a table
    ids = [v.get("varID") for v in outputs]
    names = [v.get("name") for v in outputs]
    assert len(set(ids)) == len(set(names)) == 9
    assert any(i.endswith("_cm_alpha_surface_integration_cg") for i in ids)
    assert any(i.endswith("_cm_alpha_pooled_mean_pooled_1_2_3_cg") for i in ids)
    assert any("profile_method about base (0 m from base)" in n for n in names)
    assert any("synthetic" in n and "planar_fit test #2 about cg" in n for n in names)
    # CSV: a method column; read back, the same values
    path = tmp_path / "cma.csv"
    export(db_url, "csv", path, method="surface_integration", **flt)
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    assert [(r["method"], r["moment_ref"]) for r in rows] == [
        ("surface_integration", "base"), ("surface_integration", "cg")]
    back = read_csv(path)
    assert {r.method for r in back} == {"surface_integration"}
    assert not ingest_records(db_url, back, message="again").created


def test_regress_filters_by_method(db_url, tmp_path):
    _study(db_url)
    table = tmp_path / "baseline.toml"
    table.write_text(f"""
[table]
title = "frozen baseline"
citation = "this project, baseline of the test"
[defaults]
model = "DREV-ISL"
variant = "cavity"
mach = 2.0
source_kind = "cfd"
program = "baseline"
ref_length_m = {D}
ref_area_m2 = 1.2566370614359172e-3
unit = "1/rad"
moment_ref = "cg"
moment_ref_x_m = {X_CG}
moment_ref_datum = "base"
grade = "computed"
[[value]]
coefficient = "Cmα"
value = {CM_ALPHA_CG["cavity"]}
[regress]
[regress.tolerance]
"Cmα" = {{ abs = 1e-9 }}
""")
    every = regress(db_url, table)
    # about the CG at Mach 2: CFD surface and profile, 3 tests, pooled, joint
    assert every.n_compared == 7 and not every.passed
    one = regress(db_url, table, method="surface_integration")
    assert one.n_compared == 1 and one.passed
    assert list(one.table["db_method"]) == ["surface_integration"]
    assert list(one.table["moment_ref"]) == [f"cg ({X_CG:g} m from base)"]
    res = CliRunner().invoke(cli, ["--db", db_url, "regress", str(table), "--method",
                                   "surface_integration", "--moment-ref", "cg"])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(cli, ["--db", db_url, "regress", str(table), "--test", "#2"])
    assert res.exit_code == 1 and "1 fail" in res.output
