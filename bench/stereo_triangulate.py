"""Triangulation speed: 20 markers × 100,000 frames, ours vs OpenCV triangulatePoints.

Same data for both (the paper's rig, no distortion, 0.1 px noise): ours
``triangulate(..., "linear")`` (paper Eqs 9–11, with the per-point reprojection
residual) and ``"optimal"``; OpenCV ``cv2.triangulatePoints`` (DLT by SVD per
point) plus ``convertPointsFromHomogeneous`` (no residual).  Median of 5 runs.

    python bench/stereo_triangulate.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aerodb.stereo.geometry.triangulation import triangulate  # noqa: E402
from aerodb.stereo.synthetic.raytrace import paper_rig  # noqa: E402

FRAMES, MARKERS, RUNS = 100_000, 20, 5


def timed(fn):
    ts = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def main() -> None:
    c1, c2 = paper_rig()
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.05, 0.05, (FRAMES, MARKERS, 3))
    uv1 = c1.project(X) + rng.normal(0, 0.1, (FRAMES, MARKERS, 2))
    uv2 = c2.project(X) + rng.normal(0, 0.1, (FRAMES, MARKERS, 2))
    p1 = np.ascontiguousarray(uv1.reshape(-1, 2).T)
    p2 = np.ascontiguousarray(uv2.reshape(-1, 2).T)

    def opencv():
        h = cv2.triangulatePoints(c1.P, c2.P, p1, p2)
        return cv2.convertPointsFromHomogeneous(h.T).reshape(FRAMES, MARKERS, 3)

    t_cv, Xcv = timed(opencv)
    t_lin, tri = timed(lambda: triangulate([c1, c2], [uv1, uv2], "linear"))
    t_opt, tri_o = timed(lambda: triangulate([c1, c2], [uv1, uv2], "optimal"))
    n = FRAMES * MARKERS
    print(f"triangulating {MARKERS} markers x {FRAMES} frames = {n:,} points (median of {RUNS})")
    print(f"  OpenCV triangulatePoints      {t_cv:7.3f} s")
    print(
        f"  ours linear (Eqs 9-11 + resid) {t_lin:7.3f} s   ratio ours/OpenCV = {t_lin / t_cv:.2f}"
    )
    print(
        f"  ours optimal (ML + resid)      {t_opt:7.3f} s   ratio ours/OpenCV = {t_opt / t_cv:.2f}"
    )
    for name, P in (("OpenCV", Xcv), ("ours linear", tri.points), ("ours optimal", tri_o.points)):
        e = np.linalg.norm(P - X, axis=-1)
        print(f"  3-D error RMS {name:13s} {np.sqrt(np.mean(e**2)) * 1e6:8.2f} µm")


if __name__ == "__main__":
    main()
