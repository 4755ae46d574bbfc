"""Attitude tables on disk: Parquet (with the conventions as metadata) and CSV.

The table is the one of :func:`aerodb.stereo.attitude.pose.attitude_table` (columns
:data:`~aerodb.stereo.attitude.pose.ATTITUDE_COLUMNS`).  The format follows the
suffix: ``.parquet``/``.pq`` or ``.csv``.

* Parquet (through pyarrow) keeps the dtypes exactly and stores
  ``DataFrame.attrs`` (the conventions of :data:`~aerodb.stereo.attitude.pose.CONVENTIONS`
  and anything the caller adds: source recordings, layout, calibration) as
  JSON under the schema-metadata key ``aerodb.attitude``.
* CSV is for interchange (spreadsheets, other tools): a header line and one
  line per frame, floats written with 17 significant digits so that they read
  back bit-exactly; it carries no metadata.

Writes are atomic (a temporary file renamed into place).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from aerodb.errors import InputFileError
from aerodb.stereo.attitude.pose import check_attitude_table

__all__ = ["METADATA_KEY", "read_attitude", "write_attitude"]

METADATA_KEY = b"aerodb.attitude"
"""Parquet schema-metadata key of the table's attrs (JSON)."""

_PARQUET = (".parquet", ".pq")

# pandas 3 parses CSV floats exactly by default (and deprecates the option); 2.x needs it
_CSV_EXACT: dict[str, str] = (
    {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
)


def _format(path: Path) -> str:
    ext = path.suffix.lower()
    if ext in _PARQUET:
        return "parquet"
    if ext == ".csv":
        return "csv"
    raise InputFileError(
        path,
        f"unknown attitude-table format {ext or '(no extension)'!r}",
        hint="use .parquet (or .pq) or .csv",
    )


def write_attitude(
    table: pd.DataFrame,
    path: str | os.PathLike[str],
    *,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write an attitude table as Parquet or CSV (by the suffix of ``path``).

    Parameters
    ----------
    table : pandas.DataFrame
        An attitude table (checked with :func:`~aerodb.stereo.attitude.pose.check_attitude_table`).
    path : path-like
        ``.parquet``/``.pq`` or ``.csv``.
    metadata : mapping, optional
        JSON-serialisable entries added to ``table.attrs`` in the Parquet metadata.

    Returns
    -------
    Path
    """
    p = Path(path)
    fmt = _format(p)
    checked = check_attitude_table(table, str(p))
    attrs = {**table.attrs, **(metadata or {})}
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    os.close(fd)
    try:
        if fmt == "parquet":
            arrow = pa.Table.from_pandas(checked, preserve_index=False)
            meta = dict(arrow.schema.metadata or {})
            meta[METADATA_KEY] = json.dumps(attrs, default=str).encode("utf-8")
            pq.write_table(arrow.replace_schema_metadata(meta), tmp)
        else:
            checked.to_csv(tmp, index=False, float_format="%.17g")
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def read_attitude(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read an attitude table written by :func:`write_attitude` (or by hand, same columns).

    Returns
    -------
    pandas.DataFrame
        The attitude columns first, in order; ``attrs`` from the Parquet metadata.

    Raises
    ------
    InputFileError
        Missing file, a file that does not parse, or missing/non-numeric columns.
    """
    p = Path(path)
    fmt = _format(p)
    if not p.is_file():
        raise InputFileError(p, "attitude table not found")
    attrs: dict[str, Any] = {}
    try:
        if fmt == "parquet":
            arrow = pq.read_table(p)
            raw = (arrow.schema.metadata or {}).get(METADATA_KEY)
            if raw:
                attrs = json.loads(raw.decode("utf-8"))
            table = arrow.to_pandas()
        else:
            table = pd.read_csv(p, **_CSV_EXACT)
    except (pa.ArrowException, OSError, ValueError, UnicodeDecodeError) as exc:
        raise InputFileError(p, f"cannot read the attitude table: {exc}") from exc
    out = check_attitude_table(table, str(p))
    out.attrs.update(attrs)
    return out
