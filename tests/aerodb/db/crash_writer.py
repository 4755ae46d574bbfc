"""A writer process for the crash and concurrency tests.

Run as ``python -m tests.aerodb.db.crash_writer``.

Ingests ``--n`` values of configuration ``--tag`` at version ``--version`` (value
= version + i·1e-6), printing ``ready``, ``progress DONE TOTAL`` while it writes
(sleeping ``--sleep`` seconds each time, so the parent can kill it mid-ingest;
with ``--hold FILE`` it holds the write lock at its first report until FILE
exists), then ``committed ID``.  Exits 3 with ``busy MESSAGE`` on ConcurrentWriteError.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from aerodb.db.ingest import ingest_records
from aerodb.db.records import CoefficientRecord, Condition, Configuration, Source
from aerodb.db.store import open_db
from aerodb.errors import ConcurrentWriteError


def records(n: int, tag: str, version: int) -> list[CoefficientRecord]:
    """The values a writer stores: one CX0 per Mach number."""
    cfg, src = Configuration("crash-test", tag), Source("cfd", program="crash_writer")
    return [
        CoefficientRecord(
            cfg, Condition(1.0 + i * 1e-4), src, "CX0", version + i * 1e-6, "1", 1e-3, "computed"
        )
        for i in range(n)
    ]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--tag", required=True)
    ap.add_argument("--version", type=int, default=1)
    ap.add_argument("--sleep", type=float, default=0.0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--hold", default="")
    args = ap.parse_args()
    recs = records(args.n, args.tag, args.version)
    db = open_db(args.url, timeout_s=args.timeout)
    print("ready", flush=True)

    def progress(done: int, total: int) -> None:
        print(f"progress {done} {total}", flush=True)
        time.sleep(args.sleep)
        deadline = time.monotonic() + 60.0
        while args.hold and not os.path.exists(args.hold) and time.monotonic() < deadline:
            time.sleep(0.01)

    try:
        res = ingest_records(db, recs, message=f"{args.tag} v{args.version}", progress=progress)
    except ConcurrentWriteError as exc:
        print(f"busy {exc}", flush=True)
        sys.exit(3)
    print(f"committed {res.commit.id if res.commit else 'none'}", flush=True)


if __name__ == "__main__":
    main()
