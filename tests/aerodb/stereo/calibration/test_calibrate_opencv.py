"""Real images: OpenCV's 13 stereo pairs (9×6 inner corners), ours against OpenCV.

OpenCV (test-only dependency) runs its usual pipeline on the same files:
findChessboardCorners, cornerSubPix (criteria EPS+MAX_ITER 30/0.001),
calibrateCamera with 5 distortion coefficients, stereoCalibrate with
CALIB_FIX_INTRINSIC.  Square = 1 (OpenCV's sample), so lengths are in squares.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from aerodb.stereo.calibration.calibrate import calibrate_board, calibrate_stereo
from aerodb.stereo.calibration.checkerboard import find_checkerboard
from aerodb.stereo.calibration.target import board_target
from aerodb.stereo.recordings.images import read_image

IDS = ["01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"]
SIZE = (640, 480)
OBJ = board_target(9, 6, 1.0).points()
CRIT = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)


@pytest.fixture(scope="module")
def files(samples_dir):
    d = samples_dir / "opencv-stereo"
    return [(d / f"left{i}.jpg", d / f"right{i}.jpg") for i in IDS]


@pytest.fixture(scope="module")
def ours(files):
    pts = [[find_checkerboard(read_image(f), 9, 6) for f in pair] for pair in files]
    c1 = calibrate_board([p[0] for p in pts], OBJ, SIZE, distortion="full", name="left")
    c2 = calibrate_board([p[1] for p in pts], OBJ, SIZE, distortion="full", name="right")
    return pts, c1, c2, calibrate_stereo(c1, c2)


def _opencv(files, win):
    L, R = [], []
    for a, b in files:
        out = []
        for f in (a, b):
            img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
            found, c = cv2.findChessboardCorners(img, (9, 6))
            assert found, f
            out.append(cv2.cornerSubPix(img, c, (win, win), (-1, -1), CRIT))
        L.append(out[0])
        R.append(out[1])
    objp = np.zeros((54, 3), np.float32)
    objp[:, :2] = np.mgrid[0:9, 0:6].T.reshape(-1, 2)  # OpenCV's own ordering of its corners
    objs = [objp] * len(L)
    r1, K1, d1, _, _ = cv2.calibrateCamera(objs, L, SIZE, None, None)
    r2, K2, d2, _, _ = cv2.calibrateCamera(objs, R, SIZE, None, None)
    rs, *_, T, _, _ = cv2.stereoCalibrate(
        objs, L, R, K1, d1, K2, d2, SIZE, flags=cv2.CALIB_FIX_INTRINSIC
    )
    return {"rms": (r1, r2), "K": (K1, K2), "stereo_rms": rs, "baseline": float(np.linalg.norm(T))}


@pytest.fixture(scope="module")
def opencv11(files):
    """OpenCV's tutorial window, 11 × 11."""
    return _opencv(files, 11)


@pytest.fixture(scope="module")
def opencv5(files):
    """A 5 × 5 window: stays off the board's rim (the outer squares are cut short)."""
    return _opencv(files, 5)


def test_all_boards_found(ours):
    pts = ours[0]
    assert len(pts) == 13 and all(p.shape == (54, 2) for pair in pts for p in pair)


def test_rms_not_above_opencv(ours, opencv11, opencv5):
    """Acceptance: per-camera and stereo RMS no more than 0.02 px above OpenCV's."""
    _, c1, c2, st = ours
    for cv in (opencv11, opencv5):
        assert c1.rms_px <= cv["rms"][0] + 0.02
        assert c2.rms_px <= cv["rms"][1] + 0.02
        assert st.rms_px <= cv["stereo_rms"] + 0.02


def test_focal_and_baseline_within_half_percent(ours, opencv5):
    """Acceptance: focal lengths and baseline within 0.5 % of OpenCV's (5 × 5 window).

    With its 11 × 11 window OpenCV's corners next to the rim are pulled by up to
    6 px (its RMS doubles to 0.41/0.46 px) and its focal lengths move by 0.6 %;
    see the README for the numbers."""
    _, c1, c2, st = ours
    for cam, K in zip((c1.camera, c2.camera), opencv5["K"], strict=True):
        assert cam.alpha_u == pytest.approx(K[0, 0], rel=5e-3)
        assert cam.alpha_v == pytest.approx(K[1, 1], rel=5e-3)
    assert st.baseline == pytest.approx(opencv5["baseline"], rel=5e-3)


def test_same_corners_same_answer_as_opencv(ours):
    """Like for like: OpenCV's calibrateCamera / stereoCalibrate on *our* corners give
    our calibration (the models and the definitions of RMS are the same)."""
    pts, c1, c2, st = ours
    objs = [OBJ.astype(np.float32)] * len(pts)
    L = [p[0].astype(np.float32) for p in pts]
    R = [p[1].astype(np.float32) for p in pts]
    r1, K1, d1, _, _ = cv2.calibrateCamera(objs, L, SIZE, None, None)
    r2, K2, d2, _, _ = cv2.calibrateCamera(objs, R, SIZE, None, None)
    assert c1.rms_px == pytest.approx(r1, rel=1e-5)
    assert c2.rms_px == pytest.approx(r2, rel=1e-5)
    np.testing.assert_allclose(c1.camera.K, K1, rtol=1e-5)
    np.testing.assert_allclose(c2.camera.K, K2, rtol=1e-5)
    np.testing.assert_allclose(c1.camera.dist, d1.ravel(), atol=1e-4)
    rs, *_, Rr, T, _, _ = cv2.stereoCalibrate(
        objs,
        L,
        R,
        c1.camera.K,
        c1.camera.dist.copy(),
        c2.camera.K,
        c2.camera.dist.copy(),
        SIZE,
        flags=cv2.CALIB_FIX_INTRINSIC,
    )
    assert st.rms_px == pytest.approx(rs, rel=1e-4)
    np.testing.assert_allclose(st.T, T.ravel(), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(st.R, Rr, atol=1e-5)


def test_left_right_orderings_agree(ours):
    """Both cameras label the same physical corner first (stereo needs it): the
    relative pose is then consistent across views, i.e. the stereo RMS stays at the
    per-camera level."""
    _, c1, c2, st = ours
    assert st.rms_px < 1.2 * max(c1.rms_px, c2.rms_px)
