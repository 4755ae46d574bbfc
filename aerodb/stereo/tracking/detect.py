"""Marker detection in images: white dots by 2-D Gaussian fit, Secchi markers as X-junctions.

The paper's two kinds of markers (§4.5):

* **dots** (tests #1–#2): white discs on the black model, located by a
  least-squares fit of a 2-D elliptical Gaussian plus a constant background,
  ``I(x) = B + A·exp(−½ (x − x0)ᵀ Q (x − x0))`` (7 parameters;
  Levenberg–Marquardt, vectorised over windows).  A disc is not a Gaussian,
  but the fit is symmetric, so the centre of a symmetric spot is found
  without bias; a dot that is not round moves the centre (the paper's
  "algorithmic noise", Fig 22).
* **Secchi markers** (test #3): discs of four alternating black and white
  quadrants whose centre is an X-junction, found by the Harris & Stephens
  detector and refined to sub-pixel precision by gradient orthogonality
  (:func:`aerodb.stereo.geometry.features.refine_corners`, the iteration of OpenCV's
  ``cornerSubPix``).

Two entry points:

* full-frame detection, :func:`detect_markers` (first frames of a chunk and
  re-initialisation): candidates everywhere in the image, each verified;
* window detection, :func:`detect_in_windows` (tracking): a small window
  around each predicted position, all windows of a block of frames at once.
  Windows are stacked into one tall mosaic image so that the corner
  refinement of :mod:`~aerodb.stereo.geometry.features` runs on all of them in one
  vectorised call.

**Quality** of every detection (:class:`Detections`):

``residual``
    Secchi: the weighted RMS of ``g·(p − q)/|g|`` over the refinement window
    [px] — the distance from the corner at which the image gradients'
    lines pass (0 for an ideal X-junction).  Dot: the RMS of the Gaussian
    fit's residual divided by its amplitude (dimensionless).
``contrast``
    [grey levels]: Secchi: the amplitude of the second angular harmonic of
    the intensity on a circle around the centre (a quadrant pattern is a
    square wave of period π there); dot: the Gaussian's amplitude ``A``.
``xness``
    Secchi only: second-harmonic amplitude over the first (an X-junction
    has a strong 2nd and a weak 1st harmonic; an edge or an L-corner the
    opposite); NaN for dots.

A detection that does not converge, leaves its window or fails the
quality thresholds of :class:`DetectorConfig` is NaN with ``ok = False``,
never a guess.

Pixel convention of :mod:`aerodb.stereo.geometry.camera`: ``(u, v)``, centre of
pixel ``image[i, j]`` at ``(j, i)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from aerodb.errors import ArgumentError, FrameIndexError, TrackingError
from aerodb.stereo.geometry.features import harris_corners

__all__ = [
    "DetectorConfig",
    "Detections",
    "MarkerKind",
    "detect_in_windows",
    "detect_markers",
    "extract_windows",
    "fit_gaussian_windows",
    "refine_secchi_windows",
]

MarkerKind = Literal["dot", "secchi"]

_N_CIRCLE = 16  # samples on the circle of the X-junction test


@dataclass(frozen=True)
class DetectorConfig:
    """Settings of the detectors (pixels of the image being processed).

    Parameters
    ----------
    marker_radius_px : float
        Expected radius of a marker in the image [px] (its disc seen face on).
    half_window : float, optional
        Secchi: scale [px] of the Gaussian weights of the sub-pixel
        refinement; default 0.22 × ``marker_radius_px`` (the weights reach
        about 3 scales, which must stay inside the disc), at least 1.
    min_xness : float
        Secchi: minimum ratio of the 2nd to the 1st angular harmonic.
    max_residual_px : float
        Secchi: maximum corner residual [px].
    max_dot_residual : float
        Dot: maximum relative RMS residual of the Gaussian fit.
    min_contrast : float
        Minimum contrast [grey levels] (both kinds).
    min_area_fraction, max_area_fraction : float
        Dots (full frame): accepted blob areas relative to ``π r²``.
    """

    marker_radius_px: float = 10.0
    half_window: float | None = None
    min_xness: float = 2.0
    max_residual_px: float = 1.5
    max_dot_residual: float = 0.4
    min_contrast: float = 50.0
    min_area_fraction: float = 0.15
    max_area_fraction: float = 3.0

    def __post_init__(self) -> None:
        if not self.marker_radius_px >= 2.0:
            raise TrackingError(
                f"marker_radius_px = {self.marker_radius_px!r}: markers must be at least "
                "2 px in radius to be detected (check the layout's size_m and the calibration)"
            )

    @property
    def hw(self) -> float:
        """Secchi refinement: scale of the Gaussian weights [px] (their support is ~3×)."""
        if self.half_window is not None:
            return max(1.0, float(self.half_window))
        return max(1.0, 0.22 * self.marker_radius_px)

    @property
    def secchi_drift(self) -> float:
        """Farthest [px] a Secchi corner may lie from where its refinement starts."""
        return max(3.0, 1.2 * self.hw)

    @property
    def secchi_half(self) -> int:
        """Half side [px] of a Secchi window: the weights' reach (2.5 scales) plus the drift."""
        return int(np.ceil(2.5 * self.hw + self.secchi_drift)) + 1

    @property
    def dot_half(self) -> int:
        """Half side [px] of a dot window: the disc and a ring of background."""
        return int(np.ceil(self.marker_radius_px)) + 5

    def half(self, kind: MarkerKind) -> int:
        """Window half side for ``kind``."""
        return self.secchi_half if kind == "secchi" else self.dot_half


@dataclass(frozen=True, eq=False)
class Detections:
    """Detected markers: positions and quality (see the module docstring).

    Attributes
    ----------
    uv : (..., 2) ndarray of float
        ``(u, v)`` [px]; NaN where not detected.
    residual, contrast, xness : (...) ndarray of float
    ok : (...) ndarray of bool
    """

    uv: NDArray
    residual: NDArray
    contrast: NDArray
    xness: NDArray
    ok: NDArray

    def __len__(self) -> int:
        return int(self.uv.shape[0])

    def take(self, index: ArrayLike) -> Detections:
        """The detections at ``index`` (boolean mask or integer indices)."""
        i = np.asarray(index)
        return Detections(self.uv[i], self.residual[i], self.contrast[i], self.xness[i], self.ok[i])


def _empty(shape: tuple[int, ...]) -> Detections:
    nan = np.full(shape, np.nan)
    return Detections(
        np.full((*shape, 2), np.nan), nan, nan.copy(), nan.copy(), np.zeros(shape, bool)
    )


# ------------------------------------------------------------------ windows
def extract_windows(
    frames: NDArray, frame_index: ArrayLike, centre_px: ArrayLike, half: int
) -> tuple[NDArray, NDArray]:
    """Square windows of a stack of frames, one per (frame, centre).

    Parameters
    ----------
    frames : (F, H, W) array_like
        Frames (a memory map is read only where the windows are).
    frame_index : (K,) array_like of int
        Frame of each window.
    centre_px : (K, 2) array_like of int
        ``(u, v)`` of each window's central pixel.
    half : int
        Half side [px]: windows are ``2·half + 1`` square.

    Returns
    -------
    windows : (K, 2·half+1, 2·half+1) ndarray of float32
        Pixel values; pixels beyond the image repeat the edge.
    inside : (K,) ndarray of bool
        Window entirely inside the image.
    """
    from aerodb.stereo.tracking._jit import gather_windows

    fi = np.ascontiguousarray(np.asarray(frame_index, np.int64).reshape(-1))
    c = np.asarray(centre_px, np.int64).reshape(-1, 2)
    if len(fi) != len(c):
        raise ArgumentError(f"{len(fi)} frame indices for {len(c)} window centres")
    frames = np.asarray(frames)  # a memory map as a plain array view: no copy
    n, h, w = frames.shape
    if len(fi) and (fi.min() < -n or fi.max() >= n):
        raise FrameIndexError(f"frame index out of [0, {n}) in the windows' frames")
    fi = np.where(fi < 0, fi + n, fi)
    inside = (c[:, 1] - half >= 0) & (c[:, 1] + half < h) & (c[:, 0] - half >= 0) & (
        c[:, 0] + half < w
    )
    dt = frames.dtype
    if not (dt.isnative and (dt.kind in "ui" or dt in (np.float32, np.float64))):
        # byte-swapped or half-float frames (not from our readers): numpy's own indexing
        o = np.arange(-half, half + 1)
        rows = np.clip(c[:, 1, None] + o, 0, h - 1)
        cols = np.clip(c[:, 0, None] + o, 0, w - 1)
        return np.asarray(frames[fi[:, None, None], rows[:, :, None], cols[:, None, :]],
                          np.float32), inside
    win = np.empty((len(fi), 2 * half + 1, 2 * half + 1), np.float32)
    gather_windows(frames, fi, np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1]),
                   int(half), win)
    return win, inside


_THETA = np.arange(_N_CIRCLE) * (2 * np.pi / _N_CIRCLE)
_E1 = np.exp(-1j * _THETA) * (2.0 / _N_CIRCLE)
_E2 = np.exp(-2j * _THETA) * (2.0 / _N_CIRCLE)


def _circle_harmonics(win: NDArray, q: NDArray, radius: NDArray) -> tuple[NDArray, NDArray]:
    """Amplitudes of the 1st and 2nd angular harmonics of the intensity on circles (K,)."""
    k, s, _ = win.shape
    rad = np.broadcast_to(np.asarray(radius, float), (k,))[:, None]
    u = np.clip(q[:, 0, None] + rad * np.cos(_THETA), 0, s - 1.001)
    v = np.clip(q[:, 1, None] + rad * np.sin(_THETA), 0, s - 1.001)
    u0, v0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - u0, v - v0
    flat = win.reshape(-1)
    base = (np.arange(k) * (s * s))[:, None] + v0 * s + u0
    f = (1 - fv) * ((1 - fu) * flat.take(base) + fu * flat.take(base + 1)) + fv * (
        (1 - fu) * flat.take(base + s) + fu * flat.take(base + s + 1)
    )
    return np.abs(f @ _E1), np.abs(f @ _E2)


_CORNER_BATCH = 64  # windows per batch of the corner refinement (temporaries stay in cache)


def _forstner(
    win: NDArray, q0: NDArray, scale: NDArray, max_shift: NDArray, iterations: int = 12
) -> tuple[NDArray, NDArray, NDArray]:
    """Sub-pixel corners of windows, by the compiled kernel :func:`._jit.forstner_windows`.

    The same estimator as :func:`_forstner_numpy` (equations in
    :func:`_forstner_batch`), window by window in compiled code.
    """
    from aerodb.stereo.tracking._jit import (
        forstner_windows,  # numba loads on first use, not on import
    )

    win = np.asarray(win)
    if win.ndim != 3 or win.shape[1] != win.shape[2] or win.shape[1] < 3:
        # the compiled kernel indexes S × S windows without bounds checks
        raise ArgumentError(f"corner windows must be (K, S, S) with S >= 3, got {win.shape}")
    k = len(win)
    return forstner_windows(
        np.ascontiguousarray(win, np.float32),
        np.ascontiguousarray(np.asarray(q0, float).reshape(k, 2)),
        np.ascontiguousarray(np.broadcast_to(np.asarray(scale, float), (k,))),
        np.ascontiguousarray(np.broadcast_to(np.asarray(max_shift, float), (k,))),
        int(iterations),
    )


def _forstner_numpy(
    win: NDArray, q0: NDArray, scale: NDArray, max_shift: NDArray, iterations: int = 12
) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`_forstner_batch` over batches of windows: the vectorised numpy reference."""
    k = len(win)
    scale = np.broadcast_to(np.asarray(scale, float), (k,))
    max_shift = np.broadcast_to(np.asarray(max_shift, float), (k,))
    parts = [
        _forstner_batch(
            win[i : i + _CORNER_BATCH],
            q0[i : i + _CORNER_BATCH],
            scale[i : i + _CORNER_BATCH],
            max_shift[i : i + _CORNER_BATCH],
            iterations,
        )
        for i in range(0, k, _CORNER_BATCH)
    ]
    return tuple(np.concatenate(v) for v in zip(*parts, strict=True))  # type: ignore[return-value]


def _forstner_batch(
    win: NDArray, q0: NDArray, scale: NDArray, max_shift: NDArray, iterations: int
) -> tuple[NDArray, NDArray, NDArray]:
    """Gradient-orthogonality corners on the pixel grid with smooth Gaussian weights.

    At the corner q every image gradient g(p) is orthogonal to p − q, so q
    solves ``Σ w g gᵀ · q = Σ w g gᵀ · p`` (Förstner & Gülch; the equation of
    OpenCV's ``cornerSubPix``).  Here the gradients are central differences on
    the pixel grid and the weights ``exp(−|p − q|²/s²)`` move with q: no
    image interpolation and no hard window edge, hence no pixel-locking (the
    bilinear resampling of ``cornerSubPix`` locks the estimate to the pixel
    grid by a few hundredths of a pixel).  The weights are separable, so an
    iteration costs a few matrix–vector products per window.

    Returns q (K, 2) (NaN if it moved further than ``max_shift`` or the system
    is degenerate), the corner residual [px] and a convergence flag.
    """
    k, s, _ = win.shape
    # float32 images and sums (relative precision 1e-7 of sums of ~10³ terms: a few
    # 1e-5 px in q), the 2 × 2 solve in float64
    gy, gx = np.gradient(np.asarray(win, np.float32), axis=(1, 2))
    idx = np.arange(s, dtype=np.float32)
    gxx, gxy, gyy = gx * gx, gx * gy, gy * gy
    jx = idx[None, None, :]  # column (u) of each pixel
    iy = idx[None, :, None]  # row (v)
    # the five weighted sums of the normal equations, stacked: (K, 5, S, S)
    M = np.stack([gxx, gxy, gyy, gxx * jx + gxy * iy, gxy * jx + gyy * iy], axis=1)
    q = q0.astype(float).copy()
    sc = np.broadcast_to(np.asarray(scale, float), (k,))[:, None]
    ok = np.ones(k, bool)
    conv = np.zeros(k, bool)
    prev = np.zeros(k)
    for _ in range(iterations):  # all windows each time: cheaper than copying the active ones
        wx = np.exp(-(((idx[None] - q[:, 0, None]) / sc) ** 2)).astype(np.float32)  # (K, S)
        wy = np.exp(-(((idx[None] - q[:, 1, None]) / sc) ** 2))  # over rows
        t = np.matmul(M, wx[:, None, :, None])[..., 0]  # (K, 5, S): sum over columns
        a, b, c, bx, by = np.einsum("kms,ks->mk", t.astype(float), wy)
        det = a * c - b * b
        good = det > 1e-12 * (a + c) ** 2 + 1e-30
        with np.errstate(invalid="ignore", divide="ignore"):
            qn = np.stack([(c * bx - b * by) / det, (a * by - b * bx) / det], axis=1)
        upd = ~conv & good & np.all(np.isfinite(qn), axis=1)
        ok &= good | conv
        d = qn - q
        step = np.where(upd, np.hypot(*d.T), 0.0)
        # the fixed-point iteration converges linearly (ratio ~0.2): extrapolate its
        # geometric series with the ratio of the last two steps (Aitken-like)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.clip(step / prev, 0.0, 0.6)
        boost = np.where(np.isfinite(ratio) & (prev > 0), 1.0 / (1.0 - ratio), 1.0)
        q = np.where(upd[:, None], q + boost[:, None] * d, q)
        prev = step
        conv |= (step < 2e-4) | ~good
        if conv.all():
            break
    ok &= np.hypot(*(q - q0).T) <= max_shift
    # residual: weighted RMS distance from q of each pixel's edge line
    wx = np.exp(-(((idx[None] - q[:, 0, None]) / sc) ** 2)).astype(np.float32)
    wy = np.exp(-(((idx[None] - q[:, 1, None]) / sc) ** 2)).astype(np.float32)
    wgt = wy[:, :, None] * wx[:, None, :]
    qf = q.astype(np.float32)
    proj = gx * (jx - qf[:, 0, None, None]) + gy * (iy - qf[:, 1, None, None])
    with np.errstate(invalid="ignore", divide="ignore"):
        resid = np.sqrt(
            np.sum(wgt * proj * proj, axis=(1, 2), dtype=float)
            / np.sum(wgt * (gxx + gyy), axis=(1, 2), dtype=float)
        )
    return np.where(ok[:, None], q, np.nan), resid, ok & conv


def refine_secchi_windows(
    windows: NDArray,
    q0: ArrayLike,
    config: DetectorConfig,
    half_window: ArrayLike | None = None,
    max_shift: float | ArrayLike | None = None,
) -> Detections:
    """Sub-pixel X-junctions in windows, from starting points ``q0`` (window coordinates).

    The gradient-orthogonality estimator with moving Gaussian weights of
    scale ``half_window`` [px] (:func:`_forstner`), vectorised over windows,
    then the X-junction test (angular harmonics on a circle) and the quality
    thresholds of ``config``.

    Parameters
    ----------
    windows : (K, S, S) ndarray
        With ``S ≥ 2·(2.5·hw + drift) + 1``: the weights reach 2.5 scales.
    q0 : (K, 2) array_like of float
        Starting ``(u, v)`` in each window's own coordinates [px].
    config : DetectorConfig
    half_window : (K,) array_like of float, optional
        Weight scale per window (default ``config.hw``): smaller for a marker
        seen obliquely, whose foreshortened rim comes closer.
    max_shift : float or (K,) array_like, optional
        Farthest the corner may lie from ``q0`` [px] (default ``config.secchi_drift``).

    Returns
    -------
    Detections
        ``uv`` in window coordinates.
    """
    win = np.asarray(windows, np.float32)
    k, s, _ = win.shape
    q0 = np.asarray(q0, float).reshape(k, 2)
    if k == 0:
        return _empty((0,))
    hw = np.broadcast_to(np.asarray(config.hw if half_window is None else half_window, float), (k,))
    if max_shift is None:
        shift = np.full(k, config.secchi_drift)
    else:
        shift = np.broadcast_to(np.asarray(max_shift, float), (k,))
    ref, resid, ok = _forstner(win, q0, hw, shift)
    margin = (2.5 * hw)[:, None]  # the weights must not reach past the window
    ok &= np.all((ref >= margin) & (ref <= s - 1 - margin), axis=1)
    q = np.where(ok[:, None], ref, 0.5 * (s - 1))
    radius = np.maximum(2.0, np.minimum(2.0 * hw, 0.6 * config.marker_radius_px))
    c1, c2 = _circle_harmonics(win, q, radius)
    contrast = c2 * (np.pi / 4.0) * 2.0  # square wave: fundamental = 4/π × half the swing
    with np.errstate(invalid="ignore", divide="ignore"):
        xness = c2 / c1
    good = (
        ok
        & (xness >= config.min_xness)
        & (contrast >= config.min_contrast)
        & (resid <= config.max_residual_px)
    )
    uv = np.where(good[:, None], ref, np.nan)
    return Detections(
        uv,
        np.where(ok, resid, np.nan),
        np.where(ok, contrast, np.nan),
        np.where(ok, xness, np.nan),
        good,
    )


# ------------------------------------------------------------- Gaussian fit
_GAUSS_BATCH = 48  # windows per batch: the temporaries stay in cache


def _gauss_batch(win: NDArray, iterations: int) -> tuple[NDArray, ...]:
    """Fit one batch of windows; returns B, A, x0, y0, relative RMS residual, start ok."""
    k, s, _ = win.shape
    ii, jj = np.meshgrid(np.arange(s, dtype=float), np.arange(s, dtype=float), indexing="ij")
    x, y = jj.ravel(), ii.ravel()
    img = win.reshape(k, -1).astype(float)
    border = np.concatenate([win[:, 0], win[:, -1], win[:, 1:-1, 0], win[:, 1:-1, -1]], axis=1)
    B = np.median(border, axis=1).astype(float)
    top = img.max(axis=1)
    # moments of the spot above half its height: centre and shape (covariance) of the start
    wpos = np.clip(img - (B + 0.5 * (top - B))[:, None], 0, None)
    wsum = wpos.sum(axis=1)
    ok0 = wsum > 0
    wsum = np.where(ok0, wsum, 1.0)
    x0 = (wpos @ x) / wsum
    y0 = (wpos @ y) / wsum
    cxx = (wpos * (x - x0[:, None]) ** 2).sum(1) / wsum
    cyy = (wpos * (y - y0[:, None]) ** 2).sum(1) / wsum
    cxy = (wpos * (x - x0[:, None]) * (y - y0[:, None])).sum(1) / wsum
    # the disc above half height has variance ρ²/4 per axis; the Gaussian of the same
    # half-height width has σ² = ρ²/(2 ln 2): scale the shape accordingly
    scale = 0.25 * 2.0 * np.log(2.0)
    det = np.maximum(cxx * cyy - cxy * cxy, 1e-9)
    p = scale * cyy / det
    q = -scale * cxy / det
    r = scale * cxx / det
    A = top - B
    active = np.arange(k)
    for _ in range(iterations):  # Gauss–Newton on (B, A, x0, y0), shape fixed
        if active.size == 0:
            break
        dx = x[None, :] - x0[active, None]
        dy = y[None, :] - y0[active, None]
        pa, qa, ra = p[active, None], q[active, None], r[active, None]
        g = np.exp(-0.5 * (pa * dx * dx + 2.0 * qa * dx * dy + ra * dy * dy))
        Ag = A[active, None] * g
        res = img[active] - B[active, None] - Ag
        J = np.stack([np.ones_like(g), g, Ag * (pa * dx + qa * dy), Ag * (qa * dx + ra * dy)], -1)
        JtJ = np.matmul(J.transpose(0, 2, 1), J)
        gr = np.matmul(J.transpose(0, 2, 1), res[..., None])
        try:
            step = np.linalg.solve(JtJ + 1e-9 * np.eye(4), gr)[..., 0]
        except np.linalg.LinAlgError:
            break
        step[:, 2:] = np.clip(step[:, 2:], -2.0, 2.0)  # no wild jumps from a bad start
        B[active] += step[:, 0]
        A[active] += step[:, 1]
        x0[active] += step[:, 2]
        y0[active] += step[:, 3]
        active = active[np.hypot(step[:, 2], step[:, 3]) > 1e-3]
    dx = x[None, :] - x0[:, None]
    dy = y[None, :] - y0[:, None]
    g = np.exp(-0.5 * (p[:, None] * dx * dx + 2.0 * q[:, None] * dx * dy + r[:, None] * dy * dy))
    rms = np.sqrt(np.mean((img - B[:, None] - A[:, None] * g) ** 2, axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = rms / A
    return B, A, x0, y0, rel, ok0


def fit_gaussian_windows(
    windows: NDArray, config: DetectorConfig, *, iterations: int = 6
) -> Detections:
    """Fit a 2-D elliptical Gaussian on a constant background to each window.

    ``I(x) = B + A·exp(−½ (x − x0)ᵀ Q (x − x0))``: the shape ``Q`` comes from
    the second moments of the spot above half its height (scaled so that the
    Gaussian and the spot have the same half-height width); ``B, A, x0, y0``
    are fitted by Gauss–Newton, vectorised over windows.  For a spot that is
    symmetric about its centre every symmetric model is stationary there,
    so the shape does not bias the centre; it does decide how much the
    interior pixels (photon noise, irregular paint) pull the centre.

    Parameters
    ----------
    windows : (K, S, S) ndarray
        Each holding one white dot on a darker background.
    config : DetectorConfig
    iterations : int
        Most Gauss–Newton iterations (a window stops when its centre moves
        less than 10⁻³ px; 3–4 suffice from the moments).

    Returns
    -------
    Detections
        Centres ``uv`` in window coordinates, relative RMS residuals,
        amplitudes ``A`` as contrast.
    """
    win = np.asarray(windows, np.float32)
    k, s, _ = win.shape
    if k == 0:
        return _empty((0,))
    parts = [_gauss_batch(win[i : i + _GAUSS_BATCH], iterations) for i in range(0, k, _GAUSS_BATCH)]
    B, A, x0, y0, rel, ok0 = (np.concatenate(v) for v in zip(*parts, strict=True))
    margin = 1.0
    inside = (x0 > margin) & (x0 < s - 1 - margin) & (y0 > margin) & (y0 < s - 1 - margin)
    ok = (
        ok0
        & inside
        & np.isfinite(x0)
        & np.isfinite(y0)
        & (A >= config.min_contrast)
        & (rel <= config.max_dot_residual)
    )
    uv = np.where(ok[:, None], np.c_[x0, y0], np.nan)
    return Detections(uv, rel, A, np.full(k, np.nan), ok)


# --------------------------------------------------------- window detection
def _fit_dots(
    frames: NDArray, frame_index: NDArray, centre: NDArray, config: DetectorConfig
) -> tuple[Detections, NDArray]:
    """Gaussian fits in windows re-centred on a first fit (window offset ≤ ½ px).

    A symmetric model fitted to a symmetric spot is unbiased only in a window
    symmetric about the spot: the first fit's centre is rounded and the
    window moved there (within a margin of 2 px read at once) for the final fit.
    Returns the detections in image pixels and whether the final window lies
    inside the image.
    """
    half = config.dot_half
    m = 2
    big, inside = extract_windows(frames, frame_index, centre, half + m)
    k = len(centre)
    rows = np.arange(k)[:, None, None]
    o = np.arange(2 * half + 1)

    def crop(shift: NDArray) -> NDArray:
        r0 = (m + shift[:, 1])[:, None, None] + o[None, :, None]
        c0 = (m + shift[:, 0])[:, None, None] + o[None, None, :]
        return big[rows, r0, c0]

    zero = np.zeros((k, 2), np.int64)
    first = fit_gaussian_windows(crop(zero), config, iterations=4)
    shift = np.where(np.isfinite(first.uv), np.rint(first.uv - half), 0).astype(np.int64)
    shift = np.clip(shift, -m, m)
    det = fit_gaussian_windows(crop(shift), config)
    uv = det.uv + (centre + shift - half)
    return Detections(uv, det.residual, det.contrast, det.xness, det.ok & inside), inside


def detect_in_windows(
    frames: NDArray,
    frame_index: ArrayLike,
    predicted_uv: ArrayLike,
    kinds: ArrayLike,
    config: DetectorConfig,
    half_window: ArrayLike | None = None,
) -> Detections:
    """Detect one marker per window around predicted positions (tracking mode).

    Parameters
    ----------
    frames : (F, H, W) array_like
        A block of frames of one camera.
    frame_index : (K,) array_like of int
        Frame (in ``frames``) of each prediction.
    predicted_uv : (K, 2) array_like of float
        Predicted positions [px]; the refinement starts there.
    kinds : (K,) array_like of str
        ``"dot"`` or ``"secchi"`` per prediction.
    config : DetectorConfig
    half_window : (K,) array_like of float, optional
        Secchi weight scale per prediction (default ``config.hw``).

    Returns
    -------
    Detections
        ``(K,)``, positions in image pixels; windows that reach beyond the
        image are not detected (``ok = False``: a marker cut by the edge
        would be biased).
    """
    pred = np.asarray(predicted_uv, float).reshape(-1, 2)
    fi = np.asarray(frame_index, np.int64).reshape(-1)
    kinds = np.asarray(kinds).reshape(-1)
    hw_all = np.broadcast_to(
        np.asarray(config.hw if half_window is None else half_window, float), (len(pred),)
    )
    out = _empty((len(pred),))
    for kind in ("secchi", "dot"):
        sel = np.nonzero((kinds == kind) & np.all(np.isfinite(pred), axis=1))[0]
        if sel.size == 0:
            continue
        half = config.half(kind)  # type: ignore[arg-type]
        centre = np.rint(pred[sel]).astype(np.int64)
        if kind == "secchi":
            win, inside = extract_windows(frames, fi[sel], centre, half)
            hw = np.clip(hw_all[sel], 1.0, config.hw)
            det = refine_secchi_windows(win, pred[sel] - centre + half, config, hw)
            uv = det.uv + (centre - half)
        else:
            det, inside = _fit_dots(frames, fi[sel], centre, config)
            uv = det.uv
        ok = det.ok & inside
        out.uv[sel] = np.where(ok[:, None], uv, np.nan)
        out.residual[sel] = det.residual
        out.contrast[sel] = det.contrast
        out.xness[sel] = det.xness
        out.ok[sel] = ok
    return out


# -------------------------------------------------------- full-frame search
def _dedupe(uv: NDArray, score: NDArray, radius: float) -> NDArray:
    """Indices of the points kept when points closer than ``radius`` merge (best score kept)."""
    order = np.argsort(-score)
    keep = np.ones(len(uv), bool)
    tree = cKDTree(uv)
    for i in order:
        if not keep[i]:
            continue
        for j in tree.query_ball_point(uv[i], radius):
            if j != i:
                keep[j] = False
    return np.nonzero(keep)[0]


def _detect_secchi(img: NDArray, config: DetectorConfig) -> Detections:
    r = config.marker_radius_px
    cand = harris_corners(
        img,
        min_distance=max(2, int(0.5 * r)),
        threshold_rel=0.02,
        border=config.secchi_half + 1,
        sigma_d=1.0,
        sigma_i=max(1.5, 0.25 * r),
    )
    if len(cand) == 0:
        return _empty((0,))
    half = config.secchi_half
    centre = cand.astype(np.int64)
    win, inside = extract_windows(img[None], np.zeros(len(cand), np.int64), centre, half)
    det = refine_secchi_windows(win, np.full((len(cand), 2), float(half)), config)
    ok = det.ok & inside
    uv = det.uv + (centre - half)
    det = Detections(uv, det.residual, det.contrast, det.xness, ok).take(ok)
    if len(det) == 0:
        return det
    keep = _dedupe(det.uv, det.contrast, 0.5 * r)
    return det.take(keep)


def _detect_dots(img: NDArray, config: DetectorConfig) -> Detections:
    r = config.marker_radius_px
    smooth = ndimage.uniform_filter(img.astype(np.float32), 3)
    lo = float(np.median(smooth))
    hi = float(smooth.max())
    if not hi - lo >= config.min_contrast:
        return _empty((0,))
    labels, n = ndimage.label(smooth > 0.5 * (lo + hi))
    if n == 0:
        return _empty((0,))
    idx = np.arange(1, n + 1)
    area = ndimage.sum_labels(np.ones_like(smooth), labels, idx)
    a0 = np.pi * r * r
    good = (area >= config.min_area_fraction * a0) & (area <= config.max_area_fraction * a0)
    if not good.any():
        return _empty((0,))
    com = np.array(ndimage.center_of_mass(smooth - lo, labels, idx[good]))  # (row, col)
    centre = np.rint(com[:, ::-1]).astype(np.int64)
    det, _ = _fit_dots(img[None], np.zeros(len(centre), np.int64), centre, config)
    det = det.take(det.ok)
    if len(det) == 0:
        return det
    return det.take(_dedupe(det.uv, det.contrast, 0.5 * r))


def detect_markers(image: ArrayLike, kind: MarkerKind, config: DetectorConfig) -> Detections:
    """Find every marker of one kind in a whole image (no prediction).

    Secchi: Harris maxima, refined in windows and kept if they are
    X-junctions of enough contrast; dots: bright blobs of plausible area,
    each fitted with a Gaussian.  Only detections that pass the quality
    thresholds are returned.

    Parameters
    ----------
    image : (H, W) array_like
        Grey image (any integer or float type; grey levels as stored).
    kind : {"dot", "secchi"}
    config : DetectorConfig

    Returns
    -------
    Detections
        ``(K,)`` detections, all ``ok``.
    """
    img = np.asarray(image)
    if img.ndim != 2 or img.size == 0:
        raise TrackingError(f"detect_markers needs a 2-D grey image, got shape {img.shape}")
    if kind == "secchi":
        return _detect_secchi(img, config)
    if kind == "dot":
        return _detect_dots(img, config)
    raise TrackingError(f"unknown marker kind {kind!r}: expected 'dot' or 'secchi'")
