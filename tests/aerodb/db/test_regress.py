"""Checks against reference tables: the paper's Table 2 and the Basic Finner Table IX.

Both tables are *validations* (independent measurements): no tolerance, the
deviation is compared with U = 2·sqrt(u_ours² + u_ref²).  The expected numbers
are the printed values and their transfer by the closed form
Cm_B = Cm_A − CN·(x_B − x_A)/d, worked here from the printed numbers, never
taken from the code under test.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from aerodb.db import Condition, Configuration, Source, ingest_records
from aerodb.db.io import read_records
from aerodb.db.io.toml_tables import read_toml
from aerodb.db.regress import regress
from aerodb.errors import ConfigError, RegressionFailure

REPO = Path(__file__).resolve().parents[3]
TABLE2 = REPO / "cases/drev_isl_m2/reference/table2.toml"
TABLE9 = REPO / "cases/basic_finner/reference/table9.toml"

D = 0.040  # the paper's calibre [m]
PRINTED_CMA = {"#1": -4.52, "#2": -4.55, "#3": -4.45}  # Table 2, about 0.104 m from the base
CN_ALPHA_CAVITY = 6.95  # Table 1 CFD, the cavity model [1/rad]: what table2.toml transfers with


def _cfd_cm_alpha(record, value: float, sigma: float, variant: str = "cavity"):
    """Our CFD Cmα about the case's CG (0.105 m from the base), as the sweep stores it."""
    return record(
        "Cmα",
        value,
        configuration=Configuration("DREV-ISL", variant, 0.105, "base"),
        condition=Condition(2.0),
        source=Source("cfd", program="rhoCentralFoam", program_version="v1912"),
        moment_ref="cg",
        moment_ref_x_m=0.105,
        method="surface_integration",
        uncertainty=sigma,
        uncertainty_kind="sigma",
    )


def test_table2_validates_cfd_cm_alpha_against_the_rig_moved_to_the_case_cg(db, record):
    """The rig's Cmα, printed about 0.104 m, is moved to the case's 0.105 m before the
    comparison: Cm(0.105) = Cm(0.104) − CNα·(0.105 − 0.104)/d, x forward from the base."""
    ingest_records(db, read_records(TABLE2), message="paper Table 2")  # never compared with itself
    ours, sigma = -4.70, 0.02
    ingest_records(db, [_cfd_cm_alpha(record, ours, sigma)], message="CFD")
    rep = regress(db, TABLE2)
    t = rep.table[rep.table["coefficient"] == "Cmα"].set_index("test_number")
    u_ref = 0.005  # printed to 0.01, no uncertainty stated: half the last digit
    big_u = 2 * math.sqrt(sigma**2 + u_ref**2)
    for test, printed in PRINTED_CMA.items():
        moved = printed - CN_ALPHA_CAVITY * (0.105 - 0.104) / D
        row = t.loc[test]
        assert row["check"] == "validation"
        assert row["reference"] == pytest.approx(moved, abs=1e-9)
        assert row["delta"] == pytest.approx(ours - moved, abs=1e-9)
        assert row["tolerance"] == pytest.approx(big_u, rel=1e-9)
        assert row["status"] == ("pass" if abs(ours - moved) <= big_u else "FAIL")
    assert list(t.loc[["#1", "#2", "#3"], "status"]) == ["pass", "pass", "FAIL"]
    assert "known discrepancy" in t.loc["#1", "note"]  # test #1 keeps no tolerance of its own
    # the damping rows cannot be moved (they would need CNq+CNα̇): refused, never passed
    cmq = rep.table[rep.table["coefficient"] == "Cmq+Cmα̇"]
    assert set(cmq["status"]) == {"refused"}


def test_table2_does_not_validate_synthetic_miro_values(db, record):
    """The bundled MiRo tests are rendered from Table 2's own frequencies: comparing them
    with Table 2 would be circular, so the table's select leaves them out."""
    rendered = record(
        "Cmα",
        -4.55,
        configuration=Configuration("DREV-ISL", "cavity", 0.105, "base"),
        source=Source("synthetic", program="aerodb.identify", test_number="#2"),
        moment_ref="cg",
        moment_ref_x_m=0.105,
        method="planar_fit",
    )
    ingest_records(db, [rendered], message="synthetic MiRo test")
    rep = regress(db, TABLE2)
    assert rep.n_compared == 0
    with pytest.raises(RegressionFailure):
        rep.raise_if_failed()


def test_missing_values_fail_unless_the_table_says_skip(db, record):
    # only the cavity model's CFD: the free-flight row (the shape without cavity) has no value
    ingest_records(db, [_cfd_cm_alpha(record, -4.70, 0.02)], message="cavity only")
    rep = regress(db, TABLE2)
    missing = rep.table[rep.table["status"] == "missing"]
    assert list(missing["variant"]) == ["reference"] and not rep.passed
    with pytest.raises(RegressionFailure, match="no database value"):
        rep.raise_if_failed()


def _finner(record, coefficient: str, value: float, **kw):
    return record(
        coefficient,
        value,
        configuration=Configuration("Basic Finner", "reference"),
        condition=Condition(2.375),
        source=Source("cfd", program="rhoCentralFoam", program_version="v1912"),
        ref_length_m=0.030,
        ref_area_m2=math.pi * 0.030**2 / 4,
        **kw,
    )


def test_basic_finner_prediction_against_table9(db, record):
    """Table IX at M 2.375: the deviation against U = 2·sqrt(u² + u_range²), u_range the
    printed probable error as σ (PE/0.6745) or, where none is printed, half the last digit."""
    cg = {"moment_ref": "cg", "moment_ref_x_m": 0.165, "moment_ref_datum": "nose"}
    s = {"uncertainty_kind": "sigma"}
    preds = [
        _finner(record, "CX0", 0.484 + 0.003, uncertainty=0.002, **s),  # inside
        _finner(record, "CNα", 10.52 * math.pi / 180 * 1.15, unit="1/deg",
                uncertainty=0.05 * math.pi / 180, **s),  # 15 % high, per degree: outside
        _finner(record, "Cmα", -18.904 + 0.05, uncertainty=0.03, **cg, **s),  # inside
        _finner(record, "Cmq+Cmα̇", -306.5 * 1.05, uncertainty=5.0, **cg, **s),
        _finner(record, "Cmα", -18.904, moment_ref="cg", moment_ref_x_m=0.183,
                moment_ref_datum="nose", uncertainty=0.03, **s),  # another point: not matched
    ]
    c1 = ingest_records(db, preds, message="CFD at M 2.375").commit
    rep = regress(db, TABLE9)
    compared = rep.table[rep.table.status.isin(["pass", "FAIL"])].set_index("coefficient")
    assert list(compared.index) == ["CX0", "CNα", "Cmα", "Cmq+Cmα̇"]
    expect = {  # (ours, u_ours, reference, u_ref) worked from the printed table
        "CX0": (0.487, 0.002, 0.484, 0.0005),
        "CNα": (10.52 * 1.15, 0.05, 10.52, 0.005),
        "Cmα": (-18.854, 0.03, -18.904, 0.0005),
        "Cmq+Cmα̇": (-306.5 * 1.05, 5.0, -306.5, 0.04 * 306.5 / 0.6745),
    }
    for coef, (ours, u, ref, u_ref) in expect.items():
        row = compared.loc[coef]
        big_u = 2 * math.sqrt(u**2 + u_ref**2)
        assert row["value"] == pytest.approx(ours)  # compared per radian
        assert row["tolerance"] == pytest.approx(big_u, rel=1e-6)
        assert row["status"] == ("pass" if abs(ours - ref) <= big_u else "FAIL"), coef
    assert list(compared["status"]) == ["pass", "FAIL", "pass", "pass"]
    # as of an older commit: a better CNα is not there yet
    ingest_records(db, [_finner(record, "CNα", 10.52 * math.pi / 180, unit="1/deg",
                                uncertainty=0.05 * math.pi / 180, **s)], message="finer mesh")
    def cn_alpha_status(**kw):
        t = regress(db, TABLE9, **kw).table
        return t[(t["coefficient"] == "CNα") & (t["mach"] == 2.375)]["status"].tolist()

    assert cn_alpha_status() == ["pass"] and cn_alpha_status(as_of=c1.id) == ["FAIL"]


def test_nothing_compared_is_a_failure(db, record):
    ingest_records(db, read_records(TABLE9), message="the table itself")
    rep = regress(db, TABLE9)
    assert rep.n_compared == 0 and not rep.passed
    with pytest.raises(RegressionFailure, match="nothing to compare"):
        rep.raise_if_failed()


@pytest.mark.parametrize(
    ("regress_section", "match"),
    [
        ('[regress]\ncolour = "red"\n', r"unknown key\(s\) \['colour'\]"),
        ('[regress]\nmatch = ["shape"]\n', r"match: unknown field\(s\) \['shape'\]"),
        ('[regress]\nmissing = "ignore"\n', "missing must be"),
        ("[regress]\n", r"no tolerance for CX0"),
        ("[regress.tolerance]\nCX0 = { abs = -1 }\n", "must be finite and non-negative"),
        ("[regress.tolerance]\nCX0 = { tol = 1 }\n", r"unknown tolerance key\(s\) \['tol'\]"),
        (
            '[regress.select]\ncolour = "red"\n[regress.tolerance]\nCX0 = { abs = 1 }\n',
            "select: unknown filter",
        ),
    ],
)
def test_bad_regress_sections(db, tmp_path, regress_section, match, record):
    ingest_records(db, [record("CX0", 0.5)], message="m")
    p = tmp_path / "ref.toml"
    p.write_text(
        '[defaults]\nmodel = "M"\nsource_kind = "literature"\ncitation = "c"\nref_area_m2 = 1.0\n'
        'grade = "printed"\n[[value]]\ncoefficient = "CX0"\nmach = 2.0\nvalue = 0.5\nunit = "1"\n'
        + regress_section
    )
    with pytest.raises(ConfigError, match=match):
        regress(db, read_toml(p))
