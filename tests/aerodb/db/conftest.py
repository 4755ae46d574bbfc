"""Fixtures of the database tests: one empty database per test, on SQLite and on PostgreSQL.

The PostgreSQL server comes from ``AERODB_TEST_PG_URL`` (``.ci/run`` starts a
throw-away one and exports it).  Each test gets its own schema in that database
(through libpq's ``options=-c search_path=...``), so tests run in parallel and
leave nothing behind.  Without the variable the PostgreSQL cases are skipped
locally, and *fail* under CI (``CI`` set to anything non-empty: the rule of
``tests/conftest.py``), so the back end can never go untested.
"""

from __future__ import annotations

import math
import os
import urllib.parse
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

from aerodb.db.records import CoefficientRecord, Condition, Configuration, Provenance, Source
from aerodb.db.store import Database, open_db
from aerodb.db.vocabulary import canonical_coefficient
from tests.conftest import missing_service

PG_ENV = "AERODB_TEST_PG_URL"
BACKENDS = [
    pytest.param("sqlite", id="sqlite"),
    pytest.param("postgresql", id="postgresql", marks=pytest.mark.postgres),
]


def _pg_base() -> str:
    url = os.environ.get(PG_ENV, "").strip()
    if not url:
        # the suite's one rule (tests/conftest.py): any non-empty CI makes this a failure
        missing_service(
            f"{PG_ENV} is not",
            f"set {PG_ENV} to a PostgreSQL URL to run the PostgreSQL cases "
            "(.ci/run starts a throw-away server)",
        )
    return url


def _with_schema(url: str, schema: str) -> str:
    sep = "&" if "?" in url else "?"
    return f"{url}{sep}options={urllib.parse.quote(f'-c search_path={schema}')}"


@pytest.fixture(scope="session")
def _pg_schemas() -> Iterator[list[str]]:
    """Schemas made by this test session, dropped at its end in batches of 20 (one statement
    for all of a long single-process run can exceed max_locks_per_transaction)."""
    made: list[str] = []
    yield made
    if made:
        import psycopg

        with psycopg.connect(_pg_base(), autocommit=True) as conn:
            for k in range(0, len(made), 20):
                conn.execute(f"DROP SCHEMA {', '.join(made[k:k + 20])} CASCADE")


def _new_pg_schema(made: list[str]) -> str:
    import psycopg

    base = _pg_base()
    schema = f"t_{uuid.uuid4().hex[:16]}"
    with psycopg.connect(base, autocommit=True) as conn:
        conn.execute(f"CREATE SCHEMA {schema}")
    made.append(schema)
    return _with_schema(base, schema)


@pytest.fixture
def pg_schema_url(_pg_schemas: list[str]) -> str:
    """A PostgreSQL URL whose search path is a fresh, empty schema."""
    return _new_pg_schema(_pg_schemas)


@pytest.fixture(params=BACKENDS)
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """URL of an empty, not yet initialised database, for each back end."""
    if request.param == "sqlite":
        return str(tmp_path / "aero.sqlite")
    return request.getfixturevalue("pg_schema_url")


@pytest.fixture
def new_db_url(db_url: str, tmp_path: Path, _pg_schemas: list[str]):
    """Factory of further empty database URLs on the back end of ``db_url``."""
    count = iter(range(1, 1000))

    def make() -> str:
        if db_url.startswith("postgresql"):
            return _new_pg_schema(_pg_schemas)
        return str(tmp_path / f"other{next(count)}.sqlite")

    return make


@pytest.fixture
def db(db_url: str) -> Iterator[Database]:
    """An initialised, empty database on each back end."""
    database = open_db(db_url, create=True)
    try:
        yield database
    finally:
        database.close()


def make_record(
    coefficient: str = "CNα",
    value: float = 7.0,
    *,
    mach: float = 2.0,
    model: str = "DREV-ISL",
    variant: str = "reference",
    kind: str = "cfd",
    test_number: str = "",
    alpha_deg: float | None = None,
    **kw: object,
) -> CoefficientRecord:
    """A valid record with the conventions its coefficient needs; ``kw`` overrides fields."""
    coef = canonical_coefficient(coefficient)
    fields: dict[str, object] = {
        "unit": "1" if coef.kind == "static" else "1/rad",
        "ref_area_m2": math.pi * 0.04**2 / 4,
        "grade": "computed",
        "ref_length_m": 0.04,
    }
    if coef.moment:
        fields.update(moment_ref="cg", moment_ref_x_m=0.105, moment_ref_datum="base")
    if coef.kind == "rate":
        fields["normalisation"] = "qd/V"
    fields.update(kw)
    cond = fields.pop("condition", None) or Condition(
        mach, alpha_rad=None if alpha_deg is None else math.radians(alpha_deg)
    )
    src = fields.pop("source", None) or Source(kind, program="test", test_number=test_number)
    cfg = fields.pop("configuration", None) or Configuration(model, variant, 0.105, "base")
    return CoefficientRecord(cfg, cond, src, coefficient, value, **fields)  # type: ignore[arg-type]


@pytest.fixture
def record():
    """The :func:`make_record` factory."""
    return make_record


@pytest.fixture
def provenance() -> Provenance:
    """A provenance with one input file."""
    return Provenance(
        "aerodb 0.1.0", {"window_s": [0.02, 0.4]}, ({"path": "t.csv", "sha256": "ab" * 32},)
    )
