"""Compiled kernel of the tracking hot path: the sub-pixel corner of many small windows.

Tracking refines ~40 Secchi corners per frame pair (20 markers, 2 cameras) in
23 × 23 px windows.  The vectorised numpy form of the estimator
(:func:`aerodb.stereo.tracking.detect._forstner_numpy`) spends most of its time in
temporaries and per-call overhead of arrays of 64 windows; this numba kernel
runs the same equations window by window, in registers, about 5× faster
(``bench/bench_track.py``).  numba is a dependency for this kernel alone
(pyMRAW, the MRAW peer of the tests, uses it too); compiled code is cached in
``__pycache__`` so a worker process loads it instead of compiling it again.

The equations and stopping rules are those of :func:`~aerodb.stereo.tracking.detect._forstner_numpy`
(its docstring); the tests check that both give the same corners.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["forstner_windows"]


@njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def forstner_windows(win, q0, scale, max_shift, iterations):  # pragma: no cover - compiled
    """Corners of windows (K, S, S) float32 from q0 (K, 2) [px]; see the module docstring.

    Returns q (K, 2) (NaN where rejected), the residual (K,) [px] and the
    converged flag (K,).
    """
    k_n, s, _ = win.shape
    q_out = np.empty((k_n, 2))
    resid = np.empty(k_n)
    flag = np.zeros(k_n, np.bool_)
    gx = np.empty((s, s), np.float32)
    gy = np.empty((s, s), np.float32)
    m = np.empty((5, s, s))
    wx = np.empty(s)
    wy = np.empty(s)
    for k in range(k_n):
        w = win[k]
        # central differences inside, one-sided at the edges (np.gradient, float32)
        for i in range(s):
            for j in range(s):
                if j == 0:
                    gx[i, j] = w[i, 1] - w[i, 0]
                elif j == s - 1:
                    gx[i, j] = w[i, s - 1] - w[i, s - 2]
                else:
                    gx[i, j] = (w[i, j + 1] - w[i, j - 1]) / np.float32(2.0)
                if i == 0:
                    gy[i, j] = w[1, j] - w[0, j]
                elif i == s - 1:
                    gy[i, j] = w[s - 1, j] - w[s - 2, j]
                else:
                    gy[i, j] = (w[i + 1, j] - w[i - 1, j]) / np.float32(2.0)
        # the five moment images of the normal equations Σ w g gᵀ q = Σ w g gᵀ p
        for i in range(s):
            for j in range(s):
                x, y = float(gx[i, j]), float(gy[i, j])
                xx, xy, yy = x * x, x * y, y * y
                m[0, i, j] = xx
                m[1, i, j] = xy
                m[2, i, j] = yy
                m[3, i, j] = xx * j + xy * i
                m[4, i, j] = xy * j + yy * i
        qx, qy = float(q0[k, 0]), float(q0[k, 1])
        sc = float(scale[k])
        ok = True
        conv = False
        prev = 0.0
        for _ in range(iterations):
            for j in range(s):
                wx[j] = math.exp(-(((j - qx) / sc) ** 2))
                wy[j] = math.exp(-(((j - qy) / sc) ** 2))
            a = b = c = bx = by = 0.0
            for i in range(s):
                t0 = t1 = t2 = t3 = t4 = 0.0
                for j in range(s):
                    wj = wx[j]
                    t0 += wj * m[0, i, j]
                    t1 += wj * m[1, i, j]
                    t2 += wj * m[2, i, j]
                    t3 += wj * m[3, i, j]
                    t4 += wj * m[4, i, j]
                wi = wy[i]
                a += wi * t0
                b += wi * t1
                c += wi * t2
                bx += wi * t3
                by += wi * t4
            det = a * c - b * b
            good = det > 1e-12 * (a + c) ** 2 + 1e-30
            step = 0.0
            dx = dy = 0.0
            if good:
                nx = (c * bx - b * by) / det
                ny = (a * by - b * bx) / det
                if math.isfinite(nx) and math.isfinite(ny):
                    dx, dy = nx - qx, ny - qy
                    step = math.hypot(dx, dy)
                    # linear convergence (ratio ~0.2): extrapolate the geometric series
                    boost = 1.0
                    if prev > 0.0:
                        boost = 1.0 / (1.0 - min(max(step / prev, 0.0), 0.6))
                    qx += boost * dx
                    qy += boost * dy
            else:
                ok = False
            prev = step
            if step < 2e-4 or not good:
                conv = True
                break
        ok = ok and math.hypot(qx - q0[k, 0], qy - q0[k, 1]) <= max_shift[k]
        # residual: weighted RMS distance from q of each pixel's edge line
        num = den = 0.0
        for j in range(s):
            wx[j] = math.exp(-(((j - qx) / sc) ** 2))
            wy[j] = math.exp(-(((j - qy) / sc) ** 2))
        for i in range(s):
            for j in range(s):
                x, y = float(gx[i, j]), float(gy[i, j])
                wgt = wy[i] * wx[j]
                p = x * (j - qx) + y * (i - qy)
                num += wgt * p * p
                den += wgt * (x * x + y * y)
        resid[k] = math.sqrt(num / den) if den > 0.0 else math.nan
        if ok:
            q_out[k, 0], q_out[k, 1] = qx, qy
        else:
            q_out[k, 0] = q_out[k, 1] = math.nan
        flag[k] = ok and conv
    return q_out, resid, flag


@njit(cache=True, nogil=True)
def gather_windows(frames, frame_index, cu, cv, half, out):  # pragma: no cover - compiled
    """Copy square windows (K, 2·half+1, 2·half+1) of frames (F, H, W) into ``out`` (float32).

    Window k is centred on pixel (cu[k], cv[k]) of frame ``frame_index[k]``;
    pixels beyond the image repeat the edge.  The caller checks the frame
    indices (compiled code does not).
    """
    _, h, w = frames.shape
    s = 2 * half + 1
    for k in range(frame_index.shape[0]):
        f = frame_index[k]
        for a in range(s):
            r = min(max(cv[k] - half + a, 0), h - 1)
            for b in range(s):
                c = min(max(cu[k] - half + b, 0), w - 1)
                out[k, a, b] = frames[f, r, c]
