"""Issue 20: the bulk ingest writes exactly what the row-by-row ingest wrote.

* The same records give the same commit ids, counts, dimension rows and value
  versions as the code before the bulk path (``bulk_ingest_ids.json``, recorded by
  that code: see :mod:`.bulk_ingest_data`), on both back ends.
* A re-ingest makes no commit; a second ingest into a database that already holds
  some of the dimension rows and values writes only what is new.
* The indexes are there after a bulk commit (and after one that failed half-way),
  and a failed bulk write leaves the previous commit.
"""

from __future__ import annotations

import json

import pytest

from aerodb.db.ingest import ingest_records
from aerodb.db.query import query
from aerodb.db.store import open_db
from aerodb.errors import DatabaseError

from .bulk_ingest_data import FIXTURE, bulk_records, fixed_clock, make_history, varied_records


def test_commit_ids_are_those_of_the_code_before_the_bulk_path(db_url, monkeypatch):
    expected = json.loads(FIXTURE.read_text())
    with fixed_clock(monkeypatch):
        got = make_history(db_url)
    assert got["commits"] == expected["commits"]
    assert got["content"] == expected["content"]
    with open_db(db_url) as db:
        assert db.verify(deep=True) == 5


def _indexes(db) -> set[str]:
    if db.dialect.name == "sqlite":
        rows = db.execute(
            "SELECT name FROM sqlite_master WHERE type = 'index' AND tbl_name = ?",
            ("coefficient_values",),
        ).fetchall()
    else:
        rows = db.execute(
            "SELECT indexname FROM pg_indexes WHERE schemaname = current_schema() "
            "AND tablename = ?",
            ("coefficient_values",),
        ).fetchall()
    return {r[0] for r in rows if not r[0].startswith(("sqlite_autoindex", "coefficient_values_"))}


VALUE_INDEXES = {"values_current", "values_coef", "values_added", "values_removed"}


def test_bulk_commit_keeps_the_indexes_and_reads_back(db):
    recs = bulk_records(1, n_cfg=2, n_mach=20, n_alpha=20)  # 4,000 values
    res = ingest_records(db, recs, message="bulk")
    assert res.created and res.n_added == 4000
    assert VALUE_INDEXES <= _indexes(db)
    again = ingest_records(db, recs, message="again")
    assert not again.created and again.n_unchanged == 4000
    df = query(db, coefficient="Cm", configuration="M01")
    assert len(df) == 20 * 20
    mine = {(r.condition.mach, r.condition.alpha_rad): r.value for r in recs}
    for mach, alpha, value in zip(df["mach"], df["alpha_rad"], df["value"], strict=True):
        assert (mach, alpha) in mine
    db.verify(deep=True)


def test_second_ingest_writes_only_what_is_new(db):
    ingest_records(db, bulk_records(1, n_cfg=1, n_mach=10, n_alpha=10), message="one")
    n_dims = {
        t: db.execute(f"SELECT count(*) FROM {t}").fetchone()[0]
        for t in ("configurations", "conditions", "sources", "provenance", "provenance_inputs")
    }
    recs = bulk_records(2, n_cfg=2, n_mach=10, n_alpha=10) + varied_records()
    res = ingest_records(db, recs, message="two")
    assert (res.n_added, res.n_changed) == (500 + 16, 500)
    counts = {
        t: db.execute(f"SELECT count(*) FROM {t}").fetchone()[0]
        for t in ("configurations", "conditions", "sources", "provenance", "provenance_inputs")
    }
    assert counts["configurations"] == n_dims["configurations"] + 3  # M01, cavity, reference
    assert counts["provenance"] == 2 and counts["provenance_inputs"] == 2
    db.verify(deep=True)


def test_failed_bulk_write_leaves_the_previous_commit(db, monkeypatch):
    first = ingest_records(db, bulk_records(1, n_cfg=1, n_mach=10, n_alpha=10), message="one")
    recs = bulk_records(2, n_cfg=2, n_mach=20, n_alpha=20)
    dialect = type(db.dialect)
    real = dialect.commit

    def broken(self, conn):
        raise DatabaseError("the commit failed")

    monkeypatch.setattr(dialect, "commit", broken)
    with pytest.raises(DatabaseError, match="the commit failed"):
        ingest_records(db, recs, message="two")
    monkeypatch.setattr(dialect, "commit", real)
    assert db.head() == first.commit
    assert db.execute("SELECT count(*) FROM coefficient_values").fetchone()[0] == 500
    assert VALUE_INDEXES <= _indexes(db)
    db.verify(deep=True)
    res = ingest_records(db, recs, message="two")
    assert res.n_added == 3500 and res.n_changed == 500
    db.verify(deep=True)
