"""The sweep study and the cfd-postproc CLI on a synthetic case with closed-form answers."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pytest
from click.testing import CliRunner

from cfd_postproc.case import load_case
from cfd_postproc.cli import cli
from cfd_postproc.flow import FreeStream
from cfd_postproc.study import analyse_case

from .bodies import cone_cylinder_meridian, polyhedron_volume_centroid, revolved_surface

D, R, LC, L = 0.04, 0.02, 0.057, 0.24
NT = 24
FS = FreeStream.from_static(2.0, 51122.0, 166.7)
S = math.pi * D * D / 4
X_CG = 0.135  # aft of the nose at x = 0
GX = -2.0e5  # Pa/m along x: the axial force of the field
GZ = 4.0e6  # Pa/m per radian of alpha along z


def _grad(alpha_rad):
    return np.array([GX, 0.0, GZ * alpha_rad])


def _meridian():
    return cone_cylinder_meridian(R, LC, L, 10, 30, 4)


def _exact(alpha_rad, x_ref):
    """F = -V grad p, M = -V (x_c - x_ref) x grad p on the exact polyhedron."""
    x, r = _meridian()
    vol, xc = polyhedron_volume_centroid(x, r, NT)
    g = _grad(alpha_rad)
    force = -vol * g
    moment = -vol * np.cross(np.array([xc - x_ref, 0.0, 0.0]), g)
    return force[0] / (FS.q * S), force[2] / (FS.q * S), moment[1] / (FS.q * S * D)


@pytest.fixture
def synthetic_case(tmp_path):
    x, r = _meridian()
    nseg = len(x) - 1
    patch = [0] * 10 + [1] * 30 + [2] * (nseg - 40)
    runs = []
    for a_deg in (0.0, 1.0, 2.0):
        g = _grad(math.radians(a_deg))
        s = revolved_surface(x, r, NT, pressure=lambda p, g=g: FS.p + p @ g, location="point",
                             patch_of_segment=patch, patch_names=("nose", "body", "base"))
        mesh = s.to_pyvista()
        path = tmp_path / f"aoa{a_deg:g}.vtk"
        mesh.save(path, binary=False)
        runs.append(f'[[cfd.runs]]\nalpha_deg = {a_deg}\nsurface = "{path.name}"\n')
    text = textwrap.dedent(f"""
        name = "synthetic"
        [model]
        name = "cone-cylinder"
        d_m = {D}
        cg_m = [{X_CG}, 0.0, 0.0]
        base_m = [{L}, 0.0, 0.0]
        [flow]
        mach = 2.0
        p_pa = 51122.0
        t_k = 166.7
        [[cfd]]
        variant = "reference"
        format = "vtk"
        """) + "\n".join(runs)
    (tmp_path / "case.toml").write_text(text)
    return tmp_path


def test_sweep_matches_the_closed_form(synthetic_case):
    case = load_case(synthetic_case)
    res = analyse_case(case)
    ca = res.configurations["reference"]
    a1 = math.radians(1.0)
    cx0, _, _ = _exact(0.0, X_CG)
    _, cn1, cm1 = _exact(a1, X_CG)
    _, _, cmb1 = _exact(a1, L)
    assert ca.sweep.cx0 == pytest.approx(cx0, rel=1e-9)
    assert ca.sweep.cn_alpha == pytest.approx(cn1 / a1, rel=1e-9)
    assert ca.sweep.cm_alpha == pytest.approx(cm1 / a1, rel=1e-7)
    assert ca.sweep_base.cm_alpha == pytest.approx(cmb1 / a1, rel=1e-7)
    # base-to-CG transfer closes: Cmα_cg = Cmα_base − CNα (x_cg − x_base)/d, x forward
    assert ca.sweep.cm_alpha == pytest.approx(
        ca.sweep_base.cm_alpha - ca.sweep.cn_alpha * ((L - X_CG) / D), rel=1e-9)
    table = res.comparison
    assert table.loc["CNα", "reference"] == pytest.approx(ca.sweep.cn_alpha)
    # the profile method runs too and is listed as its own column
    assert "reference [profiles]" in table.columns
    assert ca.runs[1].profile_estimate is not None
    assert table.loc["CNα", "reference [profiles]"] == pytest.approx(cn1 / a1, rel=2e-2)


def test_sweep_cli_json_and_text(synthetic_case):
    runner = CliRunner()
    out = runner.invoke(cli, ["sweep", str(synthetic_case / "case.toml"), "--json"])
    assert out.exit_code == 0, out.output
    doc = json.loads(out.stdout)
    a1 = math.radians(1.0)
    assert doc["configurations"]["reference"]["summary"]["cn_alpha"] == pytest.approx(
        _exact(a1, X_CG)[1] / a1, rel=1e-9)
    assert doc["model"]["x_cg_from_base_m"] == pytest.approx(L - X_CG)
    text = runner.invoke(cli, ["sweep", str(synthetic_case)])
    assert text.exit_code == 0 and "Comparison (Table 1 shape)" in text.stdout


def test_integrate_cli_json(synthetic_case):
    runner = CliRunner()
    path = synthetic_case / "aoa2.vtk"
    out = runner.invoke(cli, ["integrate", str(path), "--format", "vtk", "--ref-point",
                              f"{X_CG},0,0", "--mach", "2", "--p-inf", "51122", "--t-inf",
                              "166.7", "--ref-length", str(D), "--alpha-deg", "2", "--json",
                              "--p-ref", "51122"])
    assert out.exit_code == 0, out.output
    doc = json.loads(out.stdout)
    cx, cn, cm = _exact(math.radians(2.0), X_CG)
    assert doc["coefficients"]["CN"] == pytest.approx(cn, rel=1e-9)
    assert doc["coefficients"]["Cm"] == pytest.approx(cm, rel=1e-7)
    assert doc["coefficients"]["CX"] == pytest.approx(cx, rel=1e-9)
    assert set(doc["patches"]) == {"nose", "body", "base"}
    assert doc["area"] > 0 and len(doc["force"]) == 3


def test_cli_exit_codes(synthetic_case, tmp_path):
    runner = CliRunner()
    bad = tmp_path / "garbled.vtk"
    bad.write_text("# vtk DataFile Version 3.0\nnot really\n")
    res = runner.invoke(cli, ["integrate", str(bad)])
    assert res.exit_code == 1 and "error:" in res.stderr
    res = runner.invoke(cli, ["integrate", str(synthetic_case / "aoa0.vtk"), "--mach", "2"])
    assert res.exit_code == 2 and "--mach, --p-inf and --t-inf go together" in res.output
    res = runner.invoke(cli, ["integrate", str(synthetic_case / "aoa0.vtk"),
                              "--ref-point", "1,2"])
    assert res.exit_code == 2
    res = runner.invoke(cli, ["integrate", str(synthetic_case / "aoa0.vtk"), "--patches", "fin"])
    assert res.exit_code == 1 and "unknown patch" in res.stderr and "'fin'" in res.stderr
    (synthetic_case / "case.toml").write_text(
        (synthetic_case / "case.toml").read_text().replace("d_m =", "calibre ="))
    res = runner.invoke(cli, ["sweep", str(synthetic_case)])
    assert res.exit_code == 1 and "calibre" in res.stderr


def test_profiles_cli_writes_csv(synthetic_case, tmp_path):
    import pandas as pd

    out = tmp_path / "prof.csv"
    res = CliRunner().invoke(cli, ["profiles", str(synthetic_case / "aoa2.vtk"), "--d", str(D),
                                   "--mach", "2", "--p-inf", "51122", "--t-inf", "166.7",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out)
    assert set(df["side"]) == {"upper", "lower", "base"}
    up = df[(df.label == "body") & (df.side == "upper")]
    g = _grad(math.radians(2.0))
    expect = FS.p + up[["px_m", "py_m", "pz_m"]].to_numpy() @ g
    np.testing.assert_allclose(up["p_pa"], expect, rtol=1e-6)  # float32 points in VTK files
    np.testing.assert_allclose(df["x_over_d"], df["x_m"] / D)
