"""Mesh-carrying formats read through pyvista/VTK: VTK (legacy, XML), STL/PLY/OBJ,
CGNS (HDF5 and ADF), EnSight Gold and Tecplot ASCII.

Also the converter every VTK-based reader of this package uses
(:func:`surface_from_blocks`): a list of named VTK datasets becomes one
:class:`~cfd_postproc.surface.Surface` with one patch per name.

Rules (decided here, once)
--------------------------
* 2-D cells (triangles, quads, polygons) are kept with their vertex order, so
  the source's face orientation is preserved.  Volume cells are reduced to
  their outer boundary (VTK's ``vtkDataSetSurfaceFilter``), whose faces point
  out of the volume, i.e. out of the fluid.  Lines and vertices are ignored.
* Pressure is looked up by ``pressure_field`` or, by default, under the usual
  names (``p``, ``pressure``, ``Pressure``, ``P``, ``static_pressure``,
  ``SV_P``); face (cell) data is preferred over point data.
* Values are taken as Pa, absolute, unless the caller says otherwise: these
  formats do not carry units.  ``operating_pressure`` given to a generic reader
  marks the pressure as gauge with that offset.
* CGNS: the boundary patches (``BC_t`` nodes) are read; every patch name is a
  Surface patch, gathered over all zones.  EnSight: every part is a patch
  (its description is the name); ``time`` picks the step.  Tecplot: every zone.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import (
    CfdPostprocError,
    CountMismatchError,
    FormatError,
    MissingConnectivityError,
    MissingFieldError,
    NonFiniteDataError,
)
from ..surface import SourceInfo, Surface
from ._common import (
    COORDINATE_LIMIT,
    PRESSURE_LIMIT,
    check_bounds,
    check_file,
    check_rho_inf,
    choose_time,
    unknown_patch_error,
)
from ._ensight import validate_ensight
from ._vtk import trial_read, validate_tecplot, validate_vtk_file, vtk_reading

__all__ = [
    "PRESSURE_NAMES",
    "flatten_blocks",
    "read_cgns",
    "read_ensight",
    "read_tecplot",
    "read_vtk",
    "surface_from_blocks",
]

PRESSURE_NAMES = ("p", "pressure", "Pressure", "P", "static_pressure", "StaticPressure", "SV_P")
"""Array names taken as pressure when ``pressure_field`` is not given."""


def flatten_blocks(data: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """Non-empty leaf datasets of a (nested) MultiBlock as ``(name, dataset)``."""
    import pyvista as pv

    if data is None:
        return []
    if not isinstance(data, pv.MultiBlock):
        return [(prefix or "surface", data)] if data.n_cells > 0 else []
    out: list[tuple[str, Any]] = []
    for i in range(data.n_blocks):
        name = _text(data.get_block_name(i)) or f"block{i}"
        out += flatten_blocks(data[i], name)
    return out


def _text(name: Any) -> str:
    """A VTK name as text (VTK hands over names it cannot decode as bytes)."""
    if isinstance(name, bytes):
        return name.decode("utf-8", "replace")
    return "" if name is None else str(name)


def _polys(mesh: Any) -> tuple[NDArray, NDArray, NDArray, NDArray, Any]:
    """Polygons of a dataset: points, offsets, connectivity, source cell of each
    polygon (to take cell data from) and the PolyData the points belong to.
    """
    import pyvista as pv
    from vtkmodules.util.numpy_support import vtk_to_numpy

    if isinstance(mesh, pv.PolyData):
        surf = mesh
        ids = np.arange(mesh.n_cells)
    else:
        # 2-D cells keep their vertex order; volumes give their outer boundary,
        # each face carrying the id of the volume cell it bounds.
        surf = mesh.extract_surface(
            pass_pointid=False, pass_cellid=True, algorithm="dataset_surface"
        )
        ids = np.asarray(surf.cell_data["vtkOriginalCellIds"], dtype=np.int64)
    polys = surf.GetPolys()
    offsets = vtk_to_numpy(polys.GetOffsetsArray()).astype(np.int64)
    conn = vtk_to_numpy(polys.GetConnectivityArray()).astype(np.int64)
    # PolyData orders its cells verts, lines, polys, strips
    first = surf.GetNumberOfVerts() + surf.GetNumberOfLines()
    cell_index = ids[first : first + len(offsets) - 1]
    return np.asarray(surf.points, dtype=np.float64), offsets, conn, cell_index, surf


def _cell_dimensions(mesh: Any) -> NDArray:
    import vtk

    if mesh.n_cells == 0:
        return np.zeros(0)
    types = np.unique(np.asarray(mesh.celltypes)) if hasattr(mesh, "celltypes") else None
    if types is None:
        return np.array([mesh.GetCell(0).GetCellDimension()])
    return np.array([vtk.vtkCellTypes.GetDimension(int(t)) for t in types])


def _pick_array(
    blocks: Sequence[tuple[str, Any]], pressure_field: str | None, where: str
) -> tuple[str, str]:
    """(array name, "cell" | "point") present on every block."""
    names = [pressure_field] if pressure_field else list(PRESSURE_NAMES)
    for loc in ("cell", "point"):
        for n in names:
            if all(n in (b.cell_data if loc == "cell" else b.point_data) for _, b in blocks):
                return n, loc
    avail = sorted(
        {_text(k) for _, b in blocks for k in (*b.cell_data.keys(), *b.point_data.keys())}
        - {"vtkOriginalCellIds", "vtkOriginalPointIds"}
    )
    what = repr(pressure_field) if pressure_field else "a pressure field (" + ", ".join(names) + ")"
    raise MissingFieldError(
        f"{where}: no {what} on every patch; arrays present: "
        f"{', '.join(map(repr, avail)) or 'none'}; pass pressure_field= to choose one"
    )


def surface_from_blocks(
    blocks: Sequence[tuple[str, Any]],
    *,
    source: SourceInfo,
    pressure_field: str | None = None,
    factor: float = 1.0,
    pressure_kind: str = "absolute",
    pressure_offset: float = 0.0,
    patches: Sequence[str] | None = None,
    shear_field: str | None = None,
    shear_factor: float = 1.0,
) -> Surface:
    """One :class:`Surface` from named VTK datasets (same names are merged into one patch).

    Parameters
    ----------
    blocks : sequence of (str, pyvista.DataSet)
        Patch name and dataset.
    source : SourceInfo
        Origin, for the surface and error messages.
    pressure_field : str, optional
        Array to use; default: the first of :data:`PRESSURE_NAMES` found.
    factor : float
        Multiply the array by this to get Pa.
    pressure_kind, pressure_offset
        As :class:`Surface`.
    patches : sequence of str, optional
        Keep only these names (unknown names raise).
    shear_field : str, optional
        Cell array (3 components) with the wall shear stress.
    shear_factor : float
        Multiply it by this to get the stress the fluid exerts on the wall [Pa]
        (−1 for OpenFOAM's ``wallShearStress``, the wall's traction on the fluid;
        times ρ∞ for kinematic fields).
    """
    where = source.describe()
    blocks = [(n, b) for n, b in blocks if b is not None and b.n_cells > 0]
    names_in = list(dict.fromkeys(n for n, _ in blocks))
    if patches is not None:
        wanted = [patches] if isinstance(patches, str) else list(patches)
        if any(w not in names_in for w in wanted):
            raise unknown_patch_error(where, wanted, names_in)
        blocks = [(n, b) for n, b in blocks if n in wanted]
        names_in = [w for w in wanted]
    if not blocks:
        raise MissingConnectivityError(f"{where}: no surface cells found")
    field, loc = _pick_array(blocks, pressure_field, where)
    pts_all, off_all, conn_all, p_all, pid_all, shear_all = [], [0], [], [], [], []
    n_pts = 0
    n_conn = 0
    for name, mesh in blocks:
        pts, off, conn, cell_index, surf = _polys(mesh)
        if len(off) < 2:
            raise MissingConnectivityError(
                f"{where}: patch {name!r} has no polygons (points or lines only); "
                "integration needs faces: export a surface mesh"
            )
        if loc == "cell":
            vals = np.asarray(mesh.cell_data[field], dtype=np.float64)[cell_index]
        else:
            vals = np.asarray(surf.point_data[field], dtype=np.float64)
        if vals.ndim != 1:
            raise MissingFieldError(
                f"{where}: array {field!r} of patch {name!r} has {vals.shape[1]} components, "
                "a scalar pressure was expected"
            )
        if shear_field is not None and shear_field in mesh.cell_data:
            shear_all.append(shear_factor * np.asarray(mesh.cell_data[shear_field],
                                                       dtype=np.float64)[cell_index])
        _check_patch(pts, off, conn, vals, field, name, where, source.path)
        pts_all.append(pts)
        conn_all.append(conn + n_pts)
        off_all.append(off[1:] + n_conn)
        p_all.append(vals)
        pid_all.append(np.full(len(off) - 1, names_in.index(name), dtype=np.int32))
        n_pts += len(pts)
        n_conn += len(conn)
    shear = np.concatenate(shear_all) if len(shear_all) == len(blocks) else None
    pressure = np.concatenate(p_all) * factor
    check_bounds(pressure, PRESSURE_LIMIT, source.path, f"pressure {field!r} (x {factor:g})",
                 kinds="pressure bound, Pa")
    try:
        return Surface.from_polygons(
            np.concatenate(pts_all),
            (np.concatenate([np.array([0]), *off_all[1:]]), np.concatenate(conn_all)),
            pressure,
            pressure_location=loc,
            patch_ids=np.concatenate(pid_all),
            patch_names=names_in,
            pressure_kind=pressure_kind,  # type: ignore[arg-type]
            pressure_offset=pressure_offset,
            wall_shear=shear,
            source=source,
        )
    except CfdPostprocError:
        raise
    except (ValueError, IndexError) as exc:  # what VTK returned does not make a surface
        raise FormatError(source.path, f"the surface read does not hold together ({exc})",
                          check="surface consistency") from exc


def _check_patch(pts, off, conn, vals, field, name, where, path) -> None:
    """What VTK returned for one patch: finite coordinates inside the bound, polygons
    of >= 3 points inside the point range, faces not all collapsed onto a line,
    finite pressure (its bound is checked in Pa).
    """
    if not np.isfinite(pts).all():
        raise NonFiniteDataError(f"{where}: patch {name!r} has non-finite "
                                 "point coordinates; the export is damaged")
    check_bounds(pts, COORDINATE_LIMIT, path, f"points of patch {name!r}",
                 kinds="coordinate bound, m")
    sizes = np.diff(off)
    if off[0] != 0 or off[-1] != len(conn) or (sizes < 3).any():
        raise CountMismatchError(path, f"patch {name!r}: polygons with fewer than 3 points or "
                                 "offsets that do not match the connectivity",
                                 check="connectivity")
    if conn.size and (conn.min() < 0 or conn.max() >= len(pts)):
        raise CountMismatchError(path, f"patch {name!r}: connectivity refers to point "
                                 f"{int(conn.max())} of {len(pts)}", check="connectivity range")
    used = pts[np.unique(conn)] if conn.size else pts
    if len(used) > 2:
        # the faces' points span a plane at least: on one line (or one point) every
        # face has zero area, which a reader gives when it returns zeros for a
        # coordinate array it cannot read
        spread = np.linalg.svd(used - used.mean(axis=0), compute_uv=False)
        if spread[1] <= 1e-12 * max(spread[0], np.finfo(float).tiny):
            raise FormatError(path, f"patch {name!r}: the {len(used)} points of its faces lie "
                              "on one line or point, so every face has zero area (a reader "
                              "returns zeros for a coordinate it cannot read)",
                              check="degenerate patch", hint="the file is damaged: re-export it")
    if not np.isfinite(vals).all():
        raise NonFiniteDataError(f"{where}: patch {name!r}: {field!r} has NaN "
                                 "or inf; the solver diverged or the export is damaged")


# ----------------------------------------------------------------- readers
def _generic_kind(
    operating_pressure: float | None, rho_inf: float | None, where: str
) -> tuple[float, str, float, dict]:
    """(factor, kind, offset, metadata) of a generic reader's pressure.

    The rule of every generic reader, written once: the values are Pa, absolute;
    ``operating_pressure`` makes them gauge with that offset; ``rho_inf`` (a
    positive, finite density) multiplies kinematic values into Pa, gauge.
    """
    if operating_pressure is None:
        kind, offset = "absolute", 0.0
        meta: dict = {"pressure_note": "units not stored in the file: taken as Pa"}
    else:
        kind, offset = "gauge", float(operating_pressure)
        meta = {"pressure_note": "gauge, offset = operating_pressure argument"}
    factor = 1.0
    if rho_inf is not None:
        factor, kind = check_rho_inf(rho_inf, where), "gauge"
        meta["rho_inf"] = factor
    return factor, kind, offset, meta


def _split_by_patch_id(mesh: Any, path: os.PathLike[str]) -> list[tuple[str, Any]] | None:
    """Patches of a single dataset written by :meth:`Surface.to_pyvista`.

    That writer stores the patch of each cell in the cell array ``patch_id`` and
    the names in the field array ``patch_names``; without both, None.
    """
    if "patch_id" not in mesh.cell_data or "patch_names" not in mesh.field_data:
        return None
    ids = np.asarray(mesh.cell_data["patch_id"]).astype(np.int64)
    names = [str(n) for n in np.asarray(mesh.field_data["patch_names"]).tolist()]
    if ids.size and (ids.min() < 0 or ids.max() >= len(names)):
        raise FormatError(path, f"cell array 'patch_id' refers to patch {int(ids.max())} but "
                          f"field 'patch_names' lists {len(names)} names")
    return [(name, mesh.extract_cells(np.flatnonzero(ids == k)))
            for k, name in enumerate(names) if (ids == k).any()]


def read_vtk(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
    format_name: str = "vtk",
) -> Surface:
    """Any surface pyvista reads (VTK legacy/XML, STL, PLY, OBJ, VTM) with a pressure array.

    Every block of a multi-block file is a patch; a single dataset is one patch
    named after the file.  Parameters as :func:`cfd_postproc.io.read_surface`;
    ``rho_inf`` multiplies the values (kinematic pressure) when given.
    """
    import pyvista as pv

    p = check_file(path)
    validate_vtk_file(p)
    with vtk_reading(p, "pyvista/VTK"):
        data = pv.read(p)
    blocks = flatten_blocks(data, p.name.split(".")[0])
    if not blocks:
        raise FormatError(p, "the file holds no cells", hint="is it a complete export?")
    if len(blocks) == 1:
        blocks = _split_by_patch_id(blocks[0][1], p) or blocks
    factor, kind, offset, meta = _generic_kind(operating_pressure, rho_inf, str(p))
    src = SourceInfo(p, format_name, None, None, meta)
    surf = surface_from_blocks(
        blocks,
        source=src,
        pressure_field=pressure_field,
        factor=factor,
        pressure_kind=kind,
        pressure_offset=offset,
        patches=patches,
    )
    return surf


def read_cgns(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> Surface:
    """The boundary patches (``BC_t``) of a CGNS file (HDF5 or ADF) as a Surface.

    Patches of the same name in several zones are merged.  With no BC patches
    in the file, the zones themselves are used (surface zones kept as they are,
    volume zones reduced to their outer boundary).
    """
    import pyvista as pv

    p = check_file(path)
    factor, kind, offset, meta = _generic_kind(operating_pressure, rho_inf, str(p))

    def read() -> tuple[Any, list[str], list[str]]:
        reader = pv.CGNSReader(str(p))
        reader.load_boundary_patch = True
        reader.enable_all_bases()
        reader.enable_all_families()
        reader.enable_all_cell_arrays()
        reader.enable_all_point_arrays()
        times = list(getattr(reader, "time_values", []) or [])
        if times:
            reader.set_active_time_value(choose_time(times, time, str(p)))
        return reader.read(), list(reader.base_array_names), list(reader.family_array_names)

    # the CGNS library aborts or crashes on some damaged ADF/HDF5 files, whose
    # internals are not checked here: another process reads the file first
    trial_read(p, "the CGNS reader", _CGNS_TRIAL)
    with vtk_reading(p, "the CGNS reader", fail_on=_CGNS_ERROR):
        data, bases, families = read()
    blocks = [(n, b) for n, b in _cgns_patches(data)]
    internal = False
    if not blocks:
        blocks = [(n, b) for n, b in flatten_blocks(data) if n == "Internal"]
        internal = True
    meta.update(
        {
            "bases": bases,
            "families": families,
            "patches_from": "zones (no BC patches)" if internal else "BC_t patches",
        }
    )
    src = SourceInfo(p, "cgns", None, None, meta)
    return surface_from_blocks(
        blocks,
        source=src,
        pressure_field=pressure_field,
        factor=factor,
        pressure_kind=kind,
        pressure_offset=offset,
        patches=patches,
    )


_CGNS_ERROR = re.compile(r"\bADF \d+|cgio_|CGNS error|Error", re.IGNORECASE)
"""What the CGNS library prints when it cannot read a node (VTK then returns zeros)."""

_CGNS_TRIAL = """
from vtkmodules.vtkIOCGNSReader import vtkCGNSReader
r = vtkCGNSReader()
r.SetFileName(path)
r.SetLoadBndPatch(True)
r.EnableAllBases()
r.EnableAllFamilies()
r.EnableAllCellArrays()
r.EnableAllPointArrays()
r.Update()
"""


def _cgns_patches(data: Any) -> list[tuple[str, Any]]:
    import pyvista as pv

    out: list[tuple[str, Any]] = []

    def walk(block: Any) -> None:
        if not isinstance(block, pv.MultiBlock):
            return
        for i in range(block.n_blocks):
            name = block.get_block_name(i)
            child = block[i]
            if name == "Patches" and isinstance(child, pv.MultiBlock):
                out.extend(flatten_blocks(child))
            else:
                walk(child)

    walk(data)
    return out


def read_ensight(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> Surface:
    """An EnSight Gold case (``.case``/``.encas``): every part is a patch, at ``time``."""
    import pyvista as pv

    p = check_file(path)
    factor, kind, offset, meta = _generic_kind(operating_pressure, rho_inf, str(p))
    validate_ensight(p)  # VTK's reader loops or crashes on damaged counts
    with vtk_reading(p, "the EnSight reader"):
        reader = pv.EnSightReader(str(p))
        times = list(reader.time_values)
        t = choose_time(times, time, str(p)) if times else None
        if t is not None:
            reader.set_active_time_value(t)
        data = reader.read()
    blocks = flatten_blocks(data)
    meta["times"] = times
    src = SourceInfo(p, "ensight", t, None, meta)
    return surface_from_blocks(
        blocks,
        source=src,
        pressure_field=pressure_field,
        factor=factor,
        pressure_kind=kind,
        pressure_offset=offset,
        patches=patches,
    )


def read_tecplot(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> Surface:
    """A Tecplot ASCII file (``TITLE``/``VARIABLES``/``ZONE``): every zone is a patch.

    Binary ``.plt`` is not readable by VTK: export Tecplot ASCII instead.
    """
    import pyvista as pv

    p = check_file(path)
    with p.open("rb") as fh:
        head = fh.read(8)
    if head.startswith(b"#!TDV"):
        raise FormatError(
            p, "binary Tecplot (.plt) cannot be read", hint="export Tecplot ASCII from the solver"
        )
    factor, kind, offset, meta = _generic_kind(operating_pressure, rho_inf, str(p))
    # VTK's Tecplot reader reads '5.0e-0Z' as 5.0 and crashes on some damaged
    # files: the file is checked against its declared zone sizes first
    validate_tecplot(p)
    with vtk_reading(p, "the Tecplot reader"):
        reader = pv.TecplotReader(str(p))
        reader.enable_all_data_arrays() if hasattr(reader, "enable_all_data_arrays") else None
        data = reader.read()
    blocks = flatten_blocks(data)
    if not blocks:
        raise FormatError(p, "no zone with cells found", hint="is the file complete?")
    src = SourceInfo(p, "tecplot", None, None, meta)
    return surface_from_blocks(
        blocks,
        source=src,
        pressure_field=pressure_field,
        factor=factor,
        pressure_kind=kind,
        pressure_offset=offset,
        patches=patches,
    )
