"""The OpenFOAM case-generation scripts of cases/tools (no OpenFOAM needed)."""

from __future__ import annotations

import math
import re

# finned_body, foam_case and run_case are the project's own scripts (cases/tools, put
# on sys.path by tests/cases/conftest.py): imported, never importorskip-ed, so a moved
# or broken script fails here.
import finned_body
import foam_case
import numpy as np
import pytest
import run_case

from cfd_postproc.flow import FreeStream


def _body():
    fins = finned_body.Fins(chord=0.04, span=0.02, thickness=0.002, le_wedge=0.004)
    return finned_body.FinnedBody(name="t", diameter=0.04, length=0.24, nose_length=0.12,
                                  nose_shape="tangent_ogive", tip_radius=0.001, fins=fins)


def test_tangent_ogive_meets_the_cylinder_tangentially():
    body = _body()
    r_b, ln = body.radius, body.nose_length
    assert finned_body.nose_radius(body, ln) == pytest.approx(r_b)
    # slope at the shoulder -> 0 (tangent), slope at the tip = tan of the half-angle
    h = 1e-7
    slope_end = (finned_body.nose_radius(body, ln) - finned_body.nose_radius(body, ln - h)) / h
    assert abs(slope_end) < 1e-3
    rho = (r_b**2 + ln**2) / (2 * r_b)
    half_angle = math.atan(ln / (rho - r_b))  # closed form of the tip half-angle
    slope_tip = finned_body.nose_radius(body, h) / h
    assert slope_tip == pytest.approx(math.tan(half_angle), rel=1e-4)
    # the flat tip sits where the ogive reaches the tip radius
    assert finned_body.nose_radius(body, body.x_tip) == pytest.approx(0.001, rel=1e-9)


def test_cone_nose_and_unknown_shape():
    body = _body()
    cone = type(body)(**{**body.__dict__, "nose_shape": "cone"})
    assert finned_body.nose_radius(cone, 0.03) == pytest.approx(0.02 * 0.03 / 0.12)
    bad = type(body)(**{**body.__dict__, "nose_shape": "parabola"})
    with pytest.raises(ValueError, match="unknown nose_shape 'parabola'"):
        finned_body.nose_radius(bad, 0.05)


def test_settled_compares_the_means_of_the_last_two_windows():
    t = np.linspace(0.0, 1e-3, 1001)
    flat = np.column_stack([0.5 + 0 * t, 0.1 + 0 * t, -0.05 + 0 * t])
    kw = {"window": 1e-4, "tolerance": 1e-3, "min_time": 5e-4}
    assert run_case.settled(t, flat, **kw)
    assert not run_case.settled(t[:400], flat[:400], **kw)  # before min_time
    drift = flat.copy()
    drift[:, 1] += 15.0 * t  # the mean moves by 1.5e-3 per window
    assert not run_case.settled(t, drift, **kw)
    slow = flat.copy()
    slow[:, 2] += 5.0 * t  # 5e-4 per window
    assert run_case.settled(t, slow, **kw)
    # an oscillation of period window/4 and amplitude 5e-3: its window means are equal
    wavy = flat.copy()
    wavy[:, 0] += 5e-3 * np.sin(2 * np.pi * t / 2.5e-5)
    assert run_case.settled(t, wavy, **kw)
    # ... unless the period is long compared with the window
    slow_wave = flat.copy()
    slow_wave[:, 0] += 5e-3 * np.sin(2 * np.pi * t / 4e-4)
    assert not run_case.settled(t[:951], slow_wave[:951], **kw)  # means differ by 4.5e-3
    # two full windows of history are needed
    assert not run_case.settled(t[-150:], flat[-150:], **{**kw, "min_time": 0})


def test_rotate_u_file_tilts_the_free_stream(tmp_path):
    u = tmp_path / "U"
    u.write_text(
        "FoamFile { version 2.0; class volVectorField; object U; }\n"
        "dimensions [0 1 -1 0 0 0 0];\n"
        "internalField nonuniform List<vector> 2\n(\n(500 0 0)\n(0 0 10)\n);\n"
        "boundaryField { farfield { type fixedValue; value uniform (500 0 0); } }\n"
    )
    n = run_case.rotate_u_file(u, 2.0)
    assert n == 3
    vecs = [tuple(map(float, m)) for m in re.findall(r"\(([-\d.e+]+) ([-\d.e+]+) ([-\d.e+]+)\)",
                                                     u.read_text())]
    a = math.radians(2.0)
    assert vecs[0] == pytest.approx((500 * math.cos(a), 0.0, 500 * math.sin(a)))
    assert vecs[1] == pytest.approx((-10 * math.sin(a), 0.0, 10 * math.cos(a)))
    assert "[0 1 -1 0 0 0 0]" in u.read_text()
    bad = tmp_path / "V"
    bad.write_text("nothing here")
    with pytest.raises(SystemExit, match="no internalField"):
        run_case.rotate_u_file(bad, 1.0)


def test_case_files_carry_the_free_stream_and_the_body_axes(tmp_path):
    body = _body()
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    rc = foam_case.RunControl(0.0, 1e-3, 5e-4, 1e-4, 1e-3)
    foam_case.write_case(tmp_path, body, fs, 2.0, 0.135, rc)
    u = (tmp_path / "0" / "U").read_text()
    a = math.radians(2.0)
    vx, vz = fs.velocity * math.cos(a), fs.velocity * math.sin(a)
    m = re.search(r"farfield \{ type fixedValue; value uniform \((\S+) (\S+) (\S+)\);", u)
    assert m is not None
    assert [float(v) for v in m.groups()] == pytest.approx([vx, 0.0, vz], rel=1e-9)
    assert "nose     { type slip; }" in u
    thermo = (tmp_path / "constant" / "thermophysicalProperties").read_text()
    w = float(re.search(r"molWeight (\S+);", thermo).group(1))
    cp = float(re.search(r"Cp (\S+);", thermo).group(1))
    r_gas = 8314.46261815324 / w
    assert r_gas == pytest.approx(287.05, rel=1e-9)
    assert cp / (cp - r_gas) == pytest.approx(1.4, rel=1e-9)
    assert "mu 0;" in thermo
    cd = (tmp_path / "system" / "controlDict").read_text()
    assert "dragDir         (1 0 0);" in cd and "liftDir         (0 0 1);" in cd
    assert f"rhoInf          {fs.rho:.10g};" in cd
    assert f"magUInf         {fs.velocity:.10g};" in cd
    assert f"Aref            {math.pi * 0.04**2 / 4:.10g};" in cd
    assert cd.count("CofR            (0.135 0 0);") == 1 + 4 + 1  # total, 4 patches, coeffs
    assert "patches         (nose body fins base);" in cd
    assert "type            patchCloud;" in cd



def test_checkpoint_decision_is_independent_of_when_it_is_asked():
    rc = foam_case.RunControl(start_time=1e-3, end_time=2e-3, min_time=1.3e-3, window=1e-4,
                              tolerance=1e-3, check_interval=5e-5)
    t = np.linspace(1e-3, 1.8e-3, 8001)
    # settles (range over 1e-4 below 1e-3) once 10 * exp(-(t - t0)/1e-4) * 1e-4 / 1e-4 ... :
    values = np.column_stack([0.5 + 0.2 * np.exp(-(t - 1e-3) / 6e-5)] * 3)
    # evaluate in one go and incrementally: same answer
    k_all, stop_all = run_case.checkpoint_decision(t, values, rc, 1)
    k, stop = 1, None
    for n in range(200, len(t) + 1, 173):
        k, stop = run_case.checkpoint_decision(t[:n], values[:n], rc, k)
        if stop is not None:
            break
    assert stop == pytest.approx(stop_all)
    # closed form: the first checkpoint where the mean of 0.5 + 0.2 exp(-(t - t0)/tau)
    # over [tk - W, tk] differs from that over [tk - 2W, tk - W] by <= tol, plus one interval
    tau, w = 6e-5, 1e-4
    tk = 1e-3 + np.arange(1, 17) * 5e-5

    def mean(a, b):
        return 0.2 * tau * (np.exp(-(a - 1e-3) / tau) - np.exp(-(b - 1e-3) / tau)) / (b - a)

    shift = np.abs(mean(tk - w, tk) - mean(tk - 2 * w, tk - w))
    first = tk[(shift <= 1e-3) & (tk >= 1.3e-3 - 1e-12)][0]
    assert stop_all == pytest.approx(first + 5e-5)
    # nothing to decide before the history reaches min_time
    assert run_case.checkpoint_decision(t[:100], values[:100], rc, 1)[1] is None
