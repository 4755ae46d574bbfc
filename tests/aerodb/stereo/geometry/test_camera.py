import cv2
import numpy as np
import pytest

from aerodb.stereo.geometry.camera import Camera, distort, distortion_mask, undistort
from aerodb.stereo.geometry.rotations import euler_to_matrix

DIST = np.array([-0.29, 0.11, 0.0013, -0.0004, 0.04])


@pytest.fixture
def cam():
    R = euler_to_matrix(0.3, -0.2, 0.1)
    return Camera(
        alpha_u=800.0,
        alpha_v=790.0,
        u0=320.5,
        v0=239.0,
        R=R,
        t=[0.1, -0.05, 2.0],
        image_size=(640, 480),
        dist=DIST,
    )


def test_projection_matches_opencv(cam):
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.5, 0.5, (200, 3))
    rvec = cv2.Rodrigues(cam.R)[0]
    ref = cv2.projectPoints(X, rvec, cam.t, cam.K, cam.dist)[0].reshape(-1, 2)
    np.testing.assert_allclose(cam.project(X), ref, atol=1e-9)


def test_projection_is_eq5_without_distortion(cam):
    c = cam.with_(dist=np.zeros(5))
    X = np.array([[0.1, 0.2, 0.3], [-0.2, 0.0, 0.5]])
    h = (c.P @ np.c_[X, np.ones(2)].T).T
    np.testing.assert_allclose(c.project(X), h[:, :2] / h[:, 2:], atol=1e-10)


def test_vectorised_over_frames(cam):
    X = np.random.default_rng(1).uniform(-0.3, 0.3, (5, 7, 3))
    uv = cam.project(X)
    assert uv.shape == (5, 7, 2)
    np.testing.assert_allclose(uv[3], cam.project(X[3]))


def test_behind_camera_is_nan(cam):
    X = cam.center + 0.5 * (-cam.R[2])  # half a metre behind the optical centre
    assert np.all(np.isnan(cam.project(X[None])))


def test_undistort_inverts_distort():
    xy = np.random.default_rng(2).uniform(-0.5, 0.5, (1000, 2))
    np.testing.assert_allclose(undistort(distort(xy, DIST), DIST), xy, atol=1e-12)


def test_rays_pass_through_points(cam):
    X = np.random.default_rng(3).uniform(-0.4, 0.4, (50, 3))
    d = cam.rays(cam.project(X))
    v = X - cam.center
    cross = np.cross(d, v)
    assert (
        np.max(
            np.linalg.norm(cross, axis=1) / np.linalg.norm(v, axis=1) / np.linalg.norm(d, axis=1)
        )
        < 1e-9
    )


def test_look_at_and_euler():
    c = Camera.look_at([0, -2, 0], [0, 0, 0], up=[0, 0, 1], alpha_u=1000, alpha_v=1000, u0=0, v0=0)
    np.testing.assert_allclose(c.center, [0, -2, 0], atol=1e-12)
    np.testing.assert_allclose(c.project(np.array([[0.0, 0, 0]])), [[0, 0]], atol=1e-9)
    # world up appears upwards in the image (v decreases), world +x to the right
    assert c.project(np.array([[0, 0, 0.1]]))[0, 1] < 0
    assert c.project(np.array([[0.1, 0, 0]]))[0, 0] > 0
    c2 = Camera.from_euler(*c.euler, t=c.t, alpha_u=1000, alpha_v=1000, u0=0, v0=0)
    np.testing.assert_allclose(c2.R, c.R, atol=1e-12)


def test_bad_camera():
    with pytest.raises(ValueError, match="proper rotation"):
        Camera(alpha_u=1, alpha_v=1, u0=0, v0=0, R=np.diag([1, 1, -1]))
    with pytest.raises(ValueError, match="alpha_u and alpha_v must be > 0"):
        Camera(alpha_u=-1, alpha_v=1, u0=0, v0=0)
    with pytest.raises(ValueError, match="finite"):
        Camera(alpha_u=1, alpha_v=1, u0=np.nan, v0=0)
    with pytest.raises(ValueError, match="Bad distortion model"):
        distortion_mask("fisheye")
