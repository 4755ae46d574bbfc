"""The current_values view: what a SQL client sees is what `query` gives as of HEAD."""

from __future__ import annotations

import pytest

from aerodb.db import ingest_records
from aerodb.db.query import query
from aerodb.db.store import open_db


def test_the_view_holds_exactly_the_current_values(db_url, record):
    with open_db(db_url, create=True) as db:
        ingest_records(db, [record("CNα", 7.0), record("CX0", 0.5, unit="1")], message="one")
        ingest_records(db, [record("CNα", 7.2)], message="a changed CNα")
        rows = db.execute("SELECT coefficient, value, model, source_kind, message "
                          "FROM current_values ORDER BY coefficient").fetchall()
    assert [(r[0], r[1]) for r in rows] == [("CNα", pytest.approx(7.2)), ("CX0", 0.5)]
    assert rows[0][4] == "a changed CNα" and rows[1][4] == "one"  # the commit that added it
    df = query(db_url)
    assert sorted(zip(df["coefficient"], df["value"], strict=True)) == sorted(
        (r[0], r[1]) for r in rows
    )
    assert {r[2] for r in rows} == set(df["model"]) and {r[3] for r in rows} == {"cfd"}
