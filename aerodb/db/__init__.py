"""The versioned aerodynamic coefficient database.

SQLite by default, PostgreSQL through a URL; one code path (:mod:`.dialect` is
the only back-end-specific module).  The pieces:

* :mod:`.vocabulary` -- coefficient names, units, normalisations, kinds;
* :mod:`.records` -- :class:`CoefficientRecord` and its parts, the canonical record;
* :mod:`.schema` -- tables and migrations; :mod:`.store` -- commits, refs, tags,
  revert, integrity check;
* :mod:`.ingest`, :mod:`.query` (query, history, diff), :mod:`.export`,
  :mod:`.regress`;
* :mod:`.io` -- file formats (CSV, TOML, JSON, DAVE-ML, identification results);
* :mod:`.cli` -- the ``aerodb`` subcommands.

The names below are imported on first use (the writer path needs only the
standard library; pandas and scipy cost a second a subprocess should not pay).
The functions :func:`~aerodb.db.query.query`, :func:`~aerodb.db.export.export`
and :func:`~aerodb.db.regress.regress` share their module's name, so they are
imported from their modules.

Example
-------
>>> from aerodb.db import open_db, ingest_records              # doctest: +SKIP
>>> from aerodb.db.query import query
>>> from aerodb.db.io import read_records
>>> with open_db("study.sqlite", create=True) as db:
...     ingest_records(db, read_records("table2.toml"), message="Table 2")
...     db.tag("paper-v1")
...     query(db, coefficient="Cmα", configuration="DREV-ISL", as_of="paper-v1")
"""

from importlib import import_module
from typing import Any

# Public names and their modules, imported on first use (see the docstring).
_EXPORTS = {
    "CoefficientRecord": "records",
    "Condition": "records",
    "Configuration": "records",
    "InputFile": "records",
    "Provenance": "records",
    "Source": "records",
    "record_from_row": "records",
    "record_to_row": "records",
    "Commit": "store",
    "Database": "store",
    "Tag": "store",
    "open_db": "store",
    "IngestResult": "ingest",
    "ingest_records": "ingest",
    "retract_records": "ingest",
    "DiffResult": "query",
    "diff": "query",
    "history": "query",
    "QUERY_COLUMNS": "query",
    "ExportResult": "export",
    "records_from_frame": "export",
    "RegressionReport": "regress",
}


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


__all__ = [
    "CoefficientRecord",
    "Commit",
    "Condition",
    "Configuration",
    "Database",
    "DiffResult",
    "ExportResult",
    "IngestResult",
    "InputFile",
    "Provenance",
    "RegressionReport",
    "Source",
    "Tag",
    "QUERY_COLUMNS",
    "diff",
    "history",
    "ingest_records",
    "open_db",
    "record_from_row",
    "record_to_row",
    "records_from_frame",
    "retract_records",
]
