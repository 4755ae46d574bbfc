"""Fluent report-definition files (``*-rfile.out``) and monitor CSV exports.

``.out`` layout::

    "torque-rfile"                 <- report-file name
    "Iteration" "torque"           <- column names (quoted, may contain spaces)
    ("Iteration" "torque")         <- the same, in parentheses
    1 91.7971638389151

Restarts write ``name_1.out``, ``name_1_1.out`` ... next to the first file; all
of them are read and merged by iteration (a later file wins on iterations it
repeats).  The ``Auto-generated-*-data-static.csv`` monitor files of ``.cffdb``
projects are plain CSV (``Iteration,<report>``), read the same way.

Reference values (area, length, density, velocity) of coefficient reports are
not in these files; they are in the case settings.
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import FormatError, MissingFieldError
from ._common import check_file, parse_rows, read_text, strip_gz

__all__ = ["read_report", "report_files"]

_ITER_NAMES = ("Iteration", "iteration", "Time Step", "flow-time")


def report_files(path: str | os.PathLike[str]) -> list[Path]:
    """The file and its restart continuations (``stem_1.out``, ``stem_1_1.out``), in order."""
    p = check_file(path)
    name = strip_gz(p).lower()
    if not name.endswith(".out"):
        return [p]
    stem = p.name[: p.name.lower().index(".out")]
    base = re.sub(r"(_\d+)+$", "", stem)
    pat = re.compile(rf"^{re.escape(base)}((?:_\d+)*)\.out(\.gz)?$", re.IGNORECASE)
    found = []
    for f in p.parent.iterdir():
        m = pat.match(f.name)
        if m and f.is_file():
            key = tuple(int(v) for v in m.group(1).split("_")[1:])
            found.append((key, f))
    return [f for _, f in sorted(found, key=lambda kv: kv[0])]


def _read_out(p: Path) -> pd.DataFrame:
    lines = read_text(p, complete_last_line=True).splitlines()
    if len(lines) < 3:
        raise FormatError(p, f"a report file has 3 header lines, this one has {len(lines)} lines",
                          line=len(lines))
    try:
        title = shlex.split(lines[0])
        names = shlex.split(lines[1])
    except ValueError as exc:
        raise FormatError(p, f"bad quoting in the header ({exc})", line=2, text=lines[1]) from exc
    if len(title) != 1 or not lines[0].lstrip().startswith('"'):
        raise FormatError(p, "line 1 should be the quoted report-file name", line=1, text=lines[0])
    if not lines[2].lstrip().startswith("("):
        raise FormatError(p, "line 3 should be the parenthesised column list", line=3,
                          text=lines[2])
    rows = [(i + 1, ln) for i, ln in enumerate(lines[3:], start=3) if ln.strip()]
    arr = parse_rows(rows, p, ncols=len(names), what="columns", names=names)
    df = pd.DataFrame(arr, columns=names)
    df.attrs["report"] = title[0]
    return df


def _read_csv(p: Path) -> pd.DataFrame:
    lines = read_text(p, complete_last_line=True).splitlines()
    names = [c.strip().strip('"') for c in lines[0].split(",")]
    if not names or any(not n for n in names):
        raise FormatError(p, "a monitor CSV needs a header of column names", line=1,
                          text=lines[0])
    try:
        float(names[0])
    except ValueError:
        pass
    else:
        raise FormatError(p, "the first line is data, a header was expected", line=1,
                          text=lines[0])
    rows = [(i + 1, ln.replace(",", " ")) for i, ln in enumerate(lines[1:], start=1)
            if ln.strip()]
    arr = parse_rows(rows, p, ncols=len(names), what="columns", names=names)
    df = pd.DataFrame(arr, columns=names)
    df.attrs["report"] = p.name.split(".")[0]
    return df


def read_report(path: str | os.PathLike[str]) -> pd.DataFrame:
    """A Fluent report file (``.out``, restarts merged) or monitor CSV as a DataFrame.

    Parameters
    ----------
    path : path-like
        The first ``.out`` file of the report (its ``_1``, ``_1_1`` ...
        continuations beside it are merged), or a monitor ``.csv``.

    Returns
    -------
    pandas.DataFrame
        The file's columns (names as written), sorted by the iteration (or
        time-step) column, one row per iteration.  ``attrs`` has ``report``,
        ``files`` and ``index_column``.
    """
    files = report_files(path)
    frames = []
    for f in files:
        frames.append(_read_csv(f) if strip_gz(f).lower().endswith(".csv") else _read_out(f))
    cols = list(frames[0].columns)
    for f, df in zip(files[1:], frames[1:], strict=True):
        if list(df.columns) != cols:
            raise FormatError(f, f"columns {list(df.columns)} differ from {files[0].name}'s {cols}")
    key = next((c for c in _ITER_NAMES if c in cols), None)
    if key is None:
        raise MissingFieldError(
            f"{files[0]}: no iteration column ({', '.join(_ITER_NAMES)}); columns: {cols}"
        )
    merged = pd.concat(frames, ignore_index=True)
    # later files win where iterations repeat
    merged = merged.drop_duplicates(subset=key, keep="last").sort_values(key, kind="stable")
    merged = merged.reset_index(drop=True)
    if key in ("Iteration", "iteration", "Time Step") and np.all(
        merged[key].to_numpy() == np.round(merged[key].to_numpy())
    ):
        merged[key] = merged[key].astype(np.int64)
    merged.attrs.update(
        {"report": frames[0].attrs["report"], "files": [str(f) for f in files],
         "index_column": key}
    )
    return merged
