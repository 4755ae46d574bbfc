"""Correspondence of detections: between the two cameras (epipolar) and to the marker layout.

Used when tracking starts (the first frame of a chunk) or restarts after the
pose was lost; afterwards the tracker keeps the identities by prediction.

1. **Stereo candidates** (:func:`stereo_candidates`).  Every pair of a
   camera-1 and a camera-2 detection is triangulated (Eq 11); the pair is a
   candidate when its reprojection residual — the distance of the points to
   the epipolar geometry — is under ``max_residual_px``.  Markers in a row
   along an epipolar line give several candidates each, most of them false:
   the next step sorts them out.
2. **Robust pose search against the layout** (:func:`match_layout`).  A
   RANSAC over triplets: three candidates that share no detection, whose
   three distances match those of a triplet of layout markers (to
   ``2·tol_m``), give a pose by Kabsch (:func:`aerodb.stereo.attitude.pose.kabsch`);
   the pose is scored by the number of layout markers it puts within
   ``tol_m`` of a candidate (each detection used once).  All layout triplets
   compatible with a sampled candidate triplet are tried, so a layout with a
   symmetry (equal spacings around a ring) shows up as two poses with the
   same score: the search then reports the match as ``ambiguous`` rather
   than picking one.  Sampling stops when the best score makes a miss
   unlikely (confidence 0.999 of having drawn one all-inlier triplet) or at
   ``max_triplets``; the random generator is seeded, so a result is
   reproducible.
3. The best pose is refined on all its inliers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerodb.errors import TrackingError
from aerodb.stereo.attitude.pose import kabsch
from aerodb.stereo.geometry.camera import Camera
from aerodb.stereo.geometry.triangulation import triangulate

__all__ = ["LayoutMatch", "StereoCandidates", "match_layout", "rotation_angle", "stereo_candidates"]


@dataclass(frozen=True, eq=False)
class StereoCandidates:
    """Pairs of detections that satisfy the epipolar constraint.

    Attributes
    ----------
    i1, i2 : (M,) ndarray of int
        Indices of the camera-1 and camera-2 detections.
    points : (M, 3) ndarray of float
        Triangulated points [m] (world axes).
    residual_px : (M,) ndarray of float
        RMS reprojection residual of each pair [px].
    """

    i1: NDArray
    i2: NDArray
    points: NDArray
    residual_px: NDArray

    def __len__(self) -> int:
        return len(self.i1)


def stereo_candidates(
    cameras: Sequence[Camera],
    uv1: ArrayLike,
    uv2: ArrayLike,
    *,
    max_residual_px: float = 2.0,
) -> StereoCandidates:
    """Every camera-1 × camera-2 detection pair within the epipolar tolerance.

    Parameters
    ----------
    cameras : (Camera, Camera)
    uv1, uv2 : (K1, 2), (K2, 2) array_like of float
        Detections [px] in each camera.
    max_residual_px : float
        Largest RMS reprojection residual of a pair [px].

    Returns
    -------
    StereoCandidates
    """
    a = np.asarray(uv1, float).reshape(-1, 2)
    b = np.asarray(uv2, float).reshape(-1, 2)
    if len(a) == 0 or len(b) == 0:
        e = np.zeros(0, np.int64)
        return StereoCandidates(e, e, np.zeros((0, 3)), np.zeros(0))
    A = np.broadcast_to(a[:, None, :], (len(a), len(b), 2))
    B = np.broadcast_to(b[None, :, :], (len(a), len(b), 2))
    tri = triangulate(cameras, [A, B], "linear")
    res = tri.residual_px
    in_front = np.all([cam.to_camera(tri.points)[..., 2] > 0 for cam in cameras], axis=0) & np.all(
        np.isfinite(tri.points), axis=-1
    )
    i1, i2 = np.nonzero(in_front & (res <= max_residual_px))
    return StereoCandidates(i1, i2, tri.points[i1, i2], res[i1, i2])


@dataclass(frozen=True, eq=False)
class LayoutMatch:
    """The pose of the layout that explains the most stereo candidates.

    Attributes
    ----------
    rotation : (3, 3) ndarray
        Body → world rotation.
    translation : (3,) ndarray
        Body origin in world axes [m].
    assignment : (N,) ndarray of int
        For each layout marker, the index of its candidate (−1: none).
    n_inliers : int
        Layout markers matched.
    rms_m : float
        RMS distance of the matched candidates to the posed layout [m].
    runner_up : int
        Inliers of the best pose that differs from this one by more than
        ``distinct_deg`` or ``distinct_m`` (0 if none was found).
    ambiguous : bool
        ``runner_up`` is within one marker of ``n_inliers``.
    n_triplets : int
        Candidate triplets drawn.
    """

    rotation: NDArray
    translation: NDArray
    assignment: NDArray
    n_inliers: int
    rms_m: float
    runner_up: int
    ambiguous: bool
    n_triplets: int


def rotation_angle(Ra: ArrayLike, Rb: ArrayLike) -> NDArray:
    """Angle [rad] of the rotation between rotation matrices (vectorised, (..., 3, 3))."""
    Ra = np.asarray(Ra, float)
    Rb = np.asarray(Rb, float)
    tr = np.einsum("...ij,...ij->...", Ra, Rb)  # trace(Raᵀ Rb)
    return np.arccos(np.clip(0.5 * (tr - 1.0), -1.0, 1.0))


def _score(
    layout: NDArray, points: NDArray, R: NDArray, t: NDArray, tol: float
) -> tuple[NDArray, NDArray, NDArray]:
    """Inliers, nearest candidate and distance of every layout marker, per hypothesis."""
    posed = np.einsum("hij,nj->hni", R, layout) + t[:, None, :]  # (H, N, 3)
    # |a − b|² = |a|² + |b|² − 2 a·b: one matmul instead of an (H, N, M, 3) difference
    d2 = (
        np.einsum("hni,hni->hn", posed, posed)[:, :, None]
        + np.einsum("mi,mi->m", points, points)[None, None, :]
        - 2.0 * posed @ points.T
    )
    nearest = np.argmin(d2, axis=2)
    dist = np.sqrt(np.maximum(np.take_along_axis(d2, nearest[..., None], axis=2)[..., 0], 0.0))
    return (dist < tol).sum(axis=1), nearest, dist


def match_layout(
    layout_xyz: ArrayLike,
    candidates: StereoCandidates | ArrayLike,
    *,
    tol_m: float = 1.0e-3,
    min_inliers: int = 4,
    max_triplets: int = 4000,
    confidence: float = 0.999,
    min_spacing_m: float | None = None,
    distinct_deg: float = 3.0,
    distinct_m: float = 3.0e-3,
    rng: np.random.Generator | None = None,
) -> LayoutMatch:
    """Find the layout's pose among stereo candidates (RANSAC over triplets).

    Parameters
    ----------
    layout_xyz : (N, 3) array_like
        Marker positions in body axes [m].
    candidates : StereoCandidates or (M, 3) array_like
        Candidate 3-D points [m]; with :class:`StereoCandidates`, two
        candidates sharing a detection are never both used.
    tol_m : float
        Inlier distance [m]: triangulation noise plus layout error.
    min_inliers : int
        Fewest matched markers for a pose.
    max_triplets : int
        Most candidate triplets drawn.
    confidence : float
        Stop when a miss of every all-inlier triplet is this unlikely.
    min_spacing_m : float, optional
        Shortest side of a sampled triplet [m] (default: 4 × ``tol_m``):
        short sides give poorly conditioned poses.
    distinct_deg, distinct_m : float
        Poses that differ by more than these are different answers (for the
        ambiguity test).
    rng : numpy.random.Generator, optional
        Default: seeded with 0 (reproducible).

    Returns
    -------
    LayoutMatch

    Raises
    ------
    TrackingError
        Fewer than 3 candidates, or no pose with ``min_inliers`` markers.
    """
    L = np.asarray(layout_xyz, float)
    if isinstance(candidates, StereoCandidates):
        P = np.asarray(candidates.points, float)
        i1, i2 = candidates.i1, candidates.i2
    else:
        P = np.asarray(candidates, float).reshape(-1, 3)
        i1 = i2 = np.arange(len(P))
    M, N = len(P), len(L)
    if M < 3 or N < 3:
        raise TrackingError(
            f"initial pose search: {M} stereo candidates for a layout of {N} markers; "
            "at least 3 markers must be detected in both cameras"
        )
    rng = np.random.default_rng(0) if rng is None else rng
    spacing = 4.0 * tol_m if min_spacing_m is None else float(min_spacing_m)
    DL = np.linalg.norm(L[:, None] - L[None], axis=-1)
    DC = np.linalg.norm(P[:, None] - P[None], axis=-1)
    clash = (i1[:, None] == i1[None]) | (i2[:, None] == i2[None])
    dmax = DL.max() + 2 * tol_m
    usable = ~clash & (DC >= spacing) & (DC <= dmax)
    # compat[i, j, p, q]: candidate pair (i, j) may be layout pair (p, q)
    compat = (np.abs(DC[:, :, None, None] - DL[None, None]) < 2 * tol_m) & usable[..., None, None]
    best: tuple[int, NDArray, NDArray] | None = None
    hyps_R: list[NDArray] = []
    hyps_t: list[NDArray] = []
    hyps_n: list[NDArray] = []
    drawn = 0
    needed = max_triplets
    batch = 64
    while drawn < min(needed, max_triplets):
        tri = rng.integers(0, M, size=(batch, 3))
        drawn += batch
        a, b, c = tri.T
        tri = tri[usable[a, b] & usable[a, c] & usable[b, c]]
        if len(tri) == 0:
            continue
        i, j, k = tri.T
        # layout triplets (p, q, r) whose three sides match the candidates' (T, N, N, N)
        fit = (
            compat[i, j][:, :, :, None] & compat[i, k][:, :, None, :] & compat[j, k][:, None, :, :]
        )
        h, p_, q_, r_ = np.nonzero(fit)
        if len(h) == 0:
            continue
        H = len(h)
        pts = np.full((H, N, 3), np.nan)
        hh = np.arange(H)
        pts[hh, p_] = P[i[h]]
        pts[hh, q_] = P[j[h]]
        pts[hh, r_] = P[k[h]]
        R, t = kabsch(L, pts)
        for s in range(0, H, 256):  # bounded memory: (256, N, M) distances
            n_in, _, _ = _score(L, P, R[s : s + 256], t[s : s + 256], tol_m)
            hyps_R.append(R[s : s + 256])
            hyps_t.append(t[s : s + 256])
            hyps_n.append(n_in)
            kbest = int(np.argmax(n_in))
            if best is None or n_in[kbest] > best[0]:
                best = (int(n_in[kbest]), R[s + kbest], t[s + kbest])
        if best is not None and best[0] >= 3:
            w = min(1.0, best[0] / M)
            miss = 1.0 - w**3
            needed = drawn if miss <= 0 else int(np.ceil(np.log(1 - confidence) / np.log(miss)))
            needed = max(needed, 4 * batch)
    if best is None or best[0] < min_inliers:
        got = 0 if best is None else best[0]
        raise TrackingError(
            f"initial pose search: no pose of the layout explains {min_inliers} or more "
            f"markers (best: {got} of {M} stereo candidates, {drawn} triplets); check the "
            "layout (body axes, metres), the calibration, and that the markers are visible"
        )
    R_all = np.concatenate(hyps_R)
    t_all = np.concatenate(hyps_t)
    n_all = np.concatenate(hyps_n)
    # refine the best on its inliers (twice: the inlier set can grow)
    R_b, t_b = best[1], best[2]
    for _ in range(3):
        n_in, nearest, dist = _score(L, P, R_b[None], t_b[None], tol_m)
        inl = dist[0] < tol_m
        pts = np.full((N, 3), np.nan)
        pts[inl] = P[nearest[0, inl]]
        R2, t2 = kabsch(L, pts)
        R_b, t_b = R2[0], t2[0]
    n_in, nearest, dist = _score(L, P, R_b[None], t_b[None], tol_m)
    inl = dist[0] < tol_m
    assignment = np.where(inl, nearest[0], -1)
    # a detection used twice (two markers within tol of one candidate) keeps the nearer
    for cand in np.unique(assignment[assignment >= 0]):
        who = np.nonzero(assignment == cand)[0]
        if len(who) > 1:
            keep = who[np.argmin(dist[0, who])]
            assignment[who[who != keep]] = -1
    used = assignment >= 0
    n_best = int(used.sum())
    rms = float(np.sqrt(np.mean(dist[0, used] ** 2))) if n_best else float("nan")
    far = (np.degrees(rotation_angle(R_all, R_b[None])) > distinct_deg) | (
        np.linalg.norm(t_all - t_b, axis=1) > distinct_m
    )
    runner = int(n_all[far].max()) if far.any() else 0
    return LayoutMatch(
        rotation=R_b,
        translation=t_b,
        assignment=assignment,
        n_inliers=n_best,
        rms_m=rms,
        runner_up=runner,
        ambiguous=runner >= n_best - 1 and n_best > 0,
        n_triplets=drawn,
    )
