"""What VTK is handed, checked first, and what VTK says, sent to logging.

VTK's readers trust their input: a legacy file cut short gives zeros or
uninitialised memory, a flipped base64 character in an XML file gives 1e32,
a Tecplot token like ``5.0e-0Z`` reads as 5.0 and some damaged Tecplot files
crash the process.  The validators here check what each format lets one check
before VTK sees the file:

* legacy VTK (ASCII and BINARY, POLYDATA and UNSTRUCTURED_GRID): declared
  POINTS / POLYGONS / CELLS / CELL_TYPES / POINT_DATA / CELL_DATA counts and
  array sizes against the content, strict numbers, finite values, connectivity
  inside the point range, coordinates and pressures inside the bounds of
  :mod:`._common`;
* XML VTK (``.vtp``, ``.vtu``): well-formed XML with no DOCTYPE/entities,
  every DataArray decoded (ascii, inline base64, appended raw or base64;
  uncompressed or zlib/lzma/lz4 compressed) with its header sizes checked
  against the payload, its length against NumberOfPoints / NumberOfCells,
  then the same value checks;
* Tecplot ASCII: declared zone sizes (N/E or I, J, K) against the values and
  connectivity present, strict numbers, finite values, bounds, node numbers in
  ``1..N``.

:func:`vtk_reading` runs a VTK read with VTK's messages sent to the
``cfd_postproc.io.vtk`` logger (never to stderr) and turns VTK errors into
:class:`~cfd_postproc.errors.FormatError`.
"""

from __future__ import annotations

import base64
import binascii
import contextlib
import logging
import os
import re
import sys
import tempfile
import warnings
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from ..errors import (
    CfdPostprocError,
    CorruptDataError,
    CountMismatchError,
    FormatError,
    NonFiniteDataError,
    TruncatedFileError,
)
from ._common import (
    COORDINATE_LIMIT,
    PRESSURE_LIMIT,
    VALUE_LIMIT,
    check_bounds,
    decode_text,
    read_bytes,
    strict_floats,
)

__all__ = [
    "validate_legacy_vtk",
    "validate_tecplot",
    "validate_vtk_file",
    "validate_xml_vtk",
    "vtk_reading",
]

log = logging.getLogger("cfd_postproc.io.vtk")
log.addHandler(logging.NullHandler())  # shown only where the application configures logging

_PRESSURE_ARRAY = re.compile(
    r"^(p|p_rgh|pressure|static[-_ ]?pressure|absolute[-_ ]?pressure|sv_p|pmean)$", re.I
)
_COORD_VAR = re.compile(r"^(x|y|z|[xyz][-_ ]?coordinate|coordinate[xyz])$", re.I)


# ------------------------------------------------------------------ logging
_stderr_off = False


def _silence_vtk_stderr() -> None:
    """Send nothing of VTK's logger to stderr (once per process)."""
    global _stderr_off
    if _stderr_off:
        return
    try:
        from vtkmodules.vtkCommonCore import vtkLogger

        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    except ImportError:  # pragma: no cover - VTK built without vtkLogger
        pass
    _stderr_off = True


@contextlib.contextmanager
def _stderr_to_log(path: str | os.PathLike[str], lines: list[str]) -> Iterator[None]:
    """Capture what C libraries below VTK (CGNS/ADF, HDF5) print on file descriptor 2
    during the block, log it and append it to ``lines``; process-wide while it lasts.
    """
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable stderr: nothing to capture
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            try:
                sys.stderr.flush()
            except (OSError, ValueError):
                pass
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            for line in tmp.read().decode("utf-8", "replace").splitlines():
                if line.strip():
                    log.warning("%s: %s", path, line.strip())
                    lines.append(line.strip())


@contextlib.contextmanager
def vtk_reading(
    path: str | os.PathLike[str], what: str, *, fail_on: re.Pattern[str] | None = None
) -> Iterator[None]:
    """Run a VTK read: its warnings and errors go to the ``cfd_postproc.io.vtk`` logger,
    an error (or any exception of the read) becomes a :class:`FormatError`.

    VTK's own logger is switched off for stderr, and what the C libraries below
    it print on file descriptor 2 during the read is logged too.

    Parameters
    ----------
    path : path-like
        The file being read (for messages).
    what : str
        The reader, for the message (``"VTK's legacy reader"`` ...).
    fail_on : compiled regex, optional
        A line of the libraries' stderr output that matches it is an error
        (the CGNS library reports a damaged node on stderr, and VTK then returns
        zeros without an error of its own).
    """
    import pyvista as pv

    _silence_vtk_stderr()
    catcher = pv.VtkErrorCatcher(raise_errors=False, send_to_logging=False)
    failure: BaseException | None = None
    printed: list[str] = []
    with warnings.catch_warnings(record=True) as caught, _stderr_to_log(path, printed):
        warnings.simplefilter("always")
        with catcher:
            try:
                yield
            except CfdPostprocError:
                raise
            except Exception as exc:  # VTK/pyvista failures of any type
                failure = exc
    for w in caught:
        log.warning("%s: %s", path, w.message)
    for ev in catcher.warning_events:
        log.warning("%s: VTK: %s", path, ev.alert)
    for ev in catcher.error_events:
        log.error("%s: VTK: %s", path, ev.alert)
    if catcher.error_events or failure is not None:
        first = (catcher.error_events[0].alert if catcher.error_events else str(failure))
        raise FormatError(path, f"{what} failed: {first.strip()[:300]}",
                          check="VTK reader") from failure
    bad = [ln for ln in printed if fail_on is not None and fail_on.search(ln)]
    if bad:
        raise FormatError(path, f"{what} reported a damaged file: {bad[0][:300]}",
                          check="VTK reader")


def _trial_limits(memory: int) -> None:  # pragma: no cover - runs in the child
    """Limits of a trial-read process: address space, and death with its parent."""
    import resource

    try:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    except (ValueError, OSError):
        pass
    try:
        import ctypes
        import signal

        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def trial_read(path: str | os.PathLike[str], what: str, code: str,
               timeout: float = 120.0) -> None:
    """Run a VTK read once in a fresh Python process first: a reader that crashes
    (segfault, abort) or hangs on a damaged file then costs that process, not the
    caller, and the caller gets a :class:`FormatError` naming the signal.

    ``code`` is Python that reads the file named by the variable ``path`` with
    VTK.  For readers whose file format cannot be checked here (CGNS: ADF and
    HDF5 internals).  A fresh process, not a fork: a fork of a process whose
    VTK thread pool holds a lock deadlocks.  The process's address space is
    limited (a damaged size makes the CGNS library allocate gigabytes) and it
    dies with its parent.
    """
    import functools
    import signal
    import subprocess

    # a damaged count makes the CGNS library allocate without end: the trial gets
    # 2 GiB + 16 x the file's size of address space (a sound read needs a fraction)
    memory = (2 << 30) + 16 * Path(path).stat().st_size
    try:
        proc = subprocess.run(
            [sys.executable, "-c", f"path = {os.fspath(path)!r}\n{code}"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            timeout=timeout, check=False,
            preexec_fn=functools.partial(_trial_limits, memory) if os.name == "posix" else None,
        )
    except subprocess.TimeoutExpired as exc:
        raise FormatError(path, f"{what} did not finish within {timeout:g} s on this file "
                          "(a damaged file makes it loop)", check="VTK trial read") from exc
    if proc.returncode < 0:
        sig = -proc.returncode
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        raise FormatError(path, f"{what} crashes on this file ({name}): the file is damaged",
                          check="VTK trial read",
                          hint="re-export the file; VTK's reader cannot read it safely")


# ----------------------------------------------------------------- helpers
def _line_of(raw: bytes, pos: int) -> int:
    return raw.count(b"\n", 0, max(0, pos)) + 1


def _legacy_floats(tokens: list[bytes], path, what: str, raw: bytes, pos: int,
                   end: int | None = None) -> np.ndarray:
    """ASCII value tokens (of ``raw[pos:end]``) as float64, strictly; errors name the line.

    Good input costs one bytes regex search and one numpy conversion.
    """
    chunk = raw[pos:end] if end is not None else b" ".join(tokens)
    if _BAD_NUMBER_BYTES.search(chunk) is None:
        try:
            return np.array(tokens, dtype=np.float64)
        except ValueError:
            pass
    words = [t.decode("latin-1") for t in tokens]

    def locate(k: int) -> tuple[int, None]:
        return _line_of(raw, raw.find(tokens[k], pos)), None

    return strict_floats(words, path, what, locate)


_BAD_NUMBER_BYTES = re.compile(rb"[^0-9eE+\-.\s]")


def _check_values(arr: np.ndarray, path, what: str, name: str, byte: int | None = None) -> None:
    """Finite values within the bound that fits the array's role."""
    if arr.dtype.kind != "f":
        return
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.flatnonzero(bad.ravel())[0])
        where = f"{path}" + (f", byte {byte}" if byte is not None else "")
        raise NonFiniteDataError(
            f"{where}: {what} has NaN or inf (entry {k}); the export is damaged"
        )
    if name == "Points":
        check_bounds(arr, COORDINATE_LIMIT, path, what, kinds="coordinate bound, m")
    elif _PRESSURE_ARRAY.match(name):
        check_bounds(arr, PRESSURE_LIMIT, path, what, kinds="pressure bound, Pa")
    else:
        check_bounds(arr, VALUE_LIMIT, path, what, kinds="bound of any exported quantity")


def _check_cells(offsets: np.ndarray, conn: np.ndarray, n_points: int, path, what: str) -> None:
    """Offsets start at 0, never decrease, end at len(conn); ids inside the points."""
    if offsets.size == 0:
        return
    if offsets[0] != 0 or (np.diff(offsets) < 0).any() or offsets[-1] != conn.size:
        raise CountMismatchError(
            path, f"{what}: offsets do not run from 0 to the {conn.size} connectivity entries "
            f"(first {int(offsets[0])}, last {int(offsets[-1])})", check="declared count")
    if conn.size and (conn.min() < 0 or conn.max() >= n_points):
        bad = int(conn.min() if conn.min() < 0 else conn.max())
        raise CountMismatchError(
            path, f"{what}: connectivity refers to point {bad}, the file has {n_points} points",
            check="connectivity range")


def validate_vtk_file(path: str | os.PathLike[str]) -> None:
    """Validate a legacy or XML VTK file (by content) before VTK reads it; others pass."""
    p = Path(path)
    with open(p, "rb") as fh:
        head = fh.read(256)
    if head.startswith(b"\x1f\x8b"):
        return  # VTK cannot read gzipped VTK files; its own error follows
    if head.lstrip().startswith(b"# vtk DataFile"):
        validate_legacy_vtk(p)
    elif b"<?xml" in head[:64] or b"<VTKFile" in head:
        validate_xml_vtk(p)


# --------------------------------------------------------------- legacy VTK
_LEGACY_TYPES = {
    "bit": None, "unsigned_char": ">u1", "char": ">i1", "unsigned_short": ">u2",
    "short": ">i2", "unsigned_int": ">u4", "int": ">i4", "unsigned_long": ">u8",
    "long": ">i8", "float": ">f4", "double": ">f8", "vtkidtype": ">i4",
    "vtktypeint64": ">i8", "vtktypeint32": ">i4", "vtktypeuint64": ">u8",
}
_CELL_SECTIONS = ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS", "CELLS")
_ATTR_KEYS = ("SCALARS", "VECTORS", "NORMALS", "TENSORS", "TEXTURE_COORDINATES",
              "COLOR_SCALARS", "LOOKUP_TABLE", "FIELD", "GLOBAL_IDS", "PEDIGREE_IDS")


class _Legacy:
    """A cursor over a legacy VTK file: keyword lines, then ASCII tokens or binary bytes."""

    def __init__(self, raw: bytes, path: Path, binary: bool, pos: int):
        self.raw, self.path, self.binary, self.pos = raw, path, binary, pos

    def line(self) -> tuple[list[str], int] | None:
        """The next non-blank line's words (and its start), or None at the end."""
        raw = self.raw
        while self.pos < len(raw):
            end = raw.find(b"\n", self.pos)
            end = len(raw) if end < 0 else end
            start, self.pos = self.pos, end + 1
            words = raw[start:end].split()
            if words:
                return [w.decode("latin-1") for w in words], start
        return None

    def lines(self, n: int, what: str) -> None:
        """Step over ``n`` lines of text values (an ASCII string array)."""
        for k in range(n):
            if self.pos >= len(self.raw):
                raise TruncatedFileError(
                    self.path, f"{what}: {n} strings declared, the file ends after {k}",
                    line=_line_of(self.raw, len(self.raw)), check="declared count")
            end = self.raw.find(b"\n", self.pos)
            self.pos = len(self.raw) if end < 0 else end + 1

    def values(self, n: int, vtype: str, what: str) -> np.ndarray:
        """``n`` values of a data type (ASCII tokens or big-endian binary)."""
        vt = vtype.lower()
        if vt not in _LEGACY_TYPES or _LEGACY_TYPES[vt] is None:
            raise FormatError(self.path, f"{what}: data type {vtype!r} is not supported",
                              line=_line_of(self.raw, self.pos), check="data type")
        if self.binary:
            dt = np.dtype(_LEGACY_TYPES[vt])
            need = n * dt.itemsize
            if self.pos + need > len(self.raw):
                have = (len(self.raw) - self.pos) // dt.itemsize
                raise TruncatedFileError(
                    self.path, f"{what}: {n} values declared, the file ends after {have}",
                    byte=self.pos, check="declared count")
            arr = np.frombuffer(self.raw, dtype=dt, count=n, offset=self.pos)
            self.pos += need
            if self.pos < len(self.raw) and self.raw[self.pos : self.pos + 1] == b"\n":
                self.pos += 1
            return arr.astype(np.float64 if dt.kind == "f" else np.int64)
        start = self.pos
        tokens = self._tokens(n, what)
        arr = _legacy_floats(tokens, self.path, what, self.raw, start, self.pos)
        if vt in ("float", "double"):
            return arr
        if not np.array_equal(arr, np.round(arr)):
            raise CorruptDataError(self.path, f"{what}: non-integer values in an integer array",
                                   line=_line_of(self.raw, self.pos), check="number syntax")
        return arr.astype(np.int64)

    def _tokens(self, n: int, what: str) -> list[bytes]:
        """The ``n`` ASCII value tokens at the cursor: everything up to the next line that
        starts with a letter (a keyword or a field array's name), which must be exactly
        ``n`` tokens; one regex search and one split, no loop over lines.
        """
        raw = self.raw
        m = _WORD_LINE.search(raw, self.pos)
        end = m.start() if m else len(raw)
        out = raw[self.pos:end].split()
        if len(out) < n:
            if m is None:
                raise TruncatedFileError(
                    self.path, f"{what}: {n} values declared, the file ends after {len(out)}",
                    line=_line_of(raw, len(raw)), check="declared count")
            word = raw[m.start():m.start() + 40].split()[0].decode("latin-1")
            raise CountMismatchError(
                self.path, f"{what}: {n} values declared, {len(out)} found before the "
                f"next section {word!r}", line=_line_of(raw, m.start()),
                check="declared count")
        if len(out) > n:
            raise CountMismatchError(
                self.path, f"{what}: {n} values declared, {len(out)} found",
                line=_line_of(raw, self.pos), check="declared count")
        self.pos = end
        return out


_WORD_LINE = re.compile(rb"^[ \t]*[A-Za-z_]", re.MULTILINE)
"""A line that starts with a letter: a section keyword or an array name, never a value."""


def _int(word: str, cur: _Legacy, at: int, what: str) -> int:
    if not re.fullmatch(r"\d{1,12}", word):
        raise FormatError(cur.path, f"{what}: {word!r} is not a count",
                          line=_line_of(cur.raw, at), check="declared count")
    return int(word)


def validate_legacy_vtk(path: str | os.PathLike[str]) -> None:
    """Check a legacy ``.vtk`` file (POLYDATA, UNSTRUCTURED_GRID) before VTK reads it.

    Other dataset types are left to VTK.  Raises the typed errors of
    :mod:`cfd_postproc.errors` naming the line (ASCII) or byte (BINARY).
    """
    p = Path(path)
    raw = read_bytes(p)
    lines = raw.split(b"\n", 4)
    if len(lines) < 5:
        raise TruncatedFileError(p, "a legacy VTK file has 4 header lines", check="header")
    if not lines[0].startswith(b"# vtk DataFile Version"):
        raise FormatError(p, "line 1 should be '# vtk DataFile Version x.x'", line=1,
                          check="header")
    mode = lines[2].strip().upper()
    if mode not in (b"ASCII", b"BINARY"):
        raise FormatError(p, f"line 3 should be ASCII or BINARY, found {mode[:20]!r}",
                          line=3, check="header")
    binary = mode == b"BINARY"
    if not binary:
        decode_text(raw, p)  # encoding check with a byte position
    cur = _Legacy(raw, p, binary, len(lines[0]) + len(lines[1]) + len(lines[2]) + 3)
    first = cur.line()
    if first is None or first[0][0].upper() != "DATASET" or len(first[0]) < 2:
        raise FormatError(p, "line 4 should be 'DATASET <type>'", line=4, check="header")
    dataset = first[0][1].upper()
    if dataset not in ("POLYDATA", "UNSTRUCTURED_GRID"):
        return
    n_points: int | None = None
    n_cells = 0
    attr_n: int | None = None
    attr_what = ""
    cell_sections: dict[str, int] = {}
    while True:
        item = cur.line()
        if item is None:
            break
        words, at = item
        key = words[0].upper()
        where = f"line {_line_of(raw, at)}" if not binary else f"byte {at}"
        if key == "POINTS" and len(words) >= 3:
            n_points = _int(words[1], cur, at, "POINTS")
            pts = cur.values(3 * n_points, words[2], f"POINTS ({n_points} points, {where})")
            _check_values(pts, p, f"POINTS ({where})", "Points")
        elif key in _CELL_SECTIONS and len(words) >= 3:
            n = _int(words[1], cur, at, key)
            size = _int(words[2], cur, at, key)
            nxt_pos = cur.pos
            nxt = cur.line()
            if nxt is not None and nxt[0][0].upper() == "OFFSETS":  # format 5.x
                offsets = cur.values(n, nxt[0][1], f"{key} OFFSETS ({where})")
                c = cur.line()
                if c is None or c[0][0].upper() != "CONNECTIVITY":
                    raise TruncatedFileError(p, f"{key}: CONNECTIVITY expected after OFFSETS",
                                             check="declared count")
                conn = cur.values(size, c[0][1], f"{key} CONNECTIVITY ({where})")
                count = n - 1
            else:
                cur.pos = nxt_pos
                flat = cur.values(size, "vtkidtype" if binary else "int",
                                  f"{key} ({n} cells, {size} entries, {where})")
                offsets, conn = _legacy_cells(flat, n, p, f"{key} ({where})")
                count = n
            if n_points is None:
                raise FormatError(p, f"{key} before POINTS", check="section order")
            _check_cells(offsets, conn, n_points, p, f"{key} ({where})")
            cell_sections[key] = count
            n_cells += count
        elif key == "CELL_TYPES" and len(words) >= 2:
            n = _int(words[1], cur, at, key)
            if "CELLS" in cell_sections and n != cell_sections["CELLS"]:
                raise CountMismatchError(p, f"CELL_TYPES declares {n} cells, CELLS "
                                         f"{cell_sections['CELLS']}", check="declared count")
            cur.values(n, "int", f"CELL_TYPES ({where})")
        elif key in ("POINT_DATA", "CELL_DATA") and len(words) >= 2:
            attr_n = _int(words[1], cur, at, key)
            expect = n_points if key == "POINT_DATA" else n_cells
            if expect is not None and attr_n != expect:
                raise CountMismatchError(
                    p, f"{key} declares {attr_n} values, the file has {expect} "
                    f"{'points' if key == 'POINT_DATA' else 'cells'}",
                    line=None if binary else _line_of(raw, at),
                    byte=at if binary else None, check="declared count")
            attr_what = key
        elif key == "FIELD" and len(words) >= 3:
            for _ in range(_int(words[2], cur, at, "FIELD")):
                arr_line = cur.line()
                if arr_line is None:
                    raise TruncatedFileError(p, "FIELD: fewer arrays than declared",
                                             check="declared count")
                aw, aat = arr_line
                if aw[0] == "NULL_ARRAY":
                    continue
                if len(aw) < 4:
                    raise FormatError(p, "FIELD array: 'name ncomp ntuples type' expected",
                                      line=_line_of(raw, aat), check="header")
                nc, nt = _int(aw[1], cur, aat, aw[0]), _int(aw[2], cur, aat, aw[0])
                if attr_n is not None and nt != attr_n:
                    raise CountMismatchError(
                        p, f"field array {aw[0]!r} has {nt} tuples, {attr_what} declares "
                        f"{attr_n}", line=_line_of(raw, aat), check="declared count")
                if aw[3].lower() in ("string", "utf8_string", "variant"):
                    # names (e.g. a writer's patch_names): no numbers to check.  ASCII
                    # holds one string per line; binary ones are length-prefixed
                    # records this check does not parse, so it stops there (VTK reads on)
                    if binary:
                        return
                    cur.lines(nc * nt, f"array {aw[0]!r}")
                    continue
                vals = cur.values(nc * nt, aw[3], f"array {aw[0]!r}")
                _check_values(vals, p, f"array {aw[0]!r}", aw[0])
        elif key in ("SCALARS", "VECTORS", "NORMALS", "TENSORS", "TEXTURE_COORDINATES",
                     "GLOBAL_IDS", "PEDIGREE_IDS") and len(words) >= 3:
            if attr_n is None:
                raise FormatError(p, f"{key} outside POINT_DATA/CELL_DATA",
                                  check="section order")
            name, vtype = words[1], words[2]
            if key == "SCALARS":
                ncomp = _int(words[3], cur, at, key) if len(words) > 3 else 1
                save = cur.pos
                lt = cur.line()
                if lt is None or lt[0][0].upper() != "LOOKUP_TABLE":
                    cur.pos = save
            elif key == "TEXTURE_COORDINATES":
                ncomp, vtype = _int(words[2], cur, at, key), words[3] if len(words) > 3 else ""
            else:
                ncomp = {"TENSORS": 9, "GLOBAL_IDS": 1, "PEDIGREE_IDS": 1}.get(key, 3)
            vals = cur.values(ncomp * attr_n, vtype, f"{key} {name!r}")
            _check_values(vals, p, f"{key} {name!r}", name)
        elif key == "LOOKUP_TABLE" and len(words) >= 3:
            cur.values(4 * _int(words[2], cur, at, key), "float", "LOOKUP_TABLE")
        elif key == "COLOR_SCALARS" and len(words) >= 3 and attr_n is not None:
            cur.values(_int(words[2], cur, at, key) * attr_n,
                       "unsigned_char" if binary else "float", "COLOR_SCALARS")
        elif key == "METADATA":
            return  # free-form block: the rest is left to VTK
        else:
            raise FormatError(
                p, f"unexpected {' '.join(words)[:60]!r} (a keyword with its counts expected)",
                line=None if binary else _line_of(raw, at), byte=at if binary else None,
                check="section syntax")
    if n_points is None:
        raise TruncatedFileError(p, "no POINTS section", check="declared count")


def _legacy_cells(flat: np.ndarray, n: int, path, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Offsets and connectivity of the legacy ``n id0 id1 ...`` cell list."""
    if n and flat.size == n * (int(flat[0]) + 1) and int(flat[0]) > 0 and np.all(
            flat[:: int(flat[0]) + 1] == flat[0]):  # one cell size throughout: no walk
        s = int(flat[0])
        offsets = np.arange(n + 1, dtype=np.int64) * s
        return offsets, flat.reshape(n, s + 1)[:, 1:].ravel()
    sizes = np.empty(n, dtype=np.int64)
    k = 0
    # mixed cell sizes: the walk is sequential by nature (one index step per cell)
    for i in range(n):
        if k >= flat.size:
            raise CountMismatchError(path, f"{what}: {n} cells declared, the list holds {i}",
                                     check="declared count")
        sizes[i] = flat[k]
        if sizes[i] < 0:
            raise CorruptDataError(path, f"{what}: negative cell size", check="declared count")
        k += 1 + int(sizes[i])
    if k != flat.size:
        raise CountMismatchError(
            path, f"{what}: the cell sizes add up to {k} entries, the header declares "
            f"{flat.size}", check="declared count")
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    keep = np.ones(flat.size, dtype=bool)
    keep[offsets[:-1] + np.arange(n)] = False
    return offsets, flat[keep]


# ------------------------------------------------------------------ XML VTK
_XML_TYPES = {
    "Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "Int32": "i4",
    "UInt32": "u4", "Int64": "i8", "UInt64": "u8", "Float32": "f4", "Float64": "f8",
}


def _decompress(block: bytes, compressor: str, path, byte: int) -> bytes:
    try:
        if compressor == "vtkZLibDataCompressor":
            return zlib.decompress(block)
        if compressor == "vtkLZMADataCompressor":
            import lzma

            return lzma.decompress(block)
        if compressor == "vtkLZ4DataCompressor":
            try:
                import lz4.block as lz4b
            except ImportError:
                raise FormatError(path, "LZ4-compressed data cannot be checked (no lz4 "
                                  "module)", byte=byte, check="compression") from None
            return lz4b.decompress(block, uncompressed_size=1 << 31)
    except FormatError:
        raise
    except Exception as exc:
        raise CorruptDataError(path, f"a {compressor} block does not inflate ({exc})",
                               byte=byte, check="compression integrity") from exc
    raise FormatError(path, f"unknown compressor {compressor!r}", check="compression")


def _b64(text: bytes, path, byte: int) -> bytes:
    compact = b"".join(text.split())
    try:
        return base64.b64decode(compact, validate=True)
    except (binascii.Error, ValueError) as exc:
        bad = re.search(rb"[^A-Za-z0-9+/=]", compact)
        at = byte + (bad.start() if bad else 0)
        raise CorruptDataError(path, f"invalid base64 ({exc})", byte=at,
                               check="base64 integrity") from exc


def _b64_len(nbytes: int) -> int:
    return 4 * ((nbytes + 2) // 3)


class _XmlBlocks:
    """Reads the binary payload of DataArrays: header, optional compression, data."""

    def __init__(self, path: Path, htype: str, compressor: str | None, order: str):
        self.path = path
        self.hdt = np.dtype("u8" if htype == "UInt64" else "u4").newbyteorder(order)
        self.compressor = compressor
        self.order = order

    def header_len(self, first_word: int) -> int:
        return (3 + first_word) * self.hdt.itemsize if self.compressor else self.hdt.itemsize

    def decode(self, header: bytes, body: bytes, byte: int) -> bytes:
        """The data bytes from a decoded header and the (decoded) body."""
        h = np.frombuffer(header, dtype=self.hdt)
        if not self.compressor:
            # VTK reads min(header, what the piece needs); OpenFOAM v1912 writes
            # connectivity headers 4x too large, so a larger header is accepted
            # and the array's length is checked against the piece's counts
            if int(h[0]) < len(body):
                raise CorruptDataError(self.path, f"a data block declares {int(h[0])} bytes "
                                       f"and holds {len(body)}", byte=byte, check="block size")
            return body
        nb, bsize, last = int(h[0]), int(h[1]), int(h[2])
        csizes = h[3 : 3 + nb].astype(np.int64)
        if csizes.size != nb or int(csizes.sum()) != len(body):
            cls = TruncatedFileError if int(csizes.sum()) > len(body) else CorruptDataError
            raise cls(self.path, f"compressed blocks declare {int(csizes.sum())} bytes and the "
                      f"payload holds {len(body)}", byte=byte, check="block size")
        out, k = [], 0
        for i, cs in enumerate(csizes):
            block = _decompress(body[k : k + int(cs)], self.compressor, self.path, byte)
            want = last if (i == nb - 1 and last) else bsize
            if len(block) != want:
                raise CorruptDataError(self.path, f"compressed block {i} inflates to "
                                       f"{len(block)} bytes, {want} declared", byte=byte,
                                       check="compression integrity")
            out.append(block)
            k += int(cs)
        return b"".join(out)


def _xml_root(raw: bytes, path: Path) -> tuple[Any, bytes | None, int]:
    """The parsed XML (appended raw data cut out first), that data and its offset."""
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw[:65536]:
        raise FormatError(path, "DOCTYPE/ENTITY declarations are not accepted in a VTK XML "
                          "file (external entities are never resolved)", check="XML safety")
    appended: bytes | None = None
    app_at = 0
    start = raw.find(b"<AppendedData")
    xml = raw
    if start >= 0:
        u = raw.find(b"_", raw.find(b">", start))
        end = raw.rfind(b"</AppendedData>")
        if u < 0 or end < 0 or end < u:
            raise TruncatedFileError(path, "the AppendedData section is not closed",
                                     byte=start, check="XML structure")
        appended, app_at = raw[u + 1 : end], u + 1
        xml = raw[: u + 1] + raw[end:]
    try:
        parser = ElementTree.XMLParser()
        parser.feed(xml)
        root = parser.close()
    except ElementTree.ParseError as exc:
        line, col = exc.position
        raise FormatError(path, f"XML does not parse ({exc})", line=line,
                          check="XML structure") from exc
    except LookupError as exc:  # a damaged encoding declaration
        raise FormatError(path, f"unknown XML encoding ({exc})", line=1,
                          check="encoding") from exc
    return root, appended, app_at


def validate_xml_vtk(path: str | os.PathLike[str]) -> None:
    """Check an XML VTK file (``.vtp``, ``.vtu`` ...) before VTK reads it.

    Every DataArray is decoded (ascii, inline base64 or appended, with its
    header sizes and compression checked) and compared with the piece's
    NumberOfPoints / NumberOfCells; float values must be finite and inside the
    bounds (Points: coordinates, pressure-named arrays: pressures); the
    connectivity must stay inside the points.
    """
    p = Path(path)
    raw = read_bytes(p)
    root, appended, app_at = _xml_root(raw, p)
    if root.tag != "VTKFile":
        raise FormatError(p, f"root element <{root.tag}>, <VTKFile> expected",
                          check="XML structure")
    order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
    blocks = _XmlBlocks(p, root.get("header_type", "UInt32"), root.get("compressor"), order)
    app_enc = None
    if appended is not None:
        app_el = root.find("AppendedData")
        app_enc = app_el.get("encoding", "raw") if app_el is not None else "raw"
        if app_enc == "base64":
            appended = b"".join(appended.split())
    kind = root.get("type", "")
    for piece in root.iter("Piece"):
        if kind not in ("PolyData", "UnstructuredGrid"):
            return
        n_pts = _attr_int(piece, "NumberOfPoints", p)
        cells_tag = "Polys" if kind == "PolyData" else "Cells"
        n_cells = 0
        arrays: dict[tuple[str, str], np.ndarray] = {}
        for sec in piece:
            for da in sec.iter("DataArray"):
                arr = _data_array(da, blocks, appended, app_enc, app_at, p)
                name = da.get("Name", "")
                ncomp = _attr_int(da, "NumberOfComponents", p, default=1)
                what = f"<{sec.tag}> DataArray {name!r}"
                if sec.tag == "Points":
                    _expect(arr.size, 3 * n_pts, p, what, f"3 x NumberOfPoints={n_pts}")
                    name = "Points"
                elif sec.tag == "PointData":
                    _expect(arr.size, ncomp * n_pts, p, what,
                            f"{ncomp} x NumberOfPoints={n_pts}")
                ntup = da.get("NumberOfTuples")
                if ntup is not None:
                    _expect(arr.size, ncomp * _attr_int(da, "NumberOfTuples", p), p, what,
                            f"{ncomp} x NumberOfTuples")
                arrays[(sec.tag, name)] = arr
                _check_values(arr, p, what, name)
        for tag in ("Verts", "Lines", "Polys", "Strips", "Cells"):
            off = arrays.get((tag, "offsets"))
            conn = arrays.get((tag, "connectivity"))
            declared = _attr_int(piece, f"NumberOf{tag}" if tag != "Cells" else
                                 "NumberOfCells", p, default=0)
            if off is None and conn is None:
                if declared and tag == cells_tag:
                    raise CountMismatchError(p, f"NumberOf{tag}={declared} but no <{tag}> "
                                             "arrays", check="declared count")
                continue
            if off is None or conn is None:
                raise FormatError(p, f"<{tag}> needs connectivity and offsets",
                                  check="XML structure")
            _expect(off.size, declared, p, f"<{tag}> offsets", f"NumberOf{tag}={declared}")
            _check_cells(np.concatenate([[0], off.astype(np.int64)]), conn.astype(np.int64),
                         n_pts, p, f"<{tag}>")
            if tag == "Cells":
                types = arrays.get((tag, "types"))
                if types is None or types.size != declared:
                    got = 0 if types is None else types.size
                    raise CountMismatchError(p, f"<Cells> types: {got} for NumberOfCells="
                                             f"{declared}", check="declared count")
            n_cells += declared
        for (tag, name), arr in arrays.items():
            if tag == "CellData":
                da = next(d for d in piece.find("CellData") if d.get("Name", "") == name)
                ncomp = _attr_int(da, "NumberOfComponents", p, default=1)
                _expect(arr.size, ncomp * n_cells, p, f"<CellData> DataArray {name!r}",
                        f"{ncomp} x {n_cells} cells")


def _attr_int(el, name: str, path, default: int | None = None) -> int:
    v = el.get(name)
    if v is None and default is not None:
        return default
    if v is None or not re.fullmatch(r"\d{1,12}", v.strip()):
        raise FormatError(path, f"<{el.tag}> {name}={v!r} is not a count",
                          check="declared count")
    return int(v)


def _expect(got: int, want: int, path, what: str, declared: str) -> None:
    if got != want:
        cls = TruncatedFileError if got < want else CountMismatchError
        raise cls(path, f"{what} holds {got} values, {declared} declares {want}",
                  check="declared count")


def _data_array(da, blocks: _XmlBlocks, appended, app_enc, app_at, path) -> np.ndarray:
    """The values of one DataArray element, decoded and size-checked."""
    vtype = da.get("type", "")
    if vtype not in _XML_TYPES:
        if vtype == "String":
            return np.zeros(0)
        raise FormatError(path, f"DataArray {da.get('Name')!r}: type {vtype!r}",
                          check="data type")
    dt = np.dtype(_XML_TYPES[vtype]).newbyteorder(blocks.order)
    fmt = da.get("format", "ascii")
    name = da.get("Name", "")
    text = (da.text or "").encode("latin-1", "replace") if fmt != "appended" else b""
    if fmt == "ascii":
        arr = _legacy_floats(text.split(), path, f"DataArray {name!r}", text, 0)
        return arr if dt.kind == "f" else arr.astype(np.int64)
    if fmt == "binary":
        compact = b"".join(text.split())
        at = 0
        first = _b64(compact[: _b64_len(blocks.hdt.itemsize)], path, at)
        if len(first) < blocks.hdt.itemsize:
            raise TruncatedFileError(path, f"DataArray {name!r}: no block header",
                                     check="block size")
        nwords = int(np.frombuffer(first[: blocks.hdt.itemsize], dtype=blocks.hdt)[0])
        if blocks.compressor:
            if nwords > 1 << 24:
                raise CorruptDataError(path, f"DataArray {name!r}: {nwords} compressed "
                                       "blocks declared", check="block size")
            hl = _b64_len(blocks.header_len(nwords))
            header = _b64(compact[:hl], path, at)
            body = _b64(compact[hl:], path, at + hl)
        else:
            both = _b64(compact, path, at)
            header, body = both[: blocks.hdt.itemsize], both[blocks.hdt.itemsize :]
        data = blocks.decode(header[: blocks.header_len(nwords)], body, at)
    elif fmt == "appended":
        if appended is None:
            raise FormatError(path, f"DataArray {name!r} is appended but there is no "
                              "AppendedData", check="XML structure")
        off = _attr_int(da, "offset", path)
        hs = blocks.hdt.itemsize
        if app_enc == "base64":
            first = _b64(appended[off : off + _b64_len(hs)], path, app_at + off)
            nwords = int(np.frombuffer(first[:hs], dtype=blocks.hdt)[0]) if len(first) >= hs \
                else 0
            hl = blocks.header_len(nwords)
            header = _b64(appended[off : off + _b64_len(hl)], path, app_at + off)[:hl]
            h = np.frombuffer(header, dtype=blocks.hdt)
            n_body = int(h[3:].sum()) if blocks.compressor else int(h[0])
            if blocks.compressor:
                start = off + _b64_len(hl)
                body = _b64(appended[start : start + _b64_len(n_body)], path, app_at + start)
            else:
                both = _b64(appended[off : off + _b64_len(hs + n_body)], path, app_at + off)
                body = both[hs:]
        else:
            if off + hs > len(appended):
                raise TruncatedFileError(path, f"DataArray {name!r}: offset {off} is past the "
                                         "appended data", byte=app_at + off, check="block size")
            nwords = int(np.frombuffer(appended, dtype=blocks.hdt, count=1, offset=off)[0])
            hl = blocks.header_len(nwords)
            header = appended[off : off + hl]
            if len(header) < hl:
                raise TruncatedFileError(path, f"DataArray {name!r}: header cut",
                                         byte=app_at + off, check="block size")
            h = np.frombuffer(header, dtype=blocks.hdt)
            n_body = int(h[3:].sum()) if blocks.compressor else int(h[0])
            body = appended[off + hl : off + hl + n_body]
        data = blocks.decode(header, body, app_at + off)
    else:
        raise FormatError(path, f"DataArray {name!r}: format {fmt!r}", check="data type")
    if len(data) % dt.itemsize:
        raise CorruptDataError(path, f"DataArray {name!r}: {len(data)} bytes is not a whole "
                               f"number of {vtype} values", check="block size")
    arr = np.frombuffer(data, dtype=dt)
    return arr.astype(np.float64) if dt.kind == "f" else arr.astype(np.int64)


# ------------------------------------------------------------------ Tecplot
_NODES_PER = {
    "FELINESEG": 2, "LINESEG": 2, "FETRIANGLE": 3, "TRIANGLE": 3, "FEQUADRILATERAL": 4,
    "QUADRILATERAL": 4, "FETETRAHEDRON": 4, "TETRAHEDRON": 4, "FEBRICK": 8, "BRICK": 8,
}
_ZONE_PARAM = re.compile(r'([A-Za-z]+)\s*=\s*("[^"]*"|\([^)]*\)|[^\s,]+)')
_NUMERIC_START = re.compile(rb"^\s*[-+]?(\d|\.\d)")


def validate_tecplot(path: str | os.PathLike[str]) -> None:
    """Check a Tecplot ASCII file before VTK's reader sees it.

    Zones: finite-element (``N``/``E`` with ``ET``/``ZONETYPE``; ``F``/
    ``DATAPACKING`` BLOCK, POINT, FEBLOCK, FEPOINT) and ordered (``I``, ``J``,
    ``K``).  The values present must match the declared sizes, parse strictly,
    be finite and inside the bounds (X/Y/Z coordinates, pressure-named
    variables), and element node numbers must lie in ``1..N``.
    """
    p = Path(path)
    raw = read_bytes(p)
    text = decode_text(raw, p)
    lines = text.splitlines(keepends=True)
    variables: list[str] = []
    i = 0
    n_lines = len(lines)
    while i < n_lines:
        ln = lines[i].strip()
        up = ln.upper()
        if not ln or ln.startswith("#"):
            i += 1
        elif up.startswith("TITLE"):
            i += 1
        elif up.startswith("VARIABLES"):
            body = ln.split("=", 1)[1] if "=" in ln else ""
            i += 1
            while i < n_lines and not lines[i].strip().upper().startswith(("ZONE", "TITLE")) \
                    and not _NUMERIC_START.match(lines[i].encode()):
                body += " " + lines[i].strip()
                i += 1
            variables = [v.strip('"') for v in re.findall(r'"[^"]*"|[^\s,"]+', body)]
        elif up.startswith("ZONE"):
            i = _tecplot_zone(lines, i, variables, p)
        else:
            raise FormatError(p, f"unexpected record {ln[:40]!r} (TITLE, VARIABLES or ZONE "
                              "expected)", line=i + 1, check="record syntax")
    if not variables:
        raise FormatError(p, "no VARIABLES record", check="record syntax")


def _tecplot_zone(lines: list[str], i: int, variables: list[str], path: Path) -> int:
    """Validate one zone starting at line ``i``; the index of the line after it."""
    start = i
    header = lines[i].strip()[4:]
    i += 1
    while i < len(lines) and lines[i].strip() and not _NUMERIC_START.match(
            lines[i].encode()) and not lines[i].strip().upper().startswith("ZONE"):
        header += " " + lines[i].strip()
        i += 1
    params = {k.upper(): v.strip('"') for k, v in _ZONE_PARAM.findall(header)}
    nv = len(variables)
    if nv == 0:
        raise FormatError(path, "ZONE before VARIABLES", line=start + 1, check="record syntax")
    pack = params.get("DATAPACKING", params.get("F", "POINT")).upper()
    et = params.get("ZONETYPE", params.get("ET", "ORDERED")).upper()
    cell_vars: set[int] = set()
    loc = params.get("VARLOCATION", "")
    for m in re.finditer(r"\[([^\]]*)\]\s*=\s*CELLCENTERED", loc, re.I):
        for part in m.group(1).split(","):
            a, _, b = part.partition("-")
            if a.strip().isdigit():
                cell_vars.update(range(int(a) - 1, int(b or a)))

    def count(key: str, *alts: str) -> int | None:
        for k in (key, *alts):
            if k in params:
                v = params[k]
                if not re.fullmatch(r"\d{1,12}", v):
                    raise FormatError(path, f"ZONE {k}={v!r} is not a count", line=start + 1,
                                      check="declared count")
                return int(v)
        return None

    if et == "ORDERED":
        ni, nj, nk = (count("I") or 1), (count("J") or 1), (count("K") or 1)
        n_nodes, n_elem, npe = ni * nj * nk, max(ni - 1, 1) * max(nj - 1, 1) * max(nk - 1, 1), 0
    else:
        if et not in _NODES_PER:
            raise FormatError(path, f"zone type {et!r} is not supported", line=start + 1,
                              check="zone type")
        n_nodes, n_elem = count("N", "NODES"), count("E", "ELEMENTS")
        if n_nodes is None or n_elem is None:
            raise FormatError(path, "a finite-element zone needs N= and E=", line=start + 1,
                              check="declared count")
        npe = _NODES_PER[et]
    n_values = sum(n_elem if v in cell_vars else n_nodes for v in range(nv))
    # the zone's data: every token up to the next record (one split, no token loop)
    j = i
    while j < len(lines) and not _RECORD_START.match(lines[j]):
        j += 1
    chunk_lines = lines[i:j]
    toks = "".join(chunk_lines).split()
    tok_line = _TokenLines(chunk_lines, i + 1)
    need = n_values + n_elem * npe
    if len(toks) < need:
        raise TruncatedFileError(
            path, f"zone {params.get('T', '')!r}: {need} values declared "
            f"({n_values} variable values for {n_nodes} nodes / {n_elem} elements, "
            f"{n_elem * npe} node numbers), {len(toks)} found",
            line=start + 1, check="declared count")
    if len(toks) > need:
        raise CountMismatchError(
            path, f"zone {params.get('T', '')!r}: more values than the {need} declared",
            line=tok_line[need], check="declared count")
    if any("*" in t for t in toks):
        raise FormatError(path, "repeat counts (n*value) are not supported by VTK's reader",
                          line=tok_line[next(k for k, t in enumerate(toks) if "*" in t)],
                          check="number syntax")
    vals = _strict_tokens(toks[:n_values], tok_line, 0, path)
    if pack in ("POINT", "FEPOINT"):
        if cell_vars:
            raise FormatError(path, "cell-centred variables need BLOCK packing",
                              line=start + 1, check="zone syntax")
        table = vals.reshape(n_nodes, nv).T
        per_var = [table[v] for v in range(nv)]
    else:
        per_var, k = [], 0
        for v in range(nv):
            n = n_elem if v in cell_vars else n_nodes
            per_var.append(vals[k : k + n])
            k += n
    first = np.cumsum([0] + [n_elem if v in cell_vars else n_nodes for v in range(nv)])
    for v, name in enumerate(variables):
        arr = per_var[v]
        # the token of value r of variable v, for the line in a bound error
        if pack in ("POINT", "FEPOINT"):
            where = _Mapped(tok_line, lambda r, v=v: r * nv + v)
        else:
            where = _Mapped(tok_line, lambda r, v=v: int(first[v]) + r)
        if _COORD_VAR.match(name):
            limit, kind = COORDINATE_LIMIT, "coordinate bound, m"
        elif _PRESSURE_ARRAY.match(name):
            limit, kind = PRESSURE_LIMIT, "pressure bound, Pa"
        else:
            limit, kind = VALUE_LIMIT, "bound of any exported quantity"
        check_bounds(arr, limit, path, f"variable {name!r}", kinds=kind, lines=where)
    if npe:
        conn = _strict_tokens(toks[n_values:], tok_line, n_values, path)
        if not np.array_equal(conn, np.round(conn)) or conn.min() < 1 or conn.max() > n_nodes:
            k = int(np.flatnonzero((conn != np.round(conn)) | (conn < 1) | (conn > n_nodes))[0])
            raise CountMismatchError(
                path, f"element node number {toks[n_values + k]!r} is not in 1..{n_nodes}",
                line=tok_line[n_values + k], check="connectivity range")
    return j


_RECORD_START = re.compile(r"\s*(ZONE|TEXT|GEOMETRY|VARIABLES|TITLE)\b", re.I)


class _TokenLines:
    """Line number of the k-th token of some lines, worked out only when asked (errors)."""

    def __init__(self, lines: list[str], first_line: int):
        self.lines, self.first_line = lines, first_line
        self._ends: np.ndarray | None = None

    def __getitem__(self, k: int) -> int:
        if self._ends is None:
            self._ends = np.cumsum([len(ln.split()) for ln in self.lines])
        return self.first_line + int(np.searchsorted(self._ends, k, side="right"))


class _Mapped:
    """A :class:`_TokenLines` seen through an index map (value index -> token index)."""

    def __init__(self, lines: _TokenLines, index):
        self.lines, self.index = lines, index

    def __getitem__(self, r: int) -> int:
        return self.lines[self.index(r)]


def _strict_tokens(toks: list[str], tok_line, first: int, path) -> np.ndarray:
    """Tecplot value tokens as float64: strict syntax, finite."""
    arr = strict_floats(toks, path, "the zone data", lambda k: (tok_line[first + k], None))
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise NonFiniteDataError(
            f"{path}, line {tok_line[first + k]}: NaN or inf ({toks[k]!r}) in the zone data")
    return arr
