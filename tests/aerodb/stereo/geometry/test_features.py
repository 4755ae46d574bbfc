import numpy as np
import pytest

from aerodb.errors import CornerDetectionError
from aerodb.stereo.calibration.checkerboard import associate_face, find_checkerboard
from aerodb.stereo.calibration.target import board_target
from aerodb.stereo.geometry.features import (
    harris_corners,
    harris_response,
    homography,
    is_x_junction,
    refine_corners,
)
from aerodb.stereo.synthetic.raytrace import Sensor, render_target, stereo_rig


def _xcorner(size=41, c=(20.3, 19.6), blur=1.0):
    """An ideal X-junction at c, anti-aliased by 16× supersampling, then blurred."""
    from scipy import ndimage

    s = 16
    v, u = (np.mgrid[0 : size * s, 0 : size * s] + 0.5) / s - 0.5
    img = (((u - c[0]) > 0) ^ ((v - c[1]) > 0)).astype(float)
    img = img.reshape(size, s, size, s).mean(axis=(1, 3))
    return ndimage.gaussian_filter(img, blur)


def test_harris_peaks_near_corner():
    img = _xcorner()
    r = harris_response(img)
    assert r.shape == img.shape
    pk = harris_corners(img, min_distance=3)
    assert np.min(np.linalg.norm(pk - [20.3, 19.6], axis=1)) < 3.0


@pytest.mark.parametrize("w", [3, 5, 8])
@pytest.mark.parametrize("c", [(20.3, 19.6), (20.0, 20.0), (19.5, 20.25)])
def test_refine_matches_opencv_cornersubpix(w, c):
    """Same algorithm as OpenCV's cornerSubPix (the peer): same answer, and within
    0.06 px of the true corner (the method's pixel-locking bias for axis-aligned edges)."""
    import cv2

    img = _xcorner(c=c)
    start = np.array([[c[0] + 1.2, c[1] - 0.8]])
    q = refine_corners(img, start, w)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
    ref = cv2.cornerSubPix(img.astype(np.float32), start.astype(np.float32), (w, w), (-1, -1), crit)
    np.testing.assert_allclose(q, ref.reshape(1, 2), atol=2e-3)
    np.testing.assert_allclose(q[0], c, atol=0.06)


def test_refine_flags_no_corner():
    flat = np.zeros((30, 30))
    assert np.all(np.isnan(refine_corners(flat, [[15.0, 15.0]], 4)))


def test_x_junction_test():
    img = _xcorner()
    assert is_x_junction(img, [[20.3, 19.6]], 5)[0]
    # an L-corner (one dark quadrant) is not an X-junction
    v, u = np.mgrid[0:41, 0:41]
    L = ((u > 20) & (v > 20)).astype(float)
    assert not is_x_junction(L, [[20.5, 20.5]], 5)[0]


def test_homography_exact():
    H = np.array([[1.2, 0.1, 30], [-0.05, 0.9, 12], [1e-4, 2e-4, 1]])
    src = np.random.default_rng(0).uniform(0, 100, (10, 2))
    h = np.c_[src, np.ones(10)] @ H.T
    Hest = homography(src, h[:, :2] / h[:, 2:])
    np.testing.assert_allclose(Hest, H, rtol=1e-8, atol=1e-10)


def test_cube_corners_against_rendered_truth(small_rig, cube, cube_images, cube_picks):
    """Acceptance: corners of rendered images within 0.05 px RMS of the truth."""
    errs = []
    for cam, img, picks in zip(small_rig, cube_images, cube_picks, strict=True):
        cand = harris_corners(img, min_distance=2, threshold_rel=0.001)
        for face in cube.faces:
            fc = associate_face(img, face, picks[face.name], cand)
            assert len(fc.index) == fc.n_expected
            errs.append(fc.uv - cam.project(face.points()[fc.index]))
    e = np.concatenate(errs)
    rms = np.sqrt(np.mean(np.sum(e**2, axis=1)))
    assert rms < 0.05, rms


def test_face_not_found(small_rig, cube, cube_images, cube_picks):
    cand = harris_corners(cube_images[0], min_distance=2, threshold_rel=0.001)
    wrong = cube_picks[0]["floor"][[1, 2, 3, 0]] + [40.0, -30.0]  # shifted off the face
    with pytest.raises(CornerDetectionError, match="face 'floor' not found.*extreme inner corners"):
        associate_face(cube_images[0], cube.face("floor"), wrong, cand)


def test_find_checkerboard_rendered():
    """A 9×6 board in a rendered view: found, ordered like board_target, and within
    0.07 px RMS of the truth (squares of ~18 px: the half-window is 4 px on the rim)."""
    board = board_target(9, 6, 0.02)
    cam, _ = stereo_rig(
        image_size=(320, 240),
        pixel_pitch=110e-6,
        target=(0.1, 0.07, 0),
        view_direction=(0.3, -0.2, -1.0),
        up=(0, -1, 0),
        distance=1.0,
        angle_deg=0,
    )
    img = render_target(cam, board, Sensor(bits=12), seed=1, background=0.95)
    c = find_checkerboard(img, 9, 6)
    truth = cam.project(board.points())
    rms = np.sqrt(np.mean(np.sum((c - truth) ** 2, axis=1)))
    assert rms < 0.07, rms
    with pytest.raises(CornerDetectionError, match="checkerboard 10x6 not found"):
        find_checkerboard(img, 10, 6)
