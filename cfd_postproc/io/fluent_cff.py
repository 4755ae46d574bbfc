"""Fluent native CFF case/data files (``.cas.h5`` + ``.dat.h5``).

Geometry and face values come from VTK's FLUENT CFF reader with face zones
switched on (``ReadFacesOn`` + ``EnableAllFaceArrays``: without them VTK returns
only the cell zone).  The HDF5 structure is read with h5py for what VTK does
not give: the zone types (default selection: zones of type wall, Fluent type
3), the adjacent cell ``c0`` of each face, and the settings (operating
pressure, reference depth of 2-D cases, solver version).

Conventions
-----------
* ``SV_P`` is Fluent's static pressure, gauge relative to the operating
  pressure.  The operating pressure is read from the case settings
  (``(operating-pressure 101325)`` in ``settings/Rampant Variables``) and set as
  ``pressure_offset``; the ``operating_pressure`` argument overrides it (the
  SourceInfo records both).
* Fluent orders face nodes so that the right-hand-rule normal points from the
  face's ``c0`` cell (the fluid, for boundary faces) outwards: out of the
  fluid into the body, this package's convention; faces are kept as written.
  In 2-D cases a face is an edge n0 -> n1 and its area vector is
  ``depth * (dy, -dx, 0)`` (the 3-D rule applied to the edge extruded along +z),
  ``depth`` being the case's reference depth (1 m by default).
  ``metadata["faces_towards_c0"]`` counts faces whose area vector points
  towards their c0 cell centre (0 for a consistent file).
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import (
    CfdPostprocError,
    CountMismatchError,
    FormatError,
    MissingDependencyError,
    MissingFieldError,
    NonFiniteDataError,
)
from ..surface import SourceInfo, Surface
from ._common import (
    AREA_LIMIT,
    COORDINATE_LIMIT,
    PRESSURE_LIMIT,
    VALUE_LIMIT,
    check_bounds,
    check_file,
    unknown_patch_error,
)
from ._vtk import vtk_reading
from .vtk_generic import surface_from_blocks

__all__ = ["FLUENT_ZONE_TYPES", "read_cff", "read_cff_zones"]

FLUENT_ZONE_TYPES = {
    2: "interior", 3: "wall", 4: "pressure-inlet", 5: "pressure-outlet", 7: "symmetry",
    8: "periodic-shadow", 9: "pressure-far-field", 10: "velocity-inlet", 12: "periodic",
    14: "fan", 20: "mass-flow-inlet", 24: "interface", 31: "parent", 36: "outflow",
    37: "axis",
}
"""Fluent face-zone type codes (``zoneType`` in ``meshes/1/faces/zoneTopology``)."""


def _h5():
    try:
        import h5py
    except ImportError as exc:  # pragma: no cover - h5py is a dependency
        msg = "reading Fluent CFF files needs h5py (pip install h5py)"
        raise MissingDependencyError(msg) from exc
    return h5py


def _data_file(cas: Path) -> Path:
    name = cas.name
    if name.endswith(".cas.h5"):
        return cas.with_name(name[: -len(".cas.h5")] + ".dat.h5")
    return cas


def read_cff_zones(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Zones and settings of a ``.cas.h5``: ``zones`` {name: (type, first id, last id)},
    ``settings`` (operating pressure, reference depth, dimension, origin).
    """
    h5py = _h5()
    p = check_file(path)
    try:
        with h5py.File(p, "r") as f:
            mesh = f["meshes/1"]
            zt = mesh["faces/zoneTopology"]
            names = zt["name"][0].decode().split(";")
            types = zt["zoneType"][()]
            lo, hi = zt["minId"][()], zt["maxId"][()]
            dim = int(np.asarray(mesh.attrs["dimension"]).ravel()[0])
            rv = f["settings/Rampant Variables"][0].decode(errors="replace")
            origin = f["settings/Origin"][0].decode(errors="replace")
            c0 = np.concatenate([f[f"meshes/1/faces/c0/{k}"][()]
                                 for k in sorted(f["meshes/1/faces/c0"], key=int)])
    except OSError as exc:
        raise FormatError(p, f"not a readable HDF5 Fluent case ({exc})",
                          check="HDF5 structure") from exc
    except KeyError as exc:
        raise FormatError(p, f"not a Fluent CFF case: missing {exc}",
                          check="HDF5 structure") from exc
    except Exception as exc:  # damaged datasets: h5py/numpy errors of any kind
        raise FormatError(p, f"the Fluent CFF case is damaged ({type(exc).__name__}: {exc})",
                          check="HDF5 structure") from exc
    if not (len(names) == len(types) == len(lo) == len(hi)):
        raise FormatError(p, f"{len(names)} zone names for {len(types)} zone types",
                          check="declared count")
    zones = {
        n: (FLUENT_ZONE_TYPES.get(int(t), f"type-{int(t)}"), int(a), int(b))
        for n, t, a, b in zip(names, types, lo, hi, strict=True)
    }
    settings: dict[str, Any] = {"dimension": dim, "origin": origin}
    for key in ("operating-pressure", "reference-depth"):
        m = re.search(rf"\({key}\s+([-+0-9.eE]+)\)", rv)
        if m:
            settings[key] = float(m.group(1))
    return {"zones": zones, "settings": settings, "c0": c0}


def _h5_face_values(dat: Path, field: str) -> np.ndarray | None:
    """All face values of ``field`` in a ``.dat.h5`` (every section, by face id), read
    and decompressed by h5py, which raises on a truncated file or a damaged chunk;
    None when the data file has no such face field.
    """
    h5py = _h5()
    try:
        with h5py.File(dat, "r") as f:
            grp = f.get(f"results/1/phase-1/faces/{field}")
            if grp is None:
                return None
            keys = sorted(grp, key=lambda k: int(k) if k.isdigit() else 0)
            return np.concatenate([np.asarray(grp[k][()], dtype=np.float64).ravel()
                                   for k in keys])
    except Exception as exc:  # OSError (truncated), decompression and h5py errors
        raise FormatError(dat, f"the Fluent CFF data file is damaged ({type(exc).__name__}: "
                          f"{exc})", check="HDF5 integrity") from exc


def read_cff(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> Surface:
    """Wall face zones of a Fluent CFF case/data pair as a Surface.

    Parameters
    ----------
    path : path-like
        The ``.cas.h5`` (its ``.dat.h5`` must sit beside it).
    patches : sequence of str, optional
        Face zones to read (any type); default: all wall zones.
    pressure_field : str, optional
        Face array; default ``SV_P``.
    operating_pressure : float, optional
        Operating pressure [Pa]; default: the case setting.
    time, rho_inf
        Not used (one data file holds one solution).
    """
    import pyvista as pv

    p = check_file(path)
    info = read_cff_zones(p)
    zones, settings = info["zones"], info["settings"]
    dat = _data_file(p)
    if not dat.is_file():
        raise MissingFieldError(
            f"{p}: no data file {dat.name} beside the case: the case holds the mesh only; "
            "write the data (File > Write > Data) or copy the .dat.h5 next to it"
        )
    walls = [n for n, (t, _, _) in zones.items() if t == "wall"]
    faces = [n for n, (t, _, _) in zones.items() if t != "interior"]
    if patches is None:
        wanted = walls
        if not wanted:
            raise MissingFieldError(f"{p}: no wall zone; face zones: {', '.join(faces)}")
    else:
        wanted = [patches] if isinstance(patches, str) else list(patches)
        if any(w not in zones for w in wanted):
            raise unknown_patch_error(str(p), wanted, list(zones))
    field = pressure_field or "SV_P"
    # VTK's reader gives zeros or garbage for a truncated or damaged data file:
    # the values are read with h5py first (which checks) and compared below
    h5_values = _h5_face_values(dat, field)
    if h5_values is not None:
        if not np.isfinite(h5_values).all():
            k = int(np.flatnonzero(~np.isfinite(h5_values))[0])
            raise NonFiniteDataError(f"{dat}: face field {field!r} has NaN or inf (face id "
                                     f"{k + 1}); the solver diverged or the file is damaged")
        pressure = field == "SV_P"
        check_bounds(h5_values, PRESSURE_LIMIT if pressure else VALUE_LIMIT, dat,
                     f"face field {field!r}", kinds="pressure bound, Pa" if pressure
                     else "bound of any exported quantity")
    with vtk_reading(p, "VTK's FLUENT CFF reader"):
        reader = pv.FLUENTCFFReader(str(p))
        reader.reader.ReadFacesOn()
        reader.reader.EnableAllFaceArrays()
        data = reader.read()
    if data is None or data.n_blocks == 0:
        raise FormatError(p, "VTK's FLUENT CFF reader returned nothing", check="VTK reader")
    names = [data.get_block_name(i) for i in range(data.n_blocks)]
    cells = data[0]
    blocks = []
    for n in wanted:
        if n not in names:
            raise FormatError(p, f"VTK returned no block for face zone {n!r}")
        b = data[names.index(n)]
        if field not in b.cell_data:
            raise MissingFieldError(
                f"{p}: face zone {n!r} has no {field!r}; arrays: {', '.join(b.cell_data.keys())}"
            )
        _, lo, hi = zones[n]
        if h5_values is not None:
            mine = h5_values[lo - 1 : hi] if 1 <= lo <= hi <= h5_values.size else None
            theirs = np.asarray(b.cell_data[field], dtype=np.float64)
            if mine is None or mine.shape != theirs.shape or not np.array_equal(
                    mine.astype(np.float32), theirs.astype(np.float32)):
                raise CountMismatchError(
                    dat, f"face zone {n!r} (face ids {lo}..{hi}): VTK's {field!r} values differ "
                    f"from the HDF5 data ({theirs.size} vs "
                    f"{0 if mine is None else mine.size} values)", check="VTK cross-check")
        blocks.append((n, b))

    op = settings.get("operating-pressure")
    meta: dict[str, Any] = {
        "pressure_field": field,
        "pressure_kind_note": "SV_P is gauge static pressure (relative to operating pressure)",
        "operating_pressure_case": op,
        "zone_types": {n: zones[n][0] for n in wanted},
        "dimension": settings["dimension"],
        "data_file": str(dat),
    }
    if operating_pressure is not None:
        offset = float(operating_pressure)
        meta["operating_pressure_source"] = "argument"
    elif op is not None:
        offset = op
        meta["operating_pressure_source"] = "case settings (operating-pressure)"
    else:
        offset = 0.0
        meta["operating_pressure_source"] = "unknown: offset 0, pass operating_pressure="
    kind = "gauge" if field == "SV_P" else "absolute"
    src = SourceInfo(p, "fluent-cff", None, settings["origin"], meta)
    cc = np.asarray(cells.cell_centers().points) if cells is not None else None
    if settings["dimension"] == 2:
        surf = _surface_2d(blocks, field, kind, offset, src, settings)
    else:
        surf = surface_from_blocks(
            blocks, source=src, pressure_field=field, pressure_kind=kind, pressure_offset=offset
        )
    if cc is not None:
        try:
            towards = _count_towards_c0(surf, info["c0"], zones, wanted, cc)
        except (IndexError, ValueError) as exc:
            raise FormatError(p, f"face zone ids do not match the c0 cells ({exc})",
                              check="declared count") from exc
        meta["faces_towards_c0"] = towards
        surf = replace(surf, source=SourceInfo(p, "fluent-cff", None, settings["origin"], meta))
    return surf


def _surface_2d(blocks, field, kind, offset, src, settings) -> Surface:
    depth = float(settings.get("reference-depth", 1.0))
    centres, areas, pres, pids = [], [], [], []
    for k, (_, b) in enumerate(blocks):
        from vtkmodules.util.numpy_support import vtk_to_numpy

        cellarr = b.GetCells()
        off = vtk_to_numpy(cellarr.GetOffsetsArray())
        conn = vtk_to_numpy(cellarr.GetConnectivityArray())
        if not np.all(np.diff(off) == 2):
            raise FormatError(src.path, "2-D face zone with faces of more than 2 nodes")
        pts = np.asarray(b.points, dtype=np.float64)
        p0, p1 = pts[conn[0::2]], pts[conn[1::2]]
        d = p1 - p0
        a = np.zeros_like(d)
        a[:, 0], a[:, 1] = d[:, 1] * depth, -d[:, 0] * depth
        centres.append(0.5 * (p0 + p1))
        areas.append(a)
        pres.append(np.asarray(b.cell_data[field], dtype=np.float64))
        pids.append(np.full(len(d), k, dtype=np.int32))
    meta = dict(src.metadata)
    meta["depth"] = depth
    c, a, pr = np.concatenate(centres), np.concatenate(areas), np.concatenate(pres)
    for arr, lim, what, kind_ in ((c, COORDINATE_LIMIT, "face centres", "coordinate bound, m"),
                                  (a, AREA_LIMIT, "face areas", "area bound, m^2"),
                                  (pr, PRESSURE_LIMIT, f"pressure {field!r}",
                                   "pressure bound, Pa")):
        if not np.isfinite(arr).all():
            raise NonFiniteDataError(f"{src.path}: {what} have NaN or inf")
        check_bounds(arr, lim, src.path, what, kinds=kind_)
    try:
        return Surface.from_face_vectors(
            c, a, pr,
            patch_ids=np.concatenate(pids), patch_names=[n for n, _ in blocks],
            pressure_kind=kind, pressure_offset=offset,
            source=SourceInfo(src.path, src.format, None, src.program, meta),
        )
    except CfdPostprocError:
        raise
    except ValueError as exc:
        raise FormatError(src.path, f"the face zones do not make a surface ({exc})",
                          check="surface consistency") from exc


def _count_towards_c0(surf: Surface, c0, zones, wanted, cc) -> int:
    """Faces whose area vector points towards their c0 cell (0 when consistent)."""
    ids = np.concatenate([np.arange(zones[n][1], zones[n][2] + 1) for n in wanted])
    if len(ids) != surf.n_faces:
        return -1
    cell = c0[ids - 1].astype(np.int64) - 1
    if cell.max() >= len(cc):
        return -1
    to_cell = cc[cell] - surf.face_centres
    return int(((to_cell * surf.face_areas).sum(axis=1) > 0).sum())
