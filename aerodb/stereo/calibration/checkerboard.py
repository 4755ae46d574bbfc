"""Checkerboard corners associated to target coordinates (calibration, paper §2.2.3).

The image features themselves (Harris corners, sub-pixel refinement,
X-junction test, homographies) are in :mod:`aerodb.stereo.geometry.features`;
this module associates them to a target's grid:

* :func:`associate_face` (cube target): from the four picked extreme corners of
  a face, a homography predicts every inner corner, the nearest detected corner
  is taken, and the homography is refitted on all matches;
* :func:`find_checkerboard` (planar boards, no picks): grid growth from a seed
  corner, then orientation by handedness and by the colour of the corner squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from aerodb.errors import CornerDetectionError
from aerodb.stereo.calibration.target import Face
from aerodb.stereo.geometry.features import (
    apply_homography,
    as_image,
    harris_corners,
    homography,
    refine_windows,
    sample_bilinear,
    x_junction_mask,
)

__all__ = ["FaceCorners", "associate_face", "find_checkerboard"]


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
    img = as_image(image)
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
            pred = apply_homography(H, grid)
            du = apply_homography(H, grid + [0.5, 0]) - apply_homography(H, grid - [0.5, 0])
            dv = apply_homography(H, grid + [0, 0.5]) - apply_homography(H, grid - [0, 0.5])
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
    ref = refine_windows(img, uv, hw)
    good = np.all(np.isfinite(ref), axis=1)
    good &= np.linalg.norm(ref - pred[idx], axis=1) < tolerance * spacing[idx]
    good[good] = x_junction_mask(img, ref[good], np.clip(0.25 * short[idx][good], 2.0, 6.0))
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
        q = refine_windows(self.img, pred[None], w)[0]
        self.failed.add(key)
        if np.all(np.isfinite(q)) and np.hypot(*(q - pred)) < limit:
            if x_junction_mask(self.img, q[None], self.radius)[0]:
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
                float(
                    sample_bilinear(self.img, np.array([a[0], b[0]]), np.array([a[1], b[1]]))
                    @ [1, -1]
                )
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
    vals = sample_bilinear(img, centres[..., 0], centres[..., 1])
    jj, ii = np.mgrid[: vals.shape[0], : vals.shape[1]]
    scores = [abs(np.mean((-1.0) ** (ii + jj) * (vals - vals.mean())))]
    for g in (grid, grid[::-1], grid.transpose(1, 0, 2), grid.transpose(1, 0, 2)[::-1]):
        edge, inner = g[0], g[1]
        beyond = 2 * edge - inner  # extrapolated next row of corners
        centres = 0.25 * (edge[:-1] + edge[1:] + beyond[:-1] + beyond[1:])
        vals = sample_bilinear(img, centres[:, 0], centres[:, 1])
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
        :func:`aerodb.stereo.calibration.target.board_target`.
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
    img = as_image(image)
    n = cols * rows
    cand = harris_corners(img, min_distance=3, threshold_rel=0.005)
    # Harris maxima sit up to a few px off the X-junction: refine before testing
    cand = refine_windows(img, cand, max(2, int(radius)))
    cand = cand[np.all(np.isfinite(cand), axis=1)]
    cand = cand[x_junction_mask(img, cand, radius)]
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
        ref = _finalrefine_windows(img, _orient(img, win.copy()), half_window, radius)
        if ref is not None:
            return ref
    raise CornerDetectionError(
        f"checkerboard {cols}x{rows} not found as a complete grid of X-junctions; check "
        "--cols/--rows (inner corners), that the board is entirely visible and sharp"
    )


def _finalrefine_windows(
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
    ref = refine_windows(img, start, hw)
    lost = ~np.isfinite(ref[:, 0])
    if lost.any():  # e.g. a glare in the window: retry with half the window
        ref[lost] = refine_windows(img, start[lost], np.maximum(hw[lost] // 2, 2))
    if not np.all(np.isfinite(ref)):
        return None
    if not np.all(x_junction_mask(img, ref, np.minimum(radius, np.maximum(hw, 2)))):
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
        win[j, i] = apply_homography(H, np.array([[i, j]], float))[0]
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
        io = sample_bilinear(img, outer[0] + off[:, 0], outer[1] + off[:, 1]).mean()
        ii = sample_bilinear(img, inner[0] + off[:, 0], inner[1] + off[:, 1]).mean()
        return float(ii - io)

    if (cols + rows) % 2 == 1:
        rotated = grid[::-1, ::-1]
        if outer_darkness(rotated) > outer_darkness(grid):
            grid = rotated
    return grid
