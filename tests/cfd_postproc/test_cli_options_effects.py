"""The effect of each ``cfd-postproc`` option no other test exercises (issue 22).

Every expectation is derived without the code under test: the closed form of
the synthetic case (F = -V grad p on an exact polyhedron, tests/cfd_postproc/
synthetic.py), the solver's own ``forces`` function object of the stored
OpenFOAM case, invariance of the answer under a rigid motion of the body
given with its axes, or a scaling law of a coefficient.  tests/test_cli_options.py
names the test of each option.
"""

from __future__ import annotations

import gzip
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from cfd_postproc.cli import cli

from .bodies import revolved_surface
from .synthetic import FS, NT, X_CG, D, S, _exact, _grad, _meridian, write_synthetic_case

TINY = Path(__file__).resolve().parents[1] / "data" / "openfoam_tiny" / "serial"
FLOW = ["--mach", "2", "--p-inf", "51122", "--t-inf", "166.7"]
A2 = math.radians(2.0)


@pytest.fixture
def synthetic_case(tmp_path):
    return write_synthetic_case(tmp_path)


def _invoke(*args: str, code: int = 0):
    res = CliRunner().invoke(cli, [str(a) for a in args])
    assert res.exit_code == code, (args, res.output)
    return res


def _coefficients(path, *extra):
    res = _invoke("integrate", path, "--ref-length", D, "--alpha-deg", "2", "--p-ref", FS.p,
                  "--json", *extra)
    return json.loads(res.stdout)


def _solver_force(patch: str, time: str) -> np.ndarray:
    """The pressure force of ``forces_<patch>`` at ``time``, as OpenFOAM wrote it (pRef 0)."""
    for start in ("0", "0.002"):
        for line in (TINY / f"postProcessing/forces_{patch}/{start}/force.dat").read_text() \
                .splitlines():
            if line.startswith("#"):
                continue
            t, rest = line.split(None, 1)
            if float(t) == float(time):
                groups = rest.replace("(", "").split(")")
                return np.array([float(v) for v in groups[1].split()])
    raise AssertionError(f"no time {time} in forces_{patch}")


def _write_rigid(tmp_path: Path, rot: np.ndarray, shift=(0.0, 0.0, 0.0), name="moved.vtk"):
    """The synthetic body at α = 2° moved by x -> rot x + shift, its pressure moved with it."""
    x, r = _meridian()
    patch = [0] * 10 + [1] * 30 + [2] * (len(x) - 1 - 40)
    g = _grad(A2)
    s = revolved_surface(x, r, NT, pressure=lambda p: FS.p + p @ g, location="point",
                         patch_of_segment=patch, patch_names=("nose", "body", "base"))
    mesh = s.to_pyvista()
    mesh.points = np.asarray(mesh.points, float) @ rot.T + np.asarray(shift)
    path = tmp_path / name
    mesh.save(path, binary=False)
    return path


ROT_Z = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # x -> y, z kept
ROT_X = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # z -> -y, x kept


# ------------------------------------------------------------------ integrate

def test_integrate_q_inf_sets_the_dynamic_pressure(synthetic_case):
    """--q-inf instead of the free stream: coefficients scale as 1/q."""
    q = 2.5 * FS.q
    doc = _coefficients(synthetic_case / "aoa2.vtk", "--q-inf", q)
    cx, cn, cm = _exact(A2, 0.0)
    c = doc["coefficients"]
    assert (c["CX"], c["CN"], c["Cm"]) == pytest.approx(
        (cx / 2.5, cn / 2.5, cm / 2.5), rel=1e-7)


def test_integrate_ref_area_divides_the_coefficients(synthetic_case):
    """--ref-area A instead of π d²/4: CX, CN, Cm scale as S/A (Cm = M/(q A d))."""
    area = 3.0 * S
    doc = _coefficients(synthetic_case / "aoa2.vtk", *FLOW, "--ref-area", area,
                        "--ref-point", f"{X_CG},0,0")
    cx, cn, cm = _exact(A2, X_CG)
    c = doc["coefficients"]
    assert (c["CX"], c["CN"], c["Cm"]) == pytest.approx((cx / 3, cn / 3, cm / 3), rel=1e-7)


@pytest.mark.parametrize(("rot", "option", "value"), [
    (ROT_Z, "--nose-axis", "0,-1,0"),  # the body along y, nose towards -y
    (ROT_X, "--up-axis", "0,-1,0"),    # the incidence plane turned: up is -y
], ids=["nose-axis", "up-axis"])
def test_integrate_axes_follow_a_rotated_body(tmp_path, rot, option, value):
    """A body rotated in the file, with its axes given, has the closed-form coefficients
    of the unrotated body; with the default axes it does not."""
    path = _write_rigid(tmp_path, rot)
    ref = rot @ np.array([X_CG, 0.0, 0.0])
    ref_opt = ("--ref-point", ",".join(f"{v:.17g}" for v in ref))
    want = _exact(A2, X_CG)
    c = _coefficients(path, *FLOW, *ref_opt, option, value)["coefficients"]
    assert (c["CX"], c["CN"], c["Cm"]) == pytest.approx(want, rel=1e-6, abs=1e-12)
    c0 = _coefficients(path, *FLOW, *ref_opt)["coefficients"]
    assert (c0["CX"], c0["CN"], c0["Cm"]) != pytest.approx(want, rel=1e-3)


def test_integrate_fix_orientation_reverses_flipped_faces(synthetic_case, tmp_path):
    """The nose faces written reversed: without the flag an orientation error (exit 1); with
    it the closed-form force of the closed body."""
    import pyvista as pv

    mesh = pv.read(synthetic_case / "aoa2.vtk")
    cells = mesh.faces.reshape(-1, 4).copy()  # triangles: [3, a, b, c]
    nose = np.asarray(mesh.cell_data["patch_id"]) == 0
    assert nose.sum() == 19 * NT  # 10 cone segments: the tip ring NT triangles, 9 rings 2 NT
    cells[nose, 1:] = cells[nose, 1:][:, ::-1]
    mesh.faces = cells.ravel()
    bad = tmp_path / "flipped.vtk"
    mesh.save(bad, binary=False)
    res = _invoke("integrate", bad, "--p-ref", FS.p, "--json", code=1)
    assert "error:" in res.stderr
    doc = _coefficients(bad, *FLOW, "--ref-point", f"{X_CG},0,0", "--fix-orientation")
    cx, cn, cm = _exact(A2, X_CG)
    c = doc["coefficients"]
    assert (c["CX"], c["CN"], c["Cm"]) == pytest.approx((cx, cn, cm), rel=1e-7)


def test_integrate_time_selects_the_solution_time():
    """--time 0.001 integrates the 1 ms solution: the solver's forces_ramp at 1 ms; the
    default (latest) gives its 3 ms row; the two differ."""
    def force(*extra):
        res = _invoke("integrate", TINY, "--patches", "ramp", "--json", *extra)
        return np.array(json.loads(res.stdout)["force"]), json.loads(res.stdout)["source"]

    f1, src1 = force("--time", "0.001")
    f3, src3 = force()
    np.testing.assert_allclose(f1, _solver_force("ramp", "0.001"), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(f3, _solver_force("ramp", "0.003"), rtol=1e-6, atol=1e-6)
    assert src1["time"] == pytest.approx(0.001) and src3["time"] == pytest.approx(0.003)
    assert np.linalg.norm(f1 - f3) > 100.0  # 2457 N vs 2656 N along x: the option matters


def _kinematic_copy(tmp_path: Path) -> Path:
    """The stored case's mesh and 3 ms solution, its p relabelled kinematic
    ([0 2 -2 0 0 0 0], the values kept)."""
    case = tmp_path / "case"
    shutil.copytree(TINY / "constant", case / "constant")
    shutil.copytree(TINY / "system", case / "system")
    shutil.copytree(TINY / "0.003", case / "0.003")
    p = case / "0.003" / "p.gz"
    text = gzip.decompress(p.read_bytes()).decode()
    assert "[1 -1 -2 0 0 0 0]" in text
    p.write_bytes(gzip.compress(text.replace("[1 -1 -2 0 0 0 0]", "[0 2 -2 0 0 0 0]").encode()))
    return case


def test_integrate_rho_inf_converts_kinematic_pressure(tmp_path):
    """The 3 ms p field relabelled kinematic ([0 2 -2 0 0 0 0], values unchanged): with
    --rho-inf ρ the force is ρ times the solver's force of the Pa field; without it, exit 1."""
    case = _kinematic_copy(tmp_path)
    res = _invoke("integrate", case, "--patches", "ramp", "--json", code=1)
    assert "rho_inf" in res.stderr
    rho = 1.75
    res = _invoke("integrate", case, "--patches", "ramp", "--rho-inf", rho, "--json")
    f = np.array(json.loads(res.stdout)["force"])
    np.testing.assert_allclose(f, rho * _solver_force("ramp", "0.003"), rtol=1e-6, atol=1e-6)


# ------------------------------------------------------------------- profiles

def _profiles(path, *extra) -> pd.DataFrame:
    from io import StringIO

    res = _invoke("profiles", path, "--ref-length", D, *FLOW, *extra)
    return pd.read_csv(StringIO(res.stdout))


def _upper_body(df):
    return df[(df.label == "body") & (df.side == "upper")].sort_values("x_m")


def test_profiles_roll_deg_turns_the_cutting_plane(synthetic_case):
    """--roll-deg 60: the upper profile's points lie in the plane 60° from up about the axis
    (z = ρ cos 60°, |y| = ρ sin 60°), and p there is the field's p∞ + x·grad p."""
    df = _upper_body(_profiles(synthetic_case / "aoa2.vtk", "--roll-deg", "60"))
    y, z = df["py_m"].to_numpy(), df["pz_m"].to_numpy()
    rho = np.hypot(y, z)
    assert len(df) > 5 and rho.min() > 0.5 * D / 2
    np.testing.assert_allclose(z, rho * math.cos(math.radians(60)), atol=1e-6)
    np.testing.assert_allclose(np.abs(y), rho * math.sin(math.radians(60)), atol=1e-6)
    g = _grad(A2)
    np.testing.assert_allclose(df["p_pa"], FS.p + df[["px_m", "py_m", "pz_m"]].to_numpy() @ g,
                               rtol=1e-6)
    flat = _upper_body(_profiles(synthetic_case / "aoa2.vtk"))
    np.testing.assert_allclose(flat["py_m"], 0.0, atol=1e-6)  # the default plane: y = 0


@pytest.mark.parametrize(("rot", "shift", "extra"), [
    (np.eye(3), (0.1, 0.0, 0.0), ("--nose", "0.1,0,0")),
    (ROT_Z, (0.0, 0.0, 0.0), ("--nose-axis", "0,-1,0")),
    (ROT_X, (0.0, 0.0, 0.0), ("--up-axis", "0,-1,0")),
], ids=["nose", "nose-axis", "up-axis"])
def test_profiles_body_frame_options_follow_a_moved_body(tmp_path, rot, shift, extra):
    """The body moved rigidly in the file, with its nose / axes given: the upper body profile
    is the unmoved body's (same x aft of the nose, same closed-form pressure); with the
    defaults it is not."""
    g = _grad(A2)
    moved = _write_rigid(tmp_path, rot, shift)
    df = _upper_body(_profiles(moved, *extra))
    home = rot.T @ (df[["px_m", "py_m", "pz_m"]].to_numpy() - np.asarray(shift)).T
    # x aft of the nose = the unmoved point's x (nose at 0); it is on the upper side (z > 0)
    np.testing.assert_allclose(df["x_m"], home[0], atol=1e-6)
    assert (home[2] > 0).all() and np.allclose(home[1], 0.0, atol=1e-6)
    np.testing.assert_allclose(df["p_pa"], FS.p + home.T @ g, rtol=1e-6)
    np.testing.assert_allclose(df["x_over_d"], home[0] / D, atol=1e-5)
    res = CliRunner().invoke(cli, ["profiles", str(moved), "--ref-length", str(D), *FLOW])
    if res.exit_code == 0:  # with the default frame: another profile, or none of the body
        from io import StringIO

        other = _upper_body(pd.read_csv(StringIO(res.stdout)))
        same = len(other) == len(df) and np.allclose(other["x_m"], df["x_m"], atol=1e-6) \
            and np.allclose(other["p_pa"], df["p_pa"], rtol=1e-9)
        assert not same


def _profile_method(path, *extra):
    res = _invoke("profiles", path, "--ref-length", D, *FLOW, "--coefficients",
                  "--ref-point", f"{X_CG},0,0", "--json", *extra)
    return json.loads(res.stdout)


def test_profiles_fin_patches_are_left_out_of_the_profile_method(synthetic_case):
    """--fin-patches body: the body is not a part of the estimate, the totals lose exactly its
    part, and the comparison reports the body's surface CN as missed."""
    path = synthetic_case / "aoa2.vtk"
    full = _profile_method(path)["profile_method"]
    doc = _profile_method(path, "--fin-patches", "body")
    pm = doc["profile_method"]
    assert "body" in full["parts"] and "body" not in pm["parts"]
    for k in ("CX", "CN", "Cm"):
        assert pm[k] == pytest.approx(full[k] - full["parts"]["body"][k], rel=1e-9, abs=1e-12)
    row = [r for r in doc["comparison"] if r["patch"] == "body"][0]
    assert row["CN_diff"] == pytest.approx(-row["CN_surface"])


def test_profiles_cavity_patches_are_inner_walls(synthetic_case):
    """--cavity-patches body: an inner wall has the fluid on the other side, so the same
    pressure profile gives the opposite force and moment; the other parts are unchanged."""
    path = synthetic_case / "aoa2.vtk"
    full = _profile_method(path)["profile_method"]
    inner = _profile_method(path, "--cavity-patches", "body")["profile_method"]
    for k in ("CX", "CN", "Cm"):
        assert inner["parts"]["body"][k] == pytest.approx(-full["parts"]["body"][k], rel=1e-9)
        assert inner["parts"]["nose"][k] == pytest.approx(full["parts"]["nose"][k], rel=1e-12)
        assert inner[k] == pytest.approx(full[k] - 2 * full["parts"]["body"][k], rel=1e-9,
                                         abs=1e-12)
    assert abs(full["parts"]["body"]["CN"]) > 0.01  # the flip is visible


def test_profiles_patches_cuts_only_those_patches(synthetic_case):
    """--patches nose,base: the profiles are of those patches only (the body is not cut)."""
    full = _profiles(synthetic_case / "aoa2.vtk")
    some = _profiles(synthetic_case / "aoa2.vtk", "--patches", "nose,base")
    assert set(full["label"]) == {"nose", "body", "base"}
    assert set(some["label"]) == {"nose", "base"}
    nose = full[full.label == "nose"].reset_index(drop=True)
    np.testing.assert_allclose(some[some.label == "nose"]["p_pa"].to_numpy(), nose["p_pa"])


def test_profiles_p_ref_is_the_pressure_subtracted(synthetic_case):
    """--p-ref p∞ − Δp: a uniform Δp on a body of revolution has no normal force and no
    pitching moment, so the profile method's CN and Cm stay; its base disc (facing aft, about
    the base's area S) gains the axial coefficient −Δp·A/(q S), A/S in (0.95, 1]; the surface
    integration beside it, of the closed body, does not move at all."""
    path = synthetic_case / "aoa2.vtk"
    at_inf = _profile_method(path)  # default: p_ref = p∞
    dp = 0.1 * FS.p
    shifted = _profile_method(path, "--p-ref", repr(FS.p - dp))
    assert at_inf["p_ref_pa"] == pytest.approx(FS.p)
    assert shifted["p_ref_pa"] == pytest.approx(FS.p - dp)
    a, b = at_inf["profile_method"], shifted["profile_method"]
    assert (b["CN"], b["Cm"]) == pytest.approx((a["CN"], a["Cm"]), rel=1e-9, abs=1e-12)
    base_key = next(k for k in a["parts"] if "disc" in k)
    ratio = (b["parts"][base_key]["CX"] - a["parts"][base_key]["CX"]) / (-dp / FS.q)
    assert 0.95 < ratio <= 1.0 + 1e-9
    rows_a = {r["patch"]: r for r in at_inf["comparison"]}
    rows_b = {r["patch"]: r for r in shifted["comparison"]}
    for k in ("CX_surface", "CN_surface", "Cm_surface"):
        assert rows_b["total"][k] == pytest.approx(rows_a["total"][k], rel=1e-6, abs=1e-9)


# --------------------------------------------------------------------- export

def _exported(path):
    import pyvista as pv

    mesh = pv.read(path)
    names = [str(n) for n in mesh.field_data["patch_names"]]
    ids = np.asarray(mesh.cell_data["patch_id"])
    force = np.asarray(mesh.cell_data["force_N"])
    return {name: force[ids == k].sum(axis=0) for k, name in enumerate(names) if (ids == k).any()}


def test_export_time_and_patches_choose_the_solution_and_the_walls(tmp_path):
    """--time 0.001 --patches ramp: the file holds the ramp only, its face forces summing to
    the solver's forces_ramp at 1 ms; --patches ramp,floor without --time: those two at 3 ms."""
    out = tmp_path / "ramp1.vtp"
    _invoke("export", TINY, "--time", "0.001", "--patches", "ramp", "--out", out)
    parts = _exported(out)
    assert list(parts) == ["ramp"]
    np.testing.assert_allclose(parts["ramp"], _solver_force("ramp", "0.001"), rtol=1e-6,
                               atol=1e-6)
    out3 = tmp_path / "two3.vtp"
    _invoke("export", TINY, "--patches", "ramp,floor", "--out", out3)
    parts = _exported(out3)
    assert set(parts) == {"floor", "ramp"}
    for name in parts:
        np.testing.assert_allclose(parts[name], _solver_force(name, "0.003"), rtol=1e-6,
                                   atol=1e-6)


def test_export_all_patches_of_a_surfaces_folder(tmp_path):
    """A folder of one surface per patch: the model's patches must be named, or
    --all-patches exports every one, each with the solver's force of that patch."""
    folder = TINY / "postProcessing" / "surfacesVtkLegacy" / "0.003"
    res = _invoke("export", folder, "--out", tmp_path / "x.vtp", code=2)
    assert "--all-patches" in res.output
    out = tmp_path / "all.vtp"
    _invoke("export", folder, "--all-patches", "--out", out)
    parts = _exported(out)
    assert set(parts) == {"floor", "ramp", "plateau"}
    for name, force in parts.items():
        np.testing.assert_allclose(force, _solver_force(name, "0.003"), rtol=1e-5, atol=1e-3)


def test_export_format_names_the_reader(tmp_path):
    """--format openfoam reads the case folder (the solver's ramp force); --format vtk takes
    the same path for a VTK file and stops with a message (exit 1)."""
    out = tmp_path / "of.vtp"
    _invoke("export", TINY, "--format", "openfoam", "--patches", "ramp", "--out", out)
    np.testing.assert_allclose(_exported(out)["ramp"], _solver_force("ramp", "0.003"),
                               rtol=1e-6, atol=1e-6)
    res = _invoke("export", TINY, "--format", "vtk", "--patches", "ramp", "--out",
                  tmp_path / "v.vtp", code=1)
    assert "error:" in res.stderr and "directory" in res.stderr


def test_export_rho_inf_converts_kinematic_pressure(tmp_path):
    """The kinematic copy of the 3 ms field (see the integrate test): --rho-inf ρ exports face
    forces summing to ρ times the solver's force; without it, exit 1."""
    case = _kinematic_copy(tmp_path)
    _invoke("export", case, "--patches", "ramp", "--out", tmp_path / "k.vtp", code=1)
    out = tmp_path / "k.vtp"
    _invoke("export", case, "--patches", "ramp", "--rho-inf", "1.75", "--out", out)
    np.testing.assert_allclose(_exported(out)["ramp"], 1.75 * _solver_force("ramp", "0.003"),
                               rtol=1e-6, atol=1e-6)


# -------------------------------------------------------------------- history

def test_history_last_is_the_fraction_of_samples_at_the_end():
    """--last 0.5: the statistics of the last half of the samples (⌊n/2⌋ or ⌈n/2⌉ of them),
    their mean computed here from the file; the default window (0.2) is another one."""
    from cfd_postproc.io.openfoam_forces import read_force_coefficients

    run = Path(__file__).resolve().parents[2] / "cases/drev_isl_m2/cfd/cavity/aoa0/" \
        "postProcessing/forceCoeffs"
    hist = read_force_coefficients(run)
    cd = np.asarray(hist.coefficients["Cd"])
    t = np.asarray(hist.time)
    row = json.loads(_invoke("history", run, "--last", "0.5", "--columns", "Cd", "--json")
                     .stdout)["stats"][0]
    k = row["n"]
    assert k in (len(cd) // 2, -(-len(cd) // 2))
    assert row["mean"] == pytest.approx(cd[-k:].mean(), rel=1e-12)
    assert row["t_start"] == pytest.approx(t[-k], rel=1e-12)
    default = json.loads(_invoke("history", run, "--columns", "Cd", "--json").stdout)["stats"][0]
    assert default["n"] in (int(0.2 * len(cd)), -(-len(cd) // 5), round(0.2 * len(cd)))
    assert default["n"] != k


def test_integrate_and_profiles_format_name_the_reader(synthetic_case, tmp_path):
    """--format openfoam reads the stored case folder (the solver's ramp force); --format vtk
    takes it for a VTK file and stops (exit 1).  profiles: --format vtk reads the synthetic
    surface, --format cgns refuses it (exit 1)."""
    res = _invoke("integrate", TINY, "--format", "openfoam", "--patches", "ramp", "--json")
    np.testing.assert_allclose(json.loads(res.stdout)["force"], _solver_force("ramp", "0.003"),
                               rtol=1e-6, atol=1e-6)
    assert json.loads(res.stdout)["source"]["format"] == "openfoam"
    res = _invoke("integrate", TINY, "--format", "vtk", "--patches", "ramp", code=1)
    assert "error:" in res.stderr
    path = synthetic_case / "aoa2.vtk"
    df = _profiles(path, "--format", "vtk")
    assert set(df["side"]) == {"upper", "lower", "base"}
    res = _invoke("profiles", path, "--ref-length", D, *FLOW, "--format", "cgns", code=1)
    assert "error:" in res.stderr


def test_profiles_flow_gives_p_over_pinf_and_cp(synthetic_case):
    """--mach 2 --p-inf 51122 --t-inf 166.7: p/p∞ and Cp = (p − p∞)/q with q = γ/2 p∞ M²
    (= 143 141.6 Pa, written out here); other free streams scale them as they must."""
    q = 0.5 * 1.4 * 51122.0 * 2.0**2
    df = _profiles(synthetic_case / "aoa2.vtk")
    np.testing.assert_allclose(df["p_over_pinf"], df["p_pa"] / 51122.0, rtol=1e-12)
    np.testing.assert_allclose(df["cp"], (df["p_pa"] - 51122.0) / q, rtol=1e-9, atol=1e-12)
    res = _invoke("profiles", synthetic_case / "aoa2.vtk", "--ref-length", D, "--mach", "3",
                  "--p-inf", "40000", "--t-inf", "200")
    from io import StringIO

    other = pd.read_csv(StringIO(res.stdout))
    np.testing.assert_allclose(other["p_over_pinf"], other["p_pa"] / 40000.0, rtol=1e-12)
    np.testing.assert_allclose(other["cp"], (other["p_pa"] - 40000.0) / (0.7 * 40000.0 * 9),
                               rtol=1e-9, atol=1e-12)
    without = _invoke("profiles", synthetic_case / "aoa2.vtk", "--ref-length", D)
    assert "cp" not in pd.read_csv(StringIO(without.stdout)).columns
