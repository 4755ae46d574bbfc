"""Crash safety and concurrent writers, with real processes, on both back ends.

* A writer killed with SIGKILL inside its write transaction (lock taken, values
  partly written, everything written but COMMIT not sent) leaves the database at
  the previous commit; killed just after COMMIT, at the complete new one; the
  integrity check passes and nothing committed before is lost.  Where each kill
  lands is forced by the writer's ``--kill-at`` hook, not by timing, so the test
  asserts on every kill.
* Two writers at once either both commit, one after the other, or the one that
  waited longer than its timeout gets ConcurrentWriteError; either way the
  history stays one chain and every reported commit holds all its values.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aerodb.db.ingest import ingest_records
from aerodb.db.query import query
from aerodb.db.store import open_db

from .crash_writer import records

REPO = Path(__file__).resolve().parents[3]
pytestmark = pytest.mark.slow


def _spawn(
    url: str,
    *,
    n: int,
    tag: str,
    version: int = 1,
    sleep: float = 0.0,
    timeout: float = 30.0,
    hold: str = "",
    kill_at: str = "",
):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    args = {"url": url, "n": n, "tag": tag, "version": version, "sleep": sleep,
            "timeout": timeout, "hold": hold, "kill-at": kill_at}  # fmt: skip
    cmd = [sys.executable, "-m", "tests.aerodb.db.crash_writer"]
    for k, v in args.items():
        cmd += [f"--{k}", str(v)]
    return subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _state(url: str, tag: str, *, deep: bool = False) -> tuple[int, dict[float, float]]:
    with open_db(url) as db:
        db.verify(deep=deep)
        head = db.head()
        df = query(db, configuration="crash-test", variant=tag)
        return head.seq, dict(zip(df["mach"], df["value"], strict=True))


def _expected(n: int, tag: str, version: int) -> dict[float, float]:
    return {r.condition.mach: r.value for r in records(n, tag, version)}


# Where each SIGKILL lands: points of the writer's transaction, forced by the writer's
# --kill-at hook (crash_writer.py), not by timing.  A version of 3000 values writes one
# insert chunk and, from the second version on, 6 batches of closes: 7 progress reports.
KILLS = [
    ("locked", False),  # write lock taken, nothing written
    ("progress:1", False),  # the new versions inserted, none of the old ones closed
    ("progress:4", False),  # half of the old versions closed
    ("before-commit", False),  # everything written, COMMIT not sent
    ("after-commit", True),  # COMMIT returned: the new version must be there, whole
    ("progress:7", False),  # the last close written
    ("before-commit", False),
    ("after-commit", True),
]


def test_sigkill_inside_the_transaction_leaves_the_previous_commit(db_url):
    n, tag = 3000, "kill"
    with open_db(db_url, create=True) as db:
        ingest_records(db, records(n, tag, 0), message="version 0")
    seq, values = _state(db_url, tag)
    expected = _expected(n, tag, 0)
    assert (seq, values) == (1, expected)
    version = 0
    for attempt, (stage, committed) in enumerate(KILLS, start=1):
        proc = _spawn(db_url, n=n, tag=tag, version=attempt, kill_at=stage)
        lines = []
        for line in proc.stdout:
            lines.append(line.strip())
            if line.strip() == f"at {stage}":
                break
        assert lines and lines[-1] == f"at {stage}", (stage, lines, proc.stderr.read())
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL, stage
        proc.stdout.close()
        proc.stderr.close()
        new_seq, values = _state(db_url, tag)
        if committed:
            # the kill came after COMMIT: the whole new version is there
            assert new_seq == seq + 1, f"kill at {stage}: the commit is lost"
            seq, version = new_seq, attempt
            expected = _expected(n, tag, attempt)
        else:
            assert new_seq == seq, f"kill at {stage}: a commit appeared"
        assert values == expected, f"kill at {stage}: partial ingest visible"
    assert version == len(KILLS)  # the last kill was after a COMMIT
    _state(db_url, tag, deep=True)  # every digest recomputed from the stored content
    with open_db(db_url) as db:  # every earlier commit is still readable in full
        commits = db.commits()
        assert [c.message for c in commits] == ["version 0", f"{tag} v5", f"{tag} v8"]
        for c in commits:
            v = int(c.message.split(" v")[-1]) if " v" in c.message else 0
            df = query(db, configuration="crash-test", as_of=c.id)
            assert dict(zip(df["mach"], df["value"], strict=True)) == _expected(n, tag, v)


def _run_pair(url: str, *, second_timeout: float, hold: Path | None = None, version: int = 1):
    """Writers A and B; with ``hold``, A keeps the write lock until B gave up or waited."""
    a = _spawn(url, n=3000, tag="A", version=version, hold=str(hold or ""))
    assert a.stdout.readline().strip() == "ready"
    if hold is not None:
        assert a.stdout.readline().startswith("progress")  # A now holds the write lock
    b = _spawn(url, n=2000, tag="B", version=version, timeout=second_timeout)
    out_b = None
    if hold is not None:
        assert b.stdout.readline().strip() == "ready"
        if second_timeout < 5:
            out_b = b.communicate(timeout=60)  # B gives up while A holds the lock
        else:
            time.sleep(0.5)  # B is waiting for the lock
        hold.touch()
    out_a, err_a = a.communicate(timeout=60)
    out, err = out_b if out_b is not None else b.communicate(timeout=60)
    return [(a.returncode, out_a, err_a), (b.returncode, out, err)]


def _check_reported_commits(
    url: str, outs, version: int = 1, before: dict | None = None
) -> list[str]:
    committed = [o.split("committed ")[1].split()[0] for code, o, _ in outs if code == 0]
    with open_db(url) as db:
        db.verify()
        ids = [c.id for c in db.commits()]
        for cid in committed:
            assert cid in ids  # nothing that was reported committed is lost
        chain = db.commits()
        assert all(c.parent_id == (chain[i - 1].id if i else None) for i, c in enumerate(chain))
    for tag, n, (code, _, _) in (("A", 3000, outs[0]), ("B", 2000, outs[1])):
        _, values = _state(url, tag)
        assert values == (_expected(n, tag, version) if code == 0 else (before or {}).get(tag, {}))
    return committed


def test_second_writer_waits_then_commits(db, tmp_path):
    outs = _run_pair(db.url, second_timeout=30.0, hold=tmp_path / "release")
    assert [code for code, _, _ in outs] == [0, 0], outs
    committed = _check_reported_commits(db.url, outs)
    with open_db(db.url) as fresh:
        assert [c.id for c in fresh.commits()] == committed  # A first, B on top of it


def test_second_writer_times_out_with_a_clear_error(db, tmp_path):
    outs = _run_pair(db.url, second_timeout=0.2, hold=tmp_path / "release")
    (code_a, _, _), (code_b, out_b, _) = outs
    assert code_a == 0 and code_b == 3, outs
    assert "busy another writer holds the database" in out_b and "retry the write" in out_b
    assert len(_check_reported_commits(db.url, outs)) == 1


def test_simultaneous_writers_never_lose_a_commit(db):
    before: dict = {}
    for version in (1, 2):
        outs = _run_pair(db.url, second_timeout=10.0, version=version)
        assert all(code in (0, 3) for code, _, _ in outs) and any(
            code == 0 for code, _, _ in outs
        ), outs
        _check_reported_commits(db.url, outs, version, before)
        before = {tag: _state(db.url, tag)[1] for tag in ("A", "B")}
