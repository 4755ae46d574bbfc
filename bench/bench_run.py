"""Benchmark: the main job, ``aerodb run`` on a bundled case, step by step.

Runs the whole study of a case from an empty cache and an empty database (as
from a fresh clone: the step cache and the shared render cache both point to
empty temporary folders), then once more with everything cached (no
recomputation, no new commit), and prints the time of each step of both runs.
Goals (issue #20): the bundled DREV-ISL case to its report in under 60 s cold
and 5 s warm on this 2-core machine.  The peer is the same command with a warm
cache.

Run: ``python bench/bench_run.py [CASE_DIR] [--workers N]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from aerodb.workflow.cache import RENDER_CACHE_ENV
from aerodb.workflow.run import run_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default="cases/drev_isl_m2")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        os.environ[RENDER_CACHE_ENV] = str(Path(tmp) / "renders")  # cold: nothing rendered yet
        db = f"sqlite:///{Path(tmp) / 'bench.sqlite'}"
        out = Path(tmp) / "report"
        runs = []
        for label in ("cold (empty cache, empty database)", "warm (unchanged inputs)"):
            t0 = time.perf_counter()
            res = run_study(args.case, db_url=db, out_dir=out, workers=args.workers)
            runs.append((label, time.perf_counter() - t0, res))
    for label, total, res in runs:
        print(
            f"{label}: {total:.1f} s, new commit: {res.ingest.created}, "
            f"regressions passed: {res.passed}"
        )
        for step, sec in res.timings.items():
            print(f"    {step:<22} {sec:8.2f} s")
        for s in res.steps:
            print(
                f"    step {s.step:<30} {'computed' if s.computed else 'cached  '} "
                f"{s.seconds:8.2f} s"
            )
    cold, warm = runs[0][1], runs[1][1]
    print(f"cold run {cold:.1f} s (goal < 60 s); warm/cold ratio {warm / cold:.3f}")


if __name__ == "__main__":
    main()
