"""Regression against reference tables: the paper's Table 2 and the Basic Finner Table IX.

The Table 2 inputs are what the identification would store: the printed B = 2πf and
the notes' A through the package's Eq 13/14 code; the expected numbers are printed
(table2.toml) or computed by the reference notes, never by the test.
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
from aerodb.identify.coefficients import ModelReference, cm_alpha_from_b, cm_q_from_a
from cfd_postproc.flow import FreeStream

REPO = Path(__file__).resolve().parents[3]
TABLE2 = REPO / "cases/drev_isl_m2/reference/table2.toml"
TABLE9 = REPO / "cases/basic_finner/reference/table9.toml"

D, IY = 0.040, 9.3e-4  # the paper's calibre [m] and Iy [kg m²]
REF = ModelReference(D, IY)
# Table 2's printed frequencies [Hz], and the A [1/s] its printed Cmq stand for on the CFD
# free stream according to reference-aero-data.md §1.3 (computed there by its own script)
PRINTED_F = {"#1": 29.60, "#2": 29.86, "#3": 29.53}
NOTES_A = {"#2": -11.09, "#3": -11.15}


def _miro(record, test: str, coefficient: str, value: float):
    """A value as the identification would store it for MiRo test ``test``."""
    return record(
        coefficient,
        value,
        configuration=Configuration("DREV-ISL", "cavity", 0.105, "base"),
        # table2.toml selects source kind "synthetic" (the bundled MiRo tests are rendered,
        # not measured), and these values are computed from printed numbers, not measured
        source=Source("synthetic", program="aerodb.identify", test_number=test),
        moment_ref="cg",
        moment_ref_x_m=0.105,
    )


def _table2_inputs(record, fs: FreeStream) -> list:
    """What the identification stores: the printed B and A through its Eq 13/14 code."""
    cm_alpha = [
        _miro(record, k, "Cmα", cm_alpha_from_b(2 * math.pi * f, fs, REF))
        for k, f in PRINTED_F.items()
    ]
    cm_q = [_miro(record, k, "Cmq+Cmα̇", cm_q_from_a(a, fs, REF)) for k, a in NOTES_A.items()]
    return cm_alpha + cm_q


def test_regress_passes_the_printed_b_and_a_through_eq13_14_on_the_cfd_basis(db, record):
    """The regression of the printed Table 2 against the values our Eq 13/14 code gives.

    The expected values are the paper's (table2.toml, as printed) and the notes' own
    computation (reference-aero-data.md §1.3: -4.471, -4.550, -4.450 to the third
    decimal), not this package's.
    """
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    ingest_records(db, read_records(TABLE2), message="paper Table 2")  # never compared with itself
    ingest_records(db, _table2_inputs(record, fs), message="MiRo identification")
    rep = regress(db, TABLE2)
    t = rep.table.set_index(["coefficient", "test_number"])
    assert rep.passed and rep.n_compared == 5
    assert set(t["status"]) == {"pass", "skipped"}  # the free-flight rows are skipped
    assert t.loc[("Cmα", "#2"), "value"] == pytest.approx(-4.550, abs=5e-4)
    assert t.loc[("Cmα", "#3"), "value"] == pytest.approx(-4.450, abs=5e-4)
    # known discrepancy of the paper: test #1 does not close (-4.471 from 29.60 Hz against
    # the printed -4.52).  table2.toml gives #1 its own tolerance 0.06 and says why; the
    # delta is pinned here so the discrepancy stays visible
    assert t.loc[("Cmα", "#1"), "delta"] == pytest.approx(-4.471 + 4.52, abs=1e-3)
    assert t.loc[("Cmα", "#1"), "tolerance"] == 0.06
    # A printed to 0.01 1/s: ±0.005 × 37.1/11.09 = ±0.017 on Cmq
    assert t.loc[("Cmq+Cmα̇", "#2"), "value"] == pytest.approx(-37.1, abs=0.02)
    assert t.loc[("Cmq+Cmα̇", "#3"), "value"] == pytest.approx(-37.3, abs=0.02)
    rep.raise_if_failed()


def test_table2_fails_on_the_stated_tunnel_stagnation_basis(db, record):
    # p0 = 4.1 bar, T0 = 298 K gives Cmα 2.4 % smaller in magnitude: regress must catch it
    fs = FreeStream.from_stagnation(mach=2.0, p0_pa=4.1e5, t0_k=298.0)
    ingest_records(db, _table2_inputs(record, fs), message="MiRo, wrong basis")
    rep = regress(db, TABLE2)
    t = rep.table.set_index(["coefficient", "test_number"])
    assert t.loc[("Cmα", "#2"), "status"] == "FAIL" and t.loc[("Cmα", "#3"), "status"] == "FAIL"
    # the notes' §1.3 values on this basis: -4.362, -4.439, -4.341 (to ±5e-4)
    assert t.loc[("Cmα", "#2"), "delta"] == pytest.approx(-4.439 + 4.55, abs=1e-3)
    assert t.loc[("Cmα", "#3"), "delta"] == pytest.approx(-4.341 + 4.45, abs=1e-3)
    assert t.loc[("Cmα", "#1"), "delta"] == pytest.approx(-4.362 + 4.52, abs=1e-3)
    assert not rep.passed and rep.n_failed == 3  # #1 fails too (Δ 0.16 > 0.06)
    with pytest.raises(
        RegressionFailure, match=r"3 of 7 comparisons .* failed.*Cmα DREV-ISL/cavity M 2 test #2"
    ):
        rep.raise_if_failed()


def test_missing_values_fail_unless_the_table_says_skip(db, record):
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    ingest_records(db, _table2_inputs(record, fs)[1:2], message="only test #2 Cmα")
    rep = regress(db, TABLE2)
    assert list(rep.table["status"]).count("missing") == 4 and not rep.passed
    with pytest.raises(RegressionFailure, match="test #1: no database value"):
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
    cg = {"moment_ref": "cg", "moment_ref_x_m": 0.165, "moment_ref_datum": "nose"}
    preds = [
        _finner(record, "CX0", 0.484 * 1.15),  # +15 % of 20 %: pass
        _finner(record, "CNα", 10.52 * 0.85 * math.pi / 180, unit="1/deg"),  # -15 %, per degree
        _finner(record, "Cmα", -18.904 + 3.0, **cg),  # X_cp band 0.3·10.52 = 3.156: pass
        _finner(record, "Cmq+Cmα̇", -306.5 * 1.35, **cg),  # +35 % of 30 %: FAIL
        _finner(
            record, "Cmα", -18.904, moment_ref="cg", moment_ref_x_m=0.183, moment_ref_datum="nose"
        ),
    ]
    c1 = ingest_records(db, preds, message="CFD at M 2.375").commit
    rep = regress(db, TABLE9)
    compared = rep.table[rep.table.status.isin(["pass", "FAIL"])].set_index("coefficient")
    assert list(compared.index) == [
        "CX0",
        "CNα",
        "Cmα",
        "Cmq+Cmα̇",
    ]  # the 0.183 m moment is not matched
    assert list(compared["status"]) == ["pass", "pass", "pass", "FAIL"]
    assert compared.loc["CNα", "value"] == pytest.approx(10.52 * 0.85)  # compared per radian
    assert compared.loc["Cmq+Cmα̇", "tolerance"] == pytest.approx(0.30 * 306.5)
    assert (rep.table.status == "missing").sum() == 28 and rep.n_failed == 1  # other groups skipped
    # as of an older commit: the fixed damping was not there yet
    ingest_records(db, [_finner(record, "Cmq+Cmα̇", -306.5 * 1.1, **cg)], message="finer mesh")
    assert regress(db, TABLE9).passed
    assert not regress(db, TABLE9, as_of=c1.id).passed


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
