"""The effect of each ``aerodb`` database option no other test exercises (issue 22).

The database is filled through the library with values that differ from a
base value in exactly one key field each (variant, model, source, Mach, moment
reference, method, test), every value distinct, so each filter's answer is the
set of labels written down here from the data, not computed by the code.
tests/test_cli_options.py names the test of each option.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.db.ingest import ingest_records
from aerodb.db.query import query
from aerodb.db.store import open_db
from tests.aerodb.db.conftest import make_record
from tests.aerodb.db.identity_data import identify_document

SI = {"method": "surface_integration"}
ROWS: dict[str, tuple[float, dict]] = {
    # label: (value, what differs from the base record: Cmα of DREV-ISL reference, CFD, M 2,
    # about the CG, surface integration)
    "base": (-4.00, SI),
    "cavity": (-4.01, {**SI, "variant": "cavity"}),
    "finner": (-4.02, {**SI, "model": "Basic Finner"}),
    "mach3": (-4.03, {**SI, "mach": 3.0}),
    "about_base": (-4.04, {**SI, "moment_ref": "base", "moment_ref_x_m": 0.0}),
    "profiles": (-4.05, {"method": "profile_method"}),
    "tunnel2": (-4.06, {"kind": "wind_tunnel", "test_number": "#2", "method": "planar_fit"}),
    "tunnel3": (-4.07, {"kind": "wind_tunnel", "test_number": "#3", "method": "planar_fit"}),
    "cn": (11.0, {**SI, "coefficient": "CNα"}),
}
CM = set(ROWS) - {"cn"}
FILTERS: list[tuple[list[str], set[str]]] = [
    # (options, the labels they keep), read off ROWS
    (["--coef", "CNα"], {"cn"}),
    (["--config", "Basic Finner"], {"finner"}),
    (["--variant", "cavity"], {"cavity"}),
    (["--source", "wind_tunnel"], {"tunnel2", "tunnel3"}),
    (["--mach-min", "2.5"], {"mach3"}),
    (["--mach-max", "2.5"], set(ROWS) - {"mach3"}),
    (["--method", "profile_method"], {"profiles"}),
    (["--moment-ref", "base"], {"about_base"}),
    (["--test", "#3"], {"tunnel3"}),
]
SHIFT = 0.5  # the second commit moves every value by this


def _records(shift: float = 0.0):
    out = []
    for value, kw in ROWS.values():
        kw = dict(kw)
        coef = kw.pop("coefficient", "Cmα")
        out.append(make_record(coef, value + shift, **kw))
    return out


def _label(value: float, shift: float = 0.0) -> str:
    return next(k for k, (v, _) in ROWS.items() if abs(v + shift - value) < 1e-9)


def _csv_values(path: Path) -> list[float]:
    """The value column of an exported CSV (its header lines start with '# ')."""
    from io import StringIO

    lines = path.read_text().splitlines()
    body = [ln for i, ln in enumerate(lines) if not (ln.startswith("# ") and
                                                     all(x.startswith("# ") for x in lines[:i]))]
    return list(pd.read_csv(StringIO("\n".join(body)))["value"])


@pytest.fixture
def filled(db_url):
    """Two commits: the values of ROWS, then each moved by SHIFT; and the CLI on them."""
    db = open_db(db_url, create=True)
    try:
        first = ingest_records(db, _records(), message="first").commit.id
        ingest_records(db, _records(SHIFT), message="second")
    finally:
        db.close()
    runner = CliRunner()

    def run(*args: str, code: int = 0):
        res = runner.invoke(cli, ["--db", db_url, *args])
        assert res.exit_code == code, (args, res.output)
        return res

    return run, first


def _check_filters(labels_of):
    wrong = {}
    for opts, want in FILTERS:
        got = labels_of(opts)
        if got != want:
            wrong[" ".join(opts)] = (sorted(got), sorted(want))
    assert wrong == {}


def test_diff_filters_keep_only_the_matching_changes(filled):
    run, first = filled

    def labels(opts):
        d = json.loads(run("diff", first, "HEAD", "--json", *opts).output)
        assert d["changed"] == len(d["changes"])
        return {_label(c["value_a"]) for c in d["changes"]}

    assert labels([]) == set(ROWS)
    _check_filters(labels)


def test_export_filters_choose_what_is_written(filled, tmp_path):
    run, _ = filled

    def labels(opts):
        out = tmp_path / "out.csv"
        run("export", "--format", "csv", "--out", str(out), *opts)
        return {_label(v, SHIFT) for v in _csv_values(out)}

    assert labels([]) == set(ROWS)
    _check_filters(labels)


def test_export_as_of_writes_the_older_values(filled, tmp_path):
    run, first = filled
    out = tmp_path / "old.csv"
    run("export", "--format", "csv", "--out", str(out), "--as-of", first)
    assert {_label(v) for v in _csv_values(out)} == set(ROWS)


def test_compare_filters_and_as_of(filled):
    """compare takes one coefficient (Cmα here): each filter keeps its Cmα values; --as-of
    shows the first commit's values, HEAD the moved ones."""
    run, first = filled

    def values(*opts):
        return [v["value"] for v in
                json.loads(run("compare", "--coef", "Cmα", "--json", *opts).output)["values"]]

    def labels(opts):
        if opts[:1] == ["--coef"]:
            return {"cn"}  # compare's --coef is its one coefficient: tested elsewhere
        return {_label(v, SHIFT) for v in values(*opts)}

    assert labels([]) == CM
    wrong = {}
    for opts, want in FILTERS:
        got = labels(opts)
        if got != (want if opts[0] == "--coef" else want & CM):
            wrong[" ".join(opts)] = sorted(got)
    assert wrong == {}
    assert {_label(v) for v in values("--as-of", first)} == CM


def test_diff_atol_and_rtol_hide_small_changes(db_url):
    """A change of 0.5 on 1000 (relative 5e-4) and of 0.01 on 0.01 (relative 1): --atol 0.1
    hides the second only (0.01 <= 0.1 < 0.5), --rtol 1e-3 the first only (0.5 <= 1e-3 x 1000,
    0.01 > 1e-3 x 0.01); hidden changes are still counted."""
    big = dict(SI, unit="1")
    db = open_db(db_url, create=True)
    try:
        a = ingest_records(db, [make_record("CX0", 1000.0, **big),
                                make_record("CX0", 0.01, mach=3.0, **big)], message="a").commit.id
        ingest_records(db, [make_record("CX0", 1000.5, **big),
                            make_record("CX0", 0.02, mach=3.0, **big)], message="b")
    finally:
        db.close()

    def listed(*opts):
        res = CliRunner().invoke(cli, ["--db", db_url, "diff", a, "HEAD", "--json", *opts])
        assert res.exit_code == 0, res.output
        d = json.loads(res.output)
        return {c["value_a"] for c in d["changes"] if c["change"] == "changed"}, d

    both, d = listed()
    assert both == {1000.0, 0.01} and d["within_tolerance"] == 0
    kept, d = listed("--atol", "0.1")
    assert kept == {1000.0} and d["within_tolerance"] == 1
    kept, d = listed("--rtol", "1e-3")
    assert kept == {0.01} and d["within_tolerance"] == 1
    kept, d = listed("--atol", "0.1", "--rtol", "1e-3")
    assert kept == set() and d["within_tolerance"] == 2
    res = CliRunner().invoke(cli, ["--db", db_url, "diff", a, "HEAD", "--atol", "0.1"])
    assert "(1 within tolerance)" in res.output


def test_log_max_count_lists_the_newest(db_url):
    db = open_db(db_url, create=True)
    try:
        for i in range(3):
            ingest_records(db, [make_record("CNα", 7.0 + i)], message=f"commit {i}")
    finally:
        db.close()

    def log(*opts):
        res = CliRunner().invoke(cli, ["--db", db_url, "log", "--json", *opts])
        assert res.exit_code == 0, res.output
        return [c["message"] for c in json.loads(res.output)]

    assert log() == ["commit 2", "commit 1", "commit 0"]
    assert log("-n", "1") == ["commit 2"]
    assert log("--max-count", "2") == ["commit 2", "commit 1"]
    res = CliRunner().invoke(cli, ["--db", db_url, "log", "-n", "0"])
    assert res.exit_code == 2


def test_ingest_facility_is_stored_with_identification_results(db_url, tmp_path):
    path = tmp_path / "id.json"
    path.write_text(json.dumps(identify_document(("#2", "#3"))))
    runner = CliRunner()
    assert runner.invoke(cli, ["--db", db_url, "init"]).exit_code == 0
    res = runner.invoke(cli, ["--db", db_url, "ingest", str(path), "--model", "DREV-ISL",
                              "-m", "tests", "--facility", "Rig 7 at ISL"])
    assert res.exit_code == 0, res.output
    df = query(db_url)
    assert len(df) > 0 and set(df["facility"]) == {"Rig 7 at ISL"}
    # without the option: the default of the help, "MiRo rig"
    other = Path(str(tmp_path / "other.sqlite"))
    res = runner.invoke(cli, ["--db", str(other), "init"])
    res = runner.invoke(cli, ["--db", str(other), "ingest", str(path), "--model", "DREV-ISL",
                              "-m", "tests"])
    assert res.exit_code == 0, res.output
    assert set(query(str(other))["facility"]) == {"MiRo rig"}


def test_query_filters_keep_only_the_matching_values(filled):
    run, _ = filled

    def labels(opts):
        doc = json.loads(run("query", "--json", *opts).output)
        return {_label(r["value"], SHIFT) for r in doc["records"]}

    assert labels([]) == set(ROWS)
    _check_filters(labels)


TABLE1 = Path(__file__).resolve().parents[3] / "cases/drev_isl_m2/reference/table1.toml"


def test_json_of_ingest_tag_export_and_revert_describe_what_was_done(db_url, tmp_path):
    """The --json documents of the writing commands: counts read off the ingested file
    (one [[value]] table per value), the commit each acted on, the file written, the
    message and author given to tag and revert."""
    n = sum(1 for line in TABLE1.read_text().splitlines() if line.strip() == "[[value]]")
    runner = CliRunner()

    def run(*args):
        res = runner.invoke(cli, ["--db", db_url, *args])
        assert res.exit_code == 0, (args, res.output)
        return json.loads(res.output)

    init = run("init", "--json")
    assert init["backend"] == ("postgresql" if db_url.startswith("postgresql") else "sqlite")
    assert isinstance(init["schema_version"], int) and init["schema_version"] >= 1
    ing = run("ingest", str(TABLE1), "-m", "Table 1", "--json")
    assert (ing["n_records"], ing["n_added"], ing["n_changed"]) == (n, n, 0)
    commit = ing["commit"]["id"]
    assert ing["head"] == commit and ing["commit"]["message"] == "Table 1"
    tag = run("tag", "paper", "-m", "as printed", "--author", "Tag Author", "--json")
    assert (tag["name"], tag["commit_id"], tag["message"]) == ("paper", commit, "as printed")
    assert tag["author"] == "Tag Author"
    out = tmp_path / "t1.csv"
    exp = run("export", "--format", "csv", "--out", str(out), "--json")
    assert (exp["values"], exp["commit"], exp["format"]) == (n, commit, "csv")
    assert len(_csv_values(out)) == n
    rev = run("revert", commit, "-m", "undo", "--author", "Rev Author", "--json")
    assert (rev["message"], rev["author"]) == ("undo", "Rev Author")
    assert (rev["reverts_id"], rev["n_removed"], rev["n_added"], rev["kind"]) == (
        commit, n, 0, "revert")
    assert rev["parent_id"] == commit
