"""The attitude table of a test as an :class:`~aerodb.identify.attitude_record.AttitudeRecord`.

The table of the tracking step (:mod:`aerodb.stereo.attitude.table`) has the
columns ``frame, t_s, roll_deg, pitch_deg, yaw_deg, …, alpha_deg, beta_deg,
…``; the identification needs only ``t_s`` and ``alpha_deg`` (a hand-made or
other tool's table works too) and uses ``beta_deg`` when it is there.  Other
columns are ignored.  Rows with NaN in a used column are skipped and counted
(:meth:`~aerodb.identify.attitude_record.AttitudeRecord.from_arrays`).

* :func:`attitude_record` takes a table in memory (what the workflow hands
  over from tracking, without a file in between);
* :func:`read_attitude_record` reads a file through the one table reader,
  :func:`aerodb.stereo.attitude.table.read_table`, and records its SHA-256.

The JSON metadata the tracking step stores with a table (conventions,
recordings, calibration; ``DataFrame.attrs``) is kept in
:attr:`~aerodb.identify.attitude_record.AttitudeRecord.metadata`, so it reaches
the provenance of the result.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from aerodb.errors import InputFileError
from aerodb.identify.attitude_record import AttitudeRecord
from aerodb.stereo.attitude.table import check_times, read_table
from cfd_postproc.digest import sha256_file

__all__ = ["REQUIRED", "attitude_record", "read_attitude_record"]

REQUIRED = ("t_s", "alpha_deg")
"""Columns the identification needs: time [s] and angle of attack [deg]."""


def attitude_record(
    table: pd.DataFrame,
    *,
    use_beta: bool = True,
    source: str | None = None,
    sha256: str | None = None,
    csv_lines: bool = False,
) -> AttitudeRecord:
    """The ``t_s``, ``alpha_deg`` and (if present and ``use_beta``) ``beta_deg`` of a table.

    Parameters
    ----------
    table : pandas.DataFrame
        An attitude table; ``attrs`` become the record's metadata.
    use_beta : bool
        Use ``beta_deg`` too when the table has it (and it is not all NaN).
    source, sha256 : str, optional
        Where the table came from and the digest of its file (provenance).
    csv_lines : bool
        The table was read from CSV: errors name the file's line (data row + 1).

    Raises
    ------
    InputFileError
        A missing or non-numeric column (named, with the row).
    IdentificationError
        Time not strictly increasing, nothing usable.
    """
    columns = [str(c).strip() for c in table.columns]
    missing = [c for c in REQUIRED if c not in columns]
    if missing:
        raise InputFileError(
            source,
            f"missing column(s) {', '.join(missing)}; found {', '.join(columns[:12])}",
            hint="the attitude table needs t_s [s] and alpha_deg [deg] (beta_deg optional)",
        )
    df = table.set_axis(columns, axis=1)
    check_times(source, df, csv_lines=csv_lines)  # also for a table handed over in memory
    use = [*REQUIRED, *(["beta_deg"] if use_beta and "beta_deg" in columns else [])]
    if "beta_deg" in use and df["beta_deg"].isna().all():
        use.remove("beta_deg")  # an empty sideslip column: a pitch-only table
    data = {}
    for name in use:
        col = pd.to_numeric(df[name], errors="coerce")
        text_bad = col.isna() & df[name].notna()
        if text_bad.any():
            row = int(np.flatnonzero(text_bad.to_numpy())[0])
            raise InputFileError(
                source,
                f"column {name!r} has a non-numeric value {df[name].iloc[row]!r} "
                f"(data row {row + 1})",
                line=row + 2 if csv_lines else None,
                hint="write NaN or leave the cell empty for a missing sample",
            )
        data[name] = col.to_numpy(float)
    return AttitudeRecord.from_arrays(
        data["t_s"],
        data["alpha_deg"],
        data.get("beta_deg"),
        source=source,
        sha256=sha256,
        metadata=dict(table.attrs),
    )


def read_attitude_record(path: str | PathLike[str], *, use_beta: bool = True) -> AttitudeRecord:
    """Read an attitude table file (``.csv``, ``.parquet``/``.pq``) into an AttitudeRecord.

    Raises
    ------
    InputFileError
        Missing file, unknown suffix, unreadable table, missing or non-numeric column.
    IdentificationError
        Time not strictly increasing, nothing usable.
    """
    path = Path(path)
    table = read_table(path)
    return attitude_record(
        table,
        use_beta=use_beta,
        source=str(path),
        sha256=sha256_file(path),
        csv_lines=path.suffix.lower() == ".csv",
    )
