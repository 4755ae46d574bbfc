"""EnSight Gold cases checked before VTK's reader sees them.

VTK's EnSight reader trusts the case and the binary files: a damaged case
(a cut ``time values`` line, a flipped count) or a damaged binary geometry
(a node count that runs past the file) makes it loop for a minute or crash
the process.  :func:`validate_ensight` checks:

* the case file: ``FORMAT`` is ``ensight gold``; the ``GEOMETRY`` model and
  every ``VARIABLE`` file exist (``*`` wildcards expanded for every step);
  ``TIME`` sets have ``number of steps`` filename numbers and time values,
  all strict, finite numbers, times not decreasing;
* C-binary geometry files (both byte orders): the record structure of every
  part (unstructured ``coordinates`` + element blocks, structured ``block``
  curvilinear / rectilinear / uniform, optional iblanking, ghost flags, ids),
  every declared count against the bytes left, finite coordinates inside
  :data:`~._common.COORDINATE_LIMIT`, element node numbers in ``1..nn``; the
  file must end where the last part ends;
* per-node and per-element variable files of C-binary cases: one record per
  geometry part with the geometry's node / element count, finite values
  inside :data:`~._common.VALUE_LIMIT`.

ASCII and Fortran-binary geometry files are left to VTK (their counts are
not checked here).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from ..errors import CountMismatchError, FormatError, NonFiniteDataError, TruncatedFileError
from ._common import (
    COORDINATE_LIMIT,
    VALUE_LIMIT,
    check_bounds,
    read_bytes,
    read_text,
    strict_floats,
)

__all__ = ["validate_ensight"]

_NPE = {
    "point": 1, "bar2": 2, "bar3": 3, "tria3": 3, "tria6": 6, "quad4": 4, "quad8": 8,
    "tetra4": 4, "tetra10": 10, "pyramid5": 5, "pyramid13": 13, "penta6": 6, "penta15": 15,
    "hexa8": 8, "hexa20": 20,
}


class _Bin:
    """A cursor over a C-binary EnSight file."""

    def __init__(self, raw: bytes, path: Path, order: str):
        self.raw, self.path, self.order, self.pos = raw, path, order, 0

    def need(self, n: int, what: str) -> None:
        if n < 0 or self.pos + n > len(self.raw):
            raise TruncatedFileError(
                self.path, f"{what}: {n} bytes declared, {len(self.raw) - self.pos} left",
                byte=self.pos, check="declared count")

    def text(self, what: str) -> str:
        self.need(80, what)
        s = self.raw[self.pos : self.pos + 80].split(b"\x00", 1)[0]
        self.pos += 80
        return s.decode("latin-1").strip()

    def ints(self, n: int, what: str) -> np.ndarray:
        self.need(4 * n, what)
        a = np.frombuffer(self.raw, dtype=self.order + "i4", count=n, offset=self.pos)
        self.pos += 4 * n
        return a.astype(np.int64)

    def count(self, what: str, limit: int) -> int:
        at = self.pos
        v = int(self.ints(1, what)[0])
        if v < 0 or v > limit:
            raise CountMismatchError(self.path, f"{what}: count {v} is not possible in a file "
                                     f"of {len(self.raw)} bytes", byte=at,
                                     check="declared count")
        return v

    def floats(self, n: int, what: str, limit: float) -> np.ndarray:
        at = self.pos
        self.need(4 * n, what)
        a = np.frombuffer(self.raw, dtype=self.order + "f4", count=n, offset=self.pos)
        self.pos += 4 * n
        if not np.isfinite(a).all():
            raise NonFiniteDataError(f"{self.path}, byte {at}: {what} has NaN or inf; the file "
                                     "is damaged [check: finite values]")
        check_bounds(a, limit, self.path, what, kinds="coordinate bound, m" if
                     limit == COORDINATE_LIMIT else "bound of any exported quantity")
        return a

    def peek_text(self) -> str:
        if self.pos + 80 > len(self.raw):
            return ""
        return self.raw[self.pos : self.pos + 80].split(b"\x00", 1)[0].decode(
            "latin-1").strip()


def _byte_order(raw: bytes, first_int_at: int) -> str:
    le = int.from_bytes(raw[first_int_at : first_int_at + 4], "little", signed=True)
    be = int.from_bytes(raw[first_int_at : first_int_at + 4], "big", signed=True)
    return "<" if 0 <= le < 1 << 20 or not 0 <= be < 1 << 20 else ">"


def _geometry(path: Path) -> list[tuple[int, int]] | None:
    """(nodes, elements) of every part of a C-binary geometry file, after checking it."""
    raw = read_bytes(path)
    if not raw[:80].lower().startswith(b"c binary"):
        return None
    # the first int of the file is the part number after 5 (or 7 with extents) text lines
    k = 80 * 5
    if raw[k : k + 7].lower() == b"extents":
        k += 80 + 24
    if raw[k : k + 4] != b"part":
        raise FormatError(path, "a 'part' record expected after the header", byte=k,
                          check="record syntax")
    cur = _Bin(raw, path, _byte_order(raw, k + 80))
    cur.text("format")
    cur.text("description 1")
    cur.text("description 2")
    node_ids = cur.text("node id").lower().split()[-1:] in (["given"], ["ignore"])
    elem_ids = cur.text("element id").lower().split()[-1:] in (["given"], ["ignore"])
    if cur.peek_text().lower().startswith("extents"):
        cur.text("extents")
        cur.floats(6, "extents", COORDINATE_LIMIT)
    limit = len(raw) // 4
    parts: list[tuple[int, int]] = []
    while cur.pos < len(raw):
        at = cur.pos
        key = cur.text("part")
        if key.lower() != "part":
            raise FormatError(path, f"'part' expected, found {key[:30]!r}", byte=at,
                              check="record syntax")
        cur.count("part number", 1 << 30)
        cur.text("part description")
        kind = cur.text("coordinates or block").lower()
        if kind == "coordinates":
            nn = cur.count("coordinates: node count", limit)
            if node_ids:
                cur.ints(nn, "node ids")
            cur.floats(3 * nn, f"part {len(parts) + 1} coordinates", COORDINATE_LIMIT)
            ne = 0
            while cur.pos < len(raw) and cur.peek_text().lower() != "part":
                eat = cur.pos
                et = cur.text("element type").lower()
                base = et[1:] if et.startswith("g") and et[1:] in _NPE else et
                n = cur.count(f"{et}: element count", limit)
                if elem_ids:
                    cur.ints(n, f"{et} element ids")
                if base in _NPE:
                    conn = cur.ints(n * _NPE[base], f"{et} connectivity")
                elif base == "nsided":
                    sizes = cur.ints(n, "nsided sizes")
                    conn = cur.ints(int(sizes.sum()) if (sizes >= 0).all() else -1,
                                    "nsided connectivity")
                elif base == "nfaced":
                    nf = cur.ints(n, "nfaced face counts")
                    fs = cur.ints(int(nf.sum()) if (nf >= 0).all() else -1, "nfaced faces")
                    conn = cur.ints(int(fs.sum()) if (fs >= 0).all() else -1,
                                    "nfaced connectivity")
                else:
                    raise FormatError(path, f"unknown element type {et[:30]!r}", byte=eat,
                                      check="record syntax")
                if conn.size and (conn.min() < 1 or conn.max() > nn):
                    raise CountMismatchError(path, f"{et}: node number out of 1..{nn}",
                                             byte=eat, check="connectivity range")
                ne += n
            parts.append((nn, ne))
        elif kind.startswith("block"):
            words = kind.split()
            dims = cur.ints(3, "block dimensions")
            if (dims < 1).any() or int(np.prod(dims)) > limit:
                raise CountMismatchError(path, f"block dimensions {dims.tolist()}",
                                         byte=cur.pos - 12, check="declared count")
            nn = int(np.prod(dims))
            ne = int(np.prod(np.maximum(dims - 1, 1)))
            if "uniform" in words:
                cur.floats(6, "uniform block origin and deltas", COORDINATE_LIMIT)
            elif "rectilinear" in words:
                cur.floats(int(dims.sum()), "rectilinear block coordinates", COORDINATE_LIMIT)
            else:
                cur.floats(3 * nn, f"part {len(parts) + 1} block coordinates", COORDINATE_LIMIT)
            if "iblanked" in words:
                cur.ints(nn, "iblanking")
            if "with_ghost" in words or cur.peek_text().lower() == "ghost_flags":
                if cur.peek_text().lower() == "ghost_flags":
                    cur.text("ghost_flags")
                    cur.ints(ne, "ghost flags")
            if cur.peek_text().lower() == "node_ids":
                cur.text("node_ids")
                cur.ints(nn, "node ids")
            if cur.peek_text().lower() == "element_ids":
                cur.text("element_ids")
                cur.ints(ne, "element ids")
            parts.append((nn, ne))
        else:
            raise FormatError(path, f"'coordinates' or 'block' expected, found {kind[:30]!r}",
                              byte=cur.pos - 80, check="record syntax")
    return parts


def _variable(path: Path, parts: list[tuple[int, int]], per_node: bool, ncomp: int) -> None:
    """Check a C-binary per-node / per-element variable file against the geometry."""
    raw = read_bytes(path)
    if len(raw) < 84:
        raise TruncatedFileError(path, "a variable file has a description and parts",
                                 check="declared count")
    cur = _Bin(raw, path, _byte_order(raw, 160))
    cur.text("description")
    seen = 0
    while cur.pos < len(raw):
        at = cur.pos
        if cur.text("part").lower() != "part":
            raise FormatError(path, "'part' expected", byte=at, check="record syntax")
        num = cur.count("part number", 1 << 30)
        if not 1 <= num <= len(parts):
            raise CountMismatchError(path, f"part {num}: the geometry has {len(parts)} parts",
                                     byte=at, check="declared count")
        nn, ne = parts[num - 1]
        if per_node:
            kind = cur.text("coordinates or block").lower()
            if kind not in ("coordinates", "block"):
                raise FormatError(path, f"'coordinates' or 'block' expected, found {kind!r}",
                                  byte=cur.pos - 80, check="record syntax")
            cur.floats(ncomp * nn, f"part {num} values", VALUE_LIMIT)
        else:
            while cur.pos < len(raw) and cur.peek_text().lower() != "part":
                cur.text("element type")
                cur.floats(ncomp * ne, f"part {num} values", VALUE_LIMIT)
                break
        seen += 1
    if seen == 0:
        raise TruncatedFileError(path, "no part in the variable file", check="declared count")


_VAR_RE = re.compile(
    r"^(scalar|vector|tensor symm|tensor asym)\s+per\s+(node|element|measured node)\s*:\s*(.*)$",
    re.I)
_NCOMP = {"scalar": 1, "vector": 3, "tensor symm": 6, "tensor asym": 9}
_TIME_KEYS = ("number of steps", "filename start number", "filename increment",
              "filename numbers", "time values")


def _expand(name: str, numbers: list[int]) -> list[str]:
    stars = name.count("*")
    if stars == 0:
        return [name]
    head, _, tail = name.partition("*" * stars)
    return [f"{head}{n:0{stars}d}{tail}" for n in numbers]


def validate_ensight(path: str | os.PathLike[str]) -> None:
    """Check an EnSight Gold case and its C-binary files before VTK reads them.

    Raises the typed errors of :mod:`cfd_postproc.errors` naming the file and
    the line (case) or byte (binary files); a missing referenced file is a
    :class:`FormatError` naming it.
    """
    p = Path(path)
    text = read_text(p)
    section = ""
    model: list[str] = []
    variables: list[tuple[str, str, int, str]] = []
    times: dict[str, dict[str, list[str]]] = {}
    tset = ""
    key_prev = ""
    seen_sections: set[str] = set()
    seen_lines: set[str] = set()
    lines = text.splitlines()
    for i, ln in enumerate(lines, start=1):
        s = ln.split("#", 1)[0].strip() if not ln.lstrip().startswith("#") else ""
        if not s:
            continue
        up = s.upper()
        if up in ("FORMAT", "GEOMETRY", "VARIABLE", "TIME", "FILE", "MATERIAL",
                  "BLOCK_CONTINUATION", "SCRIPTS"):
            if up in seen_sections:
                raise FormatError(p, f"section {up} appears twice", line=i, text=ln,
                                  check="case syntax")
            seen_sections.add(up)
            section = up
            continue
        if s in seen_lines and section != "TIME":
            # VTK's reader loops on a repeated FORMAT, GEOMETRY or VARIABLE line
            raise FormatError(p, f"line repeated in {section or 'the header'}", line=i,
                              text=ln, check="case syntax")
        seen_lines.add(s)
        if section == "FORMAT":
            if s.lower().replace(" ", "") != "type:ensightgold":
                raise FormatError(p, "the FORMAT section must read 'type: ensight gold'",
                                  line=i, text=ln, check="case syntax")
        elif section == "GEOMETRY":
            key = s.split(":", 1)[0].strip().lower() if ":" in s else ""
            if key not in ("model", "measured", "match", "boundary", "rigid_body", "vector_glyphs"):
                raise FormatError(p, "a GEOMETRY line is 'model: [ts] [fs] <file>' (or measured, "
                                  "match, boundary)", line=i, text=ln, check="case syntax")
            if key == "model":
                model = s.split(":", 1)[1].split()
        elif section == "VARIABLE":
            m = _VAR_RE.match(s)
            if m is None:
                raise FormatError(p, "a VARIABLE line is '<type> per <node|element>: [ts] "
                                  "[fs] <name> <file>'", line=i, text=ln, check="case syntax")
            words = m.group(3).split()
            if len(words) < 2:
                raise FormatError(p, "a VARIABLE line needs a name and a file", line=i,
                                  text=ln, check="case syntax")
            ts = words[0] if len(words) >= 3 and words[0].isdigit() else None
            variables.append((m.group(2).lower(), words[-1], _NCOMP[m.group(1).lower()],
                              ts or "1"))
        elif section == "":
            raise FormatError(p, "a line before the first section (FORMAT)", line=i, text=ln,
                              check="case syntax")
        elif section == "TIME":
            if ":" in s:
                key, _, val = s.partition(":")
                key = key.strip().lower()
                if key == "time set":
                    tset = val.split()[0] if val.split() else "1"
                    if tset in times:
                        raise FormatError(p, f"time set {tset} declared twice", line=i,
                                          text=ln, check="case syntax")
                    times[tset] = {}
                    key_prev = ""
                    continue
                if not tset:
                    raise FormatError(p, "a TIME section starts with 'time set: <n>'", line=i,
                                      text=ln, check="case syntax")
                if key not in _TIME_KEYS or key in times.get(tset, {}):
                    raise FormatError(p, f"unknown or repeated TIME entry {key[:40]!r}", line=i,
                                      text=ln, check="case syntax")
                times.setdefault(tset, {})[key] = val.split()
                key_prev = key
            elif key_prev in ("time values", "filename numbers"):
                times[tset][key_prev] += s.split()
            else:
                raise FormatError(p, f"unexpected line in TIME: {s[:40]!r}", line=i, text=ln,
                                  check="case syntax")
    if not model:
        raise FormatError(p, "no GEOMETRY 'model:' line", check="case syntax")
    numbers: dict[str, list[int]] = {}
    for ts, entries in times.items():
        nsteps_w = entries.get("number of steps", [])
        if len(nsteps_w) != 1 or not nsteps_w[0].isdigit() or int(nsteps_w[0]) > 1_000_000:
            raise FormatError(p, f"time set {ts}: 'number of steps' is not a count",
                              check="declared count")
        nsteps = int(nsteps_w[0])
        tv = strict_floats(entries.get("time values", []), p, f"time set {ts} time values")
        if tv.size != nsteps:
            raise CountMismatchError(p, f"time set {ts}: {nsteps} steps declared, "
                                     f"{tv.size} time values", check="declared count")
        if not np.isfinite(tv).all() or (np.diff(tv) < 0).any():
            raise FormatError(p, f"time set {ts}: time values must be finite and not "
                              "decreasing", check="time values")
        if "filename numbers" in entries:
            fn = entries["filename numbers"]
        elif "filename start number" in entries:
            st = entries["filename start number"]
            inc = entries.get("filename increment", ["1"])
            if not (st and st[0].isdigit() and inc and inc[0].isdigit()):
                raise FormatError(p, f"time set {ts}: bad filename start number/increment",
                                  check="case syntax")
            fn = [str(int(st[0]) + k * int(inc[0])) for k in range(nsteps)]
        else:
            fn = [str(k) for k in range(nsteps)]
        if len(fn) != nsteps or not all(f.isdigit() for f in fn):
            raise CountMismatchError(p, f"time set {ts}: {nsteps} steps declared, filename "
                                     f"numbers {fn[:5]}", check="declared count")
        numbers[ts] = [int(f) for f in fn]
    geo_name = model[-1] if model[-1] != "change_coords_only" else model[-2]
    geo_ts = model[0] if len(model) >= 2 and model[0].isdigit() else None
    geo_files = _expand(geo_name, numbers.get(geo_ts or "1", [0]))
    parts = None
    for g in geo_files:
        gf = p.parent / g
        if not gf.is_file():
            raise FormatError(p, f"the case refers to geometry {g!r}, which is not there",
                              check="referenced file")
        parts = _geometry(gf)
    for where, fname, ncomp, ts in variables:
        for v in _expand(fname, numbers.get(ts, [0])):
            vf = p.parent / v
            if not vf.is_file():
                raise FormatError(p, f"the case refers to {v!r}, which is not there",
                                  check="referenced file")
            if parts is not None and len(geo_files) == 1 and where != "measured node":
                _variable(vf, parts, where == "node", ncomp)
