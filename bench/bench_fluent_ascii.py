"""Benchmark: read + integrate a 1,000,000-row Fluent ASCII export (with face areas)
against ``pandas.read_csv`` alone on the same file.

Ours: :func:`cfd_postproc.io.read_surface` (format fluent-ascii: header check,
pyarrow parse, validation, Surface) then
:func:`cfd_postproc.integrate.integrate_pressure`.  Peer: ``pandas.read_csv``
with its default (C) engine, the way a user would load the file by hand.

Goal (issue #2): ours <= 1.5x the peer's time.

Run: ``python bench/bench_fluent_ascii.py [--rows N] [--repeat K]``; the file is
generated in a temporary directory.  Prints medians over K runs and the ratio.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from cfd_postproc.errors import OpenSurfaceWarning
from cfd_postproc.integrate import integrate_pressure
from cfd_postproc.io import read_surface

NAMES = ["cellnumber", "x-coordinate", "y-coordinate", "z-coordinate", "pressure",
         "x-face-area", "y-face-area", "z-face-area"]


def write_export(path: Path, n: int) -> None:
    rng = np.random.default_rng(0)
    c = rng.uniform(-1, 1, (n, 3))
    a = rng.normal(size=(n, 3)) * 1e-6
    p = 101325 + rng.normal(size=n) * 1e3
    df = pd.DataFrame(np.column_stack([c, p, a]), columns=NAMES[1:])
    df.insert(0, "cellnumber", np.arange(1, n + 1))
    # Fluent pads names and values; %.9E like its export
    with open(path, "w") as fh:
        fh.write(",".join(f"{k:>16}" for k in NAMES) + "\n")
        df.to_csv(fh, header=False, index=False, float_format="%16.9E")


def median_time(func, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "wall.csv"
        write_export(f, args.rows)

        def ours():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", OpenSurfaceWarning)
                s = read_surface(f, format="fluent-ascii")
                return integrate_pressure(s, check=False)

        def peer():
            return pd.read_csv(f)

        ours(), peer()  # warm-up (imports, page cache)
        t_ours = median_time(ours, args.repeat)
        t_peer = median_time(peer, args.repeat)
    print(f"rows: {args.rows}, median of {args.repeat} runs")
    print(f"read_surface + integrate_pressure : {t_ours:8.3f} s")
    print(f"pandas.read_csv alone (C engine)   : {t_peer:8.3f} s")
    print(f"ratio ours / read_csv              : {t_ours / t_peer:8.2f}  (goal <= 1.5)")


if __name__ == "__main__":
    main()
