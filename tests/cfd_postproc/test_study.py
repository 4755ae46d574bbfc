"""The sweep study and the cfd-postproc CLI on a synthetic case with closed-form answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from cfd_postproc.case import load_case
from cfd_postproc.cli import cli
from cfd_postproc.study import analyse_case

from .synthetic import FS, X_CG, D, L, _exact, _grad, write_synthetic_case


@pytest.fixture
def synthetic_case(tmp_path):
    return write_synthetic_case(tmp_path)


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


def test_profiles_cli_coefficients_by_both_methods(synthetic_case):
    path = synthetic_case / "aoa2.vtk"
    res = CliRunner().invoke(cli, ["profiles", str(path), "--format", "vtk", "--d", str(D),
                                   "--mach", "2", "--p-inf", "51122", "--t-inf", "166.7",
                                   "--coefficients", "--ref-point", f"{X_CG},0,0", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    _, cn, cm = _exact(math.radians(2.0), X_CG)
    pm = doc["profile_method"]
    assert pm["CN"] == pytest.approx(cn, rel=2e-2)  # a 24-gon cut: discretisation error only
    assert "cos(phi)" in pm["assumptions"][0]
    total = [r for r in doc["comparison"] if r["patch"] == "total"][0]
    assert total["CN_surface"] == pytest.approx(cn, rel=1e-9)
    assert total["CN_diff"] == pytest.approx(pm["CN"] - total["CN_surface"])
    usage = CliRunner().invoke(cli, ["profiles", str(path), "--coefficients"])
    assert usage.exit_code == 2 and "--coefficients needs" in usage.output
