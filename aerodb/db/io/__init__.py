"""File formats of the coefficient database, one module each.

========================  =====================================  ==================
module                    format                                  direction
========================  =====================================  ==================
:mod:`.csv_records`       flat CSV, one value per line            read, write
:mod:`.toml_tables`       TOML reference tables (+ regression)    read
:mod:`.json_records`      ``aerodb.records`` JSON                 read, write
:mod:`.daveml`            DAVE-ML gridded tables + checkData      read, write
:mod:`.identify_json`     ``aerodb identify --json`` results      read (adapter)
:mod:`.sweep_json`        ``cfd-postproc sweep --json`` results   read (adapter)
========================  =====================================  ==================

:data:`FORMATS` is the registry (name, files, reader, extensions);
:func:`read_records` picks the reader by file suffix and, for JSON, by content:
an ``aerodb.records`` document, a CFD sweep (self-describing) or an
identification result (which needs the configuration it was measured on:
``identify=`` the keyword arguments of :func:`records_from_identify`).

Inputs: one policy for every reader
-----------------------------------
* Text is UTF-8 (a byte-order mark is dropped); any other encoding is a
  :class:`~aerodb.errors.RecordFileError` naming the byte offset and the line
  (:mod:`aerodb._text`).
* "Not given" is only an absent key (TOML, JSON) or an empty cell (CSV; ``""``
  in a TOML ``[[series]]`` array).
* ``nan``, ``inf`` (and JSON's ``NaN``/``Infinity``) in a numeric field are an
  error naming the file, the entry (line, ``records[i]``, ``[[value]] #n``) and
  the field; never "not given" and never a stored number.
* The attitude tables the identification reads (Parquet, CSV;
  :func:`aerodb.stereo.attitude.table.read_table`) are the one place where NaN
  has a meaning: an angle of a frame without a pose.  Such rows are skipped and
  counted; a non-finite time is an error.

Outputs: control characters (other than tab and newline in free text) are
escaped in CSV, JSON and DAVE-ML exports, so that what is written reads back.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aerodb.db.io._text import load_json
from aerodb.db.io.csv_records import read_csv, write_csv
from aerodb.db.io.daveml import read_daveml, verify_checkdata, write_daveml
from aerodb.db.io.identify_json import records_from_identify
from aerodb.db.io.json_records import FORMAT as RECORDS_FORMAT
from aerodb.db.io.json_records import read_json, write_json
from aerodb.db.io.sweep_json import is_sweep_document, records_from_sweep
from aerodb.db.io.toml_tables import ReferenceTable, read_toml
from aerodb.db.records import CoefficientRecord
from aerodb.errors import RecordFileError

__all__ = [
    "FORMATS",
    "record_format",
    "RecordFormat",
    "ReferenceTable",
    "read_csv",
    "read_daveml",
    "read_json",
    "read_records",
    "read_toml",
    "records_from_identify",
    "records_from_sweep",
    "verify_checkdata",
    "write_csv",
    "write_daveml",
    "write_json",
]

@dataclass(frozen=True)
class RecordFormat:
    """One entry of the registry of record files (the style of :mod:`cfd_postproc.io`).

    Attributes
    ----------
    name : str
        Format name (``aerodb export --format``).
    description : str
        Which files, one line.
    reader : str
        ``"module:function"`` inside :mod:`aerodb.db.io`; the function takes a
        path and returns a list of :class:`~aerodb.db.records.CoefficientRecord`
        (or a :class:`ReferenceTable`, whose records are taken).
    extensions : tuple of str
        File-name endings (lower case) that select the format.
    """

    name: str
    description: str
    reader: str
    extensions: tuple[str, ...]

    def load(self) -> Callable[[Path], Any]:
        """The reader function."""
        mod, func = self.reader.split(":")
        return getattr(importlib.import_module(f"{__name__}.{mod}"), func)


FORMATS: tuple[RecordFormat, ...] = (
    RecordFormat("csv", "flat CSV, one value per line", "csv_records:read_csv", (".csv",)),
    RecordFormat("toml", "TOML reference tables", "toml_tables:read_toml", (".toml",)),
    RecordFormat("json", "aerodb.records JSON", "json_records:read_json", (".json",)),
    RecordFormat(
        "daveml", "DAVE-ML (AIAA S-119) gridded tables", "daveml:read_daveml",
        (".daveml", ".dml", ".xml"),
    ),
)
"""The registered record formats: what ``aerodb ingest`` reads and ``export`` writes."""



def record_format(path: str | Path) -> RecordFormat:
    """The registered format of a file, by its suffix.

    Raises
    ------
    RecordFileError
        An unknown suffix; the message lists the known ones.
    """
    ext = Path(path).suffix.lower()
    for fmt in FORMATS:
        if ext in fmt.extensions:
            return fmt
    known = ", ".join(e for f in FORMATS for e in f.extensions)
    raise RecordFileError(path, f"unknown file type {Path(path).suffix!r}; expected one of {known}")


def read_records(
    path: str | Path, *, identify: Mapping[str, Any] | None = None
) -> list[CoefficientRecord]:
    """Read the records of a file, by its suffix (see :data:`FORMATS`) and JSON content.

    Parameters
    ----------
    path : path
        CSV, TOML, JSON or DAVE-ML file.  A JSON file is an ``aerodb.records``
        document, a ``cfd-postproc sweep --json`` result or an ``aerodb identify
        --json`` result.
    identify : mapping, optional
        Keyword arguments of :func:`records_from_identify` (at least
        ``configuration``) for identification results, which do not say which
        model and variant they were measured on.

    Raises
    ------
    RecordFileError
        For a missing file, an unknown suffix, an identification result
        without ``identify``, and whatever the reader raises.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordFileError(path, "no such file")
    if path.suffix.lower() == ".json":
        doc = load_json(path)
        if isinstance(doc, dict) and doc.get("format") != RECORDS_FORMAT:
            if is_sweep_document(doc):
                return records_from_sweep(path)
            if "tests" in doc or "pooled" in doc:
                if identify is None:
                    raise RecordFileError(
                        path,
                        "an identification result does not say which model and variant "
                        "it was measured on",
                        hint="give them: aerodb ingest --case CASE_DIR [--variant V], "
                        "or --model NAME --variant V",
                    )
                return records_from_identify(path, **identify)
    out = record_format(path).load()(path)
    return list(out.records) if isinstance(out, ReferenceTable) else out
