"""OpenFOAM case directories: wall-patch pressure at one time, through VTK's
OpenFOAM reader (``pyvista.OpenFOAMReader`` / ``POpenFOAMReader``).

* Boundary patches only (never the internal mesh).  By default the patches of
  type ``wall`` in ``constant/polyMesh/boundary``; ``patches=`` picks any.
* Reconstructed (time directories in the case) or decomposed (``processor*``):
  ``case_type="auto"`` takes the layout with the later latest time, and the
  reconstructed one on a tie.
* A case without a ``.foam`` file works: the reader is pointed at
  ``system/controlDict`` (VTK takes the case from it).  Gzipped mesh and field
  files (``writeCompression on``) are read by VTK.
* ``p`` is Pa (absolute) when its ``dimensions`` are [1 -1 -2 0 0 0 0]
  (compressible solvers) and p/ρ [0 2 -2 0 0 0 0] for incompressible solvers,
  which needs ``rho_inf`` and gives gauge pressure (relative to the solver's
  arbitrary level).
* VTK's reader stores points and fields in single precision (relative
  rounding about 6e-8): forces integrated from them match OpenFOAM's own to
  about 1e-7, well inside engineering needs, but not bit for bit.
* Faces keep OpenFOAM's orientation: boundary-face area vectors point out of
  the domain, i.e. out of the fluid into the body; centres and areas are
  recomputed from the points the way OpenFOAM does.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from ..errors import (
    CountMismatchError,
    FormatError,
    InvalidArgumentError,
    MissingFieldError,
    MissingInputError,
)
from ..surface import SourceInfo, Surface
from ._common import (
    choose_time,
    foam_header_version,
    foam_pressure_dimensions,
    is_time_name,
    pressure_conversion,
    read_text,
    unknown_patch_error,
)
from ._vtk import vtk_reading
from .vtk_generic import surface_from_blocks

__all__ = ["case_layout", "is_case_dir", "read_boundary", "read_case"]

CaseType = Literal["auto", "reconstructed", "decomposed"]


def is_case_dir(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is an OpenFOAM case directory (or its ``.foam`` file / controlDict)."""
    p = Path(path)
    if p.is_file():
        return p.suffix == ".foam" or (p.name == "controlDict" and p.parent.name == "system")
    return p.is_dir() and (p / "system" / "controlDict").is_file()


def _case_root(path: Path) -> Path:
    if path.is_file():
        return path.parent.parent if path.name == "controlDict" else path.parent
    return path


def _time_dirs(root: Path) -> list[str]:
    return [d.name for d in root.iterdir() if d.is_dir() and is_time_name(d.name)]


def case_layout(case: str | os.PathLike[str]) -> dict[str, list[float]]:
    """The times available reconstructed (``"reconstructed"``) and in ``processor0``."""
    root = _case_root(Path(case))
    out = {"reconstructed": sorted(float(t) for t in _time_dirs(root))}
    proc = root / "processor0"
    out["decomposed"] = sorted(float(t) for t in _time_dirs(proc)) if proc.is_dir() else []
    return out


_COMMENT_RE = re.compile(r"//[^\n]*|/\*.*?\*/", re.DOTALL)
_ENTRY_RE = re.compile(r"([^\s{}();]+)\s*\{([^{}]*)\}")
_TYPE_RE = re.compile(r"\btype\s+([^\s;]+)\s*;")
_NFACES_RE = re.compile(r"\bnFaces\s+(\d+)\s*;")


def read_boundary(path: str | os.PathLike[str]) -> dict[str, str]:
    """Patch name -> type from a ``constant/polyMesh/boundary`` file (gzip allowed)."""
    return {n: t for n, (t, _) in _boundary_entries(path).items()}


_BTOKEN_RE = re.compile(r'"[^"]*"|[{}();]|[^\s{}();]+')


def _check_boundary_syntax(p: Path, text: str) -> None:
    """The structure of a boundary file (VTK's OpenFOAM reader crashes on a damaged one):
    ``N ( name { key value; ... } ... )`` with N entries, balanced braces, every
    entry with ``type``, integer ``nFaces`` and ``startFace``, the patches
    contiguous (each starts where the previous one ends).
    """
    toks = _BTOKEN_RE.findall(text)
    k = 0

    def fail(msg: str) -> FormatError:
        return FormatError(p, msg, check="boundary file syntax",
                           hint="the boundary file is damaged: re-run blockMesh or copy it again")

    if k >= len(toks) or not toks[k].isdigit():
        raise fail("the patch list must start with its count")
    n = int(toks[k])
    k += 1
    if k >= len(toks) or toks[k] != "(":
        raise fail("'(' expected after the patch count")
    k += 1
    starts: list[tuple[str, int, int]] = []
    for _ in range(n):
        if k + 1 >= len(toks) or toks[k] in "{}();" or toks[k + 1] != "{":
            raise fail(f"'<patch name> {{' expected, found {' '.join(toks[k:k + 2])[:40]!r}")
        name = toks[k]
        k += 2
        entry: dict[str, list[str]] = {}
        while k < len(toks) and toks[k] != "}":
            key = toks[k]
            if key in "{}();":
                raise fail(f"patch {name!r}: a keyword expected, found {key!r}")
            k += 1
            vals: list[str] = []
            depth = 0
            while k < len(toks) and (toks[k] != ";" or depth):
                if toks[k] in "({":
                    depth += 1
                elif toks[k] in ")}":
                    depth -= 1
                    if depth < 0:
                        raise fail(f"patch {name!r}: unbalanced {toks[k]!r}")
                vals.append(toks[k])
                k += 1
            k += 1
            entry[key] = vals
        if k >= len(toks):
            raise fail(f"patch {name!r} is not closed")
        k += 1
        nf, sf = entry.get("nFaces", []), entry.get("startFace", [])
        if "type" not in entry:
            raise fail(f"patch {name!r} has no type")
        if len(nf) != 1 or not nf[0].isdigit() or len(sf) != 1 or not sf[0].isdigit():
            raise fail(f"patch {name!r} needs integer nFaces and startFace")
        starts.append((name, int(sf[0]), int(nf[0])))
    if k >= len(toks) or toks[k] != ")" or len(toks) != k + 1:
        raise CountMismatchError(p, f"the boundary file declares {n} patches and holds "
                                 "another number of entries", check="declared count")
    for (a, sa, na), (b, sb, _) in zip(starts, starts[1:], strict=False):
        if sb != sa + na:
            raise CountMismatchError(p, f"patch {b!r} starts at face {sb}, {a!r} ends at "
                                     f"{sa + na}", check="declared count")


def _boundary_entries(path: str | os.PathLike[str]) -> dict[str, tuple[str, int | None]]:
    """Patch name -> (type, nFaces or None) from a boundary file."""
    p = Path(path)
    if not p.exists() and Path(str(p) + ".gz").exists():
        p = Path(str(p) + ".gz")
    text = _COMMENT_RE.sub(" ", read_text(p))
    start = text.find("FoamFile")
    if start >= 0:
        close = text.find("}", start)
        text = text[close + 1 :]
    _check_boundary_syntax(p, text)
    out: dict[str, tuple[str, int | None]] = {}
    for m in _ENTRY_RE.finditer(text):
        t = _TYPE_RE.search(m.group(2))
        if t is None:
            line = text[: m.start()].count("\n") + 1
            raise FormatError(p, f"patch {m.group(1)!r} has no type", line=line)
        nf = _NFACES_RE.search(m.group(2))
        out[m.group(1)] = (t.group(1), int(nf.group(1)) if nf else None)
    if not out:
        raise FormatError(p, "no patches found in the boundary file")
    return out


def read_case(
    path: str | os.PathLike[str],
    *,
    time: str | float = "latest",
    patches: Sequence[str] | None = None,
    rho_inf: float | None = None,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
    case_type: CaseType = "auto",
) -> Surface:
    """Wall-patch pressure of an OpenFOAM case at one time.

    Parameters
    ----------
    path : path-like
        Case directory, its ``.foam`` file or its ``system/controlDict``.
    time : "latest" or float
        Solution time [s] (the time directory's value).
    patches : sequence of str, optional
        Patches to read; default: every patch of type ``wall``.
    rho_inf : float, optional
        Free-stream density [kg/m³], required when ``p`` is kinematic.
    pressure_field : str, optional
        Field name; default ``p``.
    operating_pressure : float, optional
        Not used by OpenFOAM (accepted for a uniform reader signature).
    case_type : {"auto", "reconstructed", "decomposed"}
        Which layout to read.

    Returns
    -------
    Surface
        Cell (face) pressure in Pa, one patch per OpenFOAM patch; metadata has
        ``case_type``, ``pressure_dimensions``, ``patch_types`` and ``times``.
    """
    import pyvista as pv

    src_path = Path(path)
    if not src_path.exists():
        msg = f"{src_path}: no such file or directory"
        raise MissingInputError(msg)
    root = _case_root(src_path)
    where = str(root)
    if not (root / "system" / "controlDict").is_file():
        raise FormatError(
            root, "not an OpenFOAM case (no system/controlDict)", hint="give the case directory"
        )
    layout = case_layout(root)
    if case_type == "auto":
        rec, dec = layout["reconstructed"], layout["decomposed"]
        case_type = "decomposed" if dec and (not rec or max(dec) > max(rec)) else "reconstructed"
    if case_type not in ("reconstructed", "decomposed"):
        msg = f"{where}: case_type must be auto, reconstructed or decomposed, got {case_type!r}"
        raise InvalidArgumentError(msg)
    mesh_root = root / "processor0" if case_type == "decomposed" else root
    if not (mesh_root / "constant" / "polyMesh").is_dir():
        raise FormatError(
            mesh_root / "constant" / "polyMesh",
            "no mesh (constant/polyMesh) found",
            hint="run blockMesh, or read the decomposed case (processor*)",
        )
    entries = _boundary_entries(mesh_root / "constant" / "polyMesh" / "boundary")
    types = {n: t for n, (t, _) in entries.items()}
    physical = [n for n, t in types.items() if t not in ("processor", "processorCyclic", "empty")]
    if patches is None:
        wanted = [n for n in physical if types[n] == "wall"]
        if not wanted:
            raise MissingFieldError(
                f"{where}: no patch of type wall; patches: {', '.join(physical)}; "
                "name the patches to read with patches="
            )
    else:
        wanted = [patches] if isinstance(patches, str) else list(patches)
        if any(w not in physical for w in wanted):
            raise unknown_patch_error(where, wanted, physical)
    field = pressure_field or "p"
    times = layout[case_type]
    t = choose_time(times, time, where)
    tname = _time_name(mesh_root, t)

    reader_cls = pv.POpenFOAMReader if case_type == "decomposed" else pv.OpenFOAMReader
    with vtk_reading(root, "VTK's OpenFOAM reader"):
        reader = reader_cls(str(root / "system" / "controlDict"))
        if case_type == "decomposed":
            reader.case_type = "decomposed"
            reader.reader.UpdateInformation()
        reader.skip_zero_time = False
        reader.cell_to_point_creation = False
        reader.disable_all_patch_arrays()
        vtk_names = set(reader.patch_array_names)
        for n in wanted:
            name = f"patch/{n}" if f"patch/{n}" in vtk_names else n
            reader.enable_patch_array(name)
        reader.disable_all_cell_arrays()
        if field not in reader.cell_array_names:
            raise MissingFieldError(
                f"{where}: no field {field!r} at time {t:g} ({case_type}); fields: "
                f"{', '.join(reader.cell_array_names) or 'none'}"
            )
        reader.enable_cell_array(field)
        reader.set_active_time_value(t)
        data = reader.read()
    boundary = data["boundary"] if data is not None and "boundary" in data.keys() else None
    if boundary is None:
        raise FormatError(root, f"VTK returned no boundary patches at time {t:g}")
    blocks = []
    for n in wanted:
        b = boundary[n] if n in boundary.keys() else None
        if b is None or field not in b.cell_data:
            raise MissingFieldError(f"{where}: patch {n!r} has no {field!r} values at time {t:g}")
        declared = entries[n][1]
        if case_type == "reconstructed" and declared is not None and b.n_cells != declared:
            raise CountMismatchError(
                mesh_root / "constant" / "polyMesh" / "boundary",
                f"patch {n!r} declares nFaces {declared}, VTK read {b.n_cells} faces",
                check="declared count")
        blocks.append((n, b))

    _check_constraint_types(mesh_root, tname, field, types)
    dims = foam_pressure_dimensions(mesh_root, field, [tname])
    conv = pressure_conversion(dims, rho_inf, where, field)
    field_file = mesh_root / tname / field
    program = foam_header_version(field_file if field_file.exists() else Path(f"{field_file}.gz"))
    meta = {
        **conv.metadata,
        "case_type": case_type,
        "pressure_field": field,
        "pressure_dimensions": dims or "unknown",
        "patch_types": {n: types[n] for n in wanted},
        "times": times,
    }
    src = SourceInfo(root, "openfoam", t, f"OpenFOAM {program}" if program else "OpenFOAM", meta)
    return surface_from_blocks(
        blocks, source=src, pressure_field=field, factor=conv.factor, pressure_kind=conv.kind
    )


_CONSTRAINT_TYPES = ("symmetryPlane", "symmetry", "empty", "wedge", "cyclic", "cyclicAMI",
                     "processor", "processorCyclic")
_BFIELD_ENTRY_RE = re.compile(r"([^\s{}();]+)\s*\{[^{}]*?\btype\s+([^\s;]+)\s*;")


def _check_constraint_types(root: Path, tname: str, field: str, types: dict[str, str]) -> None:
    """The field's boundary types agree with the mesh's constraint patch types.

    OpenFOAM requires a constraint patch (symmetryPlane, empty, wedge, cyclic ...)
    to carry the same type in every field; a boundary file whose patch types were
    damaged (two type lines swapped) would otherwise select other wall patches.
    """
    f = root / tname / field
    f = f if f.is_file() else Path(f"{f}.gz")
    if not f.is_file():
        return
    text = _COMMENT_RE.sub(" ", read_text(f))
    k = text.find("boundaryField")
    if k < 0:
        return
    for m in _BFIELD_ENTRY_RE.finditer(text, k):
        name, ftype = m.group(1).strip('"'), m.group(2)
        mtype = types.get(name)
        if mtype is None:
            continue
        if (mtype in _CONSTRAINT_TYPES or ftype in _CONSTRAINT_TYPES) and mtype != ftype:
            raise FormatError(
                root / "constant" / "polyMesh" / "boundary",
                f"patch {name!r} is of type {mtype!r} in the mesh but {ftype!r} in {f.name} "
                "(constraint types must agree)", check="patch types",
                hint="the boundary file or the field file is damaged",
            )


def _time_name(root: Path, t: float) -> str:
    for name in _time_dirs(root):
        if abs(float(name) - t) <= 1e-9 * max(1.0, abs(t)):
            return name
    return f"{t:g}"
