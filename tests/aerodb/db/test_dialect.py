"""Database URLs and back-end selection."""

from __future__ import annotations

import sys

import pytest

from aerodb.db.dialect import PostgresDialect, SQLiteDialect, parse_url, redact
from aerodb.db.store import open_db
from aerodb.errors import DatabaseConnectionError


@pytest.mark.parametrize(
    ("url", "dialect", "target"),
    [
        ("aerodb.sqlite", SQLiteDialect, "aerodb.sqlite"),
        ("sqlite:///rel/a.db", SQLiteDialect, "rel/a.db"),
        ("sqlite:////abs/a.db", SQLiteDialect, "/abs/a.db"),
        ("postgresql://me@host/aero", PostgresDialect, "postgresql://me@host/aero"),
        ("postgres://me@/aero?host=/tmp/s", PostgresDialect, "postgres://me@/aero?host=/tmp/s"),
    ],
)
def test_parse_url(url, dialect, target):
    d, t = parse_url(url)
    assert isinstance(d, dialect) and t == target


def test_unsupported_scheme_and_redaction():
    with pytest.raises(
        DatabaseConnectionError, match="unsupported database URL 'mysql://u:\\*\\*\\*@h/d'"
    ):
        parse_url("mysql://u:secret@h/d")
    assert redact("postgresql://me:pw@host/db") == "postgresql://me:***@host/db"
    assert redact("postgresql://me@host/db") == "postgresql://me@host/db"


def test_unreachable_server_and_missing_driver(monkeypatch, tmp_path):
    with pytest.raises(
        DatabaseConnectionError, match=r"cannot connect to postgresql://me:\*\*\*@/x"
    ):
        open_db(f"postgresql://me:pw@/x?host={tmp_path}", timeout_s=1)
    monkeypatch.setitem(sys.modules, "psycopg", None)
    with pytest.raises(DatabaseConnectionError, match=r"pip install 'aerodb\[postgres\]'"):
        open_db("postgresql://me@/x")


def test_in_memory_sqlite_is_refused():
    with pytest.raises(DatabaseConnectionError, match="in-memory"):
        open_db(":memory:", create=True)
