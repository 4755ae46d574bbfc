"""The back-end fixture: PostgreSQL cases skip locally without a server but fail under CI."""

from __future__ import annotations

import pytest

from .conftest import PG_ENV, _pg_base


def test_missing_server_fails_under_ci(monkeypatch):
    monkeypatch.delenv(PG_ENV, raising=False)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI is set but AERODB_TEST_PG_URL is not"):
        _pg_base()
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="set AERODB_TEST_PG_URL"):
        _pg_base()
    monkeypatch.setenv(PG_ENV, "postgresql://u@/db")
    assert _pg_base() == "postgresql://u@/db"
