"""Read an attitude table (CSV or Parquet) into an :class:`~.record.AttitudeRecord`.

The table of the tracking step (:mod:`aerodb.stereo.attitude.table`) has the
columns ``frame, t_s, roll_deg, pitch_deg, yaw_deg, …, alpha_deg, beta_deg,
…``; this reader needs only ``t_s`` and ``alpha_deg`` (a hand-made or
other tool's table works too) and uses ``beta_deg`` when it is there.  Other
columns are ignored.  Rows with NaN in a used column are skipped and counted
(:meth:`~.record.AttitudeRecord.from_arrays`).  The JSON metadata the
tracking step stores in a Parquet schema (conventions, recordings,
calibration) is kept in :attr:`~.record.AttitudeRecord.metadata`, so it
reaches the provenance of the result.
"""

from __future__ import annotations

import hashlib
import json
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from aerodb.errors import IdentificationError, InputFileError
from aerodb.identify.attitude_record import AttitudeRecord
from aerodb.stereo.attitude.table import METADATA_KEY

__all__ = ["read_attitude", "sha256_of"]

REQUIRED = ("t_s", "alpha_deg")


def sha256_of(path: str | PathLike[str]) -> str:
    """SHA-256 hex digest of a file, read in chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_attitude(path: str | PathLike[str], *, use_beta: bool = True) -> AttitudeRecord:
    """Read ``t_s``, ``alpha_deg`` and (if present and ``use_beta``) ``beta_deg``.

    Parameters
    ----------
    path : path-like
        ``.csv`` or ``.parquet`` (``.pq``) file.
    use_beta : bool
        Read ``beta_deg`` too when the table has it.

    Returns
    -------
    AttitudeRecord

    Raises
    ------
    InputFileError
        Missing file, unknown suffix, unreadable table, missing or non-numeric column.
    IdentificationError
        Time not strictly increasing, nothing usable.
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "no such file", hint="give the attitude table of the test")
    suffix = path.suffix.lower()
    metadata: dict = {}
    try:
        if suffix == ".csv":
            df = pd.read_csv(path)
        elif suffix in (".parquet", ".pq"):
            import pyarrow.parquet as pq

            arrow = pq.read_table(path)
            raw = (arrow.schema.metadata or {}).get(METADATA_KEY)
            if raw:
                metadata = json.loads(raw.decode("utf-8"))
            df = arrow.to_pandas()
        else:
            raise InputFileError(
                path, f"unknown table format {suffix!r}", hint="use .csv or .parquet"
            )
    except InputFileError:
        raise
    except Exception as exc:  # pandas/pyarrow raise many types for a broken file
        raise InputFileError(path, f"cannot read the table: {exc}") from exc
    columns = [str(c).strip() for c in df.columns]
    df.columns = columns
    missing = [c for c in REQUIRED if c not in columns]
    if missing:
        raise InputFileError(
            path,
            f"missing column(s) {', '.join(missing)}; found {', '.join(columns[:12])}",
            hint="the attitude table needs t_s [s] and alpha_deg [deg] (beta_deg optional)",
        )
    use = [*REQUIRED, *(["beta_deg"] if use_beta and "beta_deg" in columns else [])]
    if "beta_deg" in use and df["beta_deg"].isna().all():
        use.remove("beta_deg")  # an empty sideslip column: a pitch-only table
    data = {}
    for name in use:
        col = pd.to_numeric(df[name], errors="coerce")
        text_bad = col.isna() & df[name].notna()
        if text_bad.any():
            row = int(np.flatnonzero(text_bad.to_numpy())[0])
            line = row + 2 if suffix == ".csv" else None
            raise InputFileError(
                path,
                f"column {name!r} has a non-numeric value {df[name].iloc[row]!r} "
                f"(data row {row + 1})",
                line=line,
                hint="write NaN or leave the cell empty for a missing sample",
            )
        data[name] = col.to_numpy(float)
    try:
        return AttitudeRecord.from_arrays(
            data["t_s"],
            data["alpha_deg"],
            data.get("beta_deg"),
            source=str(path),
            sha256=sha256_of(path),
            metadata=metadata,
        )
    except IdentificationError:
        raise
