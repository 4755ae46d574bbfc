"""Mutation fuzzing of the cfd_postproc readers (used by test_fuzz.py; runnable by hand).

Every *target* is one reader on one real sample (tests/data/openfoam_tiny, the
shared samples) or, where no real file exists (Fluent XY and ASCII exports),
a small synthetic file written here.  One file of the target is mutated,
deterministically from a seed, by one of the mutation classes below; the
reader runs in a separate worker process (VTK's readers can segfault), which
returns either the error or a *digest* of the result: named 2-D float arrays
whose rows are the records of the file (points, faces, samples, rows).

Verdict for one input:

* ``typed``: an error of :mod:`cfd_postproc.errors` (or FileNotFoundError for a
  mutation that removed a referenced file);
* ``equal``: the digest equals the intact file's;
* ``accepted``: a result that differs where the mutation may legitimately
  change data: every row of every array is a row of the intact result
  (truncation at a line end, deleted/duplicated/swapped lines) or, for
  flipped bytes and short garbage, at most ``FLIP_NOVEL_ROWS`` rows are new
  (a flipped digit is a different but well-formed number, which no text
  format can detect);
* ``undetectable``: a swap of two lines of the same shape (the same count of
  numbers and nothing else), e.g. a line of points with a line of velocities
  in legacy VTK: a valid file with other numbers, which no check of the format
  can see; counted apart, not a failure;
* a failure: ``foreign`` (an exception of another type), ``crash`` (the
  worker died: a segfault), ``hang`` (no answer within the timeout),
  ``stderr`` (something was printed to stderr: VTK's log must go to logging),
  ``different`` (numbers the mutation cannot explain: a cut-short number, an
  injected 1e308 that was accepted, a changed result of a data-preserving
  mutation).

Run by hand::

    python -m tests.cfd_postproc.io.fuzz_harness --n 1500 [--targets a,b] [--seed 1]

prints a table of the figures per target and writes the failing inputs to
``--keep DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import select
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
TINY = REPO / "tests" / "data" / "openfoam_tiny" / "serial"

MUTATIONS = (
    "truncate", "flip", "delete_line", "duplicate_line", "swap_lines", "token_nan",
    "token_inf", "token_1e308", "latin1", "utf16", "garbage", "nul_block", "crlf",
)
"""The mutation classes; ``crlf`` (line ends rewritten) is the one that keeps the data."""
PRESERVING = {"crlf"}
FLIP_NOVEL_ROWS = 2
TIMEOUT_S = 180.0


def samples_dir() -> Path:
    """The shared samples, found as the test suite finds them (``AERODB_SAMPLES`` ...)."""
    from tests.conftest import _samples_dir

    return _samples_dir()


# ------------------------------------------------------------------ targets
@dataclass(frozen=True)
class Target:
    """One reader on one sample.

    Attributes
    ----------
    name : str
        Target name.
    files : dict
        Relative path in the work directory -> source (a Path, or a callable
        writing the file, or "zip:<member prefix>" from the OpenFOAM zip).
    mutate : str
        The relative path of the file that is mutated.
    call : str
        Reader call, ``"function"`` of :mod:`cfd_postproc.io` (or ``module:function``).
    arg : str
        The relative path handed to the reader.
    kwargs : dict
        Keyword arguments of the call.
    text : bool
        Whether the mutated file is text (line, token and encoding mutations
        apply; binary files get truncation, flips and overwriting garbage).
    swap_novel : int
        Rows a swap of two lines may change without any way of detecting it
        (Tecplot BLOCK data: each line holds 5 values of one variable, so a
        swap moves 10 nodes' coordinate).
    flip_novel : int
        Rows one changed number may change in the result: 2, except where the
        reader derives the result (Tecplot bricks reduced to their outer
        surface: a node number changed inside its range changes the faces of
        the brick and its neighbours).
    stream : bool
        The data is a whitespace-separated stream (legacy VTK, Tecplot), so a
        data line swapped with another data line or a blank one moves values
        without a trace.
    """

    name: str
    files: dict
    mutate: str
    call: str
    arg: str
    kwargs: dict = field(default_factory=dict)
    text: bool = True
    swap_novel: int = 0
    flip_novel: int = 2
    stream: bool = False


def _fluent_xy(path: Path) -> None:
    """A synthetic Fluent XY plot file (no real one is public): two curves."""
    x = np.linspace(0.0, 1.0, 41)
    lines = ['(title "Static Pressure")', '(labels "Position" "Static Pressure")', ""]
    for label, scale in (("wall-upper", 1.0), ("wall-lower", -0.5)):
        lines.append(f'((xy/key/label "{label}")')
        lines += [f"{v:.6e}\t{scale * (-1200.0 * np.sin(np.pi * v) + 35.5 * v):.6e}"
                  for v in x]
        lines += [")", ""]
    path.write_text("\n".join(lines), newline="\n")


def _fluent_ascii(path: Path) -> None:
    """A synthetic Fluent ASCII wall export (unit cube, 4 x 4 faces a side, face areas)."""
    n = 4
    u = (np.arange(n) + 0.5) / n
    a, b = (g.ravel() for g in np.meshgrid(u, u, indexing="ij"))
    rows = []
    cell = 1
    for axis in range(3):
        for side, sign in ((0.0, 1.0), (1.0, -1.0)):
            for k in range(n * n):
                c = [0.0, 0.0, 0.0]
                s = [0.0, 0.0, 0.0]
                others = [q for q in range(3) if q != axis]
                c[axis], c[others[0]], c[others[1]] = side, a[k], b[k]
                s[axis] = sign / n**2
                p = 101325.0 - 950.0 * c[0] + 12.5 * c[1] * c[2]
                rows.append(f"{cell:10d},{c[0]:16.9E},{c[1]:16.9E},{c[2]:16.9E},{p:16.9E},"
                            f"{s[0]:16.9E},{s[1]:16.9E},{s[2]:16.9E}")
                cell += 1
    head = ("cellnumber,    x-coordinate,    y-coordinate,    z-coordinate,        pressure,"
            "     x-face-area,     y-face-area,     z-face-area")
    path.write_text(head + "\n" + "\n".join(rows) + "\n", newline="\n")


def targets() -> dict[str, Target]:
    """Every fuzz target, by name."""
    s = samples_dir()
    pp = TINY / "postProcessing"
    leg = pp / "surfacesVtkLegacy" / "0.003"
    vtp = pp / "surfacesVtp" / "0.003"
    out: list[Target] = [
        Target("legacy-vtk", {"pp/s/0.003/ramp.vtk": leg / "ramp.vtk"}, "pp/s/0.003/ramp.vtk",
               "read_surface", "pp/s/0.003/ramp.vtk", {"format": "openfoam-surface"},
               stream=True),
        Target("vtp-tiny", {"pp/s/0.003/ramp.vtp": vtp / "ramp.vtp"}, "pp/s/0.003/ramp.vtp",
               "read_surface", "pp/s/0.003/ramp.vtp", {"format": "openfoam-surface"}),
        Target("vtp-v2412", {"y.vtp": s / "openfoam-surface-vtp" /
                             "v2412_cuttingPlane_yNormal.vtp"}, "y.vtp",
               "read_surface", "y.vtp", {"format": "openfoam-surface"}),
        Target("vtp-zlib", {"body.vtp": "sphere_vtp"}, "body.vtp", "read_surface", "body.vtp",
               {"format": "vtk"}),
        Target("raw-table", {"p_freeSurface.raw": s / "openfoam-surface-raw" /
                             "p_freeSurface.raw"}, "p_freeSurface.raw",
               "openfoam_surface:read_raw_table", "p_freeSurface.raw"),
        Target("raw-tiny", {"p_ramp.raw": pp / "surfacesRaw" / "0.003" / "p_ramp.raw"},
               "p_ramp.raw", "openfoam_surface:read_raw_table", "p_ramp.raw"),
        Target("sets-xy", {"wallLine_p.xy": pp / "wallLine" / "0.003" / "wallLine_p.xy"},
               "wallLine_p.xy", "read_profiles", "wallLine_p.xy", {"format": "openfoam-sets"}),
        Target("sets-csv", {"wallLine_p.csv": pp / "wallLineCsv" / "0.003" / "wallLine_p.csv"},
               "wallLine_p.csv", "read_profiles", "wallLine_p.csv",
               {"format": "openfoam-sets"}),
        Target("sets-T-xy", {"centreLine_T.xy": s / "openfoam-sets" / "centreLine_T.xy"},
               "centreLine_T.xy", "read_profiles", "centreLine_T.xy",
               {"format": "openfoam-sets", "pressure_field": "T"}),
        Target("sets-U-csv", {"centreLine_U.csv": s / "openfoam-sets" / "centreLine_U.csv"},
               "centreLine_U.csv", "read_profiles", "centreLine_U.csv",
               {"format": "openfoam-sets", "pressure_field": "U_0"}),
        Target("forces-esi", {"f/force.dat": s / "openfoam-forces" / "v2312_force.dat",
                              "f/moment.dat": s / "openfoam-forces" / "v2312_moment.dat"},
               "f/force.dat", "read_forces", "f/force.dat"),
        Target("moment-esi", {"f/force.dat": s / "openfoam-forces" / "v2312_force.dat",
                              "f/moment.dat": s / "openfoam-forces" / "v2312_moment.dat"},
               "f/moment.dat", "read_forces", "f/force.dat"),
        Target("forces-foundation", {"forces.dat": s / "openfoam-forces" / "of4.1_forces.dat"},
               "forces.dat", "read_forces", "forces.dat"),
        Target("forces-tiny", {"force.dat": pp / "forces_total" / "0" / "force.dat",
                               "moment.dat": pp / "forces_total" / "0" / "moment.dat"},
               "force.dat", "read_forces", "force.dat"),
        Target("coeffs-v2312", {"coefficient.dat": s / "openfoam-forcecoeffs" /
                                "v2312_coefficient.dat"}, "coefficient.dat",
               "read_force_coefficients", "coefficient.dat"),
        Target("coeffs-v2006", {"coefficient.dat": s / "openfoam-forcecoeffs" /
                                "v2006_coefficient.dat"}, "coefficient.dat",
               "read_force_coefficients", "coefficient.dat"),
        Target("coeffs-foundation", {"forceCoeffs.dat": s / "openfoam-forcecoeffs" /
                                     "of4.1_forceCoeffs.dat"}, "forceCoeffs.dat",
               "read_force_coefficients", "forceCoeffs.dat"),
        Target("fluent-out", {"torque-rfile.out": s / "fluent-report-out" / "torque-rfile.out"},
               "torque-rfile.out", "read_report", "torque-rfile.out"),
        Target("fluent-monitor-csv", {"mon.csv": s / "fluent-report-out" /
                                      "Auto-generated-monitors-data-static.csv"}, "mon.csv",
               "read_report", "mon.csv", {}),
        Target("fluent-xy", {"pressure.xy": _fluent_xy}, "pressure.xy", "read_profiles",
               "pressure.xy", {"format": "fluent-xy"}),
        Target("fluent-ascii", {"wall.csv": _fluent_ascii}, "wall.csv", "read_surface",
               "wall.csv", {"format": "fluent-ascii", "operating_pressure": 0.0}),
        Target("tecplot", {"t.dat": s / "tecplot-ascii" / "tecplot_ascii.dat"}, "t.dat",
               "read_surface", "t.dat", {"format": "tecplot", "pressure_field": "X Velocity"},
               swap_novel=10, flip_novel=40, stream=True),
        Target("ensight-geo", _ensight_files(s), "naca.gold.bin.geo", "read_surface",
               "naca.bin.case", {"format": "ensight", "pressure_field": "DENS", "time": 3.0},
               text=False),
        Target("ensight-dens", _ensight_files(s), "naca.gold.bin.DENS_3", "read_surface",
               "naca.bin.case", {"format": "ensight", "pressure_field": "DENS", "time": 3.0},
               text=False),
        Target("ensight-case", _ensight_files(s), "naca.bin.case", "read_surface",
               "naca.bin.case", {"format": "ensight", "pressure_field": "DENS", "time": 3.0}),
        Target("cgns-adf", {"sq.cgns": s / "cgns" / "sqnz_s.adf.cgns"}, "sq.cgns",
               "read_surface", "sq.cgns", {"format": "cgns", "pressure_field": "Density"},
               text=False),
        Target("fluent-cff-dat", _cff_files(s), "room.dat.h5", "read_surface", "room.cas.h5",
               {"format": "fluent-cff"}, text=False),
        Target("fluent-cff-cas", _cff_files(s), "room.cas.h5", "read_surface", "room.cas.h5",
               {"format": "fluent-cff"}, text=False),
        Target("openfoam-case-p", {"case": TINY}, "case/0.003/p", "read_surface", "case",
               {"format": "openfoam"}),
        Target("openfoam-case-boundary", {"case": TINY}, "case/constant/polyMesh/boundary",
               "read_surface", "case", {"format": "openfoam"}),
    ]
    return {t.name: t for t in out}


def _ensight_files(s: Path) -> dict:
    d = s / "ensight-gold"
    return {n: d / n for n in ("naca.bin.case", "naca.gold.bin.geo", "naca.gold.bin.DENS_1",
                               "naca.gold.bin.DENS_3")}


def _cff_files(s: Path) -> dict:
    d = s / "fluent-cff-h5"
    return {"room.cas.h5": d / "room.cas.h5", "room.dat.h5": d / "room.dat.h5"}


def setup(target: Target, work: Path) -> None:
    """Write the target's files into ``work`` (the mutated file uncompressed)."""
    import gzip

    for rel, src in target.files.items():
        dst = work / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if callable(src):
            src(dst)
        elif src == "sphere_vtp":
            import pyvista as pv

            sphere = pv.Sphere(radius=0.5, theta_resolution=12, phi_resolution=10)
            sphere.cell_data["pressure"] = 1.0e5 + np.arange(sphere.n_cells, dtype=float)
            sphere.save(dst)
        elif Path(src).is_dir():
            shutil.copytree(src, dst)
        else:
            shutil.copyfile(src, dst)
    m = work / target.mutate
    if not m.exists() and Path(str(m) + ".gz").exists():  # the case's fields are gzipped
        gz = Path(str(m) + ".gz")
        m.write_bytes(gzip.decompress(gz.read_bytes()))
        gz.unlink()


# ---------------------------------------------------------------- mutations
def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True)


def _number_spans(data: bytes) -> list[tuple[int, int]]:
    import re

    return [m.span() for m in re.finditer(rb"[-+]?\d+\.?\d*(?:[eE][-+]?\d+)?", data[:400_000])]


def _numeric_shape(line: bytes) -> int | None:
    """The count of number tokens of a line made of numbers only (None otherwise)."""
    words = line.split()
    if not words or any(_number_spans(w) != [(0, len(w))] for w in words):
        return None
    return len(words)


def _payload_shape(line: bytes) -> int | None:
    """1 for a line that is one base64 payload (XML VTK inline data), else None.

    Payloads carry no array name: two of them swapped that still pass the size
    checks (the same decoded size; compressed lengths may differ) put valid
    data under the other array's name, which nothing in the file can reveal.
    """
    import re

    s = line.strip()
    return 1 if len(s) >= 8 and re.fullmatch(rb"[A-Za-z0-9+/=]+", s) else None


def in_payload(original: bytes, mutated: bytes) -> bool:
    """Whether the one changed span of ``mutated`` lies in a base64 payload line."""
    at = make_patch(original, mutated)["offset"]
    start = original.rfind(b"\n", 0, at) + 1
    end = original.find(b"\n", at)
    return _payload_shape(original[start : end if end >= 0 else len(original)]) is not None


def same_shape_swap(original: bytes, mutated: bytes, stream: bool = False) -> bool:
    """Whether ``mutated`` is ``original`` with two lines of one shape swapped: lines of
    the same count of numbers and nothing else, or two base64 payloads."""
    a, b = _lines(original), _lines(mutated)
    if len(a) != len(b):
        return False
    diff = [i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y]
    if len(diff) != 2:
        return False
    i, j = diff
    for shape in (_numeric_shape, _payload_shape):
        sa, sb = shape(a[i]), shape(a[j])
        if sa is not None and sa == sb:
            return True
    if stream:  # numbers or blank, in a format where line breaks carry no meaning
        return all(not x.strip() or _numeric_shape(x) is not None for x in (a[i], a[j]))
    return False


def mutate(data: bytes, cls: str, rng: random.Random, *, text: bool = True) -> bytes:
    """One mutation of class ``cls`` of ``data`` (deterministic for a given rng state);
    garbage in a binary file (``text=False``) overwrites, it never shifts the bytes."""
    n = len(data)
    if cls == "truncate":
        return data[: rng.randrange(0, n)]
    if cls == "flip":
        b = bytearray(data)
        i = rng.randrange(n)
        b[i] ^= 1 << rng.randrange(8)
        return bytes(b)
    if cls in ("delete_line", "duplicate_line", "swap_lines"):
        lines = _lines(data)
        if len(lines) < 2:
            return data[:-1]
        i = rng.randrange(len(lines))
        if cls == "delete_line":
            del lines[i]
        elif cls == "duplicate_line":
            lines.insert(i, lines[i])
        else:
            j = rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
        return b"".join(lines)
    if cls.startswith("token_"):
        tok = {"token_nan": b"nan", "token_inf": b"-inf", "token_1e308": b"1e308"}[cls]
        spans = _number_spans(data)
        if not spans:
            return data + tok
        a, b_ = spans[rng.randrange(len(spans))]
        return data[:a] + tok + data[b_:]
    if cls == "latin1":
        # a non-ASCII letter where an ASCII one was, written in latin-1
        idx = [i for i in range(min(n, 200_000)) if 65 <= data[i] <= 122]
        i = rng.choice(idx) if idx else 0
        return data[:i] + "é".encode("latin-1") + data[i + 1 :]
    if cls == "utf16":
        return data.decode("latin-1").encode("utf-16" if rng.random() < 0.5 else "utf-16-le")
    if cls == "garbage":
        k = rng.randrange(1, 9)
        i = rng.randrange(n)
        junk = bytes(rng.randrange(256) for _ in range(k))
        insert = text and rng.random() < 0.5
        return data[:i] + junk + data[i:] if insert else data[:i] + junk + data[i + k :]
    if cls == "nul_block":
        i = rng.randrange(n)
        return data[:i] + b"\x00" * 8 + data[i + 8 :]
    if cls == "crlf":
        return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")
    raise ValueError(cls)


def applicable(target: Target) -> tuple[str, ...]:
    """Mutation classes that make sense for the target's file."""
    if target.text:
        return MUTATIONS
    return ("truncate", "flip", "garbage", "nul_block")


# ------------------------------------------------------------------- corpus
CORPUS = HERE / "fuzz_corpus" / "corpus.json"
"""Inputs that once failed: each a patch of a target's intact file (see fuzz_corpus/README)."""


def make_patch(original: bytes, mutated: bytes) -> dict:
    """The smallest single-span patch that turns ``original`` into ``mutated``."""
    a = 0
    n = min(len(original), len(mutated))
    while a < n and original[a] == mutated[a]:
        a += 1
    c = 0
    while c < n - a and original[-1 - c] == mutated[-1 - c]:
        c += 1
    return {"offset": a, "delete": len(original) - a - c,
            "insert_hex": mutated[a : len(mutated) - c].hex()}


def apply_patch(original: bytes, patch: dict) -> bytes:
    """``original`` with a :func:`make_patch` patch applied."""
    a, d = patch["offset"], patch["delete"]
    return original[:a] + bytes.fromhex(patch["insert_hex"]) + original[a + d :]


def corpus_entries() -> list[dict]:
    """The regression corpus (``fuzz_corpus/corpus.json``)."""
    return json.loads(CORPUS.read_text(encoding="utf-8"))


def run_corpus_entry(entry: dict, worker: Worker, base: Path) -> dict:
    """Set up the entry's target in ``base``, apply its patch, run the reader; the answer."""
    import hashlib

    target = targets()[entry["target"]]
    work = base / entry["id"]
    setup(target, work)
    mfile = work / target.mutate
    data = apply_patch(mfile.read_bytes(), entry["patch"])
    if hashlib.sha256(data).hexdigest() != entry["sha256"]:
        raise AssertionError(f"{entry['id']}: the patched input is not the recorded one "
                             "(has the sample changed?)")
    mfile.write_bytes(data)
    return worker.run(entry["target"], work)


# ------------------------------------------------------------------ digests
def digest(result: Any) -> dict[str, np.ndarray]:
    """Named 2-D float arrays (rows = records) of a reader's result."""
    import pandas as pd

    from cfd_postproc.io import CoefficientHistory, ForceHistory
    from cfd_postproc.io.openfoam_surface import RawTable
    from cfd_postproc.surface import Profile, Surface

    def col(a):
        a = np.asarray(a, dtype=np.float64)
        return a.reshape(len(a), -1) if a.ndim else a.reshape(1, 1)

    out: dict[str, np.ndarray] = {}
    if isinstance(result, Surface):
        if result.points is not None:
            out["points"] = col(result.points)
            sizes = np.diff(result.offsets)
            out["faces"] = col(sizes)
            out["connectivity"] = col(result.connectivity)
        else:
            out["centres_areas"] = np.hstack([col(result.face_centres), col(result.face_areas)])
        out["pressure"] = col(result.pressure)
        out["patch_ids"] = col(result.patch_ids)
        if result.wall_shear is not None:
            out["shear"] = col(result.wall_shear)
    elif isinstance(result, list) and all(isinstance(p, Profile) for p in result):
        for i, p in enumerate(result):
            cols = [col(p.x), col(p.pressure)]
            if p.points is not None:
                cols.append(col(p.points))
            out[f"profile{i}"] = np.hstack(cols)
    elif isinstance(result, ForceHistory):
        cols = [col(result.time)]
        for name in ("force", "force_pressure", "force_viscous", "force_porous", "moment",
                     "moment_pressure", "moment_viscous", "moment_porous"):
            v = getattr(result, name)
            if v is not None:
                cols.append(col(v))
        out["history"] = np.hstack(cols)
        if result.cofr is not None:
            out["cofr"] = col(result.cofr).reshape(1, -1)
    elif isinstance(result, CoefficientHistory):
        out["history"] = np.hstack([col(result.time)] + [col(v) for v in
                                                          result.coefficients.values()])
    elif isinstance(result, RawTable):
        out["table"] = result.data.to_numpy(dtype=np.float64)
    elif isinstance(result, pd.DataFrame):
        out["table"] = result.to_numpy(dtype=np.float64)
    else:
        raise TypeError(f"no digest for {type(result).__name__}")
    return out


def novel_rows(d: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> int:
    """Rows of ``d`` (all arrays) that are not rows of the same array in ``ref``."""
    count = 0
    for name, arr in d.items():
        r = ref.get(name)
        if r is None or r.shape[1:] != arr.shape[1:]:
            count += len(arr)
            continue
        known = {row.tobytes() for row in np.ascontiguousarray(r)}
        count += sum(row.tobytes() not in known for row in np.ascontiguousarray(arr))
    return count


def same_values(d: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> bool:
    """Whether the digests hold the same numbers, wherever they are (a swap of two lines
    of a value stream, such as legacy VTK or Tecplot BLOCK data, moves values between
    records without creating any)."""
    def pool(x: dict[str, np.ndarray]) -> np.ndarray:
        return np.sort(np.concatenate([a.ravel() for a in x.values()])) if x else np.zeros(0)

    a, b = pool(d), pool(ref)
    return a.shape == b.shape and bool(np.array_equal(a, b))


def equal(d: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> bool:
    """Whether two digests are the same numbers (bit for bit)."""
    return d.keys() == ref.keys() and all(
        d[k].shape == ref[k].shape and np.array_equal(d[k], ref[k]) for k in d)


BINARY_NOVEL_ROWS = 3
"""Rows that 8 overwritten bytes of a binary file may change (3 float32 values)."""


def verdict(cls: str, res: dict, ref: dict[str, np.ndarray], swap_novel: int = 0,
            flip_novel: int = FLIP_NOVEL_ROWS) -> str:
    """The verdict of one input (see the module docstring)."""
    if res["status"] == "crash":
        return "crash"
    if res["status"] == "hang":
        return "hang"
    if res.get("stderr"):
        return "stderr"
    if res["status"] == "error":
        return "typed" if res["typed"] else "foreign"
    d = res["digest"]
    if equal(d, ref):
        return "equal"
    if cls in PRESERVING:
        return "different"
    if cls == "swap_lines" and same_values(d, ref):
        return "accepted"  # the swap moved values (a stream format cannot tell), made none
    allowed = {"flip": flip_novel, "garbage": BINARY_NOVEL_ROWS,
               "nul_block": BINARY_NOVEL_ROWS, "swap_lines": swap_novel}.get(cls, 0)
    return "accepted" if novel_rows(d, ref) <= allowed else "different"


# ------------------------------------------------------------------- worker
def _call(target: Target, work: Path) -> Any:
    import importlib

    mod_name, _, func = target.call.rpartition(":")
    mod = importlib.import_module("cfd_postproc.io" + (f".{mod_name}" if mod_name else ""))
    return getattr(mod, func)(work / target.arg, **target.kwargs)


def worker_main() -> None:
    """Serve reads: one JSON request per stdin line, one JSON answer per stdout line."""
    import logging
    import warnings

    warnings.simplefilter("ignore")
    logging.disable(logging.CRITICAL)
    from cfd_postproc.errors import CfdPostprocError

    tmap = targets()
    out = sys.stdout
    for line in sys.stdin:
        req = json.loads(line)
        target, work = tmap[req["target"]], Path(req["work"])
        err_path = work.parent / f"{work.name}.stderr"
        fd = os.open(err_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        saved = os.dup(2)
        os.dup2(fd, 2)
        try:
            try:
                d = digest(_call(target, work))
                np.savez(work.parent / f"{work.name}.npz", **d)
                ans = {"status": "ok", "keys": list(d)}
            except (CfdPostprocError, FileNotFoundError) as exc:
                ans = {"status": "error", "typed": True, "type": type(exc).__name__,
                       "msg": str(exc)[:300]}
            except Exception as exc:
                ans = {"status": "error", "typed": False, "type": type(exc).__name__,
                       "msg": str(exc)[:300]}
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            os.close(fd)
        ans["stderr"] = err_path.read_text(errors="replace")[:500]
        out.write(json.dumps(ans) + "\n")
        out.flush()


class Worker:
    """A reader process; restarted after a crash or a hang."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH",
                                                                                 ""))
        self.proc = subprocess.Popen(
            [sys.executable, "-c", "from tests.cfd_postproc.io.fuzz_harness import worker_main;"
             " worker_main()"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            cwd=str(REPO), env=env, text=True, bufsize=1,
        )

    def run(self, target: str, work: Path, timeout: float = TIMEOUT_S) -> dict:
        """Run the target's reader on ``work``; the answer (with the digest loaded)."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        assert self.proc is not None and self.proc.stdin and self.proc.stdout
        try:
            self.proc.stdin.write(json.dumps({"target": target, "work": str(work)}) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            return self._died()
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            self.proc.kill()
            self.proc.wait()
            self._release()
            return {"status": "hang"}
        line = self.proc.stdout.readline()
        if not line:
            return self._died()
        ans = json.loads(line)
        if ans["status"] == "ok":
            with np.load(work.parent / f"{work.name}.npz") as z:
                ans["digest"] = {k: z[k] for k in ans["keys"]}
        return ans

    def _died(self) -> dict:
        assert self.proc is not None
        rc = self.proc.wait()
        self._release()
        return {"status": "crash", "rc": rc}

    def _release(self) -> None:
        """Close the pipes of a finished process."""
        if self.proc is not None:
            for pipe in (self.proc.stdin, self.proc.stdout):
                try:
                    if pipe is not None:
                        pipe.close()
                except OSError:
                    pass
        self.proc = None

    def close(self) -> None:
        """Stop the process."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.stdin.close()  # type: ignore[union-attr]
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._release()


# ------------------------------------------------------------------- driver
@dataclass
class Figures:
    """Counts of one target's run."""

    target: str
    inputs: int = 0
    verdicts: Counter = field(default_factory=Counter)
    failures: list[dict] = field(default_factory=list)
    seconds: float = 0.0


FAILING = ("foreign", "crash", "hang", "stderr", "different")


def fuzz_target(name: str, n: int, seed: int, worker: Worker, base: Path,
                keep: Path | None = None) -> Figures:
    """``n`` mutated inputs of one target; their verdicts."""
    tmap = targets()
    target = tmap[name]
    work = base / name
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    setup(target, work)
    mfile = work / target.mutate
    original = mfile.read_bytes()
    fig = Figures(name)
    t0 = time.monotonic()
    intact = worker.run(name, work)
    if intact["status"] != "ok":
        raise RuntimeError(f"{name}: the intact sample does not read: {intact}")
    ref = intact["digest"]
    classes = applicable(target)
    rng = random.Random(f"{seed}:{name}")
    for k in range(n):
        cls = classes[k % len(classes)]
        data = mutate(original, cls, rng, text=target.text)
        if data == original and cls not in PRESERVING:
            data = mutate(original, cls, rng, text=target.text)
        mfile.write_bytes(data)
        res = worker.run(name, work)
        # a digit run of a base64 payload replaced by 'nan' is 3 overwritten characters
        # of binary data (valid base64 letters): as garbage, not as a number token
        eff = "garbage" if cls.startswith("token_") and in_payload(original, data) else cls
        v = verdict(eff, res, ref, target.swap_novel, target.flip_novel)
        if v == "different" and cls == "swap_lines" and same_shape_swap(original, data,
                                                                         target.stream):
            v = "undetectable"
        fig.inputs += 1
        fig.verdicts[v] += 1
        if v in FAILING:
            info = {"target": name, "class": cls, "index": k, "verdict": v,
                    "detail": {k2: res.get(k2) for k2 in ("type", "msg", "rc", "stderr")}}
            fig.failures.append(info)
            if keep is not None:
                keep.mkdir(parents=True, exist_ok=True)
                stem = f"{name}-{cls}-{seed}-{k}"
                (keep / f"{stem}{Path(target.mutate).suffix or '.bin'}").write_bytes(data)
                (keep / f"{stem}.json").write_text(json.dumps(info, indent=1, default=str))
    mfile.write_bytes(original)
    fig.seconds = time.monotonic() - t0
    return fig


def main(argv: list[str] | None = None) -> int:
    """Command line: run the fuzz and print the figures per target."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=int(os.environ.get("FUZZ_N", "200")),
                    help="inputs per target")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--targets", default="")
    ap.add_argument("--keep", type=Path, default=None, help="folder for failing inputs")
    args = ap.parse_args(argv)
    names = [t for t in args.targets.split(",") if t] or list(targets())
    worker = Worker()
    total = Counter()
    base = Path(tempfile.mkdtemp(prefix="cfd_fuzz_"))
    print(f"{'target':24s} {'inputs':>6s} {'typed':>6s} {'equal':>6s} {'accept':>6s} "
          f"{'undet':>5s} {'FAIL':>5s} {'s':>6s}")
    try:
        for name in names:
            fig = fuzz_target(name, args.n, args.seed, worker, base, args.keep)
            v = fig.verdicts
            fails = sum(v[f] for f in FAILING)
            total.update(v)
            total["inputs"] += fig.inputs
            print(f"{name:24s} {fig.inputs:6d} {v['typed']:6d} {v['equal']:6d} "
                  f"{v['accepted']:6d} {v['undetectable']:5d} {fails:5d} {fig.seconds:6.1f}",
                  flush=True)
            for f in fig.failures[:5]:
                print("    ", json.dumps(f, default=str)[:300], flush=True)
    finally:
        worker.close()
        shutil.rmtree(base, ignore_errors=True)
    fails = sum(total[f] for f in FAILING)
    print(f"{'total':24s} {total['inputs']:6d} {total['typed']:6d} {total['equal']:6d} "
          f"{total['accepted']:6d} {total['undetectable']:5d} {fails:5d}")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())


__all__ = ["MUTATIONS", "Target", "Worker", "digest", "fuzz_target", "mutate", "targets",
           "verdict"]
