"""Line samples of OpenFOAM's ``sets`` function object (and the old ``sample``
utility): ``setFormat raw`` (``<set>_<field1>_<field2>.xy``, no header) and
``setFormat csv`` (header ``x,y,z,p`` or ``distance,p``; vector components
``U_0..U_2`` or ``U_x..U_z``).

Raw files have no header: the column names come from the file name (fields
after the set name) and the column count.  The coordinate is one column
(``axis distance|x|y|z``, recorded as ``"distance"`` since a single column does
not say which) or three (``axis xyz``; the profile coordinate is then x and
``points`` holds the three).  Vector fields take three columns; fields are
taken as vectors when their name is a known vector field (U, wallShearStress,
...) or when only that reading makes the column count add up.

Pressure units follow the case's ``p`` dimensions when the case is found
(``<case>/postProcessing/<name>/<time>/file``): kinematic pressure needs
``rho_inf``.  A path may be a file, a time directory or the FO directory.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pandas as pd

from ..errors import FormatError, MissingFieldError, MissingInputError
from ..surface import Profile, SourceInfo
from ._common import (
    check_file,
    find_case_root,
    foam_pressure_dimensions,
    is_time_name,
    parse_rows,
    pressure_conversion,
    read_text,
    strip_gz,
)
from .openfoam_surface import resolve_time_dir

__all__ = ["read_set_table", "read_sets"]

_VECTOR_NAMES = re.compile(r"^(U|UMean|UPrime2Mean|wallShearStress|.*[Vv]elocity|grad.*|Sf|n)$")
_COORDS = ("distance", "x", "y", "z")


def _is_vector(name: str) -> bool:
    return bool(_VECTOR_NAMES.match(name))


def _raw_columns(stem: str, ncols: int, path: Path) -> tuple[list[str], list[str]]:
    """(coordinate column names, field column names) for a raw set file."""
    parts = stem.split("_")
    for n_fields in range(len(parts) - 1, 0, -1):
        fields = parts[-n_fields:]
        sizes = [3 if _is_vector(f) else 1 for f in fields]
        for ncoord, coords in ((1, ["distance"]), (3, ["x", "y", "z"])):
            if ncoord + sum(sizes) == ncols:
                cols: list[str] = []
                for f, s in zip(fields, sizes, strict=True):
                    cols += [f] if s == 1 else [f"{f}_x", f"{f}_y", f"{f}_z"]
                return coords, cols
    raise FormatError(
        path,
        f"cannot name the {ncols} columns from the file name {stem!r} "
        "(expected <set>_<field>..., scalar fields 1 column, vectors 3)",
        hint="use setFormat csv, which writes a header",
    )


def read_set_table(path: str | os.PathLike[str]) -> pd.DataFrame:
    """The table of one set file (raw ``.xy`` or ``.csv``) with named columns.

    ``DataFrame.attrs`` has ``set`` (the set name), ``coordinates`` (the
    coordinate columns) and ``path``.
    """
    p = check_file(path)
    name = strip_gz(p)
    stem = name.rsplit(".", 1)[0]
    lines = read_text(p, complete_last_line=True).splitlines()
    if name.lower().endswith(".csv"):
        header = lines[0].strip()
        names = [c.strip() for c in header.split(",")]
        if not names or any(not c for c in names) or _numeric(names[0]):
            raise FormatError(p, "a csv set needs a header line of column names", line=1,
                              text=lines[0])
        rows = [(i + 1, ln.replace(",", " ")) for i, ln in enumerate(lines[1:], start=1)
                if ln.strip()]
        arr = parse_rows(rows, p, ncols=len(names), what="columns", names=names)
        coords = [c for c in names if c in _COORDS]
        if not coords:
            coords = names[:1]
        set_name = stem.split("_")[0]
    else:
        rows = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.startswith("#")]
        if not rows:
            raise FormatError(p, "no data rows", hint="is the file complete?")
        ncols = len(rows[0][1].split())
        coords, fields = _raw_columns(stem, ncols, p)
        names = coords + fields
        arr = parse_rows(rows, p, ncols=ncols, what="columns", names=names)
        set_name = "_".join(stem.split("_")[: len(stem.split("_")) - _n_fields(fields)])
    df = pd.DataFrame(arr, columns=names)
    df.attrs.update({"set": set_name, "coordinates": coords, "path": str(p)})
    return df


def _n_fields(cols: list[str]) -> int:
    return len(dict.fromkeys(c.rsplit("_", 1)[0] if c[-2:] in ("_x", "_y", "_z") else c
                             for c in cols))


def _numeric(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def read_sets(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    pressure_field: str | None = None,
    rho_inf: float | None = None,
) -> list[Profile]:
    """Profiles of pressure along the set lines (one Profile per set file with the field).

    Parameters
    ----------
    path : path-like
        A set file, a time directory or the ``postProcessing/<name>`` directory.
    time : "latest" or float
        Time directory when ``path`` is the FO directory.
    pressure_field : str, optional
        Column to return as pressure (default ``p``; any column may be named).
    rho_inf : float, optional
        Density [kg/m³] for kinematic pressure.

    Returns
    -------
    list of Profile
        In the sampling order (not sorted), ``side="unknown"``, labelled with the
        set name; ``points`` holds x, y, z for ``axis xyz`` sets.
    """
    p = Path(path)
    if not p.exists():
        msg = f"{p}: no such file or directory"
        raise MissingInputError(msg)
    field = pressure_field or "p"
    tdir = resolve_time_dir(p, time)
    files = [tdir] if tdir.is_file() else sorted(
        f for f in tdir.iterdir() if strip_gz(f).lower().endswith((".xy", ".csv"))
    )
    if not files:
        raise FormatError(tdir, "no set files (.xy, .csv) found")
    here = tdir.parent if tdir.is_file() else tdir
    tval = float(here.name) if is_time_name(here.name) else None
    case = find_case_root(here)
    dims = foam_pressure_dimensions(case, "p", [here.name]) if case is not None else None
    out: list[Profile] = []
    seen: list[str] = []
    for f in files:
        df = read_set_table(f)
        seen += [c for c in df.columns if c not in seen]
        if field not in df.columns:
            continue
        conv = pressure_conversion(dims if field == "p" else None, rho_inf, str(f), field)
        if field != "p":
            conv.metadata["pressure_note"] = f"column {field!r} returned as the profile value"
        coords = df.attrs["coordinates"]
        pts = df[["x", "y", "z"]].to_numpy() if {"x", "y", "z"} <= set(df.columns) else None
        x = df[coords[0]].to_numpy()
        coordinate = coords[0] if len(coords) == 1 or coords[0] == "distance" else "x"
        meta = {**conv.metadata, "pressure_field": field, "set": df.attrs["set"]}
        if coordinate == "distance" and f.suffix != ".csv":
            meta["coordinate_note"] = "one axis column: distance, x, y or z per the set's axis"
        src = SourceInfo(f, "openfoam-sets", tval, "OpenFOAM", meta)
        out.append(
            Profile(
                x=x,
                pressure=df[field].to_numpy() * conv.factor,
                label=df.attrs["set"],
                coordinate=coordinate,
                points=pts,
                pressure_kind=conv.kind,  # type: ignore[arg-type]
                source=src,
            )
        )
    if not out:
        raise MissingFieldError(
            f"{tdir}: no set has a column {field!r}; columns found: {', '.join(seen)}; "
            "pass pressure_field= to choose one"
        )
    return out

