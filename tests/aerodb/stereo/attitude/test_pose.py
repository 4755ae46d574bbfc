"""Rigid-body fit, frames and aerodynamic angles, attitude table, angular polar."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aerodb.errors import PoseError
from aerodb.stereo.attitude.layout import MarkerLayout, revolution_layout
from aerodb.stereo.attitude.pose import (
    PoseFlag,
    TunnelFrame,
    aerodynamic_angles,
    angular_polar,
    fit_pose,
    kabsch,
    total_angle,
)
from aerodb.stereo.attitude.table import (
    ATTITUDE_COLUMNS,
    attitude_table,
    pose_fit_table,
    table_rotations,
    tare,
)
from aerodb.stereo.geometry.rotations import mean_rotation


@pytest.fixture
def layout() -> MarkerLayout:
    """20 markers on a 40-mm calibre body, like the MiRo model's."""
    return revolution_layout([0.09, 0.05, 0.0, -0.06, -0.12], 0.02, [20, 110, 200, 290])


def _observe(layout: MarkerLayout, rot: Rotation, centre: np.ndarray) -> np.ndarray:
    return np.einsum("fij,nj->fni", rot.as_matrix(), layout.xyz_m) + centre[:, None, :]


def _angle_error_deg(a: np.ndarray, b: Rotation) -> np.ndarray:
    return np.degrees((Rotation.from_matrix(a).inv() * b).magnitude())


# ------------------------------------------------------------------ accuracy
def test_noise_propagates_as_first_order_theory(
    layout: MarkerLayout, rng: np.random.Generator
) -> None:
    # Closed-form first-order errors of the least-squares fit with isotropic noise σ:
    # rotation vector covariance σ² J⁻¹ with J = Σ(|b|² I − b bᵀ) of the centred
    # markers; centre covariance σ²/N I + [b̄]× Cov(δθ) [b̄]×ᵀ.
    n_frames, sigma = 4000, 10e-6
    rot = Rotation.random(n_frames, random_state=7)
    centre = rng.normal(scale=1e-3, size=(n_frames, 3))
    pts = _observe(layout, rot, centre) + rng.normal(scale=sigma, size=(n_frames, 20, 3))
    fit = fit_pose(layout, pts, reject_outliers=False)
    b = layout.xyz_m
    bc = b - b.mean(axis=0)
    j = np.sum(np.einsum("ni,ni->n", bc, bc)) * np.eye(3) - bc.T @ bc
    cov_theta = sigma**2 * np.linalg.inv(j)
    expected_angle = np.degrees(np.sqrt(np.trace(cov_theta)))
    bbar = b.mean(axis=0)
    cross = np.array([[0, -bbar[2], bbar[1]], [bbar[2], 0, -bbar[0]], [-bbar[1], bbar[0], 0]])
    expected_centre = np.sqrt(3 * sigma**2 / 20 + np.trace(cross @ cov_theta @ cross.T))
    angle_rms = np.sqrt(np.mean(_angle_error_deg(fit.rotation, rot) ** 2))
    centre_rms = np.sqrt(np.mean(np.sum((fit.centre_m - centre) ** 2, axis=1)))
    assert angle_rms == pytest.approx(expected_angle, rel=0.05)
    assert centre_rms == pytest.approx(expected_centre, rel=0.05)
    # the RMS residual estimates σ·sqrt(3 − 6/N) (6 parameters fitted from 3N values)
    assert np.sqrt(np.mean(fit.rms_m**2)) == pytest.approx(sigma * np.sqrt(3 - 6 / 20), rel=0.02)
    assert np.all(fit.flags == 0) and np.all(fit.n_markers == 20)


def test_matches_scipy_align_vectors(layout: MarkerLayout, rng: np.random.Generator) -> None:
    n_frames = 50
    rot = Rotation.random(n_frames, random_state=3)
    pts = _observe(layout, rot, rng.normal(size=(n_frames, 3)))
    pts += rng.normal(scale=1e-4, size=pts.shape)
    pts[rng.random((n_frames, 20)) < 0.2] = np.nan
    r, t = kabsch(layout.xyz_m, pts)
    for f in range(n_frames):
        ok = np.isfinite(pts[f]).all(axis=1)
        p, b = pts[f, ok], layout.xyz_m[ok]
        peer, _ = Rotation.align_vectors(p - p.mean(axis=0), b - b.mean(axis=0))
        np.testing.assert_allclose(r[f], peer.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(t[f], p.mean(axis=0) - peer.apply(b.mean(axis=0)), atol=1e-12)


def test_reflected_data_still_give_a_proper_rotation(layout: MarkerLayout) -> None:
    mirrored = layout.xyz_m * [1.0, -1.0, 1.0]
    r, _ = kabsch(layout.xyz_m, mirrored)
    assert np.linalg.det(r[0]) == pytest.approx(1.0)


def test_outliers_are_rejected(layout: MarkerLayout, rng: np.random.Generator) -> None:
    n_frames, sigma = 2000, 10e-6
    rot = Rotation.random(n_frames, random_state=11)
    centre = rng.normal(scale=1e-3, size=(n_frames, 3))
    clean = _observe(layout, rot, centre) + rng.normal(scale=sigma, size=(n_frames, 20, 3))
    bad = clean.copy()
    hit = rng.random(n_frames) < 0.3
    which = rng.integers(0, 20, n_frames)
    # a wrong match: 1 mm off in a random direction (100 σ)
    off = rng.normal(size=(n_frames, 3))
    off *= 1e-3 / np.linalg.norm(off, axis=1, keepdims=True)
    bad[hit, which[hit]] += off[hit]
    reference = fit_pose(layout, clean, reject_outliers=False)
    robust = fit_pose(layout, bad)
    naive = fit_pose(layout, bad, reject_outliers=False)
    ref_err = np.sqrt(np.mean(_angle_error_deg(reference.rotation, rot) ** 2))
    rob_err = np.sqrt(np.mean(_angle_error_deg(robust.rotation, rot) ** 2))
    naive_err = np.sqrt(np.mean(_angle_error_deg(naive.rotation, rot) ** 2))
    assert rob_err < 1.1 * ref_err  # as good as without outliers
    assert naive_err > 5 * ref_err  # and the outliers do matter
    flagged = (robust.flags & PoseFlag.OUTLIERS_REJECTED) != 0
    assert np.all(flagged[hit])  # every planted outlier found ...
    assert flagged[~hit].mean() < 0.02  # ... and few clean frames touched
    assert np.all(~robust.used[hit, which[hit]])
    assert np.all(robust.residuals_m[hit, which[hit]] > 0.5e-3)  # reported, not used
    assert np.all(robust.n_markers[hit] <= 19)


def test_missing_markers_and_too_few(layout: MarkerLayout, rng: np.random.Generator) -> None:
    rot = Rotation.from_euler("ZYX", [[5, 2, 30]] * 4, degrees=True)
    centre = np.zeros((4, 3))
    pts = _observe(layout, rot, centre)
    pts[1, :8] = np.nan  # 12 left: fine
    pts[2, 2:] = np.nan  # 2 left: no pose
    pts[3, 5, 1] = np.nan  # one coordinate missing counts as a missing marker
    fit = fit_pose(layout, pts)
    assert list(fit.n_markers) == [20, 12, 2, 19]
    assert fit.flags[0] == 0
    assert fit.flags[1] == PoseFlag.MISSING_MARKERS
    assert fit.flags[2] == PoseFlag.MISSING_MARKERS | PoseFlag.TOO_FEW_MARKERS
    assert list(fit.valid) == [True, True, False, True]
    assert np.isnan(fit.rotation[2]).all() and np.isnan(fit.centre_m[2]).all()
    assert np.isnan(fit.rms_m[2])
    for f in (0, 1, 3):
        assert _angle_error_deg(fit.rotation[f : f + 1], rot[f : f + 1])[0] < 1e-9


def test_collinear_markers_are_degenerate(layout: MarkerLayout) -> None:
    pts = layout.xyz_m[None].copy()
    on_top = np.isclose(layout.xyz_m[:, 1], layout.xyz_m[0, 1]) & np.isclose(
        layout.xyz_m[:, 2], layout.xyz_m[0, 2]
    )
    assert on_top.sum() == 5  # one marker per station on the same line
    pts[0, ~on_top] = np.nan
    fit = fit_pose(layout, pts)
    assert fit.flags[0] & PoseFlag.DEGENERATE
    assert not fit.valid[0]


def test_high_residual_flag(layout: MarkerLayout, rng: np.random.Generator) -> None:
    pts = layout.xyz_m[None] + rng.normal(scale=1e-4, size=(1, 20, 3))
    assert fit_pose(layout, pts, max_rms_m=1e-5).flags[0] & PoseFlag.HIGH_RESIDUAL
    assert not fit_pose(layout, pts, max_rms_m=1e-3).flags[0] & PoseFlag.HIGH_RESIDUAL


def test_bad_input(layout: MarkerLayout) -> None:
    with pytest.raises(PoseError, match=r"points must be \(F, 20, 3\).*got \(4, 19, 3\)"):
        fit_pose(layout, np.zeros((4, 19, 3)))
    with pytest.raises(PoseError, match="min_markers must be >= 3"):
        fit_pose(layout, np.zeros((1, 20, 3)), min_markers=2)


# ------------------------------------------------------- conventions by hand
def _by_columns(nose: list[float], starboard: list[float]) -> np.ndarray:
    """A body→tunnel rotation from where the nose and starboard axes point (tunnel axes)."""
    x = np.asarray(nose, float)
    y = np.asarray(starboard, float)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _row(rotation: np.ndarray):
    fit = fit_pose(
        np.eye(3) * 0.05,  # three markers on the body axes
        (rotation @ (np.eye(3) * 0.05).T).T,
    )
    return pose_fit_table(fit, fps=1.0).iloc[0]


def test_nose_up_is_positive_pitch_and_alpha() -> None:
    c, s = np.cos(np.radians(2.0)), np.sin(np.radians(2.0))
    row = _row(_by_columns([c, 0.0, -s], [0.0, 1.0, 0.0]))  # nose towards −z_t = up
    assert row.pitch_deg == pytest.approx(2.0)
    assert row.alpha_deg == pytest.approx(2.0)
    assert row.yaw_deg == pytest.approx(0.0, abs=1e-12)
    assert row.beta_deg == pytest.approx(0.0, abs=1e-12)
    assert row.roll_deg == pytest.approx(0.0, abs=1e-12)


def test_nose_to_starboard_is_positive_yaw_and_negative_beta() -> None:
    c, s = np.cos(np.radians(3.0)), np.sin(np.radians(3.0))
    row = _row(_by_columns([c, s, 0.0], [-s, c, 0.0]))
    assert row.yaw_deg == pytest.approx(3.0)
    assert row.beta_deg == pytest.approx(-3.0)  # wind from port
    assert row.alpha_deg == pytest.approx(0.0, abs=1e-12)


def test_starboard_down_is_positive_roll_and_alpha_ignores_roll() -> None:
    c, s = np.cos(np.radians(10.0)), np.sin(np.radians(10.0))
    row = _row(_by_columns([1.0, 0.0, 0.0], [0.0, c, s]))  # starboard towards +z_t = down
    assert row.roll_deg == pytest.approx(10.0)
    assert row.alpha_deg == pytest.approx(0.0, abs=1e-12)
    # nose up 2°, then rolled 40° about its own axis: α, β unchanged (non-rolling axes)
    r = Rotation.from_euler("ZYX", [0.0, 2.0, 40.0], degrees=True).as_matrix()
    nose = r[:, 0]
    np.testing.assert_allclose(nose, [np.cos(np.radians(2)), 0, -np.sin(np.radians(2))])
    alpha, beta, total = aerodynamic_angles(r)
    assert np.degrees(alpha) == pytest.approx(2.0)
    assert np.degrees(beta) == pytest.approx(0.0, abs=1e-12)
    assert np.degrees(total) == pytest.approx(2.0)


def test_total_angle_is_the_angle_between_axis_and_free_stream(rng: np.random.Generator) -> None:
    rot = Rotation.from_euler("ZYX", rng.uniform(-5, 5, size=(100, 3)), degrees=True)
    alpha, beta, total = aerodynamic_angles(rot.as_matrix())
    nose = rot.as_matrix()[:, :, 0]
    by_dot = np.arccos(nose @ [1.0, 0.0, 0.0])  # free stream along −x_t: model moves +x_t
    np.testing.assert_allclose(total, by_dot, atol=1e-12)
    np.testing.assert_allclose(total_angle(alpha, beta), by_dot, atol=1e-12)
    # and α, β are the ZYX pitch and minus the yaw
    yaw, pitch, _ = rot.as_euler("ZYX").T
    np.testing.assert_allclose(alpha, pitch, atol=1e-12)
    np.testing.assert_allclose(beta, -yaw, atol=1e-12)


def test_lab_frame_x_downstream_z_up() -> None:
    # a lab frame with x downstream and z up; the model points upstream, nose raised 2°
    tunnel = TunnelFrame.from_flow(flow_direction=[1.0, 0.0, 0.0], up=[0.0, 0.0, 1.0])
    np.testing.assert_allclose(tunnel.rotation, np.diag([-1.0, 1.0, -1.0]), atol=1e-15)
    c, s = np.cos(np.radians(2.0)), np.sin(np.radians(2.0))
    nose_lab, starboard_lab = np.array([-c, 0.0, s]), np.array([0.0, 1.0, 0.0])
    r_lab = np.stack([nose_lab, starboard_lab, np.cross(nose_lab, starboard_lab)], axis=1)
    body = np.eye(3) * 0.05
    pts = (r_lab @ body.T).T + [0.3, 0.1, 0.2]
    tunnel = TunnelFrame.from_flow([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], origin_m=[0.3, 0.1, 0.2])
    row = pose_fit_table(fit_pose(body, pts), fps=1.0, tunnel=tunnel).iloc[0]
    assert row.alpha_deg == pytest.approx(2.0)
    assert row.pitch_deg == pytest.approx(2.0)
    assert (row.x_m, row.y_m, row.z_m) == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)


def test_tare_defines_zero_attitude(layout: MarkerLayout, rng: np.random.Generator) -> None:
    world = Rotation.from_euler("xyz", [30, -50, 100], degrees=True)  # calibration axes
    origin = np.array([0.2, -0.1, 1.2])
    pitch = np.r_[np.zeros(50), 1.5 * np.sin(np.linspace(0, 6 * np.pi, 200))]
    att = Rotation.from_euler("ZYX", np.stack([0 * pitch, pitch, 0 * pitch], 1), degrees=True)
    rot_w = world * att
    centre = origin + np.zeros((250, 3))
    pts = _observe(layout, rot_w, centre) + rng.normal(scale=5e-6, size=(250, 20, 3))
    fit = fit_pose(layout, pts)
    tunnel = TunnelFrame.from_reference_pose(fit.rotation, fit.centre_m, slice(0, 50))
    np.testing.assert_allclose(tunnel.origin_m, origin, atol=1e-5)
    table = pose_fit_table(fit, fps=20_000, tunnel=tunnel)
    np.testing.assert_allclose(table.pitch_deg, pitch, atol=0.01)
    np.testing.assert_allclose(table.alpha_deg, pitch, atol=0.01)
    np.testing.assert_allclose(table[["x_m", "y_m", "z_m"]], 0.0, atol=1e-5)


def test_mean_rotation_of_symmetric_spread() -> None:
    base = Rotation.from_euler("ZYX", [10, 20, 30], degrees=True)
    spread = Rotation.from_rotvec(
        np.array([[0.01, 0, 0], [-0.01, 0, 0], [0, 0.02, 0], [0, -0.02, 0]])
    )
    mean = mean_rotation((base * spread).as_matrix())
    np.testing.assert_allclose(mean, base.as_matrix(), atol=1e-12)
    with pytest.raises(PoseError, match="no finite rotation"):
        mean_rotation(np.full((2, 3, 3), np.nan))


# ----------------------------------------------------------- table and polar
def test_attitude_table_columns_and_values(layout: MarkerLayout) -> None:
    eul = np.array([[5.0, 1.0, 20.0], [-3.0, -2.0, 200.0 - 360.0], [0.0, 0.0, 0.0]])
    rot = Rotation.from_euler("ZYX", eul, degrees=True)
    centre = np.array([[1e-4, 0, 0], [0, -2e-4, 0], [0, 0, 0]])
    pts = _observe(layout, rot, centre)
    pts[2] = np.nan
    table = pose_fit_table(fit_pose(layout, pts), t_s=[0.1, 0.2, 0.3], frame=[10, 11, 12])
    assert tuple(table.columns) == ATTITUDE_COLUMNS
    assert len(ATTITUDE_COLUMNS) == 10 + 9 + 3  # angles and centre, matrix, quality
    assert table["frame"].dtype == np.int64 and table["flags"].dtype == np.int64
    np.testing.assert_allclose(
        table[["yaw_deg", "pitch_deg", "roll_deg"]].iloc[:2], eul[:2], atol=1e-9
    )
    np.testing.assert_allclose(table[["x_m", "y_m", "z_m"]].iloc[:2], centre[:2], atol=1e-15)
    np.testing.assert_allclose(table_rotations(table)[:2], rot.as_matrix()[:2], atol=1e-12)
    np.testing.assert_allclose(table.r12.iloc[0], rot.as_matrix()[0, 0, 1], atol=1e-12)
    assert table.iloc[2][["roll_deg", "alpha_deg", "x_m", "r11", "rms_m"]].isna().all()
    assert table.n_markers.tolist() == [20, 20, 0]
    assert table.attrs["conventions"]["euler"].startswith("intrinsic ZYX")
    with pytest.raises(PoseError, match="give t_s"):
        pose_fit_table(fit_pose(layout, pts))


def test_angular_polar_planar_and_coning() -> None:
    t = np.linspace(0.0, 0.2, 2000)
    amp = np.radians(2.0) * np.exp(-11.0 * t) * np.sin(2 * np.pi * 29.7 * t)
    plane = np.radians(30.0)
    planar = angular_polar(amp * np.cos(plane), amp * np.sin(plane))
    assert np.degrees(planar.plane_angle) == pytest.approx(30.0, abs=1e-9)
    assert planar.planarity == pytest.approx(0.0, abs=1e-9)
    # α_t equals the amplitude to second order in the angles (2° here: 1e-4 relative)
    np.testing.assert_allclose(planar.alpha_total, np.abs(amp), rtol=1e-4)
    w = 2 * np.pi * 10.0  # two whole turns in 0.2 s
    cone = angular_polar(np.radians(1.0) * np.sin(w * t), np.radians(1.0) * np.cos(w * t))
    assert cone.planarity == pytest.approx(1.0, abs=0.02)
    with pytest.raises(PoseError, match="at least 3 finite frames"):
        angular_polar([np.nan, 0.0, 1.0], [0.0, 0.0, np.nan])


def test_tare_of_a_table_equals_the_tare_of_the_fit(
    layout: MarkerLayout, rng: np.random.Generator
) -> None:
    """`tare(table, frames)` (what the CLI and `aerodb run` call) re-expresses a table in
    the axes of the model at rest: the same as taring the fit itself, and the truth."""
    world = Rotation.from_euler("xyz", [-20, 35, 80], degrees=True)
    origin = np.array([-0.1, 0.3, 0.9])
    pitch = np.r_[np.zeros(40), 1.2 * np.sin(np.linspace(0, 4 * np.pi, 160))]
    att = Rotation.from_euler("ZYX", np.stack([0 * pitch, pitch, 0 * pitch], 1), degrees=True)
    pts = _observe(layout, world * att, origin + np.zeros((200, 3)))
    pts += rng.normal(scale=5e-6, size=pts.shape)
    fit = fit_pose(layout, pts)
    raw = pose_fit_table(fit, fps=1000.0, frame=np.arange(100, 300))
    raw.attrs["source"] = "test"
    tared = tare(raw, (100, 140))  # pair frames, not row numbers
    ref = pose_fit_table(
        fit,
        fps=1000.0,
        frame=np.arange(100, 300),
        tunnel=TunnelFrame.from_reference_pose(fit.rotation, fit.centre_m, slice(0, 40)),
    )
    np.testing.assert_allclose(tared[list(ATTITUDE_COLUMNS)].to_numpy(float),
                               ref[list(ATTITUDE_COLUMNS)].to_numpy(float), atol=1e-12)
    np.testing.assert_allclose(tared.pitch_deg, pitch, atol=0.01)
    assert tared.attrs["source"] == "test" and tared.attrs["tare_frames"] == [100, 140]
    with pytest.raises(PoseError, match="no tracked frame"):
        tare(raw, (0, 100))


def test_attitude_table_from_arrays_defaults_and_shapes() -> None:
    """A motion known exactly (no fit) makes a table: NaN residual, no flags."""
    rot = Rotation.from_euler("ZYX", [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]], degrees=True)
    table = attitude_table(rot.as_matrix(), np.zeros((2, 3)), t_s=[0.0, 0.5])
    assert table.pitch_deg.tolist() == pytest.approx([1.0, 2.0])
    assert np.isnan(table["rms_m"]).all() and (table["flags"] == 0).all()
    with pytest.raises(PoseError, match=r"\(F, 3, 3\) rotations"):
        attitude_table(rot.as_matrix(), np.zeros((3, 3)), t_s=[0.0, 0.5])
    with pytest.raises(PoseError, match="flags must have 2 entries"):
        attitude_table(rot.as_matrix(), np.zeros((2, 3)), t_s=[0.0, 0.5], flags=[0])
