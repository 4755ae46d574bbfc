from __future__ import annotations

import numpy as np
import pytest

from cfd_postproc.errors import FormatError, MissingFieldError, TruncatedFileError
from cfd_postproc.io import detect_format, read_profiles

XY = (
    '(title "Static Pressure")\r\n(labels "Position" "Static Pressure")\r\n\r\n'
    '((xy/key/label "wall body upper")\r\n0.1\t-100.5\r\n0.3  -80\r\n0.2\t-90\r\n)\r\n\r\n'
    '((xy/key/label "wall-base")\r\n0.0\t-300\r\n0.01\t-310\r\n)\r\n'
)


@pytest.fixture
def xy_file(tmp_path):
    f = tmp_path / "pressure.xy"
    f.write_bytes(XY.encode())
    return f


def test_several_curves(xy_file):
    assert detect_format(xy_file) == "fluent-xy"
    upper, base = read_profiles(xy_file, operating_pressure=101325.0)
    assert upper.label == "wall body upper" and base.label == "wall-base"
    np.testing.assert_array_equal(upper.x, [0.1, 0.3, 0.2])  # file order kept
    np.testing.assert_array_equal(upper.pressure, [-100.5, -80, -90])
    assert upper.pressure_kind == "gauge" and upper.pressure_offset == 101325.0
    np.testing.assert_array_equal(upper.sorted().absolute_pressure(), 101325.0 + np.array([-100.5, -90, -80]))
    assert upper.coordinate == "distance" and base.n == 2


def test_bad_xy(xy_file):
    text = XY.replace(")\r\n\r\n((xy", "\r\n((xy", 1)
    xy_file.write_text(text[: text.rindex(")")])
    with pytest.raises((TruncatedFileError, FormatError)):
        read_profiles(xy_file, format="fluent-xy")
    xy_file.write_text(XY.replace("0.3  -80", "0.3  -80 7"))
    with pytest.raises(FormatError, match=r"line 6: expected 2 columns"):
        read_profiles(xy_file)
    xy_file.write_text(XY[: XY.index("\r\n)")])
    with pytest.raises(TruncatedFileError, match=r"no closing"):
        read_profiles(xy_file, format="fluent-xy")
    xy_file.write_text(XY)
    with pytest.raises(MissingFieldError, match="plots 'Static Pressure', not 'Mach'"):
        read_profiles(xy_file, pressure_field="Mach")
