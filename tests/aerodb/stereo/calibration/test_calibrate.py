import numpy as np
import pytest

from aerodb.errors import (
    CalibrationConvergenceError,
    CornerDetectionError,
    DegenerateGeometryError,
    ImageSizeError,
    PicksError,
)
from aerodb.stereo.calibration.calibrate import (
    calibrate_board,
    calibrate_cube,
    calibrate_points,
    calibrate_stereo,
    check_image_sizes,
    decompose_projection,
    dlt,
)
from aerodb.stereo.calibration.target import board_target, cube_target
from aerodb.stereo.geometry.camera import Camera
from aerodb.stereo.geometry.rotations import euler_to_matrix
from aerodb.stereo.synthetic.raytrace import paper_rig, stereo_rig

PARAMS = ("alpha_u", "alpha_v", "u0", "v0")


@pytest.fixture(scope="module")
def paper_cube():
    """The paper's setup looking into a cube target of 15 × 15 squares of 10 mm
    (it fills the 1024² image: 3 × 196 corners)."""
    tg = cube_target(0.01, 15)
    cams = stereo_rig(target=(0.06,) * 3, view_direction=(1.0, 1.0, 1.0))
    assert all(c.in_image(c.project(tg.points()), margin=5).all() for c in cams)
    return tg, cams


def _rel(a, b):
    return abs(a - b) / abs(b)


def test_dlt_and_rq_exact(paper_cube):
    tg, (cam, _) = paper_cube
    X = tg.points()
    P = dlt(X, cam.project(X))
    K, R, t = decompose_projection(P)
    np.testing.assert_allclose(K, cam.K, rtol=1e-8, atol=1e-6)
    np.testing.assert_allclose(R, cam.R, atol=1e-9)
    np.testing.assert_allclose(t, cam.t, atol=1e-9)


@pytest.mark.parametrize("distortion", ["none", "radial", "full"])
def test_cube_exact_corners_recover_every_parameter(paper_cube, distortion):
    """Acceptance: exact corners -> every parameter to 1e-6 relative."""
    tg, (cam, _) = paper_cube
    dist = {
        "none": [0] * 5,
        "radial": [-0.08, 0.05, 0, 0, 0],
        "full": [-0.08, 0.05, 4e-4, -3e-4, 0.01],
    }
    cam = cam.with_(
        dist=np.array(dist[distortion], float), alpha_v=cam.alpha_v * 1.003, u0=520.3, v0=498.7
    )
    X = tg.points()
    res = calibrate_points(X, cam.project(X), cam.image_size, distortion=distortion)
    c = res.camera
    for p in PARAMS:
        assert _rel(getattr(c, p), getattr(cam, p)) < 1e-6, p
    np.testing.assert_allclose(c.R, cam.R, atol=1e-6)
    np.testing.assert_allclose(c.t, cam.t, rtol=1e-6, atol=1e-9)
    # k1 (and p1, p2) to 1e-6; k2, k3 multiply r⁴, r⁶ < 1e-6 in a 105 mm lens's field, so
    # they are checked through the distortion they cause: the same to 1e-6 px everywhere
    for i in (0, 2, 3):
        if cam.dist[i]:
            assert _rel(c.dist[i], cam.dist[i]) < 1e-6
    from aerodb.stereo.geometry.camera import distort

    g = np.stack(np.meshgrid(np.linspace(-0.1, 0.1, 21), np.linspace(-0.1, 0.1, 21)), -1).reshape(
        -1, 2
    )
    assert np.max(np.abs(distort(g, c.dist) - distort(g, cam.dist))) * cam.alpha_u < 1e-6
    assert res.rms_px < 1e-6


def test_cube_noise_rms_and_focal(paper_cube):
    """Acceptance: 0.1 px Gaussian noise (per coordinate) -> RMS at the noise level,
    focal-length error < 0.1 % (RMS over trials; each trial's Jacobian σ < 0.1 % too),
    and the Jacobian σ matches the scatter over the trials."""
    tg, (cam, _) = paper_cube
    X = tg.points()
    rng = np.random.default_rng(42)
    m, n = 2 * len(X), 10
    err, rmss, sig = [], [], []
    for _ in range(30):
        x = cam.project(X) + rng.normal(0, 0.1, (len(X), 2))
        r = calibrate_points(X, x, cam.image_size)
        err.append([r.camera.alpha_u / cam.alpha_u - 1, r.camera.alpha_v / cam.alpha_v - 1])
        rmss.append(r.rms_px)
        sig.append(r.sigma["alpha_u"] / cam.alpha_u)
    err = np.array(err)
    assert np.sqrt(np.mean(err**2)) < 1e-3
    assert np.max(sig) < 1e-3
    assert abs(np.mean(err[:, 0])) < 3 * np.mean(sig) / np.sqrt(30)  # unbiased
    # E[rms²] = σ²·2·(m − n)/m for sqrt(mean(du² + dv²)) with σ per coordinate
    expected = 0.1 * np.sqrt(2 * (m - n) / m)
    assert np.mean(rmss) == pytest.approx(expected, rel=0.02)
    assert np.std(err[:, 0]) == pytest.approx(np.mean(sig), rel=0.35)  # 30 trials: ±13 % on a std


def test_cube_rendered_calibration(small_rig, cube, cube_images, cube_picks):
    """The whole paper method on rendered images: picks -> corners -> DLT -> LM."""
    for cam, img, pk in zip(small_rig, cube_images, cube_picks, strict=True):
        r = calibrate_cube(img, cube, pk, name=cam.name)
        assert len(r.object_points) == cube.n_points
        assert r.rms_px < 0.06
        assert _rel(r.camera.alpha_u, cam.alpha_u) < 2e-3
        assert np.linalg.norm(r.camera.center - cam.center) < 2e-3 * np.linalg.norm(cam.center)
        assert set(r.sigma) >= {
            "alpha_u",
            "alpha_v",
            "u0",
            "v0",
            "rx",
            "tx",
            "yaw",
            "pitch",
            "roll",
        }
        assert r.residuals.shape == (cube.n_points, 2)


def test_board_exact_and_stereo():
    board = board_target(9, 6, 0.025)
    cam1 = Camera(
        alpha_u=800,
        alpha_v=805,
        u0=321,
        v0=239,
        image_size=(640, 480),
        dist=[-0.2, 0.08, 1e-3, -5e-4, 0.0],
        name="c1",
    )
    Rrel = euler_to_matrix(0.25, 0.02, -0.01)
    Trel = np.array([-0.3, 0.01, 0.02])
    cam2 = Camera(
        alpha_u=790,
        alpha_v=792,
        u0=315,
        v0=245,
        image_size=(640, 480),
        dist=[-0.18, 0.05, 0, 0, 0.01],
        name="c2",
    )
    rng = np.random.default_rng(3)
    x1, x2, poses = [], [], []
    X = board.points()
    for _ in range(8):
        R = euler_to_matrix(*rng.uniform(-0.4, 0.4, 3)) @ euler_to_matrix(0, np.pi, 0)
        t = np.array([0.0, 0.0, 1.0]) - R @ X.mean(0) + rng.uniform(-0.1, 0.1, 3)
        Xc1 = X @ R.T + t
        x1.append(cam1.project(X @ R.T @ np.eye(3) + t) if True else None)
        x2.append(cam2.project(Xc1 @ Rrel.T @ np.eye(3) + Trel))
        poses.append((R, t))
    c1 = calibrate_board(x1, X, (640, 480), distortion="full", name="c1")
    c2 = calibrate_board(x2, X, (640, 480), distortion="full", name="c2")
    for p in PARAMS:
        assert _rel(getattr(c1.camera, p), getattr(cam1, p)) < 1e-6
        assert _rel(getattr(c2.camera, p), getattr(cam2, p)) < 1e-6
    np.testing.assert_allclose(c1.camera.dist, cam1.dist, atol=1e-7)
    st = calibrate_stereo(c1, c2)
    np.testing.assert_allclose(st.R, Rrel, atol=1e-8)
    np.testing.assert_allclose(st.T, Trel, atol=1e-8)
    assert st.rms_px < 1e-6
    st2 = calibrate_stereo(c1, c2, fix_intrinsics=False)
    assert st2.baseline == pytest.approx(np.linalg.norm(Trel), rel=1e-7)
    cal = st.calibration
    # world = board in view 0: camera 1's pose is view 0's
    np.testing.assert_allclose(cal.cameras[0].R, poses[0][0], atol=1e-8)
    np.testing.assert_allclose(
        cal.cameras[1].center - cal.cameras[0].center, -(poses[0][0].T @ Rrel.T @ Trel), atol=1e-8
    )


# ----------------------------------------------------------- bad input
def test_dlt_degenerate(paper_cube):
    tg, (cam, _) = paper_cube
    floor = tg.face("floor").points()
    with pytest.raises(DegenerateGeometryError, match="coplanar"):
        dlt(floor, cam.project(floor))
    X = tg.points()[::30][:5]
    with pytest.raises(DegenerateGeometryError, match="at least 6 points"):
        calibrate_points(X, cam.project(X), cam.image_size)
    X = tg.points()
    x = cam.project(X)
    x[3] = np.nan
    with pytest.raises(DegenerateGeometryError, match="NaN"):
        calibrate_points(X, x, cam.image_size)


def test_lm_not_converging(paper_cube):
    tg, (cam, _) = paper_cube
    X = tg.points()
    x = cam.project(X) + np.random.default_rng(0).normal(0, 0.5, (len(X), 2))
    with pytest.raises(
        CalibrationConvergenceError, match="did not converge.*raise the evaluation limit"
    ):
        calibrate_points(X, x, cam.image_size, distortion="full", max_nfev=3)


def test_picks_outside_and_unknown(small_rig, cube, cube_images, cube_picks):
    pk = dict(cube_picks[0])
    pk["floor"] = pk["floor"] + [0.0, 500.0]
    with pytest.raises(PicksError, match=r"face 'floor'.*outside the 384x384 image"):
        calibrate_cube(cube_images[0], cube, pk)
    with pytest.raises(PicksError, match="unknown face"):
        calibrate_cube(cube_images[0], cube, {**cube_picks[0], "ceiling": np.zeros((4, 2))})
    with pytest.raises(PicksError, match="at least two faces"):
        calibrate_cube(cube_images[0], cube, {"floor": cube_picks[0]["floor"]})


def test_face_not_found_in_calibration(small_rig, cube, cube_images, cube_picks):
    pk = dict(cube_picks[0])
    pk["wall_x"] = pk["wall_x"][[2, 3, 0, 1]] * 0.5  # elsewhere in the image
    with pytest.raises(CornerDetectionError, match="face 'wall_x'"):
        calibrate_cube(cube_images[0], cube, pk)


def test_images_of_different_sizes():
    assert check_image_sizes([(640, 480)] * 3, "camera 1") == (640, 480)
    with pytest.raises(
        ImageSizeError, match=r"camera 1: images of different sizes \[\(320, 240\), \(640, 480\)\]"
    ):
        check_image_sizes([(640, 480), (320, 240)], "camera 1")


def test_board_needs_views():
    X = board_target(4, 3, 0.01).points()
    with pytest.raises(DegenerateGeometryError, match="at least 2 views"):
        calibrate_board([np.zeros((12, 2))], X, (100, 100))
    with pytest.raises(DegenerateGeometryError, match="plane z = 0"):
        calibrate_board([np.zeros((12, 2))] * 2, X + [0, 0, 1.0], (100, 100))


def test_paper_rig_preset():
    c1, c2 = paper_rig()
    assert c1.image_size == (1024, 1024)
    assert c1.alpha_u == pytest.approx(0.105 / 20e-6)
    assert np.linalg.norm(c1.center) == pytest.approx(1.2)
    ax1, ax2 = c1.R[2], c2.R[2]
    assert np.degrees(np.arccos(ax1 @ ax2)) == pytest.approx(30.0)
