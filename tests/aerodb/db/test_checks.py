"""The kinds of check of aerodb.db.regress: validation against the combined uncertainty,
the reference-point transfer, its refusal, and the bundled tables' kinds.

Every expected number is worked out here by hand from the stated rule (half the last
printed digit; U = 2·sqrt(u_value² + u_ref²); Cm_B = Cm_A − CNα (x_B − x_A)/d), never
taken from the code under test.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from aerodb.db import ingest_records
from aerodb.db.io.toml_tables import read_toml
from aerodb.db.regress import (
    ReferencePoint,
    check_kind,
    check_reference_points,
    printed_half_digit,
    regress,
)
from aerodb.errors import ConfigError

REPO = Path(__file__).resolve().parents[3]
S = math.pi * 0.04**2 / 4

HEAD = f"""
[table]
title = "hand-made"
citation = "test"
[defaults]
model = "DREV-ISL"
variant = "cavity"
mach = 2.0
ref_length_m = 0.04
ref_area_m2 = {S!r}
grade = "printed"
source_kind = "wind_tunnel"
unit = "1/rad"
"""


def _table(tmp_path: Path, body: str, name: str = "t.toml") -> Path:
    p = tmp_path / name
    p.write_text(HEAD + textwrap.dedent(body))
    return p


@pytest.mark.parametrize(
    ("value", "half"),
    [(-4.52, 0.005), (14.12, 0.005), (-37.1, 0.05), (0.53, 0.005), (7.0, 0.5), (1e-05, 5e-06),
     (0.445, 0.0005)],
)
def test_half_the_last_printed_digit(value, half):
    assert printed_half_digit(value) == pytest.approx(half, rel=1e-12)


VALIDATION = """
[[value]]
coefficient = "CNα"
value = 7.06

[regress]
kind = "validation"
match = ["coefficient", "model", "variant", "mach"]
[regress.select]
source_kind = "cfd"
"""


def test_validation_compares_the_deviation_with_the_combined_uncertainty(db, record, tmp_path):
    ref = _table(tmp_path, VALIDATION)
    # ours 8.0 ± 0.03 (σ): Δ = 0.94, u_ref = 0.005 (none stated), U = 2·sqrt(0.03² + 0.005²)
    ingest_records(db, [record("CNα", 8.0, variant="cavity", uncertainty=0.03,
                               uncertainty_kind="sigma")], message="cfd")
    rep = regress(db, ref)
    row = rep.table.iloc[0]
    assert rep.kind == "validation" and not rep.gates
    assert row["check"] == "validation" and row["status"] == "FAIL"
    assert row["delta"] == pytest.approx(0.94)
    assert row["u_ref"] == pytest.approx(0.005) and row["u_value"] == pytest.approx(0.03)
    assert row["tolerance"] == pytest.approx(2 * math.sqrt(0.03**2 + 0.005**2))
    assert "half its last digit" in row["u_basis"] and "ours: stated sigma" in row["u_basis"]
    # ours 7.08 with a 95 % half-width 0.0196 (σ 0.01): U = 2·sqrt(0.01² + 0.005²) = 0.02236
    ingest_records(db, [record("CNα", 7.08, variant="cavity", uncertainty=0.0196,
                               uncertainty_kind="ci95")], message="better")
    row = regress(db, ref).table.iloc[0]
    assert row["u_value"] == pytest.approx(0.01)
    assert row["tolerance"] == pytest.approx(0.022360679775)
    assert row["status"] == "pass"  # |Δ| = 0.02 <= 0.02236


def test_validation_without_our_uncertainty_says_so(db, record, tmp_path):
    ref = _table(tmp_path, VALIDATION)
    ingest_records(db, [record("CNα", 7.065, variant="cavity")], message="cfd")
    row = regress(db, ref).table.iloc[0]
    assert row["u_value"] == 0 and "ours: not stated (0)" in row["u_basis"]
    assert row["tolerance"] == pytest.approx(0.01) and row["status"] == "pass"  # 0.005 <= 0.01


def test_a_stated_reference_uncertainty_is_used(db, record, tmp_path):
    # probable error 4 % of 306.5 = 12.26, as σ: 12.26 / 0.6745
    body = """
    [[value]]
    coefficient = "Cmq+Cmα̇"
    value = -306.5
    normalisation = "qd/V"
    moment_ref = "cg"
    moment_ref_x_m = 0.105
    moment_ref_datum = "base"
    uncertainty = "4%"
    uncertainty_kind = "probable_error"
    [regress]
    kind = "validation"
    [regress.select]
    source_kind = "cfd"
    """
    ingest_records(db, [record("Cmq+Cmα̇", -330.0, variant="cavity")], message="cfd")
    row = regress(db, _table(tmp_path, body)).table.iloc[0]
    sigma = 0.04 * 306.5 / 0.6745
    assert row["u_ref"] == pytest.approx(sigma)
    assert row["tolerance"] == pytest.approx(2 * sigma)  # ours not stated
    assert row["status"] == "pass"  # |Δ| = 23.5 <= 36.35


def test_a_validation_has_no_tolerance(db, record, tmp_path):
    ref = _table(tmp_path, VALIDATION + '[regress.tolerance]\n"CNα" = { rel = 0.2 }\n')
    with pytest.raises(ConfigError, match="validation has no tolerance"):
        regress(db, ref)
    body = VALIDATION.replace('value = 7.06', 'value = 7.06\nregress = { abs = 0.5 }')
    ingest_records(db, [record("CNα", 8.0, variant="cavity")], message="cfd")
    with pytest.raises(ConfigError, match="no tolerance"):
        regress(db, _table(tmp_path, body, "u.toml"))


def test_a_known_discrepancy_is_compared_and_marked(db, record, tmp_path):
    body = VALIDATION.replace(
        "value = 7.06", 'value = 7.06\nregress = { discrepancy = "the paper disagrees" }')
    ingest_records(db, [record("CNα", 8.0, variant="cavity")], message="cfd")
    row = regress(db, _table(tmp_path, body)).table.iloc[0]
    assert row["status"] == "FAIL" and row["tolerance"] == pytest.approx(0.01)
    assert "known discrepancy: the paper disagrees" in row["note"]


def test_kinds_are_checked_and_only_validation_does_not_gate(db, record, tmp_path):
    with pytest.raises(ConfigError, match="kind must be one of"):
        check_kind(read_toml(_table(tmp_path, VALIDATION.replace('"validation"', '"proof"'))))
    body = VALIDATION.replace('"validation"', '"consistency"') + (
        '[regress.tolerance]\n"CNα" = { rel = 0.01 }\n')
    ingest_records(db, [record("CNα", 8.0, variant="cavity")], message="cfd")
    rep = regress(db, _table(tmp_path, body, "c.toml"))
    assert rep.kind == "consistency" and rep.gates and not rep.passed
    assert set(rep.table["check"]) == {"consistency"}


TRANSFER = """
[defaults.parameters]
[[value]]
coefficient = "Cmα"
value = -4.55
cg_x_m = 0.104
cg_datum = "base"
moment_ref = "cg"
moment_ref_x_m = 0.104
moment_ref_datum = "base"

[[value]]
coefficient = "Cmq+Cmα̇"
value = -37.1
normalisation = "qd/V"
cg_x_m = 0.104
cg_datum = "base"
moment_ref = "cg"
moment_ref_x_m = 0.104
moment_ref_datum = "base"

[regress]
kind = "validation"
match = ["coefficient", "model", "variant", "moment_ref", "mach"]
[regress.select]
source_kind = "cfd"
"""
XFER = '[regress.transfer]\nx_m = 0.105\ndatum = "base"\ncn_alpha = { cavity = 6.95 }\n'


def test_moments_are_transferred_to_the_compared_point(db, record, tmp_path):
    ref = _table(tmp_path, TRANSFER + XFER)
    # Cm_B = Cm_A − CNα (x_B − x_A)/d = −4.55 − 6.95 · 0.001 / 0.04
    moved = -4.55 - 6.95 * 0.001 / 0.04
    ingest_records(db, [record("Cmα", moved, variant="cavity"),
                        record("Cmq+Cmα̇", -37.1, variant="cavity")], message="cfd")
    rep = regress(db, ref)
    assert rep.transfer.startswith("transferred from 0.104 m to 0.105 m")
    cm = rep.table[rep.table.coefficient == "Cmα"].iloc[0]
    assert cm["reference"] == pytest.approx(moved) and cm["delta"] == pytest.approx(0, abs=1e-12)
    assert cm["moment_ref"] == "cg (0.105 m from base)" and cm["status"] == "pass"
    assert "transferred from 0.104 m to 0.105 m" in cm["note"]
    assert cm["u_ref"] == pytest.approx(0.005)  # of the printed −4.55, not of the moved value
    cmq = rep.table[rep.table.coefficient == "Cmq+Cmα̇"].iloc[0]
    assert cmq["status"] == "refused" and "cannot be transferred" in cmq["note"]
    assert rep.n_refused == 1


CASE = ReferencePoint(d_m=0.04, area_m2=S, points_from_base_m={"cg": 0.105, "base": 0.0,
                                                              "nose": 0.24},
                      nose_from_base_m=0.24, where="the test case")


def test_a_table_whose_cg_differs_by_1_mm_is_refused_naming_both(tmp_path):
    ref = read_toml(_table(tmp_path, TRANSFER))
    with pytest.raises(ConfigError) as err:
        check_reference_points(ref, CASE)
    msg = str(err.value)
    assert "0.104 m from the base" in msg and "0.105 m from the base" in msg
    assert "the test case" in msg and "refused" in msg
    assert "transferred from 0.104 m to 0.105 m" in check_reference_points(
        read_toml(_table(tmp_path, TRANSFER + XFER, "x.toml")), CASE)
    # a transfer to another point than the case's is refused too
    wrong = XFER.replace("x_m = 0.105", "x_m = 0.1055")
    with pytest.raises(ConfigError, match=r"0\.1055 m from the base.*0\.105 m from the base"):
        check_reference_points(read_toml(_table(tmp_path, TRANSFER + wrong, "w.toml")), CASE)


def test_d_and_s_must_be_the_cases(tmp_path):
    ref = read_toml(_table(tmp_path, VALIDATION))
    assert check_reference_points(ref, CASE) == ""
    other = ReferencePoint(d_m=0.041, area_m2=S, points_from_base_m={"cg": 0.105})
    with pytest.raises(ConfigError, match=r"reference length d 0\.04 m.*0\.041 m"):
        check_reference_points(ref, other)


def test_a_point_from_the_nose_matches_the_same_point_from_the_base(db, record, tmp_path):
    body = TRANSFER.split("[[value]]\ncoefficient = \"Cmq")[0].replace(
        "0.104", "0.135").replace('"base"', '"nose"') + (
        '[regress]\nkind = "validation"\nbody_length_m = 0.24\n'
        '[regress.select]\nsource_kind = "cfd"\n')
    # 0.135 m from the nose of a 0.24 m body is 0.105 m from the base
    ingest_records(db, [record("Cmα", -4.55, variant="cavity"),
                        record("Cmα", -4.0, variant="cavity", moment_ref_x_m=0.104)],
                   message="cfd")
    rep = regress(db, _table(tmp_path, body))
    compared = rep.table[rep.table.status.isin(["pass", "FAIL"])]
    assert list(compared["value"]) == [pytest.approx(-4.55)]


def test_the_bundled_tables_state_their_kind_and_widen_nothing():
    kinds = {p: check_kind(read_toml(REPO / p)) for p in (
        "cases/drev_isl_m2/reference/solver_forcecoeffs.toml",
        "cases/basic_finner/reference/solver_forcecoeffs.toml",
        "cases/drev_isl_m2/reference/table1.toml",
        "cases/drev_isl_m2/reference/table2.toml",
        "cases/basic_finner/reference/table9.toml")}
    assert [k for p, k in kinds.items() if "solver" in p] == ["consistency"] * 2
    assert {k for p, k in kinds.items() if "table" in p} == {"validation"}
    t2 = read_toml(REPO / "cases/drev_isl_m2/reference/table2.toml")
    for rec, check in zip(t2.records, t2.checks, strict=True):
        assert "abs" not in check and "rel" not in check and not check.get("skip")
        if rec.source.test_number == "#1":
            assert "29.60 Hz" in check["discrepancy"]
    t1 = read_toml(REPO / "cases/drev_isl_m2/reference/table1.toml")
    assert not any(c.get("skip") for c in t1.checks)  # the wind-tunnel column is compared
