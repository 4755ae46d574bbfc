"""A writer process for the crash and concurrency tests.

Run as ``python -m tests.aerodb.db.crash_writer``.

Ingests ``--n`` values of configuration ``--tag`` at version ``--version`` (value
= version + i·1e-6), printing ``ready``, ``progress DONE TOTAL`` while it writes
(sleeping ``--sleep`` seconds each time; with ``--hold FILE`` it holds the write
lock at its first report until FILE exists), then ``committed ID``.  Exits 3 with
``busy MESSAGE`` on ConcurrentWriteError.

``--kill-at STAGE`` is the crash test's hook: at that point of the write the writer
prints ``at STAGE`` and waits (up to 60 s) to be killed, so the parent's SIGKILL lands
exactly there, whatever the load of the machine.  The stages are points of the
writer's own transaction, hooked by wrapping the methods of its database's dialect
(the store itself is not changed for the test):

* ``locked``: the write lock is taken (``begin_write`` returned), nothing written;
* ``progress:N``: the N-th progress report, values partly written;
* ``before-commit``: every row written, ``COMMIT`` not yet sent;
* ``after-commit``: ``COMMIT`` returned (the kill lands outside the transaction).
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


def _wait_for_the_kill(stage: str) -> None:
    print(f"at {stage}", flush=True)
    time.sleep(60.0)
    print(f"not killed at {stage}", flush=True)
    sys.exit(4)


def _hook_stages(db, stage: str) -> None:
    """Stop at ``stage`` of the write transaction (see the module docstring)."""
    dialect = db.dialect
    begin_write, commit = dialect.begin_write, dialect.commit

    def hooked_begin_write(conn, timeout_s):
        begin_write(conn, timeout_s)
        if stage == "locked":
            _wait_for_the_kill(stage)

    def hooked_commit(conn):
        if stage == "before-commit":
            _wait_for_the_kill(stage)
        commit(conn)
        if stage == "after-commit":
            _wait_for_the_kill(stage)

    dialect.begin_write, dialect.commit = hooked_begin_write, hooked_commit


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--tag", required=True)
    ap.add_argument("--version", type=int, default=1)
    ap.add_argument("--sleep", type=float, default=0.0)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--hold", default="")
    ap.add_argument("--kill-at", default="")
    args = ap.parse_args()
    recs = records(args.n, args.tag, args.version)
    db = open_db(args.url, timeout_s=args.timeout)
    if args.kill_at:
        _hook_stages(db, args.kill_at)
    print("ready", flush=True)
    reports = 0

    def progress(done: int, total: int) -> None:
        nonlocal reports
        reports += 1
        print(f"progress {done} {total}", flush=True)
        if args.kill_at == f"progress:{reports}":
            _wait_for_the_kill(args.kill_at)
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
