"""Export the database (as of a commit) to CSV, JSON or DAVE-ML; each reads back as equal records.

The exported file names the commit it was taken from (a CSV comment, the JSON
``as_of`` object, the DAVE-ML ``fileVersion`` and modification records).
Re-ingesting an export into the same database makes no commit; into an empty one
it gives a database whose query equals the original's (the commit ids differ:
they include author and time).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from aerodb.db.dialect import redact
from aerodb.db.io.csv_records import write_csv
from aerodb.db.io.daveml import write_daveml
from aerodb.db.io.json_records import write_json
from aerodb.db.query import query
from aerodb.db.records import (
    CONDITION_FIELDS,
    CONFIGURATION_FIELDS,
    SOURCE_FIELDS,
    VALUE_FIELDS,
    CoefficientRecord,
    Condition,
    Configuration,
    InputFile,
    Provenance,
    Source,
)
from aerodb.db.store import Commit, Database, format_time, open_db
from aerodb.errors import DatabaseError

__all__ = ["FORMATS", "ExportResult", "export", "records_from_frame"]

FORMATS = ("csv", "json", "daveml")


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote."""

    path: str
    format: str
    n_values: int
    n_tables: int
    commit: Commit


def _none(x: Any) -> Any:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return None
    return x


def records_from_frame(df: pd.DataFrame) -> list[CoefficientRecord]:
    """Turn the rows of a :func:`~aerodb.db.query.query` DataFrame back into records."""
    out = []
    for r in df.to_dict("records"):
        r = {k: _none(v) for k, v in r.items()}
        prov = Provenance(
            r["software"] or "",
            r["parameters"] or "{}",
            tuple(InputFile(p, s) for p, s in (r["inputs"] or ())),
        )
        out.append(
            CoefficientRecord(
                configuration=Configuration(**{f: r[f] for f in CONFIGURATION_FIELDS}),
                condition=Condition(**{f: r[f] for f in CONDITION_FIELDS}),
                source=Source(r["source_kind"], *(r[f] for f in SOURCE_FIELDS[1:])),
                provenance=prov,
                **{f: r[f] for f in VALUE_FIELDS},
            )
        )
    return out


def export(
    db: Database | str,
    fmt: str,
    path: str | Path,
    *,
    as_of: Any = None,
    **filters: Any,
) -> ExportResult:
    """Write the values as of ``as_of`` (default HEAD) to ``path``.

    Parameters
    ----------
    db : Database or str
    fmt : {"csv", "json", "daveml"}
    path : path
    as_of : reference, optional
    **filters
        The filters of :func:`~aerodb.db.query.query`.

    Raises
    ------
    DatabaseError
        For an unknown format, or when no value matches (nothing is written).
    """
    if fmt not in FORMATS:
        raise DatabaseError(f"unknown export format {fmt!r}; expected one of {', '.join(FORMATS)}")
    database = db if isinstance(db, Database) else open_db(str(db))
    try:
        commit = database.resolve("HEAD" if as_of is None else as_of)
        df = query(database, as_of=commit, **filters)
        history = [c.as_dict() for c in database.commits() if c.seq <= commit.seq]
        url = redact(database.url)
    finally:
        if database is not db:
            database.close()
    if df.empty:
        raise DatabaseError(f"no values match as of {commit.short}: nothing exported")
    records = records_from_frame(df)
    extra = [{"db_key": k, "db_commit": c} for k, c in zip(df["key"], df["commit"], strict=True)]
    now = format_time(datetime.now(UTC))
    as_of_meta = {
        "commit": commit.id,
        "committed_at": commit.committed_at,
        "message": commit.message,
    }
    n_tables = 0
    if fmt == "csv":
        write_csv(
            records,
            path,
            comments=[
                f"aerodb export of {url} as of commit {commit.id} ({commit.committed_at})",
                f"commit message: {commit.message}",
                f"{len(records)} values; exported {now}; angles in radians, SI units",
            ],
            extra=extra,
        )
    elif fmt == "json":
        write_json(
            records,
            path,
            meta={"as_of": as_of_meta, "exported_at": now, "database": url},
            extra=extra,
        )
    else:
        n_tables = write_daveml(
            records, path, name=f"aerodb export of {url}", version=commit.id, history=history
        )
    return ExportResult(str(path), fmt, len(records), n_tables, commit)
