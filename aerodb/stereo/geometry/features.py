"""Image features: Harris corners, sub-pixel refinement, X-junctions, homographies.

Pixel convention of :mod:`aerodb.stereo.geometry.camera`: ``(u, v)`` with the centre
of pixel ``image[i, j]`` at ``(u, v) = (j, i)``.

Steps (the paper's §2.2.3, stage 1):

1. :func:`harris_corners` — Harris & Stephens response
   ``det(M) − k·tr(M)²`` of the Gaussian-weighted structure tensor, local
   maxima by non-maximum suppression.
2. :func:`refine_corners` — sub-pixel position by gradient orthogonality (the
   iteration of Förstner, also OpenCV's ``cornerSubPix``): at the true corner
   q every image gradient g(p) in the window is orthogonal to ``p − q``, so q
   solves ``Σ w g gᵀ · q = Σ w g gᵀ · p``, iterated with the window re-centred
   by bilinear interpolation.  The half-window must stay under half a square:
   a larger window reaches the neighbouring corners' edges and pulls the
   estimate off by pixels at the board's rim.
3. :func:`is_x_junction` — keeps only X-junctions (two dark and two light
   sectors, point-symmetric), rejecting L-corners of the board's outer squares
   and clutter.
4. Association to target coordinates is calibration's step:
   :mod:`aerodb.stereo.calibration.checkerboard`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from aerodb.errors import ArgumentError

__all__ = [
    "apply_homography",
    "as_image",
    "harris_corners",
    "harris_response",
    "homography",
    "is_x_junction",
    "refine_corners",
    "refine_windows",
    "sample_bilinear",
    "x_junction_mask",
]


def as_image(image: ArrayLike) -> NDArray:
    """A 2-D float image (colour → luminance); :class:`ArgumentError` for other shapes."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):  # colour → luminance
        img = img[..., :3] @ np.array([0.299, 0.587, 0.114])
    if img.ndim != 2 or img.size == 0:
        msg = f"`image` must be a 2-D grey image, got shape {img.shape}"
        raise ArgumentError(msg)
    img = img.astype(float)
    lo, hi = float(img.min()), float(img.max())
    return (img - lo) / (hi - lo) if hi > lo else np.zeros_like(img)


def harris_response(
    image: ArrayLike, sigma_d: float = 1.0, sigma_i: float = 1.5, k: float = 0.04
) -> NDArray:
    """Harris & Stephens corner response of a grey image.

    Parameters
    ----------
    image : (H, W) array_like
        Grey image (any dtype; scaled to [0, 1]).
    sigma_d : float
        Gaussian derivative scale [px].
    sigma_i : float
        Integration scale of the structure tensor [px].
    k : float
        Harris constant.

    Returns
    -------
    (H, W) ndarray of float
        ``det(M) − k·tr(M)²``.
    """
    img = as_image(image)
    gx = ndimage.gaussian_filter(img, sigma_d, order=(0, 1))
    gy = ndimage.gaussian_filter(img, sigma_d, order=(1, 0))
    sxx = ndimage.gaussian_filter(gx * gx, sigma_i)
    syy = ndimage.gaussian_filter(gy * gy, sigma_i)
    sxy = ndimage.gaussian_filter(gx * gy, sigma_i)
    return sxx * syy - sxy * sxy - k * (sxx + syy) ** 2


def harris_corners(
    image: ArrayLike,
    *,
    min_distance: int = 3,
    threshold_rel: float = 0.01,
    border: int = 4,
    sigma_d: float = 1.0,
    sigma_i: float = 1.5,
) -> NDArray:
    """Local maxima of the Harris response, (K, 2) ``(u, v)`` [px], strongest first.

    Parameters
    ----------
    image : (H, W) array_like
    min_distance : int
        Non-maximum suppression radius [px].
    threshold_rel : float
        Keep maxima above this fraction of the strongest response.
    border : int
        Ignore maxima this close to the image edge [px].
    sigma_d, sigma_i : float
        Scales of :func:`harris_response`.
    """
    r = harris_response(image, sigma_d, sigma_i)
    peak = ndimage.maximum_filter(r, size=2 * min_distance + 1, mode="nearest")
    rmax = float(r.max())
    mask = (r == peak) & (r > threshold_rel * rmax) & (r > 0)
    if border > 0:
        mask[:border] = mask[-border:] = False
        mask[:, :border] = mask[:, -border:] = False
    iy, ix = np.nonzero(mask)
    order = np.argsort(-r[iy, ix])
    return np.stack([ix[order], iy[order]], axis=-1).astype(float)


def sample_bilinear(img: NDArray, u: NDArray, v: NDArray) -> NDArray:
    """Bilinear samples at pixel coordinates (u, v) (edge values beyond the border)."""
    coords = np.stack([np.asarray(v, float).ravel(), np.asarray(u, float).ravel()])
    out = ndimage.map_coordinates(img, coords, order=1, mode="nearest")
    return out.reshape(np.shape(u))


def refine_corners(
    image: ArrayLike,
    uv: ArrayLike,
    half_window: int | ArrayLike = 5,
    *,
    max_iter: int = 40,
    eps: float = 1e-3,
) -> NDArray:
    """Sub-pixel corner positions by gradient orthogonality (``cornerSubPix``).

    Parameters
    ----------
    image : (H, W) array_like
        Grey image.
    uv : (K, 2) array_like of float
        Initial positions [px], within about ``half_window/2`` of the corners.
    half_window : int or (K,) array_like of int
        Half side of the square window [px], one per corner or shared; keep it
        under half a square of the checkerboard.
    max_iter : int
        Maximum iterations.
    eps : float
        Stop when a corner moves by less than this [px].

    Returns
    -------
    (K, 2) ndarray of float
        Refined ``(u, v)`` [px]; NaN where the iteration left the window
        (no corner there) or the gradients are degenerate.
    """
    return refine_windows(as_image(image), uv, half_window, max_iter, eps)


def refine_windows(
    img: NDArray, uv: ArrayLike, half_window, max_iter: int = 40, eps: float = 1e-3
) -> NDArray:
    """Sub-pixel corners (N, 2) [px] from ``uv``, each with its own half-window [px]."""
    q0 = np.asarray(uv, dtype=float).reshape(-1, 2)
    K = len(q0)
    if K == 0:
        return q0.copy()
    hw = np.broadcast_to(np.asarray(half_window, dtype=int), (K,))
    out = np.full((K, 2), np.nan)
    for w in np.unique(hw):  # one vectorised pass per window size
        sel = np.nonzero(hw == w)[0]
        out[sel] = _refine_one_size(img, q0[sel], int(w), max_iter, eps)
    return out


def _refine_one_size(img: NDArray, q0: NDArray, w: int, max_iter: int, eps: float) -> NDArray:
    r = np.arange(-w - 1, w + 2, dtype=float)
    oy, ox = np.meshgrid(r, r, indexing="ij")  # (2w+3)² grid, gradients on the inner (2w+1)²
    inner = (slice(1, -1), slice(1, -1))
    px, py = ox[inner], oy[inner]
    weight = np.exp(-((px / w) ** 2) - (py / w) ** 2)
    q = q0.copy()
    active = np.ones(len(q), bool)
    for _ in range(max_iter):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        qa = q[idx]
        patch = sample_bilinear(img, qa[:, 0, None, None] + ox, qa[:, 1, None, None] + oy)
        gx = 0.5 * (patch[:, 1:-1, 2:] - patch[:, 1:-1, :-2])
        gy = 0.5 * (patch[:, 2:, 1:-1] - patch[:, :-2, 1:-1])
        a = np.sum(weight * gx * gx, axis=(1, 2))
        b = np.sum(weight * gx * gy, axis=(1, 2))
        c = np.sum(weight * gy * gy, axis=(1, 2))
        bx = np.sum(weight * (gx * gx * px + gx * gy * py), axis=(1, 2))
        by = np.sum(weight * (gx * gy * px + gy * gy * py), axis=(1, 2))
        det = a * c - b * b
        with np.errstate(divide="ignore", invalid="ignore"):
            dx = (c * bx - b * by) / det
            dy = (a * by - b * bx) / det
        bad = ~(np.abs(det) > 1e-12 * (a + c) ** 2 + 1e-30) | ~np.isfinite(dx) | ~np.isfinite(dy)
        dx[bad] = dy[bad] = 0.0
        q[idx, 0] += dx
        q[idx, 1] += dy
        moved = np.hypot(q[idx, 0] - q0[idx, 0], q[idx, 1] - q0[idx, 1])
        lost = bad | (moved > w)
        q[idx[lost]] = np.nan
        active[idx[lost]] = False
        active[idx[np.hypot(dx, dy) < eps]] = False
    return q


def is_x_junction(
    image: ArrayLike,
    uv: ArrayLike,
    radius: float | ArrayLike = 4.0,
    *,
    min_contrast: float = 0.1,
    min_symmetry: float = 0.5,
) -> NDArray[np.bool_]:
    """Which points are checkerboard X-junctions.

    On a circle of ``radius`` around an X-junction the intensity has two dark
    and two light sectors (4 sign changes about its median) and is
    point-symmetric (``I(θ) ≈ I(θ + π)``); an L-corner of an outer square has
    2 sign changes and is not symmetric.

    Parameters
    ----------
    image : (H, W) array_like
    uv : (K, 2) array_like of float
        Points [px].
    radius : float or (K,) array_like
        Circle radius [px]: a little under half a square.
    min_contrast : float
        Minimum (max − min) on the circle, as a fraction of the image range.
    min_symmetry : float
        Minimum correlation of ``I(θ)`` with ``I(θ + π)``.

    Returns
    -------
    (K,) ndarray of bool
    """
    return x_junction_mask(as_image(image), uv, radius, min_contrast, min_symmetry)


def x_junction_mask(
    img: NDArray, uv: ArrayLike, radius, min_contrast: float = 0.1, min_symmetry: float = 0.5
) -> NDArray[np.bool_]:
    """(N,) bool: the points of ``uv`` that are X-junctions (see :func:`is_x_junction`)."""
    q = np.asarray(uv, dtype=float).reshape(-1, 2)
    if len(q) == 0:
        return np.zeros(0, bool)
    n = 48
    th = np.arange(n) * (2 * np.pi / n)
    rad = np.broadcast_to(np.asarray(radius, float), (len(q),))[:, None]
    f = sample_bilinear(img, q[:, :1] + rad * np.cos(th), q[:, 1:] + rad * np.sin(th))
    f = ndimage.uniform_filter1d(f, 3, axis=1, mode="wrap")
    contrast = f.max(axis=1) - f.min(axis=1)
    g = f - np.median(f, axis=1, keepdims=True)
    s = np.sign(g)
    s[s == 0] = 1
    changes = np.sum(s != np.roll(s, 1, axis=1), axis=1)
    h = f - f.mean(axis=1, keepdims=True)
    hh = np.roll(h, n // 2, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        sym = np.sum(h * hh, axis=1) / np.sum(h * h, axis=1)
    ok = (changes == 4) & (contrast > min_contrast) & (sym > min_symmetry)
    return ok & np.all(np.isfinite(q), axis=1)


def homography(src: ArrayLike, dst: ArrayLike) -> NDArray:
    """Plane-to-plane homography ``dst ~ H·src`` by the normalised DLT.

    Parameters
    ----------
    src, dst : (M, 2) array_like of float, M ≥ 4
        Corresponding points.

    Returns
    -------
    (3, 3) ndarray of float
        ``H`` with ``H[2, 2] = 1``.
    """
    src = np.asarray(src, float)
    dst = np.asarray(dst, float)
    if len(src) < 4 or src.shape != dst.shape:
        msg = f"a homography needs ≥ 4 point pairs of equal shape, got {src.shape} and {dst.shape}"
        raise ArgumentError(msg)

    def norm(p: NDArray) -> NDArray:
        c = p.mean(axis=0)
        s = np.sqrt(2) / max(np.mean(np.linalg.norm(p - c, axis=1)), 1e-12)
        return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])

    Ts, Td = norm(src), norm(dst)
    a = (np.c_[src, np.ones(len(src))] @ Ts.T)[:, :2]
    b = (np.c_[dst, np.ones(len(dst))] @ Td.T)[:, :2]
    z = np.zeros(len(a))
    o = np.ones(len(a))
    A = np.concatenate(
        [
            np.stack(
                [a[:, 0], a[:, 1], o, z, z, z, -b[:, 0] * a[:, 0], -b[:, 0] * a[:, 1], -b[:, 0]], 1
            ),
            np.stack(
                [z, z, z, a[:, 0], a[:, 1], o, -b[:, 1] * a[:, 0], -b[:, 1] * a[:, 1], -b[:, 1]], 1
            ),
        ]
    )
    if len(A) < 9:  # 4 points: pad so that the reduced SVD still holds the null vector
        A = np.vstack([A, np.zeros((9 - len(A), 9))])
    Hn = np.linalg.svd(A, full_matrices=False)[2][-1].reshape(3, 3)
    H = np.linalg.inv(Td) @ Hn @ Ts
    return H / H[2, 2]


def apply_homography(H: NDArray, p: NDArray) -> NDArray:
    """Points (N, 2) mapped by the 3 × 3 homography ``H`` (inf/NaN on the horizon)."""
    q = np.c_[p, np.ones(len(p))] @ H.T
    with np.errstate(divide="ignore", invalid="ignore"):  # points on the horizon → inf/NaN
        return q[:, :2] / q[:, 2:]
