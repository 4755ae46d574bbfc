"""DAVE-ML export: grid layout, checkData verification against scipy, corrupt and foreign files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from aerodb.db import Condition
from aerodb.db.io.daveml import read_daveml, verify_checkdata, write_daveml
from aerodb.errors import CheckDataError, RecordFileError


@pytest.fixture
def grid_records(record):
    machs, alphas = (1.5, 2.0, 3.0), (0.0, 1.0, 2.0, 4.0)
    return (
        [record("CN", 0.1 * a + 0.01 * m * a, mach=m, alpha_deg=a) for m in machs for a in alphas],
        machs,
        alphas,
    )


def test_full_grid_is_one_2d_table_that_scipy_reproduces(tmp_path, grid_records):
    recs, machs, alphas = grid_records
    p = tmp_path / "g.dml"
    assert write_daveml(recs, p, version="abc") == 1
    assert verify_checkdata(p) == 2  # first and last point of a 2-D table
    back = read_daveml(p)
    assert back == sorted(recs, key=lambda r: (r.condition.mach, r.condition.alpha_rad))
    # the stored grid, read with the peer interpolator, matches the source function between points
    from aerodb.db.io.daveml import _Model, _parse

    model = _Model(p, _parse(p))
    (var,) = model.functions
    peer = RegularGridInterpolator(
        (np.array(machs), np.radians(alphas)),
        np.array([[0.1 * a + 0.01 * m * a for a in alphas] for m in machs]),
    )
    x = {"mach": 1.75, "alpha": math.radians(1.5)}
    assert model.evaluate(var, x) == pytest.approx(
        float(peer([[x["mach"], x["alpha"]]])[0]), rel=1e-12
    )


def test_ragged_points_and_repeated_breakpoints_split_into_valid_tables(tmp_path, record):
    recs = [
        record("CN", 0.1, mach=2.0, alpha_deg=1.0),
        record("CN", 0.2, mach=2.0, alpha_deg=2.0),
        record("CN", 0.3, mach=3.0, alpha_deg=1.0),  # no (3.0, 2.0): not a full grid
        record("CNα", 7.0, mach=2.0, test_number="a"),
        # same Mach, another condition (Reynolds): cannot share the Mach breakpoint
        record("CNα", 7.1, condition=Condition(2.0, reynolds=1e6), test_number="a"),
    ]
    p = tmp_path / "r.dml"
    n = write_daveml(recs, p)
    assert n == 4  # CN at α=1° over Mach, CN at α=2°, and two CNα tables
    assert sorted(read_daveml(p), key=repr) == sorted(recs, key=repr)


def test_altered_value_fails_checkdata(tmp_path, grid_records):
    recs, _, _ = grid_records
    p = tmp_path / "g.dml"
    write_daveml(recs, p)
    text = p.read_text()
    last = repr(recs[-1].value)  # the last point is a check shot
    p.write_text(text.replace(f", {last}</dataTable>", f", {recs[-1].value + 0.01!r}</dataTable>"))
    with pytest.raises(CheckDataError, match=r"staticShot 't0001_cn_unknown point 12'.*checkData says"):
        read_daveml(p)
    assert len(read_daveml(p, verify=False)) == len(recs)


def test_malformed_and_foreign_files(tmp_path):
    bad = tmp_path / "bad.dml"
    bad.write_text('<?xml version="1.0"?>\n<DAVEfunc>\n  <fileHeader>\n</DAVEfunc>\n')
    with pytest.raises(RecordFileError, match=r"bad.dml, line 4: not well-formed XML"):
        read_daveml(bad)
    other = tmp_path / "other.xml"
    other.write_text("<svg/>")
    with pytest.raises(RecordFileError, match="not a DAVE-ML file"):
        read_daveml(other)
    foreign = tmp_path / "foreign.dml"
    foreign.write_text("""<DAVEfunc>
      <variableDef varID="x" units="nd"/><variableDef varID="y" units="nd"/>
      <breakpointDef bpID="X"><bpVals>0, 10</bpVals></breakpointDef>
      <griddedTableDef gtID="T"><breakpointRefs><bpRef bpID="X"/></breakpointRefs>
        <dataTable>0, 20</dataTable></griddedTableDef>
      <function name="f"><independentVarRef varID="x"/><dependentVarRef varID="y"/>
        <functionDefn><griddedTableRef gtID="T"/></functionDefn></function>
      <checkData><staticShot name="mid">
        <checkInputs><signal><signalName>x</signalName><signalValue>2.5</signalValue></signal></checkInputs>
        <checkOutputs><signal><signalName>y</signalName><signalValue>5</signalValue><tol>1e-9</tol></signal></checkOutputs>
      </staticShot></checkData></DAVEfunc>""")
    assert verify_checkdata(foreign) == 1  # the interpolate of a file aerodb did not write
    with pytest.raises(RecordFileError, match="no aerodb metadata"):
        read_daveml(foreign)
    foreign.write_text(
        foreign.read_text().replace("<signalValue>5</signalValue>", "<signalValue>6</signalValue>")
    )
    with pytest.raises(CheckDataError, match=r"'mid': y = 5.0 from the table, checkData says 6.0"):
        verify_checkdata(foreign)


def test_the_registry_reads_what_export_writes_under_daveml(tmp_path, grid_records):
    """`export --out x.daveml` writes a file `ingest` reads (issue 19): the suffix is
    registered, and an unknown one is refused naming the known suffixes."""
    from aerodb.db.io import FORMATS, read_records, record_format
    from aerodb.errors import RecordFileError

    recs = grid_records[0]
    p = tmp_path / "x.daveml"
    write_daveml(recs, p)
    assert read_records(p) == read_daveml(p)
    assert record_format(tmp_path / "x.DAVEML").name == "daveml"
    assert {e for f in FORMATS for e in f.extensions} >= {".csv", ".toml", ".json", ".daveml"}
    bad = tmp_path / "x.xlsx"
    bad.write_text("x")
    with pytest.raises(RecordFileError, match=r"unknown file type '.xlsx'; expected .*\.daveml"):
        read_records(bad)
