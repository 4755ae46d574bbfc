"""Calibration time from one cube image per camera (the paper's setup, 1024² px).

Renders the cube target (15 × 15 squares of 10 mm) once per camera, then times
``calibrate_cube`` (Harris corners, association from the picks, sub-pixel
refinement, normalised DLT, RQ, LM).  Peer: OpenCV ``calibrateCamera`` on the
same 3-D points (a non-planar target needs CALIB_USE_INTRINSIC_GUESS; it gets
our DLT's K), against our DLT + LM alone.  Median of 5 runs.

    python bench/stereo_calibrate_cube.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aerodb.stereo.calibration.calibrate import (  # noqa: E402
    calibrate_cube,
    calibrate_points,
    decompose_projection,
    dlt,
)
from aerodb.stereo.calibration.target import cube_target  # noqa: E402
from aerodb.stereo.synthetic.raytrace import Sensor, paper_rig, render_target  # noqa: E402

RUNS = 5


def timed(fn):
    ts = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def main() -> None:
    tg = cube_target(0.01, 15)
    cams = paper_rig(target=(0.06,) * 3, view_direction=(1.0, 1.0, 1.0))
    t0 = time.perf_counter()
    imgs = [
        render_target(c, tg, Sensor(bits=12, supersample=6), seed=k) for k, c in enumerate(cams)
    ]
    print(f"rendered 2 x 1024² images in {time.perf_counter() - t0:.1f} s")
    rng = np.random.default_rng(1)
    picks = [
        {f.name: c.project(f.extreme_points()) + rng.normal(0, 1.0, (4, 2)) for f in tg.faces}
        for c in cams
    ]
    for k, (cam, img, pk) in enumerate(zip(cams, imgs, picks, strict=True)):
        report(k, cam, img, pk, tg)


def report(k, cam, img, pk, tg) -> None:
    t_full, res = timed(lambda: calibrate_cube(img, tg, pk))
    X, x = res.object_points, res.image_points
    t_fit, _ = timed(lambda: calibrate_points(X, x, cam.image_size))
    K0 = decompose_projection(dlt(X, x))[0]
    K0[0, 1] = 0.0  # OpenCV has no skew
    fixed = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
        | cv2.CALIB_ZERO_TANGENT_DIST
    )
    X32, x32 = [X.astype(np.float32)], [x.astype(np.float32)]
    t_cv, cv = timed(
        lambda: cv2.calibrateCamera(X32, x32, cam.image_size, K0.copy(), np.zeros(5), flags=fixed)
    )
    print(
        f"camera {k + 1}: {len(X)} corners, RMS ours {res.rms_px:.4f} px, OpenCV {cv[0]:.4f} px; "
        f"alpha_u ours {res.camera.alpha_u:.2f}, OpenCV {cv[1][0, 0]:.2f}, truth {cam.alpha_u:.2f}"
    )
    print(f"  ours calibrate_cube (detect + DLT + LM)   {t_full:7.3f} s")
    print(f"  ours DLT + RQ + LM on the corners         {t_fit:7.3f} s")
    print(f"  OpenCV calibrateCamera (our DLT K given)  {t_cv:7.3f} s   ratio {t_fit / t_cv:.2f}")


if __name__ == "__main__":
    main()
