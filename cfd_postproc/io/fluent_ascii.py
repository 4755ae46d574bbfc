"""Fluent "Export > Solution Data > ASCII" files.

The first line names the columns, padded with spaces (``nodenumber,
x-coordinate, y-coordinate, z-coordinate, pressure, ...`` for node values,
``cellnumber, ...`` for cell-centre / face values); rows follow, comma- or
space-separated.  Gzipped files are read.

A Surface needs the face area vectors: export the wall zones at cell centres
(``cellnumber``) with ``x-face-area``, ``y-face-area`` (and ``z-face-area`` in
3-D).  Fluent's boundary-face area vectors point from the adjacent fluid cell
out of the domain, i.e. out of the fluid into the body, as this package wants;
they are kept as written.  Node-value exports and exports without face areas
raise :class:`MissingConnectivityError` (use CFF case/data or CGNS/EnSight for
connectivity).

Pressure: ``pressure`` (static, gauge: relative to the operating pressure,
``operating_pressure`` [Pa] sets ``pressure_offset``), or
``absolute-pressure`` (absolute).  ``x-wall-shear``... become
``Surface.wall_shear`` when exported.  The ASCII export has no zone column: the
file is one patch, named after the file (export one file per zone).

Comma-separated files are parsed by pandas with the multi-threaded pyarrow
engine (about 3x faster than the C engine on a million rows); space-separated
ones by the C engine.  A parse failure is diagnosed line by line to name the
line in the error.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import FormatError, MissingConnectivityError, MissingFieldError, UnknownPatchError
from ..surface import SourceInfo, Surface
from ._common import (
    check_bounds,
    check_file,
    column_limits,
    parse_rows,
    read_bytes,
    read_first_line,
    read_text,
    require_complete_last_line,
    strip_gz,
)

__all__ = ["read_ascii", "read_ascii_table"]

_AREA = ("x-face-area", "y-face-area", "z-face-area")
_COORD = ("x-coordinate", "y-coordinate", "z-coordinate")
_SHEAR = ("x-wall-shear", "y-wall-shear", "z-wall-shear")


_NOT_NUMERIC = re.compile(rb"[^0-9eE+\-., \t\r\n]")
"""Bytes a table of strict numbers never holds (hex, nan, words, other encodings)."""


def _header(p: Path) -> tuple[list[str], str]:
    first = read_first_line(p)
    if not first.strip():
        raise FormatError(p, "the first line (column names) is empty", line=1)
    sep = "," if "," in first else r"\s+"
    names = [n.strip() for n in (first.split(",") if sep == "," else first.split())]
    if names[0] not in ("nodenumber", "cellnumber"):
        raise FormatError(
            p, "a Fluent ASCII export starts with 'nodenumber' or 'cellnumber'", line=1,
            text=first.rstrip("\n"),
        )
    return names, sep


def _diagnose(p: Path, ncols: int, sep: str, exc: Exception | None) -> FormatError:
    """Find the offending line with the slow, exact parser (error path only)."""
    lines = read_text(p).splitlines()
    rows = [(i + 1, ln.replace(",", " ") if sep == "," else ln)
            for i, ln in enumerate(lines[1:], start=1) if ln.strip()]
    try:
        parse_rows(rows, p, ncols=ncols, what="columns")
    except (FormatError, ValueError) as err:
        return err  # type: ignore[return-value]
    return FormatError(p, f"the table does not parse ({exc})", check="table syntax")


def _read_columns(
    p: Path, names: list[str], sep: str, use: list[str], *, check_values: bool
) -> dict[str, np.ndarray]:
    """The wanted columns as float64 arrays.

    Comma-separated files go through pyarrow's multi-threaded CSV reader
    directly (the stripped header names given as column names, so that column
    selection works on Fluent's padded names); others through pandas' C engine.
    The bytes are scanned first (one regex pass): anything but digits, signs,
    points, exponents, separators and line ends sends the file to the strict
    line-by-line parser, since the fast parsers accept hex (``0x10``) and read
    ``nan`` as missing.  The last line must end with a line end.
    """
    raw = read_bytes(p)
    require_complete_last_line(raw[-200:].decode("latin-1"), p)
    body = raw.find(b"\n") + 1
    if body == 0 or _NOT_NUMERIC.search(raw, body) is not None:
        raise _diagnose(p, len(names), sep, None)
    try:
        if sep == ",":
            import pyarrow.csv as pacsv
            import pyarrow.types as patypes

            table = pacsv.read_csv(
                io.BytesIO(raw),
                read_options=pacsv.ReadOptions(column_names=names, skip_rows=1),
                convert_options=pacsv.ConvertOptions(include_columns=use),
            )
            n_rows = table.num_rows
            cols = {}
            for c in use:
                col = table.column(c)
                if not (patypes.is_integer(col.type) or patypes.is_floating(col.type)):
                    raise _diagnose(p, len(names), sep, None)
                cols[c] = col.to_numpy().astype(np.float64, copy=False)
        else:
            df = pd.read_csv(io.BytesIO(raw), sep=sep, engine="c", header=None, skiprows=1,
                             names=names, usecols=use)
            n_rows = len(df)
            if any(not pd.api.types.is_numeric_dtype(df[c]) for c in use):
                raise _diagnose(p, len(names), sep, None)
            cols = {c: df[c].to_numpy(dtype=np.float64) for c in use}
    except FormatError:
        raise
    except Exception as exc:  # pyarrow/C parser errors: find the line
        raise _diagnose(p, len(names), sep, exc) from exc
    if n_rows == 0:
        raise FormatError(p, "the header has no data rows after it", line=1,
                          hint="re-export with the wall zones selected")
    if check_values and any(not np.isfinite(v).all() for v in cols.values()):
        raise _diagnose(p, len(names), sep, None)
    limits, kinds = column_limits(use)
    for k, c in enumerate(use):
        check_bounds(cols[c], limits[k], p, "the table", kinds=kinds[k], names=[c])
    return cols


def read_ascii_table(
    path: str | os.PathLike[str], columns: Sequence[str] | None = None
) -> pd.DataFrame:
    """The export as a DataFrame with stripped column names (``columns`` to keep only some)."""
    p = check_file(path)
    names, sep = _header(p)
    use = list(names) if columns is None else list(columns)
    missing = [c for c in use if c not in names]
    if missing:
        raise MissingFieldError(
            f"{p}: no column(s) {', '.join(map(repr, missing))}; columns: {', '.join(names)}"
        )
    return pd.DataFrame(_read_columns(p, names, sep, use, check_values=True))


def read_ascii(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> Surface:
    """A Fluent ASCII wall export with face areas as a Surface (no connectivity).

    Parameters
    ----------
    path : path-like
        The export.
    patches : sequence of str, optional
        Only the file's own patch name (its stem) is valid.
    pressure_field : str, optional
        Column to use; default ``pressure``, else ``absolute-pressure``.
    operating_pressure : float, optional
        Fluent's operating pressure [Pa] (gauge offset).
    time, rho_inf
        Not used (accepted for a uniform reader signature).
    """
    p = check_file(path)
    names, _ = _header(p)
    patch = strip_gz(p).rsplit(".", 1)[0] or "wall"
    if patches is not None:
        wanted = [patches] if isinstance(patches, str) else list(patches)
        if wanted != [patch]:
            raise UnknownPatchError(
                f"{p}: unknown patch(es) {', '.join(map(repr, wanted))}; a Fluent ASCII export "
                f"is one patch, here {patch!r}"
            )
    if pressure_field is None:
        pressure_field = next(
            (c for c in ("pressure", "absolute-pressure") if c in names), "pressure"
        )
    if pressure_field not in names:
        raise MissingFieldError(
            f"{p}: no pressure column {pressure_field!r}; columns: {', '.join(names)}; "
            "export 'pressure' (static) or name the column with pressure_field="
        )
    if names[0] == "nodenumber":
        raise MissingConnectivityError(
            f"{p}: node values carry no faces; integration needs face area vectors: export "
            "the wall zones with 'Location: Cell Center' and the x/y/z-face-area quantities, "
            "or use the CFF case/data (.cas.h5/.dat.h5), CGNS or EnSight export"
        )
    dim = 3 if "z-face-area" in names else 2
    area_cols = list(_AREA[:dim])
    if not all(c in names for c in area_cols):
        raise MissingConnectivityError(
            f"{p}: no {'/'.join(area_cols)} columns; integration needs connectivity or face "
            "area vectors: add x-face-area, y-face-area (and z-face-area) to the exported "
            "quantities (Location: Cell Center)"
        )
    coord_cols = [c for c in _COORD[:dim] if c in names]
    if len(coord_cols) < dim:
        raise MissingFieldError(f"{p}: coordinate columns {_COORD[:dim]} expected")
    shear_cols = [c for c in _SHEAR[:dim] if c in names]
    shear = shear_cols if len(shear_cols) == dim else []
    want = coord_cols + area_cols + [pressure_field] + shear
    # non-finite values are diagnosed line by line (not just flagged by the Surface)
    cols = _read_columns(p, names, _header(p)[1], want, check_values=True)
    n = len(cols[pressure_field])
    centres = np.zeros((n, 3))
    areas = np.zeros((n, 3))
    for k in range(dim):
        centres[:, k] = cols[coord_cols[k]]
        areas[:, k] = cols[area_cols[k]]
    shear = None
    if len(shear_cols) == dim:
        shear = np.zeros((n, 3))
        for k in range(dim):
            shear[:, k] = cols[shear_cols[k]]
    absolute = pressure_field == "absolute-pressure"
    kind = "absolute" if absolute else "gauge"
    offset = 0.0 if absolute or operating_pressure is None else float(operating_pressure)
    meta = {"pressure_field": pressure_field, "dimension": dim, "columns": names}
    if not absolute:
        meta["pressure_note"] = (
            "gauge, relative to the operating pressure"
            + (" (given)" if operating_pressure is not None
               else " (unknown: pass operating_pressure=, the offset is 0)")
        )
    if dim == 2:
        meta["depth_note"] = "2-D export: face areas as Fluent wrote them (per unit depth)"
    src = SourceInfo(p, "fluent-ascii", None, "ANSYS Fluent", meta)
    return Surface.from_face_vectors(
        centres, areas, cols[pressure_field],
        patch_names=(patch,), pressure_kind=kind, pressure_offset=offset,  # type: ignore[arg-type]
        wall_shear=shear, source=src,
    )
