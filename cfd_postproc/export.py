"""Integrated surfaces for ParaView, Tecplot and other tools: p, Cp and each face's loads.

:func:`surface_dataset` (pure) builds a :class:`pyvista.PolyData` of a surface
with, per face, the pressure ``p`` [Pa] (cell or point data, as read), ``Cp``
when a free stream is given, ``patch_id`` (names in the field array
``patch_names``), and the face's pressure force ``force_N`` [N] and moment
``moment_Nm`` [N m] about the reference point (:func:`cfd_postproc.integrate.face_loads`),
whose sums are what ``cfd-postproc integrate`` prints.

:func:`write_surface` writes it by suffix: ``.vtp``/``.vtk`` through VTK, and
through meshio the formats of other tools: ``.dat`` (Tecplot ASCII, vectors as
``force_N_0 … _2``), ``.vtu``, ``.xdmf``.  meshio's writers take triangles and
quadrilaterals; a surface with other polygons is written to VTK formats only
(the error says so).  :func:`write_collection` writes a ParaView ``.pvd`` over
angles of attack or times.  Writes are atomic (temporary file, then rename).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidArgumentError, MissingConnectivityError
from .integrate import face_loads
from .surface import Surface

__all__ = ["MESHIO_FORMATS", "VTK_FORMATS", "surface_dataset", "write_collection",
           "write_surface"]

VTK_FORMATS = (".vtp", ".vtk")
"""Suffixes written by VTK itself (any polygons)."""

MESHIO_FORMATS = {".dat": "tecplot", ".vtu": "vtu", ".xdmf": "xdmf"}
"""Suffix → meshio format (triangles and quadrilaterals)."""


def surface_dataset(
    surface: Surface,
    *,
    p_ref: float = 0.0,
    ref_point: ArrayLike = (0.0, 0.0, 0.0),
    q_pa: float | None = None,
    p_inf_pa: float | None = None,
):
    """The surface as a PolyData with p, Cp, patch ids and each face's force and moment.

    Parameters
    ----------
    surface : Surface
        With connectivity (a surface of face centres alone has nothing to draw).
    p_ref : float
        Pressure subtracted in the loads [Pa], as in :func:`integrate_pressure`.
    ref_point : (3,) array_like
        Moment reference point [m].
    q_pa, p_inf_pa : float, optional
        Free-stream dynamic and static pressure [Pa]: with both, ``Cp = (p − p∞)/q``.
    """
    if not surface.has_connectivity:
        msg = f"{surface.source.describe()}: a surface without connectivity cannot be exported"
        raise MissingConnectivityError(msg)
    mesh = surface.to_pyvista()
    force, moment = face_loads(surface, p_ref=p_ref, ref_point=ref_point)
    mesh.cell_data["force_N"] = force
    mesh.cell_data["moment_Nm"] = moment
    mesh.field_data["ref_point_m"] = np.asarray(ref_point, float)
    mesh.field_data["p_ref_Pa"] = np.array([float(p_ref)])
    if (q_pa is None) != (p_inf_pa is None):
        raise InvalidArgumentError("Cp needs both the dynamic and the static free-stream pressure")
    if q_pa is not None:
        if not q_pa > 0:
            raise InvalidArgumentError(f"q must be positive [Pa], got {q_pa!r}")
        cp = (surface.absolute_pressure() - float(p_inf_pa)) / float(q_pa)
        data = mesh.cell_data if surface.pressure_location == "cell" else mesh.point_data
        data["Cp"] = cp
    return mesh


def _atomic(path: Path, write) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_surface(mesh, path: str | os.PathLike[str]) -> Path:
    """Write a dataset of :func:`surface_dataset` by the suffix of ``path``.

    Raises
    ------
    InvalidArgumentError
        An unknown suffix (the message lists the known ones), or polygons other
        than triangles and quadrilaterals for a meshio format.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext in VTK_FORMATS:
        return _atomic(p, lambda t: mesh.save(t, binary=True))
    if ext not in MESHIO_FORMATS:
        known = ", ".join((*VTK_FORMATS, *MESHIO_FORMATS))
        raise InvalidArgumentError(f"{p}: unknown export format {ext!r}; use one of {known}")
    import meshio
    from vtkmodules.util.numpy_support import vtk_to_numpy

    polys = mesh.GetPolys()
    offsets = vtk_to_numpy(polys.GetOffsetsArray()).astype(np.int64)
    conn = vtk_to_numpy(polys.GetConnectivityArray()).astype(np.int64)
    sizes = np.diff(offsets)
    kinds = {3: "triangle", 4: "quad"}
    other = sorted(set(np.unique(sizes).tolist()) - set(kinds))
    if other:
        raise InvalidArgumentError(
            f"{p}: {MESHIO_FORMATS[ext]} takes triangles and quadrilaterals; this surface has "
            f"faces of {other} vertices: write .vtp")
    groups = [(n, np.flatnonzero(sizes == n)) for n in sorted(kinds) if (sizes == n).any()]
    cells = [(kinds[n], conn[offsets[idx][:, None] + np.arange(n)]) for n, idx in groups]
    order = np.concatenate([idx for _, idx in groups])
    split = np.cumsum([len(idx) for _, idx in groups])[:-1]
    cell_data = {name: np.split(np.asarray(mesh.cell_data[name])[order], split)
                 for name in mesh.cell_data.keys()}
    out = meshio.Mesh(np.asarray(mesh.points), cells,
                      point_data={k: np.asarray(v) for k, v in mesh.point_data.items()},
                      cell_data=cell_data)
    return _atomic(p, lambda t: meshio.write(t, out, file_format=MESHIO_FORMATS[ext]))


def write_collection(entries: Sequence[tuple[float, str | os.PathLike[str]]],
                     path: str | os.PathLike[str]) -> Path:
    """A ParaView ``.pvd`` collection: ``(step, dataset file)`` pairs, e.g. over α [deg].

    Dataset paths are written relative to the ``.pvd``'s folder, so the folder
    can be moved as a whole.
    """
    p = Path(path)
    rows = []
    for step, file in entries:
        rel = os.path.relpath(Path(file).resolve(), p.parent.resolve())
        rows.append(f'    <DataSet timestep="{float(step):.17g}" part="0" file={quoteattr(rel)}/>')
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    return _atomic(p, lambda t: t.write_text(text, encoding="utf-8"))
