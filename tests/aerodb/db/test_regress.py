"""Regression against reference tables: the paper's Table 2 and the Basic Finner Table IX."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from aerodb.db import Condition, Configuration, Source, ingest_records
from aerodb.db.io import read_records
from aerodb.db.io.toml_tables import read_toml
from aerodb.db.regress import regress
from aerodb.errors import ConfigError, RegressionFailure
from cfd_postproc.flow import FreeStream

REPO = Path(__file__).resolve().parents[3]
TABLE2 = REPO / "cases/drev_isl_m2/reference/table2.toml"
TABLE9 = REPO / "cases/basic_finner/reference/table9.toml"

D, IY = 0.040, 9.3e-4  # the paper's calibre [m] and Iy [kg m²]
S = math.pi * D**2 / 4


def _miro(record, test: str, coefficient: str, value: float):
    """A value as the identification would store it for MiRo test ``test``."""
    return record(
        coefficient,
        value,
        configuration=Configuration("DREV-ISL", "cavity", 0.105, "base"),
        source=Source("wind_tunnel", program="aerodb.identify", test_number=test),
        moment_ref="cg",
        moment_ref_x_m=0.105,
    )


def _eq14_cm_alpha(f_hz: float, fs: FreeStream) -> float:
    """Cmα from the frequency: B = 2πf = sqrt(-ρSV²d·Cmα/(2Iy)) (the paper's Eq. 14)."""
    return -2 * IY * (2 * math.pi * f_hz) ** 2 / (fs.rho * S * fs.velocity**2 * D)


def _eq13_cm_q(a_per_s: float, fs: FreeStream) -> float:
    """Cmq from the damping: A = ρSVd²·Cmq/(4Iy) (the paper's Eq. 13)."""
    return 4 * IY * a_per_s / (fs.rho * S * fs.velocity * D**2)


def _table2_inputs(record, fs: FreeStream) -> list:
    return [
        _miro(record, "#1", "Cmα", _eq14_cm_alpha(29.60, fs)),
        _miro(record, "#2", "Cmα", _eq14_cm_alpha(29.86, fs)),
        _miro(record, "#3", "Cmα", _eq14_cm_alpha(29.53, fs)),
        _miro(record, "#2", "Cmq+Cmα̇", _eq13_cm_q(-11.09, fs)),
        _miro(record, "#3", "Cmq+Cmα̇", _eq13_cm_q(-11.15, fs)),
    ]


def test_table2_reproduced_on_the_cfd_free_stream_basis(db, record):
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    ingest_records(db, read_records(TABLE2), message="paper Table 2")  # never compared with itself
    ingest_records(db, _table2_inputs(record, fs), message="MiRo identification")
    rep = regress(db, TABLE2)
    t = rep.table.set_index(["coefficient", "test_number"])
    assert rep.passed and rep.n_compared == 5
    assert set(t["status"]) == {"pass", "skipped"}  # the free-flight rows are skipped
    assert t.loc[("Cmα", "#2"), "value"] == pytest.approx(-4.550, abs=5e-4)
    assert t.loc[("Cmα", "#3"), "value"] == pytest.approx(-4.450, abs=5e-4)
    # test #1 does not close (-4.471 from 29.60 Hz against the printed -4.52): it passes
    # only on its own loosened tolerance
    assert t.loc[("Cmα", "#1"), "delta"] == pytest.approx(-4.471 + 4.52, abs=1e-3)
    assert t.loc[("Cmα", "#1"), "tolerance"] == 0.06
    assert t.loc[("Cmq+Cmα̇", "#2"), "value"] == pytest.approx(-37.1, rel=2e-3)
    rep.raise_if_failed()


def test_table2_fails_on_the_stated_tunnel_stagnation_basis(db, record):
    # p0 = 4.1 bar, T0 = 298 K gives Cmα 2.4 % smaller in magnitude: regress must catch it
    fs = FreeStream.from_stagnation(mach=2.0, p0_pa=4.1e5, t0_k=298.0)
    ingest_records(db, _table2_inputs(record, fs), message="MiRo, wrong basis")
    rep = regress(db, TABLE2)
    t = rep.table.set_index(["coefficient", "test_number"])
    assert t.loc[("Cmα", "#2"), "status"] == "FAIL" and t.loc[("Cmα", "#3"), "status"] == "FAIL"
    assert t.loc[("Cmα", "#2"), "delta"] == pytest.approx(0.024 * 4.55, rel=0.1)
    assert not rep.passed and rep.n_failed == 3  # #1 fails too (Δ 0.18 > 0.06)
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
