from __future__ import annotations

import numpy as np
import pytest

from cfd_postproc.errors import FormatError, MissingFieldError
from cfd_postproc.io import read_profiles
from cfd_postproc.io.openfoam_sets import read_set_table


def test_raw_xy_sample(samples_dir):
    f = samples_dir / "openfoam-sets" / "centreLine_T.xy"
    lines = f.read_text().splitlines()
    df = read_set_table(f)
    assert list(df.columns) == ["distance", "T"] and len(df) == len(lines) == 100
    assert df.iloc[57].tolist() == [float(v) for v in lines[57].split()]
    (prof,) = read_profiles(f, pressure_field="T")
    assert prof.label == "centreLine" and prof.coordinate == "distance"
    with pytest.raises(MissingFieldError, match=r"no set has a column 'p'; columns found: distance, T"):
        read_profiles(f)


def test_csv_sample(samples_dir):
    f = samples_dir / "openfoam-sets" / "centreLine_U.csv"
    lines = f.read_text().splitlines()
    df = read_set_table(f)
    assert list(df.columns) == lines[0].split(",")
    assert df.iloc[-1].tolist() == [float(v) for v in lines[-1].split(",")]
    (prof,) = read_profiles(f, pressure_field="U_0")
    assert prof.coordinate == "x" and prof.points.shape == (100, 3)


def test_tiny_case_wall_line(tiny):
    fo = tiny / "serial" / "postProcessing" / "wallLine"
    (raw,) = read_profiles(fo)  # latest time
    (csv,) = read_profiles(tiny / "serial" / "postProcessing" / "wallLineCsv", time=0.003)
    assert raw.source.time == pytest.approx(0.003) and raw.pressure_kind == "absolute"
    np.testing.assert_array_equal(raw.x, csv.x)
    np.testing.assert_array_equal(raw.pressure, csv.pressure)
    text = (fo / "0.003" / "wallLine_p.xy").read_text().split()
    np.testing.assert_array_equal(raw.pressure, np.array(text[1::2], float))
    assert raw.n == 40 and raw.x[0] == 0.0125
    # upstream of the ramp (x < 0.3) the supersonic floor sees the free stream, 51122 Pa
    np.testing.assert_allclose(raw.pressure[raw.x < 0.25], 51122.0, rtol=1e-9)


def test_bad_sets(tmp_path):
    f = tmp_path / "line_p.xy"
    f.write_text("0 1\n1 2 3\n")
    with pytest.raises(FormatError, match=r"line 2: expected 2 columns"):
        read_set_table(f)
    f.write_text("0 1 2 3 4\n")
    with pytest.raises(FormatError, match="cannot name the 5 columns"):
        read_set_table(f)
    g = tmp_path / "line_p.csv"
    g.write_text("1,2\n3,4\n")
    with pytest.raises(FormatError, match="header line of column names"):
        read_set_table(g)
