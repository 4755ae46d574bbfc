"""Readers of CFD exports: one registry, one module per format.

Every reader returns the package's small types: :class:`~cfd_postproc.surface.Surface`
(wall faces with pressure in Pa), lists of :class:`~cfd_postproc.surface.Profile`,
:class:`ForceHistory`/:class:`CoefficientHistory` (the solver's own force
output, to compare with our integration) or a DataFrame (Fluent reports).

Dispatch (``format="auto"``) looks at the content first and the name second
(the first bytes, gunzipped when needed; directories by their layout), see
:func:`detect_format`.  ``available_formats()`` lists the names accepted by
``format=`` and by the CLI's ``--format``.

Readers never compute coefficients, never flip faces (the orientation check
of the integration does) and raise the errors of :mod:`cfd_postproc.errors`
on bad input.
"""

from __future__ import annotations

import importlib
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pandas as pd

from ..errors import MissingInputError, UnsupportedFormatError
from ..surface import Profile, Surface
from ._common import head_bytes, is_time_name, strip_gz
from .openfoam_forces import CoefficientHistory, ForceHistory, ForceSample

__all__ = [
    "CoefficientHistory",
    "ForceHistory",
    "ForceSample",
    "FormatInfo",
    "available_formats",
    "detect_format",
    "format_info",
    "read_force_coefficients",
    "read_forces",
    "read_profiles",
    "read_report",
    "read_surface",
]

Kind = Literal["surface", "profiles", "forces", "coefficients", "report"]


@dataclass(frozen=True)
class FormatInfo:
    """One entry of the registry.

    Attributes
    ----------
    name : str
        Format name (``format=`` / ``--format``).
    kind : {"surface", "profiles", "forces", "coefficients", "report"}
        What the reader returns.
    description : str
        Which files, one line.
    reader : str
        ``"module:function"`` inside :mod:`cfd_postproc.io`.
    extensions : tuple of str
        File-name endings recognised when the content does not decide.
    """

    name: str
    kind: Kind
    description: str
    reader: str
    extensions: tuple[str, ...] = ()

    def load(self) -> Callable:
        """The reader function."""
        mod, func = self.reader.split(":")
        return getattr(importlib.import_module(f"{__name__}.{mod}"), func)


_REGISTRY: dict[str, FormatInfo] = {
    f.name: f
    for f in (
        FormatInfo("openfoam", "surface", "OpenFOAM case directory (wall patches; "
                   "reconstructed or processor*)", "openfoam_case:read_case", (".foam",)),
        FormatInfo("openfoam-surface", "surface", "OpenFOAM surfaces FO, surfaceFormat vtk "
                   "(.vtk legacy, .vtp XML), file or postProcessing/<name>[/<time>]",
                   "openfoam_surface:read_surfaces"),
        FormatInfo("openfoam-raw", "surface", "OpenFOAM surfaces FO, surfaceFormat raw "
                   "(needs area_x area_y area_z columns)", "openfoam_surface:read_surfaces",
                   (".raw",)),
        FormatInfo("fluent-cff", "surface", "Fluent CFF case/data .cas.h5 + .dat.h5 "
                   "(wall face zones)", "fluent_cff:read_cff", (".cas.h5",)),
        FormatInfo("fluent-ascii", "surface", "Fluent Export > Solution Data > ASCII "
                   "(cellnumber ... x/y/z-face-area)", "fluent_ascii:read_ascii"),
        FormatInfo("cgns", "surface", "CGNS (HDF5 or ADF), boundary patches",
                   "vtk_generic:read_cgns", (".cgns", ".adf")),
        FormatInfo("ensight", "surface", "EnSight Gold case (.case/.encas), parts as patches",
                   "vtk_generic:read_ensight", (".case", ".encas")),
        FormatInfo("tecplot", "surface", "Tecplot ASCII (.dat/.tec), zones as patches",
                   "vtk_generic:read_tecplot", (".tec", ".plt")),
        FormatInfo("vtk", "surface", "anything pyvista reads: VTK/VTU/VTP/VTM/STL/PLY/OBJ "
                   "with a pressure array", "vtk_generic:read_vtk",
                   (".vtk", ".vtp", ".vtu", ".vtm", ".stl", ".ply", ".obj", ".vts", ".vtr")),
        FormatInfo("openfoam-sets", "profiles", "OpenFOAM sets FO, setFormat raw (.xy) or csv",
                   "openfoam_sets:read_sets", (".xy",)),
        FormatInfo("fluent-xy", "profiles", "Fluent XY plot file ((xy/key/label ...) curves)",
                   "fluent_xy:read_xy"),
        FormatInfo("openfoam-forces", "forces", "OpenFOAM forces FO (force.dat+moment.dat, "
                   "forces.dat), restarts merged", "openfoam_forces:read_forces"),
        FormatInfo("openfoam-coeffs", "coefficients", "OpenFOAM forceCoeffs FO "
                   "(coefficient.dat, forceCoeffs.dat)",
                   "openfoam_forces:read_force_coefficients"),
        FormatInfo("fluent-report", "report", "Fluent report file .out (restarts merged) "
                   "or monitor .csv", "fluent_out:read_report", (".out",)),
    )
}


def available_formats(kind: Kind | None = None) -> list[str]:
    """Names of the registered formats (of one kind, or all)."""
    return [n for n, f in _REGISTRY.items() if kind is None or f.kind == kind]


def format_info(name: str) -> FormatInfo:
    """The registry entry of a format name; UnsupportedFormatError lists the valid ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnsupportedFormatError(
            f"unknown format {name!r}; supported: {', '.join(available_formats())}"
        ) from None


def _supported_text() -> str:
    return "; ".join(f"{f.name} ({f.description})" for f in _REGISTRY.values())


# --------------------------------------------------------------- detection
_VTK_FILES = (".vtk", ".vtp")


def _detect_dir(p: Path) -> str | None:
    if (p / "system" / "controlDict").is_file():
        return "openfoam"
    subdirs = [d for d in p.iterdir() if d.is_dir() and is_time_name(d.name)]
    look = [p, *sorted(subdirs, key=lambda d: float(d.name))[-1:]]
    names = [strip_gz(f).lower() for d in look for f in d.iterdir() if f.is_file()]
    if any(re.match(r"^(force|forces)(_\d+)?\.dat$", n) for n in names):
        return "openfoam-forces"
    if any(re.match(r"^(coefficient|forcecoeffs)(_\d+)?\.dat$", n) for n in names):
        return "openfoam-coeffs"
    if any(n.endswith(_VTK_FILES) for n in names):
        return "openfoam-surface"
    if any(n.endswith(".raw") for n in names):
        return "openfoam-raw"
    if any(n.endswith((".xy", ".csv")) for n in names):
        return "openfoam-sets"
    return None


def _in_postprocessing(p: Path) -> bool:
    return "postProcessing" in p.resolve().parts


def _detect_file(p: Path) -> str | None:
    head = head_bytes(p, 4096)
    name = strip_gz(p).lower()
    if head.startswith(b"\x89HDF"):
        if name.endswith((".cas.h5", ".dat.h5", ".cas", ".dat")):
            return "fluent-cff"
        if name.endswith((".cgns", ".hdf", ".h5")):
            return "cgns"
    if b"ADF Database" in head[:64] or name.endswith(".cgns"):
        return "cgns"
    if name.endswith((".cas", ".dat")) and head.lstrip().startswith(b"("):
        # legacy Fluent case/data (Scheme-like sections): VTK's vtkFLUENTReader
        # reads their cell zones only, never the boundary faces a wall
        # integration needs, so there is no reader to give them to
        raise UnsupportedFormatError(
            f"{p}: a legacy Fluent .cas/.dat file: VTK reads only its cell zones, not the "
            "wall face zones; write the case and data in CFF format (.cas.h5 + .dat.h5, "
            "Fluent 2020 R1 and later), or export the walls (File > Export > Solution Data: "
            "ASCII with x/y/z-face-area, CGNS or EnSight)"
        )
    text = head.decode("latin-1")
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    first = lines[0] if lines else ""
    if first.startswith("#"):
        low = first.lstrip("#").strip().lower()
        if low.startswith("force coefficients") or low.startswith("force and moment coeff"):
            return "openfoam-coeffs"
        if low.startswith(("force", "moment")):
            return "openfoam-forces"
        if re.match(r"^#\s*\S+\s+(POINT_DATA|FACE_DATA)\s+\d+", first):
            return "openfoam-raw"
    if first.startswith("# vtk DataFile") or (first.startswith("<?xml") or "<VTKFile" in text):
        # OpenFOAM's writers store the solution time as FieldData TimeValue
        foam = _in_postprocessing(p) or "TimeValue" in text
        return "openfoam-surface" if foam else "vtk"
    if "((xy/key/label" in text or first.startswith("(title"):
        return "fluent-xy"
    if first.startswith('"') and len(lines) >= 3 and lines[2].startswith('("'):
        return "fluent-report"
    if re.match(r"^\s*(nodenumber|cellnumber)\b", first):
        return "fluent-ascii"
    if first.lower().startswith("iteration,") or first.lower().startswith('"iteration"'):
        return "fluent-report"
    up = text.upper()
    if first.upper().startswith(("TITLE", "VARIABLES")) and "ZONE" in up:
        return "tecplot"
    if re.search(r"^\s*FORMAT\s*$", text, re.MULTILINE) and "ensight" in text.lower():
        return "ensight"
    if first.startswith("FoamFile") or "FoamFile" in text[:1200]:
        return "openfoam" if p.name == "controlDict" else None
    if name.endswith(".foam"):
        return "openfoam"
    if name.endswith((".xy", ".csv")) and _in_postprocessing(p):
        return "openfoam-sets"
    if name.endswith(".csv") and re.match(r"^(x,y,z|distance|x|y|z),", first):
        return "openfoam-sets"
    for f in _REGISTRY.values():
        if f.extensions and name.endswith(f.extensions):
            return f.name
    return None


def detect_format(path: str | os.PathLike[str]) -> str:
    """The registered format of a file or directory, from its content, then its name.

    Raises
    ------
    FileNotFoundError
        The path does not exist.
    UnsupportedFormatError
        No reader recognises it (the message lists the supported formats).
    """
    p = Path(path)
    if not p.exists():
        msg = f"{p}: no such file or directory"
        raise MissingInputError(msg)
    if p.is_dir():
        fmt = _detect_dir(p)
    elif p.suffix == ".foam":  # the usual empty marker file of a case
        fmt = "openfoam"
    elif p.stat().st_size == 0:
        from ..errors import FormatError

        raise FormatError(p, "the file is empty", hint="re-export it from the solver")
    else:
        fmt = _detect_file(p)
    if fmt is None:
        raise UnsupportedFormatError(
            f"{p}: not a recognised CFD export; supported: {_supported_text()}; "
            "pass format= if the file is one of these"
        )
    return fmt


def _resolve(path, format: str, kind: Kind) -> FormatInfo:
    name = detect_format(path) if format == "auto" else format
    info = format_info(name)
    if info.kind != kind:
        funcs = {"surface": "read_surface", "profiles": "read_profiles", "forces": "read_forces",
                 "coefficients": "read_force_coefficients", "report": "read_report"}
        raise UnsupportedFormatError(
            f"{path}: is {name} ({info.description}), which gives {info.kind}: use "
            f"{funcs[info.kind]}(); formats for {funcs[kind]}(): "
            f"{', '.join(available_formats(kind))}"
        )
    return info


# --------------------------------------------------------------- public API
def read_surface(
    path: str | os.PathLike[str],
    *,
    format: str = "auto",
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> Surface:
    """Read a wall surface with pressure from any supported export.

    Parameters
    ----------
    path : path-like
        File or directory.
    format : str
        ``"auto"`` or one of :func:`available_formats` ``("surface")``.
    time : "latest" or float
        Solution time for formats with several (OpenFOAM cases and
        postProcessing directories, EnSight).
    patches : sequence of str, optional
        Patch / zone names to keep; unknown names raise UnknownPatchError
        listing the available ones.  Default: the format's walls (OpenFOAM
        ``type wall`` patches, Fluent wall zones) or everything in the file.
    rho_inf : float, optional
        Free-stream density [kg/m³]; required when the pressure is kinematic
        (incompressible OpenFOAM).
    pressure_field : str, optional
        Name of the pressure field/column/array (format default otherwise).
    operating_pressure : float, optional
        Fluent operating pressure [Pa] (gauge offset) when the file does not say.

    Returns
    -------
    Surface
        Pressure in Pa; ``pressure_kind``/``pressure_offset`` and
        ``source.metadata`` say what the file held.
    """
    info = _resolve(path, format, "surface")
    kwargs = dict(time=time, patches=patches, rho_inf=rho_inf, pressure_field=pressure_field,
                  operating_pressure=operating_pressure)
    if info.name == "openfoam-raw":
        kwargs["raw"] = True
    elif info.name == "openfoam-surface":
        kwargs["raw"] = False
    elif info.name == "vtk":
        kwargs["format_name"] = "vtk"
    return info.load()(path, **kwargs)


def read_profiles(
    path: str | os.PathLike[str],
    *,
    format: str = "auto",
    pressure_field: str | None = None,
    time: str | float = "latest",
    rho_inf: float | None = None,
    operating_pressure: float | None = None,
) -> list[Profile]:
    """Read 1-D pressure profiles: OpenFOAM sets (raw/xy/csv) or Fluent XY files.

    Parameters
    ----------
    path : path-like
        File, or a sets time / function-object directory.
    format : str
        ``"auto"``, ``"openfoam-sets"`` or ``"fluent-xy"``.
    pressure_field : str, optional
        Column (sets) or plotted quantity (Fluent XY) to return.
    time : "latest" or float
        Time directory for a sets function-object directory.
    rho_inf : float, optional
        Density for kinematic OpenFOAM pressure.
    operating_pressure : float, optional
        Fluent operating pressure [Pa].

    Returns
    -------
    list of Profile
        In file order, unsorted, ``side="unknown"``.
    """
    info = _resolve(path, format, "profiles")
    if info.name == "fluent-xy":
        return info.load()(path, pressure_field=pressure_field,
                           operating_pressure=operating_pressure)
    return info.load()(path, time=time, pressure_field=pressure_field, rho_inf=rho_inf)


def read_forces(path: str | os.PathLike[str]) -> ForceHistory:
    """An OpenFOAM ``forces`` history (file or ``postProcessing/<name>``), restarts merged."""
    from .openfoam_forces import read_forces as _read

    return _read(path)


def read_force_coefficients(path: str | os.PathLike[str]) -> CoefficientHistory:
    """An OpenFOAM ``forceCoeffs`` history (file or directory), restarts merged."""
    from .openfoam_forces import read_force_coefficients as _read

    return _read(path)


def read_report(path: str | os.PathLike[str]) -> pd.DataFrame:
    """A Fluent report file ``.out`` (restarts merged by iteration) or monitor CSV."""
    from .fluent_out import read_report as _read

    return _read(path)
