"""Reading 12-bit packed Photron MRAW: our range unpacking against pyMRAW, same file.

Writes a synthetic 12-bit recording of 1024 x 1024 frames (the SA-Z's full
frame), then times, as medians of several runs:

* ours: ``MrawRecording.chunks(32)`` over the whole file (numpy unpacking of
  each 32-frame range from the memory map; memory bounded by one chunk);
* pyMRAW: ``load_images(..., bit=12)`` (numba, parallel, unpacks the whole
  file into memory), after one warm-up call that compiles it.

and prints frames per second, the ratio, and the memory each needs for the
decoded frames.  Run: ``nice -n 10 python bench/bench_mraw_read.py``.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.mraw import write_mraw  # noqa: E402

N_FRAMES, H, W, CHUNK, RUNS = 48, 1024, 1024, 32, 5


def main() -> None:
    import pyMRAW

    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        frames = (rng.integers(0, 4096, size=(N_FRAMES, H, W), dtype=np.uint16) for _ in [0])
        files = write_mraw(Path(tmp) / "bench", next(frames), bit_depth=12, fps=20_000)
        rec = open_recording(files.header)

        def ours() -> int:
            total = 0
            for _, block in rec.chunks(CHUNK):
                total += int(block[:, 0, 0].sum())  # touch the data
            return total

        def peer() -> int:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                images = pyMRAW.load_images(str(files.mraw), H, W, N_FRAMES, 12, roll_axis=False)
            return int(images[:, 0, 0].sum())

        assert ours() == peer()  # same pixels (and pyMRAW's numba compiled)
        t_ours = statistics.median(_time(ours) for _ in range(RUNS))
        t_peer = statistics.median(_time(peer) for _ in range(RUNS))
    fps_ours, fps_peer = N_FRAMES / t_ours, N_FRAMES / t_peer
    frame_mb = H * W * 2 / 2**20
    print(f"12-bit packed MRAW, {N_FRAMES} frames of {W}x{H}, median of {RUNS} runs")
    print(
        f"  ours   (numpy, {CHUNK}-frame ranges): {fps_ours:8.1f} frames/s, "
        f"decoded memory {CHUNK * frame_mb:7.1f} MiB (one chunk, any length)"
    )
    print(
        f"  pyMRAW (numba, whole file):        {fps_peer:8.1f} frames/s, "
        f"decoded memory {N_FRAMES * frame_mb:7.1f} MiB (grows with the recording)"
    )
    print(f"  ratio ours/pyMRAW: {fps_ours / fps_peer:.2f}")


def _time(func) -> float:
    t0 = time.perf_counter()
    func()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
