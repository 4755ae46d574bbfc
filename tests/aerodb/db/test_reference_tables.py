"""The bundled reference tables against their sources, parsed independently.

The paper's Tables 1 and 2 are read from the paper's text (shared/paper), the
Basic Finner Tables VIII and IX from the notes (shared/notes/reference-aero-data.md);
the values stored from our TOML/CSV transcriptions must equal them.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from aerodb.db import ingest_records
from aerodb.db.io import read_records
from aerodb.db.query import query

REPO = Path(__file__).resolve().parents[3]
DREV = REPO / "cases/drev_isl_m2/reference"
FINNER = REPO / "cases/basic_finner/reference"


def _num(cell: str) -> float | None:
    cell = cell.strip().replace("−", "-")
    return None if cell in ("", "-", "—") else float(cell)


def _md_rows(text: str, first_cell: str) -> list[list[str]]:
    rows = []
    for line in text.splitlines():
        if line.startswith("|") and re.match(first_cell, line.strip("| ").split("|")[0].strip()):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


@pytest.fixture(scope="module")
def shared(samples_dir: Path) -> Path:
    return samples_dir.parent


@pytest.fixture
def stored(db):
    files = [
        DREV / "table1.toml",
        DREV / "table2.toml",
        FINNER / "table9.toml",
        FINNER / "table8.csv",
    ]
    ingest_records(db, [r for f in files for r in read_records(f)], message="reference tables")
    return query(db)


def _one(df, **match) -> float:
    sel = df
    for k, v in match.items():
        sel = sel[sel[k] == v]
    assert len(sel) == 1, match
    return float(sel["value"].iloc[0])


def test_paper_table1(shared, stored):
    paper = next((shared / "paper").glob("*.txt")).read_text()
    part = paper[: paper.index("Table 1. Global aerodynamic coefficients")]
    rows = {r[0]: [_num(c) for c in r[1:]] for r in _md_rows(part, r"\$C_")[-3:]}
    names = {"$C_{X0}$": "CX0", "$C_{N\\alpha}$": "CNα", "$C_{m\\alpha,base}$": "Cmα"}
    columns = [("cavity", "cfd"), ("reference", "cfd"), ("reference", "wind_tunnel")]
    assert set(rows) == set(names)
    drev = stored[stored.model == "DREV-ISL"]
    for symbol, values in rows.items():
        for (variant, kind), printed in zip(columns, values, strict=True):
            got = _one(drev, coefficient=names[symbol], variant=variant, source_kind=kind)
            assert got == printed, (symbol, variant, kind)
    base = drev[drev.coefficient == "Cmα"]
    assert set(base[base.source_kind != "free_flight"].moment_ref) >= {"base"}


def test_paper_table2(shared, stored):
    paper = next((shared / "paper").glob("*.txt")).read_text()
    part = paper[: paper.index("Table 2. Aerodynamic coefficients measurement results")]
    rows = _md_rows(part, r"Test #\d")[-3:]
    drev = stored[(stored.model == "DREV-ISL") & (stored.moment_ref == "cg")]
    for test, freq, cma, cma_ff, cmq, cmq_ff in rows:
        number = test.split()[-1]
        miro = drev[(drev.source_kind == "wind_tunnel") & (drev.test_number == number)]
        assert _one(miro, coefficient="Cmα") == _num(cma)
        params = miro[miro.coefficient == "Cmα"]["parameters"].iloc[0]
        assert f'"frequency_hz": {_num(freq)}' in params
        if _num(cmq) is None:
            assert miro[miro.coefficient == "Cmq+Cmα̇"].empty  # test #1 has no Cmq
        else:
            assert _one(miro, coefficient="Cmq+Cmα̇") == _num(cmq)
        ff = drev[drev.source_kind == "free_flight"]
        if _num(cma_ff) is not None:
            assert _one(ff, coefficient="Cmα") == _num(cma_ff)
            assert _one(ff, coefficient="Cmq+Cmα̇") == _num(cmq_ff)
    assert set(drev["normalisation"].dropna()) == {"qd/V"}


def test_basic_finner_table9(shared, stored):
    notes = (shared / "notes/reference-aero-data.md").read_text()
    part = notes[notes.index("### 2.3 Table IX") : notes.index("Suggested tolerances")]
    rows = _md_rows(part, r"\d\.\d{3}$")
    assert len(rows) == 8
    t9 = stored[stored.test_number == "Table IX (6-DOF multiple fit)"]
    for mach, cx0, cna, cma, cmq, pe, dbsq, _xcp in rows:
        at = t9[t9.mach == _num(mach)]
        assert _one(at, coefficient="CX0") == _num(cx0)
        assert _one(at, coefficient="CNα") == _num(cna)
        assert _one(at, coefficient="Cmα") == _num(cma)
        assert _one(at, coefficient="Cmq+Cmα̇") == _num(cmq)
        damp = at[at.coefficient == "Cmq+Cmα̇"].iloc[0]
        assert damp.uncertainty == pytest.approx(abs(_num(cmq)) * _num(pe) / 100)
        assert damp.uncertainty_kind == "probable_error" and damp.rating == "A-"
        assert f'"mean_dbsq_deg2": {_num(dbsq)}' in damp.parameters
    # CG 5.50 calibres of 30 mm from the nose
    assert list(t9.moment_ref_x_m.dropna()) == pytest.approx([5.5 * 0.030] * 16)
    assert list(t9.ref_area_m2) == pytest.approx([math.pi * 0.030**2 / 4] * 32)


def test_basic_finner_table8(shared, stored):
    notes = (shared / "notes/reference-aero-data.md").read_text()
    part = notes[notes.index("### 2.2 Table VIII") : notes.index("### 2.3 Table IX")]
    rows = _md_rows(part, r"DA\d{8}")
    assert len(rows) == 25
    t8 = stored[stored.test_number.str.startswith("DA")]
    assert len(t8) == 100
    for shot, mach, dbsq, cx0, cna, cma, cmq, pe, flag in rows:
        at = t8[t8.test_number == shot]
        assert set(at.mach) == {_num(mach)}
        for coef, printed in (("CX0", cx0), ("CNα", cna), ("Cmα", cma), ("Cmq+Cmα̇", cmq)):
            assert _one(at, coefficient=coef) == _num(printed), (shot, coef)
        damp = at[at.coefficient == "Cmq+Cmα̇"].iloc[0]
        if _num(pe) is None:
            assert damp.uncertainty is None or math.isnan(damp.uncertainty)
        else:
            assert damp.uncertainty == pytest.approx(abs(_num(cmq)) * _num(pe) / 100)
        assert (flag == "ok") == ("transcriber's flag" not in at.note.iloc[0])
        assert f'"dbsq_deg2": {_num(dbsq)}' in damp.parameters
