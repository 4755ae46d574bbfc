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

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import FormatError, MissingConnectivityError, MissingFieldError, UnknownPatchError
from ..surface import SourceInfo, Surface
from ._common import check_file, open_text, parse_rows, read_text, strip_gz

__all__ = ["read_ascii", "read_ascii_table"]

_AREA = ("x-face-area", "y-face-area", "z-face-area")
_COORD = ("x-coordinate", "y-coordinate", "z-coordinate")
_SHEAR = ("x-wall-shear", "y-wall-shear", "z-wall-shear")


def _header(p: Path) -> tuple[list[str], str]:
    try:
        with open_text(p) as fh:
            first = fh.readline()
    except (OSError, EOFError) as exc:
        raise FormatError(p, f"cannot read the header ({exc})") from exc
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
    return FormatError(p, f"the table does not parse ({exc})")


def read_ascii_table(
    path: str | os.PathLike[str], columns: Sequence[str] | None = None
) -> pd.DataFrame:
    """The export as a DataFrame with stripped column names (``columns`` to keep only some)."""
    p = check_file(path)
    names, sep = _header(p)
    use = None
    if columns is not None:
        missing = [c for c in columns if c not in names]
        if missing:
            raise MissingFieldError(
                f"{p}: no column(s) {', '.join(map(repr, missing))}; columns: {', '.join(names)}"
            )
        use = list(columns)
    kw: dict = {"header": None, "skiprows": 1, "names": names}
    try:
        if sep == ",":
            df = pd.read_csv(p, engine="pyarrow", **kw)
        else:
            df = pd.read_csv(p, sep=sep, engine="c", **kw)
    except Exception as exc:  # pyarrow/C parser errors: find the line
        raise _diagnose(p, len(names), sep, exc) from exc
    if len(df) == 0:
        raise FormatError(p, "the header has no data rows after it", line=1,
                          hint="re-export with the wall zones selected")
    if use is not None:  # (pyarrow's include_columns mishandles these names: select after)
        df = df[use]
    bad_dtype = [c for c in df.columns if not pd.api.types.is_numeric_dtype(df[c])]
    if bad_dtype or df.isna().to_numpy().any():
        raise _diagnose(p, len(names), sep, None)
    return df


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
    df = read_ascii_table(p, want)
    n = len(df)
    centres = np.zeros((n, 3))
    areas = np.zeros((n, 3))
    centres[:, :dim] = df[coord_cols].to_numpy(dtype=np.float64)
    areas[:, :dim] = df[area_cols].to_numpy(dtype=np.float64)
    shear = None
    if len(shear_cols) == dim:
        shear = np.zeros((n, 3))
        shear[:, :dim] = df[shear_cols].to_numpy(dtype=np.float64)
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
        centres, areas, df[pressure_field].to_numpy(dtype=np.float64),
        patch_names=(patch,), pressure_kind=kind, pressure_offset=offset,  # type: ignore[arg-type]
        wall_shear=shear, source=src,
    )
