"""Output of OpenFOAM's ``surfaces`` function object: ``surfaceFormat vtk``
(legacy ``.vtk`` and XML ``.vtp``) and ``surfaceFormat raw``.

A path may be one file, a time directory (``postProcessing/<name>/<time>/``)
or the function object's directory (``postProcessing/<name>/``, then ``time``
picks the time directory, latest by default).  Every surface file in the time
directory is one patch, named after the surface (``floor.vtp`` -> ``floor``;
``p_floor.raw`` -> ``floor``; Foundation's per-field legacy files
``p_yNormal.vtk`` -> ``yNormal``).  The writers store no patch ids, so define
one surface per patch in the function object when patches matter.

Pressure is Pa when the case's ``p`` field has pressure dimensions and p/ρ when
it is kinematic (then ``rho_inf`` is required); the case is found from the
file's location (``<case>/postProcessing/...``).  Without a case next to the
file the values are taken as Pa, and the SourceInfo says so.

Raw files carry no connectivity.  ``FACE_DATA`` with ``area_x area_y area_z``
columns (ESI ``formatOptions { raw { normal yes; } }``) gives a Surface of face
centres and area vectors; without them a :class:`MissingConnectivityError`
explains how to export something integrable.  :func:`read_raw_table` returns
the table of any raw file.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import FormatError, MissingConnectivityError, MissingFieldError, MissingInputError
from ..surface import SourceInfo, Surface
from ._common import (
    check_file,
    choose_time,
    find_case_root,
    foam_pressure_dimensions,
    is_time_name,
    parse_rows,
    pressure_conversion,
    read_text,
    strip_gz,
    unknown_patch_error,
)
from ._vtk import validate_vtk_file, vtk_reading
from .vtk_generic import flatten_blocks, surface_from_blocks

__all__ = ["RawTable", "read_raw_table", "read_surfaces", "resolve_time_dir"]

_VTK_EXT = (".vtk", ".vtp")
_RAW_HEADER = re.compile(r"^#\s*(\S+)\s+(POINT_DATA|FACE_DATA)\s+(\d+)\s*$")
_FIELD_PREFIXES = ("p_", "U_", "T_", "rho_", "wallShearStress_")


@dataclass(frozen=True)
class RawTable:
    """The content of one ``surfaceFormat raw`` file.

    Attributes
    ----------
    field : str
        Field name from the header (``# p  FACE_DATA 160``).
    location : {"FACE_DATA", "POINT_DATA"}
        Face centres or points.
    data : pandas.DataFrame
        One column per header name (``x y z [area_x area_y area_z] p`` ...).
    path : str
        The file.
    """

    field: str
    location: str
    data: pd.DataFrame
    path: str

    @property
    def has_areas(self) -> bool:
        """Whether the face area vectors were written (``normal yes``)."""
        return {"area_x", "area_y", "area_z"} <= set(self.data.columns)


def read_raw_table(path: str | os.PathLike[str]) -> RawTable:
    """Parse a raw surface file (gzip allowed): header, column names, numeric rows."""
    p = check_file(path)
    lines = read_text(p, complete_last_line=True).splitlines()
    header = [(i + 1, ln) for i, ln in enumerate(lines[:5]) if ln.startswith("#")]
    if len(header) < 2:
        raise FormatError(
            p, "not an OpenFOAM raw surface: two '#' header lines expected", line=1,
            text=lines[0] if lines else "",
        )
    m = _RAW_HEADER.match(header[0][1])
    if m is None:
        raise FormatError(
            p, "first line should read '# <field>  POINT_DATA|FACE_DATA <n>'", line=1,
            text=header[0][1],
        )
    field, location, n = m.group(1), m.group(2), int(m.group(3))
    names = header[1][1].lstrip("#").split()
    first = header[-1][0]
    rows = [(i + 1, ln) for i, ln in enumerate(lines[first:], start=first) if ln.strip()]
    arr = parse_rows(rows, p, ncols=len(names), what="columns", names=names)
    if len(arr) != n:
        from ..errors import CountMismatchError, TruncatedFileError

        cls = TruncatedFileError if len(arr) < n else CountMismatchError
        raise cls(p, f"the header announces {n} rows, the file has {len(arr)}", line=1,
                  text=header[0][1], check="declared count")
    return RawTable(field, location, pd.DataFrame(arr, columns=names), str(p))


def resolve_time_dir(path: Path, time: str | float) -> Path:
    """The time directory to read for a file, a time directory or an FO directory."""
    if path.is_file():
        return path
    subdirs = [d for d in path.iterdir() if d.is_dir() and is_time_name(d.name)]
    if not subdirs:
        return path
    t = choose_time([float(d.name) for d in subdirs], time, str(path))
    # choose_time returns one of the times given, so a folder matches
    return next(d for d in subdirs if abs(float(d.name) - t) <= 1e-9 * max(1.0, abs(t)))


def _patch_name(file: Path) -> str:
    stem = strip_gz(file).rsplit(".", 1)[0]
    for pre in _FIELD_PREFIXES:
        if stem.startswith(pre):
            return stem[len(pre):]
    return stem


def _time_of(directory: Path) -> float | None:
    return float(directory.name) if is_time_name(directory.name) else None


def read_surfaces(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
    raw: bool | None = None,
) -> Surface:
    """Read ``surfaces`` function-object output as one Surface.

    Parameters
    ----------
    path : path-like
        A ``.vtk``/``.vtp``/``.raw`` file, a time directory or the FO directory.
    time : "latest" or float
        Time directory to use when ``path`` is the FO directory.
    patches : sequence of str, optional
        Surface (patch) names to keep.
    rho_inf : float, optional
        Density [kg/m³] for kinematic pressure.
    pressure_field : str, optional
        Field name (default ``p``).
    operating_pressure : float, optional
        Unused (OpenFOAM pressure is absolute or kinematic).
    raw : bool, optional
        Read raw files (True) or vtk files (False); default: what is there.
    """
    p = Path(path)
    if not p.exists():
        msg = f"{p}: no such file or directory"
        raise MissingInputError(msg)
    field = pressure_field or "p"
    tdir = resolve_time_dir(p, time)
    if tdir.is_file():
        files = [tdir]
        tdir = tdir.parent
    else:
        files = sorted(f for f in tdir.iterdir() if f.is_file())
        vtk = [f for f in files if strip_gz(f).lower().endswith(_VTK_EXT)]
        raws = [f for f in files if strip_gz(f).lower().endswith(".raw")]
        if raw is None:
            raw = not vtk and bool(raws)
        files = raws if raw else vtk
        if raw:
            files = [f for f in files if f.name.startswith(field + "_")]
        else:
            # Foundation writes one legacy file per field: keep the pressure ones
            per_field = [f for f in files if f.name.startswith(field + "_")]
            if per_field:
                files = per_field
        if not files:
            raise FormatError(
                tdir, f"no {'raw' if raw else 'vtk/vtp'} surface files of field {field!r} found"
            )
    names = [_patch_name(f) for f in files]
    if patches is not None:
        wanted = [patches] if isinstance(patches, str) else list(patches)
        if any(w not in names for w in wanted):
            raise unknown_patch_error(str(tdir), wanted, names)
        files = [files[names.index(w)] for w in wanted]
        names = wanted
    case = find_case_root(tdir)
    tval = _time_of(tdir)
    dims = None
    if case is not None:
        dims = foam_pressure_dimensions(case, field, [tdir.name] if tval is not None else [])
    where = str(files[0] if len(files) == 1 else tdir)
    conv = pressure_conversion(dims, rho_inf, where, field)
    meta = {**conv.metadata, "pressure_field": field, "files": [str(f) for f in files]}
    if case is not None:
        meta["case"] = str(case)
    if strip_gz(files[0]).lower().endswith(".raw"):
        return _raw_surface(files, names, field, conv, meta, tval, where)
    return _vtk_surface(files, names, field, conv, meta, tval, where)


def _vtk_surface(files, names, field, conv, meta, tval, where) -> Surface:
    import pyvista as pv

    blocks = []
    for f, n in zip(files, names, strict=True):
        check_file(f)
        validate_vtk_file(f)
        with vtk_reading(f, "VTK's surface reader"):
            data = pv.read(f)
        if tval is None and "TimeValue" in data.field_data:
            tv = np.asarray(data.field_data["TimeValue"]).ravel()
            if tv.size and np.isfinite(tv[0]):
                tval = float(tv[0])
        leaves = flatten_blocks(data, n)
        if not leaves:
            raise FormatError(f, "the surface file holds no faces", hint="is it complete?")
        blocks += [(n, b) for _, b in leaves]
    fmt = "openfoam-surface"
    src = SourceInfo(files[0] if len(files) == 1 else Path(files[0]).parent, fmt, tval,
                     "OpenFOAM", meta)
    # OpenFOAM's wallShearStress is (-Sf/|Sf|) & Reff: the wall's traction on the fluid,
    # so the stress on the wall is its negative (and kinematic when p is)
    return surface_from_blocks(
        blocks, source=src, pressure_field=field, factor=conv.factor, pressure_kind=conv.kind,
        shear_field="wallShearStress", shear_factor=-conv.factor,
    )


def _raw_surface(files, names, field, conv, meta, tval, where) -> Surface:
    centres, areas, pres, pids = [], [], [], []
    for k, f in enumerate(files):
        tab = read_raw_table(f)
        if field not in tab.data.columns:
            raise MissingFieldError(
                f"{f}: no column {field!r}; columns: {', '.join(tab.data.columns)}"
            )
        if tab.location != "FACE_DATA" or not tab.has_areas:
            what = "point values" if tab.location == "POINT_DATA" else "face centres only"
            raise MissingConnectivityError(
                f"{f}: a raw surface with {what} and no area_x/area_y/area_z columns cannot "
                "be integrated: integration needs connectivity or face area vectors. "
                "Write the surface with surfaceFormat vtk (faces and points), or with ESI "
                "OpenFOAM (v2006+) add formatOptions { raw { normal yes; } } to write the "
                "face area vectors; sample the patch with interpolate false for face values."
            )
        d = tab.data
        centres.append(d[["x", "y", "z"]].to_numpy())
        areas.append(d[["area_x", "area_y", "area_z"]].to_numpy())
        pres.append(d[field].to_numpy() * conv.factor)
        pids.append(np.full(len(d), k, dtype=np.int32))
    src = SourceInfo(files[0] if len(files) == 1 else Path(files[0]).parent, "openfoam-raw",
                     tval, "OpenFOAM", meta)
    return Surface.from_face_vectors(
        np.concatenate(centres),
        np.concatenate(areas),
        np.concatenate(pres),
        patch_ids=np.concatenate(pids),
        patch_names=names,
        pressure_kind=conv.kind,  # type: ignore[arg-type]
        source=src,
    )
