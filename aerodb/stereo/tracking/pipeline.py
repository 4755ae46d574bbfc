"""Attitude of the model from a pair of recordings: chunks of frames through an executor.

:func:`track` is the stereo pipeline of the MiRo rig from recordings to the
attitude table (paper §2.2, §4): marker detection and tracking
(:mod:`aerodb.stereo.tracking.chunk`), triangulation, rigid-body fit, Euler angles,
α, β (:mod:`aerodb.stereo.attitude.pose`).

Scale
-----
The pair's frames are cut into chunks that are tracked independently
(:func:`aerodb.stereo.tracking.chunk.track_chunk`) by a
:class:`concurrent.futures.Executor`: a process pool by default, any
executor otherwise (a thread pool; a ``dask.distributed.Client``, through
its ``get_executor()``, which is called for you).  Chunks do **not** carry
the tracker's state across their boundaries: each chunk re-seeds itself by
a full-frame detection and the robust pose search at its first frame, so
chunks run in any order on any worker; the marker identities agree across
chunks because they are the layout's, not the tracker's.  The price is one
start (≈ 0.1–0.3 s) per chunk, so chunks are long (≤ 2000 frames, about
two per worker for short recordings).

Memory is bounded whatever the recording's length: a worker reads its
chunk from the (memory-mapped) recordings a few tens of MB at a time;
at most ``workers + 1`` chunks are in flight; what comes back is, per
frame, the pose (≈ 200 bytes) — plus, with ``keep_markers``, each marker's
image positions, quality and flags (≈ 100 bytes per marker and frame).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from aerodb.errors import TrackingError
from aerodb.stereo.attitude.layout import MarkerLayout
from aerodb.stereo.attitude.pose import TunnelFrame
from aerodb.stereo.attitude.table import attitude_table
from aerodb.stereo.calibration.calibfile import Calibration
from aerodb.stereo.executors import as_executor, bounded_map
from aerodb.stereo.geometry.camera import Camera
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.tracking.chunk import ChunkTrack, TrackerConfig, track_chunk

__all__ = ["MarkerTrack", "TrackResult", "chunk_ranges", "marker_table", "track"]


@dataclass(frozen=True, eq=False)
class MarkerTrack:
    """Per-marker results over all frames (F frames, N markers, 2 cameras).

    Attributes
    ----------
    frame : (F,) ndarray of int
    ids : tuple of str
        Layout marker ids.
    uv : (F, N, 2, 2) ndarray
        Image positions [px] per camera (NaN: not used).
    flags : (F, N, 2) ndarray of uint16
        :class:`~aerodb.stereo.tracking.chunk.MarkerFlag` bits.
    residual, contrast : (F, N, 2) ndarray of float32
        Detection quality.
    points : (F, N, 3) ndarray
        Triangulated points used in the pose [m], world axes.
    reprojection_px : (F, N) ndarray of float32
    """

    frame: NDArray
    ids: tuple[str, ...]
    uv: NDArray
    flags: NDArray
    residual: NDArray
    contrast: NDArray
    points: NDArray
    reprojection_px: NDArray


@dataclass(frozen=True, eq=False)
class TrackResult:
    """The attitude table of a tracked pair and how it was obtained.

    Attributes
    ----------
    table : pandas.DataFrame
        :func:`~aerodb.stereo.attitude.table.attitude_table` (tunnel axes); ``attrs``
        hold the conventions, the tracker settings and the counts.
    markers : MarkerTrack or None
        With ``keep_markers=True``.
    stats : dict
        Frames, chunks, starts, windows, wall time.
    """

    table: pd.DataFrame
    markers: MarkerTrack | None
    stats: dict = field(default_factory=dict)


def chunk_ranges(
    start: int, stop: int, workers: int, max_chunk: int = 2000, min_chunk: int = 200
) -> list[tuple[int, int]]:
    """Cut ``[start, stop)`` into about equal chunks: a multiple of ``workers``, ≤ ``max_chunk``."""
    n = stop - start
    if n <= 0:
        return []
    k = max(1, math.ceil(n / (workers * max_chunk)))
    size = max(min_chunk, math.ceil(n / (workers * k)))
    return [(a, min(a + size, stop)) for a in range(start, stop, size)]


def _job(args: tuple) -> ChunkTrack:
    pair, cams, layout, config, a, b, keep = args
    ct = track_chunk(pair, cams, layout, a, b, config)
    if keep:
        return ct
    e = np.zeros((len(ct), 0), np.float32)
    return ChunkTrack(
        frame=ct.frame,
        uv=e,
        marker_flags=e,
        residual=e,
        contrast=e,
        points=e,
        reprojection_px=e,
        rotation=ct.rotation,
        centre_m=ct.centre_m,
        rms_m=ct.rms_m,
        n_markers=ct.n_markers,
        flags=ct.flags,
        stats=ct.stats,
    )


def track(
    pair: RecordingPair,
    calibration: Calibration | Sequence[Camera],
    layout: MarkerLayout,
    *,
    frames: tuple[int, int] | None = None,
    tunnel: TunnelFrame | None = None,
    config: TrackerConfig | None = None,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    chunk_frames: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    keep_markers: bool = False,
) -> TrackResult:
    """Track the markers of a recording pair and give the attitude table.

    Parameters
    ----------
    pair : RecordingPair
    calibration : Calibration or (Camera, Camera)
        The two cameras, in the order of the pair (the calibration's first
        two cameras).
    layout : MarkerLayout
        Marker positions in body axes (≥ 3 markers; :mod:`aerodb.stereo.attitude.layout`).
    frames : (a, b), optional
        Pair frame range ``[a, b)`` (default: all).
    tunnel : TunnelFrame, optional
        World (calibration) → tunnel axes (default: the calibration's world
        axes are the tunnel axes).
    config : TrackerConfig, optional
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Default: a process pool of ``workers`` processes.
    workers : int, optional
        Worker count for the default pool and the chunking (default: CPUs).
    chunk_frames : int, optional
        Frames per chunk (default: see :func:`chunk_ranges`).
    progress : callable, optional
        ``progress(frames_done, frames_total)`` after each chunk.
    keep_markers : bool
        Return the per-marker results too (:class:`MarkerTrack`).

    Returns
    -------
    TrackResult

    Raises
    ------
    TrackingError
        A chunk where tracking never starts (no markers, ambiguous layout),
        cameras whose image size differs from the recordings', a bad range.
    RecordingError
        Recordings without a frame rate (image sequences opened without ``fps``).
    """
    t0 = time.perf_counter()
    cams = list(calibration.cameras if isinstance(calibration, Calibration) else calibration)
    if len(cams) < 2:
        raise TrackingError(f"the calibration has {len(cams)} camera(s); the rig needs 2")
    cams = cams[:2]
    config = config or TrackerConfig()
    n = len(pair)
    a, b = (0, n) if frames is None else (int(frames[0]), int(frames[1]))
    if not 0 <= a < b <= n:
        raise TrackingError(
            f"frame range [{a}, {b}) is not inside the recordings' [0, {n}); give A:B with "
            f"0 <= A < B <= {n}"
        )
    t_s = pair.times_s(a, b)  # before the work: a recording without a frame rate fails now
    nw = int(workers or os.cpu_count() or 1)
    if chunk_frames:
        ranges = [(s, min(s + int(chunk_frames), b)) for s in range(a, b, int(chunk_frames))]
    else:
        ranges = chunk_ranges(a, b, nw)
    jobs = [(pair, cams, layout, config, s, e, keep_markers) for s, e in ranges]
    own = executor is None
    ex = cf.ProcessPoolExecutor(max_workers=nw) if own else as_executor(executor)
    chunks: list[ChunkTrack] = []
    done = 0
    try:
        for ct in bounded_map(ex, _job, jobs, ahead=nw + 1):
            chunks.append(ct)
            done += len(ct)
            if progress is not None:
                progress(done, b - a)
    finally:
        if own:
            ex.shutdown()
    cat = {
        k: np.concatenate([getattr(c, k) for c in chunks])
        for k in ("frame", "rotation", "centre_m", "rms_m", "n_markers", "flags")
    }
    table = attitude_table(
        cat["rotation"],
        cat["centre_m"],
        rms_m=cat["rms_m"],
        n_markers=cat["n_markers"],
        flags=cat["flags"],
        t_s=t_s,
        frame=cat["frame"],
        tunnel=tunnel,
    )
    stats = {
        "frames": b - a,
        "chunks": len(chunks),
        "starts": int(sum(c.stats.get("starts", 0) for c in chunks)),
        "failed_starts": int(sum(c.stats.get("failed_starts", 0) for c in chunks)),
        "blocks": int(sum(c.stats.get("blocks", 0) for c in chunks)),
        "windows": int(sum(c.stats.get("windows", 0) for c in chunks)),
        "start_s": float(sum(c.stats.get("start_s", 0.0) for c in chunks)),
        "track_s": float(sum(c.stats.get("track_s", 0.0) for c in chunks)),
        "valid_frames": int(np.isfinite(cat["rotation"][:, 0, 0]).sum()),
        "wall_s": time.perf_counter() - t0,
    }
    table.attrs["tracking"] = {
        "config": {
            k: (v if not hasattr(v, "__dataclass_fields__") else asdict(v))
            for k, v in asdict(config).items()
        },
        "stats": stats,
        "cameras": [c.name for c in cams],
        "layout": layout.source or layout.name,
        "recordings": [str(pair.cam1.path), str(pair.cam2.path)],
        "offset": pair.offset,
    }
    markers = None
    if keep_markers:
        markers = MarkerTrack(
            frame=cat["frame"],
            ids=tuple(layout.ids),
            uv=np.concatenate([c.uv for c in chunks]),
            flags=np.concatenate([c.marker_flags for c in chunks]),
            residual=np.concatenate([c.residual for c in chunks]),
            contrast=np.concatenate([c.contrast for c in chunks]),
            points=np.concatenate([c.points for c in chunks]),
            reprojection_px=np.concatenate([c.reprojection_px for c in chunks]),
        )
    return TrackResult(table=table, markers=markers, stats=stats)


def marker_table(markers: MarkerTrack) -> pd.DataFrame:
    """Long table of the per-marker results: one row per frame, marker and camera.

    Columns: ``frame, marker, camera`` (1 or 2), ``u_px, v_px, flags,
    residual, contrast, x_m, y_m, z_m`` (the marker's 3-D point, world axes,
    repeated for both cameras), ``reprojection_px``.
    """
    F, N, C = markers.flags.shape
    fr = np.repeat(markers.frame, N * C)
    mk = np.tile(np.repeat(np.asarray(markers.ids, dtype=object), C), F)
    cam = np.tile(np.arange(1, C + 1), F * N)
    pts = np.repeat(markers.points.reshape(-1, 3), C, axis=0)
    return pd.DataFrame(
        {
            "frame": fr,
            "marker": mk,
            "camera": cam,
            "u_px": markers.uv[..., 0].ravel(),
            "v_px": markers.uv[..., 1].ravel(),
            "flags": markers.flags.ravel().astype(np.int64),
            "residual": markers.residual.ravel().astype(float),
            "contrast": markers.contrast.ravel().astype(float),
            "x_m": pts[:, 0],
            "y_m": pts[:, 1],
            "z_m": pts[:, 2],
            "reprojection_px": np.repeat(markers.reprojection_px.ravel(), C).astype(float),
        }
    )
