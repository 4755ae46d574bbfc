"""Marker tracking through a block of frame pairs: detection, identities, 3-D points, pose.

:func:`track_chunk` follows the layout's markers through consecutive frame
pairs ``[start, stop)`` of a :class:`~aerodb.stereo.recordings.base.RecordingPair`
and gives, per frame, the markers' image positions, their 3-D points and the
rigid-body pose.  :mod:`aerodb.stereo.tracking.pipeline` runs it on chunks of a long
recording through an executor.

Method
------
1. **Start** (the chunk's first frame, or after the pose was lost): markers
   are detected in the whole of both images (:func:`~aerodb.stereo.tracking.detect.detect_markers`),
   paired by the epipolar constraint and matched to the layout by the
   robust pose search of :func:`~aerodb.stereo.tracking.correspond.match_layout`.
   From then on a marker's identity is the layout's: it is never re-guessed.
2. **Prediction**, per block of frames: a marker tracked in the last frames
   is predicted by extrapolating its image positions (least-squares
   quadratic over the last ``history`` frames, linear or constant with
   fewer); a marker not tracked (lost, or coming into view) by projecting
   the layout with the pose extrapolated from the last frames (quadratic
   in the rotation vector and the centre).  The pose also says which
   markers face each camera (layout normals, ``max_view_angle_deg``) and
   which are inside the image.
3. **Detection in small windows** around the predictions of a whole block
   at once (:func:`~aerodb.stereo.tracking.detect.detect_in_windows`), with gates: a
   tracked marker must be found within ``gate_px`` of its prediction, a
   marker being acquired within ``acquire_px`` of its pose projection.
4. **Block size** adapts like an ODE step: it doubles (up to ``max_block``)
   while the prediction errors stay under a quarter of the gate and halves
   above half of it; a tracked marker lost inside a block cuts the block
   there and the rest is predicted again from the frames before, so a
   prediction that drifted is never mistaken for a lost marker.
5. **3-D and pose**: markers found in both cameras are triangulated
   (:func:`~aerodb.stereo.geometry.triangulation.triangulate`); a pair whose
   reprojection residual exceeds ``epipolar_px`` is rejected (the epipolar
   check); the layout is fitted by :func:`~aerodb.stereo.attitude.pose.fit_pose`
   (Kabsch, outlier markers rejected by their residual).  A rejected
   marker is dropped from tracking and re-acquired from the pose.
6. When a frame has no pose (too few markers), the next frame starts again
   with step 1 (flag ``REINITIALISED``); a failed start is retried at
   growing intervals (1, 2, 4 … 64 frames), the frames between flagged
   ``NOT_INITIALISED``.

Chunks are independent: each starts with step 1, so chunks can run in any
order in different processes, and the identities agree between chunks
because they are the layout's.

Flags
-----
Per marker, camera and frame, :class:`MarkerFlag` (``uint16``):

==========  ================  ======================================================
bit         name              meaning
==========  ================  ======================================================
1           ``DETECTED``      found (and passed the quality gates) in this camera
2           ``NOT_FACING``    turned away from this camera (beyond ``max_view_angle_deg``)
4           ``OUT_OF_VIEW``   outside the image, or its window cut by the image edge
8           ``LOST``          expected in the window but not found there (hidden,
                              occluded, moved off the prediction)
16          ``LOW_QUALITY``   found, but the fit residual, contrast or X-junction
                              test failed
32          ``EPIPOLAR``      pair rejected: reprojection residual above ``epipolar_px``
64          ``OUTLIER``       rejected by the pose fit (residual)
128         ``ACQUIRED``      (re)acquired from the pose prediction in this frame
256         ``ONE_CAMERA``    not detectable in the other camera: no 3-D point
==========  ================  ======================================================

Per frame, :class:`TrackFlag` in bits 8–15 of the attitude table's
``flags`` (bits 0–7 are :class:`~aerodb.stereo.attitude.pose.PoseFlag`'s):

=====  ========================  =============================================
bit    name                      meaning
=====  ========================  =============================================
256    ``MARKERS_LOST``          a marker well in view of both cameras (within
                                 ``lost_view_angle_deg``) was not used: lost,
                                 low quality, epipolar or pose outlier
512    ``MARKERS_OUT_OF_VIEW``   a marker facing both cameras is outside an image
1024   ``REINITIALISED``         the pose was searched from scratch at this frame
2048   ``NOT_INITIALISED``       no pose could be found (frame before a start)
4096   ``EPIPOLAR_REJECTED``     a marker pair failed the epipolar check
=====  ========================  =============================================
"""

from __future__ import annotations

import enum
import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from aerodb.errors import TrackingError
from aerodb.stereo.attitude.layout import MarkerLayout
from aerodb.stereo.attitude.pose import PoseFlag, fit_pose
from aerodb.stereo.geometry.camera import Camera
from aerodb.stereo.geometry.rotations import matrix_to_rotvec, rotvec_to_matrix
from aerodb.stereo.geometry.triangulation import triangulate
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.tracking.correspond import match_layout, stereo_candidates
from aerodb.stereo.tracking.detect import (
    Detections,
    DetectorConfig,
    detect_in_windows,
    detect_markers,
)

__all__ = [
    "ChunkTrack",
    "MarkerFlag",
    "TrackFlag",
    "TrackerConfig",
    "marker_radius_px",
    "track_chunk",
]


class MarkerFlag(enum.IntFlag):
    """Per marker, camera and frame (see the module docstring)."""

    DETECTED = 1
    NOT_FACING = 2
    OUT_OF_VIEW = 4
    LOST = 8
    LOW_QUALITY = 16
    EPIPOLAR = 32
    OUTLIER = 64
    ACQUIRED = 128
    ONE_CAMERA = 256


class TrackFlag(enum.IntFlag):
    """Per frame, bits 8–15 of the attitude table's ``flags`` (see the module docstring)."""

    MARKERS_LOST = 256
    MARKERS_OUT_OF_VIEW = 512
    REINITIALISED = 1024
    NOT_INITIALISED = 2048
    EPIPOLAR_REJECTED = 4096


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of the tracker (pixels of the recordings, metres, degrees).

    Parameters
    ----------
    marker_radius_px : float, optional
        Radius of a marker seen face on [px]; default from the layout's
        ``size_m`` and the distance of the cameras to the point their optical
        axes aim at (:func:`marker_radius_px`).
    detector : DetectorConfig, optional
        Detection thresholds (its ``marker_radius_px`` is replaced by the one above).
    max_view_angle_deg : float
        A marker is looked for in a camera only if the angle between its
        normal and the direction to the camera is below this.
    lost_view_angle_deg : float
        Markers within this view angle that are not used set ``MARKERS_LOST``.
    epipolar_px : float
        Largest reprojection residual of a stereo pair [px].
    gate_px : float, optional
        Tracking gate: largest distance between a detection and its
        prediction [px] (default: 0.9 × the drift a Secchi window allows,
        or 0.3 × the dot radius).
    acquire_px : float
        Gate of a detection against its pose projection when a marker is
        (re)acquired [px].
    history : int
        Frames used by the image-space extrapolation.
    max_block : int
        Largest block of frames processed at once.
    min_markers : int
        Fewest markers for a pose (≥ 3).
    outlier_sigma, outlier_floor_m, max_residual_m :
        :func:`~aerodb.stereo.attitude.pose.fit_pose`'s ``threshold_sigma``,
        ``min_threshold_m`` and ``max_residual_m``.
    match_tol_m : float
        Inlier distance of the initial pose search [m].
    max_triplets : int
        Most triplets of the initial pose search.
    triangulation : {"linear", "optimal"}
        Triangulation method.
    seed : int
        Seed of the pose search's sampling.
    """

    marker_radius_px: float | None = None
    detector: DetectorConfig | None = None
    max_view_angle_deg: float = 55.0
    lost_view_angle_deg: float = 45.0
    epipolar_px: float = 2.0
    gate_px: float | None = None
    acquire_px: float = 3.0
    history: int = 6
    max_block: int = 64
    min_markers: int = 4
    outlier_sigma: float = 5.0
    outlier_floor_m: float = 5.0e-5
    max_residual_m: float | None = 1.0e-3
    match_tol_m: float = 1.0e-3
    max_triplets: int = 4000
    triangulation: Literal["linear", "optimal"] = "optimal"
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0 < self.max_view_angle_deg < 90:
            raise TrackingError(
                f"max_view_angle_deg must be in (0, 90), got {self.max_view_angle_deg}"
            )
        if self.min_markers < 3:
            raise TrackingError(f"min_markers must be >= 3, got {self.min_markers}")
        if self.history < 1 or self.max_block < 1:
            raise TrackingError("history and max_block must be >= 1")


def marker_radius_px(cameras: Sequence[Camera], layout: MarkerLayout) -> float:
    """Radius [px] of the layout's markers seen face on, from ``size_m`` and the rig.

    The model sits where the cameras aim: the midpoint of the common
    perpendicular of the two optical axes.

    Raises
    ------
    TrackingError
        The layout gives no ``size_m``.
    """
    size = np.asarray(layout.size_m if layout.size_m is not None else [np.nan], float)
    if not np.any(np.isfinite(size)):
        raise TrackingError(
            f"{layout.source or 'the layout'}: no marker size_m; give size_m in the layout "
            "or the marker radius in pixels (TrackerConfig.marker_radius_px, "
            "--marker-radius-px)"
        )
    c = [cam.center for cam in cameras]
    axes = [cam.R[2] for cam in cameras]
    tri = triangulate(cameras, [np.array([cam.u0, cam.v0]) for cam in cameras], "linear")
    target = tri.points if np.all(np.isfinite(tri.points)) else c[0] + axes[0]
    dist = float(np.mean([np.linalg.norm(target - ci) for ci in c]))
    f = float(np.mean([0.5 * (cam.alpha_u + cam.alpha_v) for cam in cameras]))
    return 0.5 * float(np.nanmedian(size)) * f / dist


@dataclass(frozen=True, eq=False)
class ChunkTrack:
    """Tracking results of a range of frame pairs (arrays over frames F, markers N, cameras 2).

    Attributes
    ----------
    frame : (F,) ndarray of int
        Pair frame indices.
    uv : (F, N, 2, 2) ndarray of float
        Image positions [px] per camera (NaN: not detected).
    marker_flags : (F, N, 2) ndarray of uint16
        :class:`MarkerFlag` bits.
    residual, contrast : (F, N, 2) ndarray of float32
        Detection quality (:class:`~aerodb.stereo.tracking.detect.Detections`).
    points : (F, N, 3) ndarray of float
        Triangulated points [m], world axes (NaN where rejected).
    reprojection_px : (F, N) ndarray of float32
        RMS reprojection residual of each pair [px].
    rotation : (F, 3, 3), centre_m : (F, 3), rms_m : (F,), n_markers : (F,)
        The pose per frame (world axes), as :class:`~aerodb.stereo.attitude.pose.PoseFit`.
    flags : (F,) ndarray of int64
        :class:`~aerodb.stereo.attitude.pose.PoseFlag` | :class:`TrackFlag` bits.
    stats : dict
        Counts (starts, failed starts, blocks, windows) and the time spent
        starting (``start_s``: full-frame detection and pose search) and
        tracking (``track_s``) [s].
    """

    frame: NDArray
    uv: NDArray
    marker_flags: NDArray
    residual: NDArray
    contrast: NDArray
    points: NDArray
    reprojection_px: NDArray
    rotation: NDArray
    centre_m: NDArray
    rms_m: NDArray
    n_markers: NDArray
    flags: NDArray
    stats: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.frame)


# ------------------------------------------------------------- frame reading
class _Frames:
    """Read-ahead of a pair's frames: blocks of at most ``budget_bytes`` per camera."""

    def __init__(self, pair: RecordingPair, start: int, stop: int, budget_bytes: int = 32 << 20):
        self.pair = pair
        self.start, self.stop = start, stop
        h, w = pair.frame_shape
        per = h * w * np.dtype(pair.cam1.dtype).itemsize
        self.size = max(1, budget_bytes // per)
        self.a = self.b = start
        self.f1: NDArray | None = None
        self.f2: NDArray | None = None

    def get(self, a: int, b: int) -> tuple[NDArray, NDArray]:
        """Frames [a, b) (absolute pair indices) of both cameras."""
        if not (self.a <= a and b <= self.b):
            self.a = a
            self.b = min(self.stop, max(b, a + self.size))
            self.f1, self.f2 = self.pair.frames(self.a, self.b)
        i, j = a - self.a, b - self.a
        assert self.f1 is not None and self.f2 is not None
        return self.f1[i:j], self.f2[i:j]


# ---------------------------------------------------------------- prediction
@functools.lru_cache(maxsize=512)
def _extrapolation_weights(n: int, horizon: int) -> NDArray:
    """Weights (horizon, n): value at τ = 1 … horizon from samples at τ = −n+1 … 0.

    Least-squares polynomial of degree min(2, n − 1), evaluated ahead.
    """
    tau = np.arange(-n + 1, 1, dtype=float)
    deg = min(2, n - 1)
    V = np.vander(tau, deg + 1, increasing=True)
    ahead = np.vander(np.arange(1, horizon + 1, dtype=float), deg + 1, increasing=True)
    return ahead @ np.linalg.pinv(V)


def _trailing_run(ok: NDArray, previous: NDArray) -> NDArray:
    """Length of the run of True at the end of ``ok`` (axis 0), continuing ``previous``."""
    b = ok.shape[0]
    rev = ok[::-1]
    first_false = np.argmax(~rev, axis=0)
    all_true = rev.all(axis=0)
    return np.where(all_true, previous + b, first_false)


class _Tracker:
    """State of one chunk's tracking (see the module docstring)."""

    def __init__(
        self,
        pair: RecordingPair,
        cameras: Sequence[Camera],
        layout: MarkerLayout,
        config: TrackerConfig,
        start: int,
        stop: int,
    ) -> None:
        self.pair = pair
        self.cams = list(cameras)
        self.layout = layout
        self.cfg = config
        self.start, self.stop = start, stop
        r_px = config.marker_radius_px or marker_radius_px(self.cams, layout)
        base = config.detector or DetectorConfig()
        self.det_cfg = replace(base, marker_radius_px=float(r_px))
        self.gate = {
            "secchi": config.gate_px or 0.9 * self.det_cfg.secchi_drift,
            "dot": config.gate_px or max(1.5, 0.3 * self.det_cfg.marker_radius_px),
        }
        self.kinds = np.asarray(layout.kinds)
        self.kind_set = sorted(set(layout.kinds))
        n = len(layout)
        self.N = n
        F = stop - start
        self.F = F
        self.uv = np.full((F, n, 2, 2), np.nan)
        self.mflags = np.zeros((F, n, 2), np.uint16)
        self.residual = np.full((F, n, 2), np.nan, np.float32)
        self.contrast = np.full((F, n, 2), np.nan, np.float32)
        self.points = np.full((F, n, 3), np.nan)
        self.reproj = np.full((F, n), np.nan, np.float32)
        self.rot = np.full((F, 3, 3), np.nan)
        self.centre = np.full((F, 3), np.nan)
        self.rms = np.full(F, np.nan)
        self.nmk = np.zeros(F, np.int64)
        self.flags = np.zeros(F, np.int64)
        self.run = np.zeros((n, 2), np.int64)  # consecutive detections up to the last frame
        normals = layout.normals
        if normals is None or not np.all(np.isfinite(normals)):
            normals = np.full((n, 3), np.nan)
        self.normals = np.asarray(normals, float)
        self.cos_max = np.cos(np.radians(config.max_view_angle_deg))
        self.cos_lost = np.cos(np.radians(config.lost_view_angle_deg))
        self.frames = _Frames(pair, start, stop)
        self.h, self.w = pair.frame_shape
        self.stats = {
            "starts": 0,
            "failed_starts": 0,
            "blocks": 0,
            "windows": 0,
            "start_s": 0.0,
            "track_s": 0.0,
        }
        self.last_error: str | None = None

    # ------------------------------------------------------------ helpers
    def _fit(self, pts: NDArray):
        c = self.cfg
        return fit_pose(
            self.layout,
            pts,
            min_markers=c.min_markers,
            threshold_sigma=c.outlier_sigma,
            min_threshold_m=c.outlier_floor_m,
            max_residual_m=c.max_residual_m,
        )

    def _view(self, R: NDArray, c: NDArray) -> tuple[NDArray, NDArray]:
        """Projections (B, N, 2, 2) and view cosines (B, N, 2) of the layout at poses."""
        X = np.einsum("bij,nj->bni", R, self.layout.xyz_m) + c[:, None, :]
        uv = np.stack([cam.project(X) for cam in self.cams], axis=2)
        nw = np.einsum("bij,nj->bni", R, self.normals)
        cos = []
        for cam in self.cams:
            d = cam.center - X
            cv = np.einsum("bni,bni->bn", nw, d) / np.linalg.norm(d, axis=-1)
            cos.append(np.where(np.isfinite(cv), cv, 1.0))  # no normals: assume facing
        return uv, np.stack(cos, axis=2)

    def _predict_pose(self, k: int, b: int) -> tuple[NDArray, NDArray] | None:
        """Pose extrapolated to frames k … k+b−1 from the valid poses before k."""
        lo = max(0, k - self.cfg.history)
        idx = np.nonzero(np.isfinite(self.rot[lo:k, 0, 0]))[0] + lo
        if idx.size == 0:
            return None
        j0 = idx[-1]
        R0 = self.rot[j0]
        rv = matrix_to_rotvec(np.einsum("ji,njk->nik", R0, self.rot[idx]))  # R0ᵀ R_j
        cen = self.centre[idx]
        tau = (idx - j0).astype(float)
        ahead = np.arange(k, k + b, dtype=float) - j0
        deg = min(2, idx.size - 1)
        V = np.vander(tau, deg + 1, increasing=True)
        A = np.vander(ahead, deg + 1, increasing=True) @ np.linalg.pinv(V)
        rv_p = A @ rv
        c_p = A @ cen
        R_p = np.einsum("ij,bjk->bik", R0, rotvec_to_matrix(rv_p))
        return R_p, c_p

    def _predict_image(self, k: int, b: int) -> NDArray:
        """Image-space extrapolation (b, N, 2, 2) of tracked markers (NaN if not tracked).

        The fit spans ``max(history, 2·b)`` frames (at most 64), or the marker's
        run of detections if shorter: a longer block needs a longer base, or
        the noise of the last positions is amplified by the extrapolation.
        """
        out = np.full((b, self.N, 2, 2), np.nan)
        span = min(64, max(self.cfg.history, 2 * b))
        run = np.minimum(self.run, span)
        for m in np.unique(run[run > 0]):
            m = int(m)
            if k - m < 0:
                continue
            sel = run == m
            W = _extrapolation_weights(m, b)  # (b, m)
            hist = self.uv[k - m : k][:, sel]  # (m, S, 2)
            out[:, sel] = np.einsum("bm,msi->bsi", W, hist)
        return out

    # --------------------------------------------------------------- start
    def initialise(self, k: int) -> bool:
        """Full-frame detection and pose search at frame k; True on success."""
        f1, f2 = self.frames.get(self.start + k, self.start + k + 1)
        dets: list[list[tuple[Detections, NDArray]]] = [[], []]
        for c, img in enumerate((f1[0], f2[0])):
            for kind in self.kind_set:
                d = detect_markers(img, kind, self.det_cfg)  # type: ignore[arg-type]
                dets[c].append((d, np.full(len(d), kind)))
        uv = [np.concatenate([d.uv for d, _ in dets[c]]) for c in range(2)]
        kd = [np.concatenate([k_ for _, k_ in dets[c]]) for c in range(2)]
        sc = stereo_candidates(self.cams, uv[0], uv[1], max_residual_px=self.cfg.epipolar_px)
        keep = kd[0][sc.i1] == kd[1][sc.i2]  # a dot never pairs with a Secchi marker
        sc = type(sc)(sc.i1[keep], sc.i2[keep], sc.points[keep], sc.residual_px[keep])
        try:
            match = match_layout(
                self.layout.xyz_m,
                sc,
                tol_m=self.cfg.match_tol_m,
                min_inliers=self.cfg.min_markers,
                max_triplets=self.cfg.max_triplets,
                rng=np.random.default_rng((self.cfg.seed, self.start + k)),
            )
        except TrackingError as exc:
            self.last_error = str(exc)
            return False
        if match.ambiguous:
            self.last_error = (
                f"initial pose search at pair frame {self.start + k}: two poses of the layout "
                f"explain {match.n_inliers} and {match.runner_up} markers; the layout is "
                "(nearly) symmetric: break its symmetry (e.g. irregular roll angles)"
            )
            return False
        a = match.assignment
        found = (a >= 0) & (kd[0][sc.i1[np.maximum(a, 0)]] == self.kinds)
        m_idx = np.nonzero(found)[0]
        self.uv[k] = np.nan
        self.uv[k, m_idx, 0] = uv[0][sc.i1[a[m_idx]]]
        self.uv[k, m_idx, 1] = uv[1][sc.i2[a[m_idx]]]
        self.mflags[k, m_idx] |= np.uint16(MarkerFlag.DETECTED | MarkerFlag.ACQUIRED)
        self._finish(k, 1, start=True)
        if np.isfinite(self.rot[k, 0, 0]):
            # the view-angle limit holds on a start too: markers the found pose turns beyond
            # max_view_angle_deg from a camera are dropped and the pose refitted without them
            _, cos = self._view(self.rot[k : k + 1], self.centre[k : k + 1])
            away = ~(cos[0] >= self.cos_max).all(axis=1) & np.isfinite(self.uv[k, :, 0, 0])
            if away.any():
                self.uv[k, away] = np.nan
                self.mflags[k, away] |= np.uint16(MarkerFlag.NOT_FACING)
                self._finish(k, 1, start=True)
        ok = bool(np.isfinite(self.rot[k, 0, 0]))
        if ok:
            self.flags[k] |= TrackFlag.REINITIALISED
            self.stats["starts"] += 1
        return ok

    # --------------------------------------------------------------- block
    def block(self, k: int, b: int) -> tuple[int, float]:
        """Track frames k … k+b−1; returns (frames accepted, largest prediction error / gate)."""
        pose = self._predict_pose(k, b)
        if pose is None:
            return 0, np.inf
        uv_pose, cos = self._view(*pose)
        uv_img = self._predict_image(k, b)
        tracked = np.isfinite(uv_img[..., 0])  # (b, N, 2)
        pred = np.where(tracked[..., None], uv_img, uv_pose)
        half = np.array([self.det_cfg.half(kd) for kd in self.kinds])[None, :, None]
        facing = cos >= self.cos_max
        inside = (
            np.isfinite(pred[..., 0])
            & (pred[..., 0] >= half)
            & (pred[..., 0] <= self.w - 1 - half)
            & (pred[..., 1] >= half)
            & (pred[..., 1] <= self.h - 1 - half)
        )
        look = facing & inside
        both = look.all(axis=2)
        f_img = np.zeros((b, self.N, 2), np.uint16)
        f_img[~facing] |= np.uint16(MarkerFlag.NOT_FACING)
        f_img[facing & ~inside] |= np.uint16(MarkerFlag.OUT_OF_VIEW)
        f_img[look & ~both[..., None]] |= np.uint16(MarkerFlag.ONE_CAMERA)
        f1, f2 = self.frames.get(self.start + k, self.start + k + b)
        det_uv = np.full((b, self.N, 2, 2), np.nan)
        det_ok = np.zeros((b, self.N, 2), bool)
        resid = np.full((b, self.N, 2), np.nan, np.float32)
        contr = np.full((b, self.N, 2), np.nan, np.float32)
        fi, mi = np.nonzero(both)
        r_px = self.det_cfg.marker_radius_px
        for c, frames in enumerate((f1, f2)):
            if fi.size == 0:
                break
            hw = np.clip(
                (0.45 * r_px * np.maximum(cos[fi, mi, c], 0.35)).astype(np.int64),
                2,
                self.det_cfg.hw,
            )
            d = detect_in_windows(frames, fi, pred[fi, mi, c], self.kinds[mi], self.det_cfg, hw)
            self.stats["windows"] += len(fi)
            det_uv[fi, mi, c] = d.uv
            det_ok[fi, mi, c] = d.ok
            resid[fi, mi, c] = d.residual
            contr[fi, mi, c] = d.contrast
            quality = np.isfinite(d.residual) & ~d.ok
            f_img[fi[quality], mi[quality], c] |= np.uint16(MarkerFlag.LOW_QUALITY)
        # gates: tracked markers against their extrapolation, others against the pose
        err = np.linalg.norm(det_uv - pred, axis=-1)
        gate = np.array([self.gate[kd] for kd in self.kinds])[None, :, None]
        gate = np.where(tracked, gate, self.cfg.acquire_px)
        det_ok &= err <= gate
        # a tracked marker lost after the first frame of a block: the prediction may have
        # drifted; keep the frames before and predict the rest again
        n_ok = b
        if b > 1:  # (markers seen obliquely fail now and then: they do not cut the block)
            well_seen = (cos >= self.cos_lost).all(axis=2) & both
            fail = tracked & well_seen[..., None] & ~det_ok
            fail_frames = np.nonzero(fail.any(axis=(1, 2)))[0]
            fail_frames = fail_frames[fail_frames > 0]
            if fail_frames.size:
                n_ok = int(fail_frames[0])
        sl = slice(0, n_ok)
        missing = look[sl] & both[sl][..., None] & ~det_ok[sl] & (f_img[sl] == 0)
        f_img[sl][missing] |= np.uint16(MarkerFlag.LOST)
        f_img[sl][det_ok[sl]] |= np.uint16(MarkerFlag.DETECTED)
        acquired = det_ok[sl] & ~tracked[sl]
        f_img[sl][acquired] |= np.uint16(MarkerFlag.ACQUIRED)
        kk = slice(k, k + n_ok)
        self.uv[kk] = np.where(det_ok[sl][..., None], det_uv[sl], np.nan)
        self.mflags[kk] |= f_img[sl]
        self.residual[kk] = resid[sl]
        self.contrast[kk] = contr[sl]
        # frame flags from the visibility
        well = (cos[sl] >= self.cos_lost).all(axis=2) & both[sl]
        self._well = well
        out_view = (facing[sl].all(axis=2) & ~inside[sl].all(axis=2)).any(axis=1)
        self.flags[kk][out_view] |= TrackFlag.MARKERS_OUT_OF_VIEW
        self._finish(k, n_ok, start=False)
        t_ok = tracked[sl] & det_ok[sl]
        g_err = (err[sl] / gate[sl])[t_ok]
        self.stats["blocks"] += 1
        return n_ok, float(g_err.max()) if g_err.size else 0.0

    def _finish(self, k: int, n: int, *, start: bool) -> None:
        """Triangulate, check the epipolar residual, fit the pose of frames k … k+n−1."""
        kk = slice(k, k + n)
        uv = self.uv[kk]
        tri = triangulate(self.cams, [uv[:, :, 0], uv[:, :, 1]], self.cfg.triangulation)
        pts = tri.points
        res = tri.residual_px
        bad = np.isfinite(res) & (res > self.cfg.epipolar_px)
        pts = np.where(bad[..., None], np.nan, pts)
        self.mflags[kk][bad] |= np.uint16(MarkerFlag.EPIPOLAR)
        self.flags[kk][bad.any(axis=1)] |= TrackFlag.EPIPOLAR_REJECTED
        fit = self._fit(pts)
        outl = np.isfinite(pts[..., 0]) & ~fit.used
        self.mflags[kk][outl] |= np.uint16(MarkerFlag.OUTLIER)
        used = fit.used & np.isfinite(pts[..., 0])
        self.points[kk] = np.where(used[..., None], pts, np.nan)
        self.reproj[kk] = res
        self.rot[kk] = fit.rotation
        self.centre[kk] = fit.centre_m
        self.rms[kk] = fit.rms_m
        self.nmk[kk] = fit.n_markers
        self.flags[kk] |= fit.flags
        # what tracking keeps: detections that made it into the pose
        keep = np.broadcast_to(used[..., None], uv.shape[:3])
        ok_cam = np.isfinite(uv[..., 0]) & keep
        self.uv[kk] = np.where(ok_cam[..., None], uv, np.nan)
        if start:
            self.run = ok_cam[-1].astype(np.int64)
        else:
            self.run = _trailing_run(ok_cam, self.run)
            lost = ~used & self._well[:n]
            self.flags[kk][lost.any(axis=1)] |= TrackFlag.MARKERS_LOST

    # ----------------------------------------------------------------- run
    def run_all(self) -> ChunkTrack:
        k, b = 0, 1
        need_start = True
        retry = 1
        while k < self.F:
            if need_start:
                t0 = time.perf_counter()
                started = self.initialise(k)
                self.stats["start_s"] += time.perf_counter() - t0
                if started:
                    need_start, retry = False, 1
                    k += 1
                    b = 1
                else:
                    self.stats["failed_starts"] += 1
                    skip = min(retry, self.F - k)
                    self.flags[k : k + skip] |= TrackFlag.NOT_INITIALISED
                    self.flags[k : k + skip] |= PoseFlag.TOO_FEW_MARKERS
                    k += skip
                    retry = min(2 * retry, 64)
                continue
            b = min(b, self.F - k, self.cfg.max_block)
            t0 = time.perf_counter()
            n_ok, err = self.block(k, b)
            self.stats["track_s"] += time.perf_counter() - t0
            if n_ok == 0:  # no pose to predict from
                need_start = True
                continue
            k += n_ok
            if not np.isfinite(self.rot[k - 1, 0, 0]):
                need_start = True
            if n_ok < b:
                b = max(1, n_ok // 2)
            elif err < 0.25:
                b = min(2 * b, self.cfg.max_block)
            elif err > 0.5:
                b = max(1, b // 2)
        if self.stats["starts"] == 0 and self.F > 0:
            raise TrackingError(
                f"pair frames [{self.start}, {self.stop}): tracking never started: "
                f"{self.last_error or 'no markers found'}"
            )
        return ChunkTrack(
            frame=np.arange(self.start, self.stop, dtype=np.int64),
            uv=self.uv,
            marker_flags=self.mflags,
            residual=self.residual,
            contrast=self.contrast,
            points=self.points,
            reprojection_px=self.reproj,
            rotation=self.rot,
            centre_m=self.centre,
            rms_m=self.rms,
            n_markers=self.nmk,
            flags=self.flags,
            stats=dict(self.stats),
        )


def track_chunk(
    pair: RecordingPair,
    cameras: Sequence[Camera],
    layout: MarkerLayout,
    start: int,
    stop: int,
    config: TrackerConfig | None = None,
) -> ChunkTrack:
    """Track the layout's markers through pair frames ``[start, stop)``.

    Parameters
    ----------
    pair : RecordingPair
        The two cameras' recordings.
    cameras : (Camera, Camera)
        Their calibration (world axes).
    layout : MarkerLayout
        Marker positions in body axes, kinds, normals (for the visibility).
    start, stop : int
        Pair frame range.
    config : TrackerConfig, optional

    Returns
    -------
    ChunkTrack

    Raises
    ------
    TrackingError
        The tracking never started in the range (no markers found, or the
        layout cannot be matched unambiguously), or bad settings.
    """
    if len(cameras) != 2:
        raise TrackingError(f"tracking needs 2 cameras, got {len(cameras)}")
    if not 0 <= start < stop <= len(pair):
        raise TrackingError(f"pair frame range [{start}, {stop}) is not inside [0, {len(pair)})")
    for cam in cameras:
        w, h = cam.image_size
        if (h, w) != pair.frame_shape:
            raise TrackingError(
                f"camera {cam.name!r} is calibrated for {w}x{h} px images but the recordings "
                f"are {pair.frame_shape[1]}x{pair.frame_shape[0]} px; use the calibration of "
                "this recording's region of interest"
            )
    return _Tracker(pair, cameras, layout, config or TrackerConfig(), start, stop).run_all()
