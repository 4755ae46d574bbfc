"""Benchmark of the coefficient database (aerodb.db), each figure beside its peer.

1. Ingest of 100,000 values (records built and validated, staged, written in
   one commit) into a fresh database, beside pandas ``DataFrame.to_sql`` of the
   same 100,000 flat rows into SQLite (an unversioned, unvalidated bulk insert).
   Also the idempotent re-ingest of the same values (no commit).
2. A query of one coefficient against Mach (and α) for one configuration over a
   database of 1,000,000 value rows (4 commits of 250,000 values, each changing
   every value), as of the second commit, beside a pandas boolean filter of the
   same 1,000,000 rows held in memory.  Goal: < 50 ms.

Medians of at least 5 runs (the runs of the ingest and of its peer take turns); the
load average is printed at the start and the end.  PostgreSQL is measured too when ``--pg URL`` (or
``AERODB_BENCH_PG_URL``) names a server; its database gets a fresh schema.

Usage::

    nice -n 10 python bench/bench_db.py [--pg postgresql://...] [--cache DIR] [--repeat N]
        [--skip-ingest] [--skip-query]
"""

from __future__ import annotations

import argparse
import math
import os
import sqlite3
import statistics
import sys
import tempfile
import time
import urllib.parse
import uuid
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pandas as pd  # noqa: E402

from aerodb.db import ingest_records, open_db  # noqa: E402
from aerodb.db.query import query  # noqa: E402
from aerodb.db.records import (  # noqa: E402
    CoefficientRecord,
    Condition,
    Configuration,
    Source,
    record_to_row,
)

COEFS = ("CX", "CN", "Cm", "CL", "CD")
AREA, D = math.pi * 0.04**2 / 4, 0.04


def make_records(n_cfg: int, n_mach: int, n_alpha: int, version: int) -> list[CoefficientRecord]:
    """n_cfg x 5 coefficients x n_mach x n_alpha values; ``version`` shifts every value."""
    src = Source("cfd", program="bench", program_version="1")
    out = []
    for c in range(n_cfg):
        cfg = Configuration(f"M{c:02d}", "reference", 0.105, "base")
        for m in range(n_mach):
            for a in range(n_alpha):
                cond = Condition(0.5 + 0.1 * m, alpha_rad=math.radians(0.25 * a))
                for k, coef in enumerate(COEFS):
                    extra = (
                        {"moment_ref": "cg", "moment_ref_x_m": 0.105, "moment_ref_datum": "base"}
                        if coef == "Cm"
                        else {}
                    )
                    out.append(
                        CoefficientRecord(
                            cfg,
                            cond,
                            src,
                            coef,
                            0.01 * (k + 1) * a + 0.001 * version,
                            "1",
                            AREA,
                            "computed",
                            ref_length_m=D,
                            **extra,
                        )  # fmt: skip
                    )
    return out


def median_time(func: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def pg_schema(base: str) -> str:
    import psycopg

    name = f"bench_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(base, autocommit=True) as conn:
        conn.execute(f"CREATE SCHEMA {name}")
    sep = "&" if "?" in base else "?"
    return f"{base}{sep}options={urllib.parse.quote(f'-c search_path={name}')}"


def drop_pg_schema(url: str) -> None:
    import psycopg

    base, _, opts = url.partition("options=")
    name = urllib.parse.unquote(opts).split("search_path=")[1]
    with psycopg.connect(base.rstrip("?&"), autocommit=True) as conn:
        conn.execute(f"DROP SCHEMA {name} CASCADE")


def bench_ingest(backends: dict[str, Callable[[], str]], tmp: Path, repeat: int) -> None:
    print("== ingest of 100,000 values (10 configurations x 5 coefficients x 50 Mach x 40 alpha)")
    t_build = median_time(lambda: make_records(10, 50, 40, 1), repeat)
    records = make_records(10, 50, 40, 1)
    assert len(records) == 100_000
    print(f"  build + validate 100,000 CoefficientRecords: {t_build:8.2f} s")
    rows = pd.DataFrame([record_to_row(r) for r in records])

    def peer() -> None:
        path = tmp / f"peer-{uuid.uuid4().hex}.sqlite"
        with sqlite3.connect(path) as conn:
            rows.to_sql("coefficient_values", conn, index=False)
        path.unlink()

    urls: dict[str, list[str]] = {name: [] for name in backends}

    def ours(name: str) -> None:
        url = backends[name]()
        urls[name].append(url)
        with open_db(url, create=True) as db:
            ingest_records(db, records, message="bench")

    # the runs of the peer and of each back end take turns, so that a change of the
    # machine's load falls on all of them alike
    jobs: dict[str, Callable[[], object]] = {"peer": peer}
    jobs |= {name: (lambda name=name: ours(name)) for name in backends}
    times: dict[str, list[float]] = {name: [] for name in jobs}
    for _ in range(repeat):
        for name, job in jobs.items():
            t0 = time.perf_counter()
            job()
            times[name].append(time.perf_counter() - t0)
    t_peer = statistics.median(times["peer"])
    print(f"  pandas DataFrame.to_sql (SQLite, no versions): {t_peer:8.2f} s")
    for name in backends:
        t_ours = statistics.median(times[name])
        with open_db(urls[name][-1]) as db:
            t_again = median_time(lambda: ingest_records(db, records, message="again"), repeat)
            assert not ingest_records(db, records, message="again").created
        if name == "postgresql":
            for u in urls[name]:
                drop_pg_schema(u)
        else:
            for u in urls[name]:
                for suffix in ("", "-wal", "-shm"):
                    Path(u + suffix).unlink(missing_ok=True)
        goal = "met" if t_ours <= 1.5 * t_peer else "NOT met"
        print(f"  aerodb ingest_records, {name:10s} (one commit):  {t_ours:8.2f} s = "
              f"{1e5 / t_ours:8.0f} values/s, {t_ours / t_peer:5.2f} x the peer "
              f"(goal <= 1.5 x: {goal})")  # fmt: skip
        print(f"  aerodb re-ingest (idempotent, no commit), {name:10s}: {t_again:8.2f} s")


def build_million(url: str) -> None:
    with open_db(url, create=True) as db:
        for version in range(1, 5):
            t0 = time.perf_counter()
            recs = make_records(50, 50, 20, version)
            res = ingest_records(db, recs, message=f"version {version}")
            assert res.n_changed == (0 if version == 1 else 250_000)
            print(
                f"    commit {version}: 250,000 values in {time.perf_counter() - t0:.1f} s",
                flush=True,
            )
        n = db.execute("SELECT count(*) FROM coefficient_values").fetchone()[0]
        assert n == 1_000_000, n
        if db.dialect.name == "postgresql":
            db.execute("ANALYZE")


def bench_query(name: str, url: str, repeat: int) -> None:
    with open_db(url) as db:
        old = db.resolve("HEAD~2")  # the second of four commits
        q = lambda: query(db, coefficient="Cm", configuration="M07", as_of=old.id)  # noqa: E731
        q()  # warm the cache
        t_ours = median_time(q, repeat)
        got = q()
        t_wide = median_time(lambda: query(db, coefficient="Cm", as_of=old.id), max(3, repeat // 2))
        rows = db.execute(
            "SELECT v.coefficient, g.model, c.mach, c.alpha_rad, v.value, v.added_seq, "
            "v.removed_seq "
            "FROM coefficient_values v JOIN configurations g ON g.id = v.configuration_id "
            "JOIN conditions c ON c.id = v.condition_id"
        ).fetchall()
    mem = pd.DataFrame(
        rows,
        columns=["coefficient", "model", "mach", "alpha_rad", "value", "added_seq", "removed_seq"],
    )
    assert len(mem) == 1_000_000
    s = old.seq

    def peer() -> pd.DataFrame:
        m = (mem["coefficient"] == "Cm") & (mem["model"] == "M07") & (mem["added_seq"] <= s)
        m &= mem["removed_seq"].isna() | (mem["removed_seq"] > s)
        return mem.loc[m, ["mach", "alpha_rad", "value"]]

    t_peer = median_time(peer, repeat)
    ref = peer().sort_values(["mach", "alpha_rad"], ignore_index=True)
    mine = got[["mach", "alpha_rad", "value"]].sort_values(["mach", "alpha_rad"], ignore_index=True)
    pd.testing.assert_frame_equal(mine, ref)  # the same 1,000 values
    goal = "met" if t_ours < 0.05 else "NOT met"
    print(
        f"  aerodb query, {name:10s}: {t_ours * 1e3:8.1f} ms for {len(got)} rows "
        f"(goal < 50 ms: {goal}); {t_ours / t_peer:5.2f} x the peer"
    )
    print(f"  pandas filter in memory:    {t_peer * 1e3:8.1f} ms (same rows)")
    print(
        f"  aerodb query, {name:10s}, all 50 configurations: {t_wide * 1e3:8.1f} ms for 50,000 rows"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--pg", default=os.environ.get("AERODB_BENCH_PG_URL"), help="PostgreSQL URL")
    ap.add_argument("--cache", type=Path, default=None, help="keep the 1M-row SQLite file here")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (at least 5)")
    ap.add_argument("--skip-ingest", action="store_true")
    ap.add_argument("--skip-query", action="store_true")
    args = ap.parse_args()
    repeat = max(5, args.repeat)
    print(f"load average at the start: {_load()}; medians of {repeat} runs")
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        backends: dict[str, Callable[[], str]] = {
            "sqlite": lambda: str(tmp / f"{uuid.uuid4().hex}.sqlite")
        }
        if args.pg:
            backends["postgresql"] = lambda: pg_schema(args.pg)
        if not args.skip_ingest:
            bench_ingest(backends, tmp, repeat)
        if args.skip_query:
            print(f"load average at the end: {_load()}")
            return
        print("== query of one coefficient against Mach over 1,000,000 rows, as of an old commit")
        cache = args.cache or tmp
        cache.mkdir(parents=True, exist_ok=True)
        sqlite_url = str(cache / "bench_1M.sqlite")
        if not Path(sqlite_url).exists():
            print("  building the SQLite database (4 commits of 250,000 values)")
            build_million(sqlite_url)
        bench_query("sqlite", sqlite_url, repeat)
        if args.pg:
            url = pg_schema(args.pg)
            try:
                print("  building the PostgreSQL database (4 commits of 250,000 values)")
                build_million(url)
                bench_query("postgresql", url, repeat)
            finally:
                drop_pg_schema(url)
    print(f"load average at the end: {_load()}")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    main()
