"""File formats of the coefficient database, one module each.

========================  =====================================  ==================
module                    format                                  direction
========================  =====================================  ==================
:mod:`.csv_records`       flat CSV, one value per line            read, write
:mod:`.toml_tables`       TOML reference tables (+ regression)    read
:mod:`.json_records`      ``aerodb.records`` JSON                 read, write
:mod:`.daveml`            DAVE-ML gridded tables + checkData      read, write
:mod:`.identify_json`     ``aerodb identify --json`` results      read (adapter)
========================  =====================================  ==================

:func:`read_records` picks the reader by file suffix.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ...errors import RecordFileError
from ..records import CoefficientRecord
from .csv_records import read_csv, write_csv
from .daveml import read_daveml, verify_checkdata, write_daveml
from .identify_json import records_from_identify
from .json_records import read_json, write_json
from .toml_tables import ReferenceTable, read_toml

__all__ = [
    "READERS",
    "ReferenceTable",
    "read_csv",
    "read_daveml",
    "read_json",
    "read_records",
    "read_toml",
    "records_from_identify",
    "verify_checkdata",
    "write_csv",
    "write_daveml",
    "write_json",
]

READERS: dict[str, Callable[[Path], list[CoefficientRecord]]] = {
    ".csv": read_csv,
    ".toml": lambda p: list(read_toml(p).records),
    ".json": read_json,
    ".dml": read_daveml,
    ".xml": read_daveml,
}
"""Reader per file suffix (lower case)."""


def read_records(path: str | Path) -> list[CoefficientRecord]:
    """Read the records of a file, by its suffix (see :data:`READERS`).

    Raises
    ------
    RecordFileError
        For a missing file or an unknown suffix, and whatever the reader raises.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordFileError(path, "no such file")
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise RecordFileError(
            path, f"unknown file type {path.suffix!r}; expected one of {', '.join(sorted(READERS))}"
        )
    return reader(path)
