"""Benchmark: marker tracking, frame pairs per second, against full-frame Harris per frame.

The paper's setup: two 1024 × 1024 16-bit SA-Z recordings at 20 000 frames/s
of the model oscillating (2°, 29.7 Hz), 20 Secchi markers tracked (a layout
of 5 rings × 14, those within the view-angle limit); rendered once by
:func:`aerodb.stereo.synthetic.recipe.render_recipe` into ``--dir``.

* ours: :func:`aerodb.stereo.tracking.pipeline.track` on the pair with ``--workers``
  processes (chunks of frames, each re-seeded by a full-frame detection and
  the pose search, then tracked in small windows), all the way to the
  attitude table;
* peer: what tracking saves — the Harris response of every whole frame of
  both cameras and its local maxima, with OpenCV (``cv2.cornerHarris`` and
  a 7 × 7 maximum filter) and with scikit-image (``corner_harris`` +
  ``corner_peaks``, on the first 60 pairs), in the same number of processes.

Medians of ``--repeat`` runs, ours and the peers alternating so that all see
the same machine load.

    python bench/bench_track.py [--pairs 600] [--workers 2] [--repeat 3] [--dir DIR]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aerodb.stereo.attitude.layout import read_layout  # noqa: E402
from aerodb.stereo.calibration.calibfile import load_calibration  # noqa: E402
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.synthetic.recipe import SyntheticRecipe, render_recipe  # noqa: E402
from aerodb.stereo.tracking.pipeline import track  # noqa: E402


def _recording(folder: Path, pairs: int, workers: int) -> Path:
    done = folder / "cam2.cihx"
    if done.exists() and (folder / "pairs.txt").read_text().strip() == str(pairs):
        return folder
    recipe = SyntheticRecipe(
        fps=20000.0,
        duration_s=pairs / 20000.0,
        t_perturbation_s=0.0,
        phase_deg=90.0,  # start at the largest swing: the fastest image motion is mid-run
        image_size_px=(1024, 1024),
        markers="secchi",
        markers_per_ring=14,
        label="bench_track",
    )
    with cf.ProcessPoolExecutor(workers) as ex:
        rec = render_recipe(recipe, folder, executor=ex)
    (folder / "pairs.txt").write_text(str(pairs))
    print(f"rendered {rec.n_frames} pairs of 1024x1024 16-bit frames in {rec.render_s:.1f} s")
    return folder


def _harris_cv2(path: str, a: int, b: int) -> int:
    import cv2

    rec = open_recording(path)
    n = 0
    for f in rec.frames(a, b):
        r = cv2.cornerHarris(f.astype(np.float32), 3, 3, 0.04)
        peak = cv2.dilate(r, np.ones((7, 7), np.uint8))
        n += int(np.count_nonzero((r == peak) & (r > 0.01 * r.max())))
    return n


def _harris_skimage(path: str, a: int, b: int) -> int:
    from skimage.feature import corner_harris, corner_peaks

    rec = open_recording(path)
    n = 0
    for f in rec.frames(a, b):
        n += len(
            corner_peaks(corner_harris(f.astype(np.float32)), min_distance=3, threshold_rel=0.01)
        )
    return n


def _peer(fn, folder: Path, pairs: int, workers: int) -> float:
    step = int(np.ceil(pairs / workers))
    jobs = [
        (str(folder / f"cam{c}.cihx"), a, min(a + step, pairs))
        for c in (1, 2)
        for a in range(0, pairs, step)
    ]
    t = time.perf_counter()
    with cf.ProcessPoolExecutor(workers) as ex:
        list(ex.map(fn, *zip(*jobs, strict=True)))
    return pairs / (time.perf_counter() - t)


def _ours(folder: Path, workers: int) -> tuple[float, dict]:
    pair = RecordingPair(open_recording(folder / "cam1.cihx"), open_recording(folder / "cam2.cihx"))
    calib = load_calibration(folder / "calibration.json")
    layout = read_layout(folder / "markers.toml")
    t = time.perf_counter()
    res = track(pair, calib, layout, workers=workers)
    rate = len(pair) / (time.perf_counter() - t)
    # tracking mode: the frames after each chunk's start, per worker-second of tracking
    mode = len(pair) / (res.stats["track_s"] / min(workers, res.stats["chunks"]))
    return rate, {
        "median_markers": float(res.table["n_markers"].median()),
        "mode": mode,
        **res.stats,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=600)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dir", default=str(Path(tempfile.gettempdir()) / "aerodb-bench-track"))
    args = ap.parse_args()
    folder = _recording(Path(args.dir), args.pairs, args.workers)
    ours, mode, cv2r, skr = [], [], [], []
    stats: dict = {}
    for _ in range(args.repeat):
        r, stats = _ours(folder, args.workers)
        ours.append(r)
        mode.append(stats["mode"])
        cv2r.append(_peer(_harris_cv2, folder, args.pairs, args.workers))
        # scikit-image is ~15x slower than OpenCV: its rate on the first 60 pairs
        skr.append(_peer(_harris_skimage, folder, min(60, args.pairs), args.workers))
    o, m, c, s = (statistics.median(x) for x in (ours, mode, cv2r, skr))
    load = os.getloadavg()[0]
    print(
        f"{args.pairs} pairs of 1024x1024 16-bit frames, {args.workers} workers, "
        f"medians of {args.repeat} (load average {load:.1f})"
    )
    print(
        f"  markers tracked per frame (median): {stats['median_markers']:.0f}, "
        f"chunks {stats['chunks']}, starts {stats['starts']}"
    )
    print(
        f"  ours, tracking mode (after each chunk's start):  {m:8.0f} pairs/s   "
        f"ratio to OpenCV {m / c:.1f}, to scikit-image {m / s:.1f}"
    )
    print(
        f"  ours, whole run (chunk starts included, {stats['chunks']} chunks): {o:8.0f} pairs/s   "
        f"ratio to OpenCV {o / c:.1f}"
    )
    print(f"  full-frame Harris, OpenCV (cornerHarris + 7x7 maxima):  {c:8.0f} pairs/s")
    print(f"  full-frame Harris, scikit-image (corner_harris + corner_peaks): {s:8.0f} pairs/s")


if __name__ == "__main__":
    main()
