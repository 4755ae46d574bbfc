"""Checkerboard corners: Harris detection, sub-pixel refinement, grid association.

Pixel convention of :mod:`aerodb.stereo.camera`: ``(u, v)`` with the centre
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
4. Association to target coordinates: :func:`associate_face` (cube target:
   from the four picked extreme corners of a face, a homography predicts every
   inner corner, the nearest detected corner is taken, and the homography is
   refitted on all matches) and :func:`find_checkerboard` (planar boards, no
   picks: grid growth from a seed corner, then orientation by handedness and
   by the colour of the corner squares).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from ..errors import CornerDetectionError
from .target import Face

__all__ = [
    "FaceCorners",
    "associate_face",
    "find_checkerboard",
    "harris_corners",
    "harris_response",
    "homography",
    "is_x_junction",
    "refine_corners",
]


def _as_image(image: ArrayLike) -> NDArray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):  # colour → luminance
        img = img[..., :3] @ np.array([0.299, 0.587, 0.114])
    if img.ndim != 2 or img.size == 0:
        msg = f"`image` must be a 2-D grey image, got shape {img.shape}"
        raise ValueError(msg)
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
    img = _as_image(image)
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


def _sample(img: NDArray, u: NDArray, v: NDArray) -> NDArray:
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
    return _refine(_as_image(image), uv, half_window, max_iter, eps)


def _refine(
    img: NDArray, uv: ArrayLike, half_window, max_iter: int = 40, eps: float = 1e-3
) -> NDArray:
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
        patch = _sample(img, qa[:, 0, None, None] + ox, qa[:, 1, None, None] + oy)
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
    return _xjunction(_as_image(image), uv, radius, min_contrast, min_symmetry)


def _xjunction(
    img: NDArray, uv: ArrayLike, radius, min_contrast: float = 0.1, min_symmetry: float = 0.5
) -> NDArray[np.bool_]:
    q = np.asarray(uv, dtype=float).reshape(-1, 2)
    if len(q) == 0:
        return np.zeros(0, bool)
    n = 48
    th = np.arange(n) * (2 * np.pi / n)
    rad = np.broadcast_to(np.asarray(radius, float), (len(q),))[:, None]
    f = _sample(img, q[:, :1] + rad * np.cos(th), q[:, 1:] + rad * np.sin(th))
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
        raise ValueError(msg)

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


def _apply_h(H: NDArray, p: NDArray) -> NDArray:
    q = np.c_[p, np.ones(len(p))] @ H.T
    with np.errstate(divide="ignore", invalid="ignore"):  # points on the horizon → inf/NaN
        return q[:, :2] / q[:, 2:]


@dataclass(frozen=True, eq=False)
class FaceCorners:
    """Detected corners of one face, associated to target coordinates.

    Attributes
    ----------
    face : str
        Face name.
    index : (M,) ndarray of int
        Indices into ``Face.points()`` of the corners found.
    uv : (M, 2) ndarray of float
        Their sub-pixel image positions [px].
    n_expected : int
        Number of inner corners of the face.
    """

    face: str
    index: NDArray
    uv: NDArray
    n_expected: int


def _half_window(spacing: NDArray, max_half_window: int) -> NDArray:
    # under half a square (with a margin for blur): the Gaussian-weighted window
    # then does not reach the far edges of the four squares around the corner
    return np.clip(np.floor(0.4 * spacing).astype(int), 2, max_half_window)


def associate_face(
    image: ArrayLike,
    face: Face,
    picks: ArrayLike,
    candidates: ArrayLike,
    *,
    tolerance: float = 0.3,
    min_fraction: float = 0.8,
    max_half_window: int = 10,
) -> FaceCorners:
    """Associate detected corners to the inner corners of one face.

    A homography from the four picked extreme corners predicts every inner
    corner (the paper's DLT deduction of each control point's approximate
    position); the nearest candidate within ``tolerance`` × local square size
    is taken, the homography is refitted on all matches and the association
    repeated; matches are then refined to sub-pixel precision with a window
    under half a square and kept if they are X-junctions.

    Parameters
    ----------
    image : (H, W) array_like
    face : Face
    picks : (4, 2) array_like of float
        Extreme inner corners in pick order [px].
    candidates : (K, 2) array_like of float
        Corner candidates, e.g. from :func:`harris_corners`.
    tolerance : float
        Association radius as a fraction of the local square size.
    min_fraction : float
        Raise if fewer than this fraction of the face's corners are found.
    max_half_window : int
        Upper bound of the refinement half-window [px].

    Raises
    ------
    CornerDetectionError
        The face is not found (too few corners near their predicted places).
    """
    img = _as_image(image)
    grid = face.grid().astype(float)
    H = homography(face.extreme_index(), picks)
    cand = np.asarray(candidates, float).reshape(-1, 2)
    n = len(grid)
    if len(cand) == 0:
        raise CornerDetectionError(f"face {face.name!r}: no corner candidates in the image")
    tree = cKDTree(cand)
    idx = np.zeros(0, int)
    uv = np.zeros((0, 2))
    with np.errstate(divide="ignore", invalid="ignore"):  # a wrong pick can send H to the horizon
        for _ in range(3):
            pred = _apply_h(H, grid)
            du = _apply_h(H, grid + [0.5, 0]) - _apply_h(H, grid - [0.5, 0])
            dv = _apply_h(H, grid + [0, 0.5]) - _apply_h(H, grid - [0, 0.5])
            su, sv = np.linalg.norm(du, axis=1), np.linalg.norm(dv, axis=1)
            spacing = 0.5 * (su + sv)  # association radius: the mean square side
            # window and X-test radius: the smallest distance from the corner to the far
            # edges of its four squares (foreshortened, sheared parallelograms)
            sin = np.abs(du[:, 0] * dv[:, 1] - du[:, 1] * dv[:, 0]) / (su * sv)
            short = np.minimum(su, sv) * sin
            finite = np.all(np.isfinite(pred), axis=1)
            dist = np.full(n, np.inf)
            nearest = np.zeros(n, int)
            if finite.any():
                dist[finite], nearest[finite] = tree.query(pred[finite])
            with np.errstate(invalid="ignore"):
                ok = np.isfinite(dist) & (dist < tolerance * spacing)
            idx = np.nonzero(ok)[0]
            uv = cand[nearest[ok]]
            if len(idx) >= 4:
                H = homography(grid[idx], uv)
    if len(idx) < max(4, min_fraction * n):
        raise CornerDetectionError(
            f"face {face.name!r} not found: only {len(idx)} of {n} corners near the places "
            "predicted from its picks; check that the four picks are this face's extreme inner "
            "corners in the order (1,1), (nu-1,1), (nu-1,nv-1), (1,nv-1) and that the face is "
            "sharp and lit"
        )
    hw = _half_window(short[idx], max_half_window)
    ref = _refine(img, uv, hw)
    good = np.all(np.isfinite(ref), axis=1)
    good &= np.linalg.norm(ref - pred[idx], axis=1) < tolerance * spacing[idx]
    good[good] = _xjunction(img, ref[good], np.clip(0.25 * short[idx][good], 2.0, 6.0))
    idx, ref = idx[good], ref[good]
    if len(idx) < max(4, min_fraction * n):
        raise CornerDetectionError(
            f"face {face.name!r}: only {len(idx)} of {n} corners refined as X-junctions; "
            "the face is too blurred, too small in the image (squares < 6 px) or not a checkerboard"
        )
    return FaceCorners(face=face.name, index=idx, uv=ref, n_expected=n)


# ------------------------------------------------------------ planar boards
class _Grower:
    """Grid growth over corner candidates, probing the image where one is missing."""

    def __init__(self, img: NDArray, cand: NDArray, radius: float, tol: float) -> None:
        self.img = img
        self.cand = cand
        self.tree = cKDTree(cand)
        self.radius = radius
        self.tol = tol
        self.extra: list[NDArray] = []  # corners found by probing, shared between seeds
        self.failed: set[tuple[int, int]] = set()  # places already probed

    def point(self, k: int) -> NDArray:
        n = len(self.cand)
        return self.cand[k] if k < n else self.extra[k - n]

    def nearest(self, pred: NDArray, limit: float) -> int | None:
        d, k = self.tree.query(pred)
        best, bd = (int(k), d) if np.isfinite(d) else (None, np.inf)
        for e, q in enumerate(self.extra):
            de = float(np.hypot(*(q - pred)))
            if de < bd:
                best, bd = len(self.cand) + e, de
        if bd < limit:
            return best
        # probe: a corner the detector missed (weak Harris peak, shadow, JPEG blocks)
        key = (round(pred[0]), round(pred[1]))
        if key in self.failed:
            return None
        w = max(2, int(self.radius))
        q = _refine(self.img, pred[None], w)[0]
        self.failed.add(key)
        if np.all(np.isfinite(q)) and np.hypot(*(q - pred)) < limit:
            if _xjunction(self.img, q[None], self.radius)[0]:
                self.extra.append(q)
                return len(self.cand) + len(self.extra) - 1
        return None

    def grow(self, seed: int, max_size: int) -> dict[tuple[int, int], int]:
        cand = self.cand
        d, nb = self.tree.query(cand[seed], k=min(9, len(cand)))
        nb, d = nb[1:], d[1:]
        if len(nb) < 2 or not np.isfinite(d[0]):
            return {}
        p0 = cand[seed]
        e1 = cand[nb[0]] - p0
        n2, best = None, 0.2
        for k in nb[1:]:
            if k >= len(cand):
                continue
            e = cand[k] - p0
            cos = abs(e @ e1) / (np.linalg.norm(e) * np.linalg.norm(e1))
            ratio = np.linalg.norm(e) / np.linalg.norm(e1)
            if cos > 0.8 or not 0.5 < ratio < 2.0:
                continue
            # a true grid neighbour: the squares on either side of the edge p0 → n1
            # differ in colour; for a diagonal neighbour both points lie on edges
            a = p0 + 0.5 * (e1 + e)
            b = p0 + 0.5 * (e1 - e)
            contrast = abs(
                float(_sample(self.img, np.array([a[0], b[0]]), np.array([a[1], b[1]])) @ [1, -1])
            )
            if contrast > best:
                n2, best = int(k), contrast
        if n2 is None:
            return {}
        grid = {(0, 0): seed, (1, 0): int(nb[0]), (0, 1): n2}
        used = set(grid.values())
        steps = [(1, 0), (-1, 0), (0, 1), (0, -1)]
        changed = True
        while changed and len(grid) <= max_size:
            changed = False
            for (i, j), k in list(grid.items()):
                p = self.point(k)
                for di, dj in steps:
                    key = (i + di, j + dj)
                    if key in grid:
                        continue
                    back = grid.get((i - di, j - dj))
                    pred = None
                    if back is not None:
                        pred = 2 * p - self.point(back)
                    else:
                        for si, sj in ((dj, di), (-dj, -di)):  # a parallel row next to this one
                            a, b = grid.get((i + si, j + sj)), grid.get((i + si + di, j + sj + dj))
                            if a is not None and b is not None:
                                pred = p + self.point(b) - self.point(a)
                                break
                    if pred is None:
                        continue
                    step = float(np.linalg.norm(pred - p))
                    kk = self.nearest(pred, self.tol * step)
                    if kk is not None and kk not in used:
                        grid[key] = kk
                        used.add(kk)
                        changed = True
        return grid


def _side_alternation(img: NDArray, grid: NDArray) -> float:
    """Smallest, over the four sides, of the dark/light alternation of the squares
    just outside a (rows, cols, 2) grid of inner corners (the board's outer squares).
    """
    # the squares inside must alternate too (a sheared labelling of the lattice,
    # with diagonals taken for neighbours, puts the cell centres on edges)
    centres = 0.25 * (grid[:-1, :-1] + grid[1:, :-1] + grid[:-1, 1:] + grid[1:, 1:])
    vals = _sample(img, centres[..., 0], centres[..., 1])
    jj, ii = np.mgrid[: vals.shape[0], : vals.shape[1]]
    scores = [abs(np.mean((-1.0) ** (ii + jj) * (vals - vals.mean())))]
    for g in (grid, grid[::-1], grid.transpose(1, 0, 2), grid.transpose(1, 0, 2)[::-1]):
        edge, inner = g[0], g[1]
        beyond = 2 * edge - inner  # extrapolated next row of corners
        centres = 0.25 * (edge[:-1] + edge[1:] + beyond[:-1] + beyond[1:])
        vals = _sample(img, centres[:, 0], centres[:, 1])
        sign = (-1.0) ** np.arange(len(vals))
        scores.append(abs(np.mean(sign * (vals - vals.mean()))))
    return float(min(scores))


def find_checkerboard(
    image: ArrayLike,
    cols: int,
    rows: int,
    *,
    half_window: int | None = None,
    radius: float = 4.0,
    max_seeds: int = 40,
    max_missing: int = 3,
) -> NDArray:
    """Find and order the ``cols × rows`` inner corners of a planar checkerboard.

    Parameters
    ----------
    image : (H, W) array_like
        Grey image with the whole board visible.
    cols, rows : int
        Inner corners along the board's two sides as in
        :func:`aerodb.stereo.target.board_target`.
    half_window : int, optional
        Refinement half-window [px]; by default 0.45 × the median square size
        (under half a square), at most 10.
    radius : float
        Radius [px] of the X-junction test of the candidates.
    max_seeds : int
        Candidates tried as the seed of the grid growth.
    max_missing : int
        Corners of the grid that may be missing from the detections (next to
        a glare, the rim); they are predicted by a homography fitted to their
        neighbours and then refined like the others.

    Returns
    -------
    (cols·rows, 2) ndarray of float
        Corners [px] ordered like ``board_target(cols, rows, s).points()``:
        index ``i`` (along ``cols``) fastest.  The orientation is fixed by the
        board itself: the ``j`` axis is clockwise from the ``i`` axis in the
        image (the board seen from its front), and square (0, 0), diagonally
        outside the first corner, is the darker of the two outer corner
        squares this leaves.  When ``cols + rows`` is even those two squares
        have the same colour and a 180° turn of the board cannot be told: use
        a board with ``cols + rows`` odd for stereo.

    Raises
    ------
    CornerDetectionError
        The board is not found.

    Notes
    -----
    Grid growth: from a seed candidate and its two nearest non-parallel
    neighbours, each next corner is predicted by linear extrapolation along
    a row or from a parallel row and taken from the candidates within 0.3
    of a square (or probed by sub-pixel refinement at the predicted place).
    T- and L-junctions along a board's rim can pass the X-junction test and
    extend the grid by a row; of the ``cols × rows`` windows of the grown
    grid, the one whose outer squares alternate dark/light most strongly on
    its weakest side is the board.
    """
    img = _as_image(image)
    n = cols * rows
    cand = harris_corners(img, min_distance=3, threshold_rel=0.005)
    # Harris maxima sit up to a few px off the X-junction: refine before testing
    cand = _refine(img, cand, max(2, int(radius)))
    cand = cand[np.all(np.isfinite(cand), axis=1)]
    cand = cand[_xjunction(img, cand, radius)]
    if len(cand) < 3:
        raise CornerDetectionError(
            f"checkerboard {cols}x{rows} not found: only {len(cand)} X-junction candidates; "
            "check --cols/--rows (inner corners) and that the whole board is in the image"
        )
    tree = cKDTree(cand)
    keep = np.ones(len(cand), bool)
    for i, j in sorted(tree.query_pairs(1.0)):  # duplicates converged onto one corner
        if keep[i] and keep[j]:
            keep[j] = False
    cand = cand[keep]
    grower = _Grower(img, cand, radius, 0.3)
    centre = np.median(cand, axis=0)
    seeds = np.argsort(np.linalg.norm(cand - centre, axis=1))[:max_seeds]
    windows: list[tuple[float, NDArray]] = []
    for s in seeds:
        g = grower.grow(int(s), 4 * n)
        if len(g) < n - max_missing:
            continue
        ij = np.array(list(g.keys()))
        ij -= ij.min(axis=0)
        span = ij.max(axis=0) + 1
        full = np.full((span[1], span[0], 2), np.nan)
        full[ij[:, 1], ij[:, 0]] = np.array([grower.point(k) for k in g.values()])
        complete = False
        for c, r in {(cols, rows), (rows, cols)}:
            for j0 in range(span[1] - r + 1):
                for i0 in range(span[0] - c + 1):
                    win = full[j0 : j0 + r, i0 : i0 + c]
                    missing = ~np.isfinite(win[..., 0])
                    if missing.sum() > max_missing:
                        continue
                    if missing.any():
                        win = _fill(win, missing)
                    score = _side_alternation(img, win) * (1.0 - 0.1 * missing.sum())
                    windows.append(
                        (score, win if (c, r) == (cols, rows) else win.transpose(1, 0, 2))
                    )
                    complete |= not missing.any() and score > 0.05
        if complete:
            break
    windows.sort(key=lambda sw: -sw[0])
    for _, win in windows[:10]:
        ref = _final_refine(img, _orient(img, win.copy()), half_window, radius)
        if ref is not None:
            return ref
    raise CornerDetectionError(
        f"checkerboard {cols}x{rows} not found as a complete grid of X-junctions; check "
        "--cols/--rows (inner corners), that the board is entirely visible and sharp"
    )


def _final_refine(
    img: NDArray, grid: NDArray, half_window: int | None, radius: float
) -> NDArray | None:
    """Refine an oriented (rows, cols, 2) grid; None if its corners are not all X-junctions."""
    n = grid.shape[0] * grid.shape[1]
    if half_window is None:
        # the outer squares of a board may be cut short by its rim: smaller window there
        spacing = _local_spacing(grid)
        spacing[[0, -1]] *= 0.6
        spacing[:, [0, -1]] *= 0.6
        hw = _half_window(spacing.ravel(), 10)
    else:
        hw = np.full(n, int(half_window))
    start = grid.reshape(-1, 2)
    ref = _refine(img, start, hw)
    lost = ~np.isfinite(ref[:, 0])
    if lost.any():  # e.g. a glare in the window: retry with half the window
        ref[lost] = _refine(img, start[lost], np.maximum(hw[lost] // 2, 2))
    if not np.all(np.isfinite(ref)):
        return None
    if not np.all(_xjunction(img, ref, np.minimum(radius, np.maximum(hw, 2)))):
        return None
    return ref


def _fill(win: NDArray, missing: NDArray) -> NDArray:
    """Predict the missing corners of a (rows, cols, 2) grid from a homography of
    the known corners within two squares of each.
    """
    win = win.copy()
    jj, ii = np.mgrid[: win.shape[0], : win.shape[1]]
    known = ~missing
    for j, i in zip(*np.nonzero(missing), strict=True):
        near = known & (np.abs(jj - j) <= 2) & (np.abs(ii - i) <= 2)
        if near.sum() < 4:
            near = known
        src = np.stack([ii[near], jj[near]], axis=-1).astype(float)
        H = homography(src, win[near])
        win[j, i] = _apply_h(H, np.array([[i, j]], float))[0]
    return win


def _local_spacing(grid: NDArray) -> NDArray:
    """Distance [px] from each corner of a (rows, cols, 2) grid to its nearest grid neighbour."""
    d = np.full(grid.shape[:2], np.inf)
    di = np.linalg.norm(np.diff(grid, axis=1), axis=-1)
    dj = np.linalg.norm(np.diff(grid, axis=0), axis=-1)
    d[:, :-1] = np.minimum(d[:, :-1], di)
    d[:, 1:] = np.minimum(d[:, 1:], di)
    d[:-1] = np.minimum(d[:-1], dj)
    d[1:] = np.minimum(d[1:], dj)
    return d


def _orient(img: NDArray, grid: NDArray) -> NDArray:
    """Flip a (rows, cols, 2) grid to the convention of :func:`find_checkerboard`."""
    ei = grid[0, 1] - grid[0, 0]
    ej = grid[1, 0] - grid[0, 0]
    if ei[0] * ej[1] - ei[1] * ej[0] < 0:  # counter-clockwise: flip j
        grid = grid[::-1]
    rows, cols = grid.shape[:2]

    def outer_darkness(g: NDArray) -> float:
        # square (0, 0) outside the first corner vs its neighbour square (0, 1)
        p00, p10, p01 = g[0, 0], g[0, 1], g[1, 0]
        outer = p00 + 0.5 * (p00 - p10) + 0.5 * (p00 - p01)
        inner = p00 + 0.5 * (p01 - p10)
        off = np.array([[0, 0], [0.7, 0], [-0.7, 0], [0, 0.7], [0, -0.7]])
        io = _sample(img, outer[0] + off[:, 0], outer[1] + off[:, 1]).mean()
        ii = _sample(img, inner[0] + off[:, 0], inner[1] + off[:, 1]).mean()
        return float(ii - io)

    if (cols + rows) % 2 == 1:
        rotated = grid[::-1, ::-1]
        if outer_darkness(rotated) > outer_darkness(grid):
            grid = rotated
    return grid
