from __future__ import annotations

import gzip
import re

import numpy as np
import pytest

from cfd_postproc.errors import FormatError, NonFiniteDataError, TruncatedFileError
from cfd_postproc.io import read_force_coefficients, read_forces


def _row(path, k):
    """The k-th data row of a forces file as floats, parentheses stripped (by hand)."""
    rows = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return np.array(re.sub(r"[()]", " ", rows[k]).split(), float), len(rows)


def test_esi_v2312_force_and_moment(samples_dir):
    d = samples_dir / "openfoam-forces"
    h = read_forces(d / "v2312_force.dat")
    f10, n = _row(d / "v2312_force.dat", 10)
    m10, _ = _row(d / "v2312_moment.dat", 10)
    assert len(h) == n == 1250 and h.layout == "esi"
    assert h.time[10] == f10[0]
    np.testing.assert_array_equal(h.force[10], f10[1:4])
    np.testing.assert_array_equal(h.force_pressure[10], f10[4:7])
    np.testing.assert_array_equal(h.force_viscous[10], f10[7:10])
    np.testing.assert_array_equal(h.moment[10], m10[1:4])
    np.testing.assert_array_equal(h.cofr, [0, 0, 0])
    last = h.last()
    assert last.time == 6.25 and h.force_porous is None
    df = h.to_dataframe()
    assert list(df.columns[:4]) == ["time", "force_x", "force_y", "force_z"] and len(df) == 1250


def test_foundation_41_forces_total_is_the_sum(samples_dir):
    f = samples_dir / "openfoam-forces" / "of4.1_forces.dat"
    h = read_forces(f)
    r, n = _row(f, 0)
    assert len(h) == n == 281 and h.layout == "foundation"
    # row: time, forces(pressure viscous porous), moment(pressure viscous porous)
    np.testing.assert_array_equal(h.force_pressure[0], r[1:4])
    np.testing.assert_array_equal(h.force_viscous[0], r[4:7])
    np.testing.assert_array_equal(h.force_porous[0], r[7:10])
    np.testing.assert_array_equal(h.moment_pressure[0], r[10:13])
    np.testing.assert_allclose(h.force[0], r[1:4] + r[4:7] + r[7:10], rtol=1e-15)
    np.testing.assert_allclose(h.moment[0], r[10:13] + r[13:16] + r[16:19], rtol=1e-15)


def test_coefficients_by_name_in_both_esi_orders(samples_dir):
    d = samples_dir / "openfoam-forcecoeffs"
    new = read_force_coefficients(d / "v2312_coefficient.dat")  # alphabetical order
    old = read_force_coefficients(d / "v2006_coefficient.dat")  # fixed order
    r_new, _ = _row(d / "v2312_coefficient.dat", 0)
    r_old, n_old = _row(d / "v2006_coefficient.dat", 0)
    assert new["Cd"][0] == r_new[1] and new["CmPitch"][0] == r_new[7] and new["Cs"][0] == r_new[10]
    assert old["Cd"][0] == r_old[1] and old["CmPitch"][0] == r_old[5] and old["Cl(r)"][0] == r_old[12]
    assert len(old) == n_old
    # the ESI identities Cl(f) = Cl/2 + CmPitch hold by name in both layouts
    for h in (new, old):
        np.testing.assert_allclose(h["Cl(f)"], h["Cl"] / 2 + h["CmPitch"], rtol=1e-5, atol=1e-6)
        assert h.layout == "esi"
    np.testing.assert_allclose(old.axes["dragDir"], [9.961949e-01, 8.715319e-02, 0])
    np.testing.assert_array_equal(old.cofr, [0.25, 0, 0])
    assert new.reference == {"magUInf": 1.0, "lRef": 1.0, "Aref": 2.0}


def test_foundation_coefficients(samples_dir):
    f = samples_dir / "openfoam-forcecoeffs" / "of4.1_forceCoeffs.dat"
    h = read_force_coefficients(f)
    r, n = _row(f, 2)
    assert h.layout == "foundation" and h.names == ("Cm", "Cd", "Cl", "Cl(f)", "Cl(r)")
    assert len(h) == n and h["Cm"][2] == r[1] and h["Cl(r)"][2] == r[5]
    np.testing.assert_array_equal(h.axes["pitchAxis"], [0, 0, 1])
    assert h.reference["magUInf"] == 26.003
    # Foundation: Cl(f) = Cl/2 + Cm
    np.testing.assert_allclose(h["Cl(f)"], h["Cl"] / 2 + h["Cm"], rtol=1e-5, atol=1e-6)
    assert h.last()["time"] == 281 and h.to_dataframe().shape == (n, 6)


def test_tiny_case_restart_folders_merged(tiny):
    fo = tiny / "serial" / "postProcessing" / "forces_total"
    first, n0 = _row(fo / "0" / "force.dat", 0)
    last, n1 = _row(fo / "0.002" / "force.dat", -1)
    h = read_forces(fo)
    assert len(h) == n0 + n1 and np.all(np.diff(h.time) > 0)
    assert h.time[0] == first[0] and h.time[-1] == last[0] == 0.003
    np.testing.assert_array_equal(h.force[-1], last[1:4])
    assert h.source.metadata["files"][-1].endswith("0.002/moment.dat")
    c = read_force_coefficients(tiny / "serial" / "postProcessing" / "forceCoeffs_total")
    assert len(c) == len(h) and c.reference["Aref"] == 0.02
    # ESI derives pitchAxis = liftDir x dragDir even though the case asked for (0 0 1)
    np.testing.assert_array_equal(c.axes["pitchAxis"], np.cross(c.axes["liftDir"], c.axes["dragDir"]))


def test_decomposed_run_forces_agree(tiny):
    ser = read_forces(tiny / "serial" / "postProcessing" / "forces_total").at(0.003)
    par = read_forces(tiny / "parallel" / "postProcessing" / "forces_total").at(0.003)
    np.testing.assert_allclose(par.force, ser.force, rtol=1e-3, atol=1e-6)


HEADER = """# Force
# CofR        : (1 2 3)
#
# Time        \ttotal_x total_y total_z\tpressure_x pressure_y pressure_z\tviscous_x viscous_y viscous_z
"""


def _write(path, times, scale):
    rows = [f"{t:g} " + " ".join(f"{scale * t * (k + 1):.6g}" for k in range(9)) for t in times]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER + "\n".join(rows) + "\n")


def test_restart_merge_later_files_win(tmp_path):
    fo = tmp_path / "forces"
    _write(fo / "0" / "force.dat", [1, 2, 3, 4], 1.0)
    _write(fo / "0" / "force_0.dat", [3, 4, 5], 2.0)  # restart at the same start time
    _write(fo / "4" / "force.dat", [4.5, 5, 6], 3.0)  # restart from t = 4
    h = read_forces(fo)
    np.testing.assert_array_equal(h.time, [1, 2, 3, 4, 4.5, 5, 6])
    np.testing.assert_array_equal(h.force[:, 0], [1, 2, 6, 8, 13.5, 15, 18])
    assert h.moment is None  # no moment.dat written
    gz = fo / "4" / "force.dat.gz"
    gz.write_bytes(gzip.compress((fo / "4" / "force.dat").read_bytes()))
    (fo / "4" / "force.dat").unlink()
    np.testing.assert_array_equal(read_forces(fo).force[:, 0], h.force[:, 0])


def test_bad_force_files(tmp_path):
    f = tmp_path / "force.dat"
    _write(f, [1, 2, 3], 1.0)
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:-1] + [lines[-1][:12]]) + "\n")
    with pytest.raises(TruncatedFileError, match=r"line 7: the last row has \d of 10"):
        read_forces(f)
    f.write_text("\n".join(lines[:5] + ["2 1 2 3 4 x 6 7 8 9"] + lines[6:]) + "\n")
    with pytest.raises(FormatError, match=r"line 6: not a number: 'x'"):
        read_forces(f)
    f.write_text("\n".join(lines[:5] + ["2 1 2 3 4 nan 6 7 8 9"] + lines[6:]) + "\n")
    with pytest.raises(NonFiniteDataError, match=r"line 6: NaN or inf"):
        read_forces(f)
    f.write_text(HEADER)
    with pytest.raises(FormatError, match="header but no data rows"):
        read_forces(f)
    f.write_text("")
    with pytest.raises(FormatError, match="empty"):
        read_forces(f)
    f.write_text("1 2 3\n")
    with pytest.raises(FormatError, match=r"no '# Time \.\.\.' column header"):
        read_forces(f)
    with pytest.raises(FormatError, match="no force.dat"):
        read_forces(tmp_path / "..")
    with pytest.raises(FileNotFoundError):
        read_forces(tmp_path / "missing")
