"""Helpers shared by the readers: opening (gzip-transparent), time and patch
selection, OpenFOAM field dimensions and the conversion of pressure to Pa.

Private to :mod:`cfd_postproc.io`; the format modules import from here so that
each rule (what "latest" means, how kinematic pressure is detected, what an
unknown patch error says) is written once.
"""

from __future__ import annotations

import gzip
import io
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import (
    FormatError,
    MissingFieldError,
    TruncatedFileError,
    UnknownPatchError,
)
from ..surface import Surface

__all__ = [
    "GZIP_MAGIC",
    "PressureConversion",
    "check_file",
    "choose_time",
    "find_case_root",
    "foam_header_version",
    "foam_pressure_dimensions",
    "head_bytes",
    "is_time_name",
    "open_text",
    "parse_rows",
    "pressure_conversion",
    "read_text",
    "select_patches",
    "split_lines",
    "unknown_patch_error",
    "strip_gz",
]

GZIP_MAGIC = b"\x1f\x8b"


def strip_gz(path: str | os.PathLike[str]) -> str:
    """The file name without a trailing ``.gz`` (case kept)."""
    name = Path(path).name
    return name[:-3] if name.lower().endswith(".gz") else name


def check_file(path: str | os.PathLike[str]) -> Path:
    """Path of an existing, non-empty file; a clear error otherwise."""
    p = Path(path)
    if not p.exists():
        msg = f"{p}: no such file or directory"
        raise FileNotFoundError(msg)
    if p.is_dir():
        msg = f"{p}: is a directory, a file was expected"
        raise IsADirectoryError(msg)
    if p.stat().st_size == 0:
        raise FormatError(p, "the file is empty", hint="re-export it from the solver")
    return p


def head_bytes(path: Path, n: int = 4096) -> bytes:
    """The first ``n`` bytes of a file, decompressed when it is gzipped."""
    with open(path, "rb") as fh:
        raw = fh.read(n)
    if raw[:2] == GZIP_MAGIC:
        try:
            with gzip.open(path, "rb") as gz:
                return gz.read(n)
        except (OSError, EOFError):
            return b""
    return raw


def open_text(path: str | os.PathLike[str]) -> io.TextIOBase:
    """Open a text file for reading, transparently gunzipping ``.gz`` content."""
    p = check_file(path)
    with open(p, "rb") as fh:
        magic = fh.read(2)
    if magic == GZIP_MAGIC:
        return io.TextIOWrapper(gzip.open(p, "rb"), encoding="utf-8", errors="replace")
    return open(p, encoding="utf-8", errors="replace", newline=None)


def read_text(path: str | os.PathLike[str]) -> str:
    """The whole text of a (possibly gzipped) file; truncated gzip is an error."""
    try:
        with open_text(path) as fh:
            text = fh.read()
    except EOFError as exc:
        raise TruncatedFileError(
            path, "the gzip stream ends early", hint="the file was cut while being copied"
        ) from exc
    except gzip.BadGzipFile as exc:
        raise FormatError(path, f"not a valid gzip file ({exc})") from exc
    if not text.strip():
        raise FormatError(path, "the file is empty", hint="re-export it from the solver")
    return text


_TIME_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def is_time_name(name: str) -> bool:
    """Whether a directory name is an OpenFOAM time name (``0``, ``0.001``, ``1e-05``)."""
    return bool(_TIME_RE.match(name))


def choose_time(
    times: Sequence[float], time: str | float, where: str, *, what: str = "time"
) -> float:
    """Pick ``"latest"`` or the available time closest to a float (within 1e-9 relative).

    Raises
    ------
    ValueError
        When the requested time is not among ``times`` (the message lists them).
    """
    if len(times) == 0:
        msg = f"{where}: no {what} directories found"
        raise FileNotFoundError(msg)
    arr = np.asarray(sorted(times), dtype=float)
    if isinstance(time, str):
        if time != "latest":
            try:
                time = float(time)
            except ValueError:
                msg = f"{where}: time must be 'latest' or a number, got {time!r}"
                raise ValueError(msg) from None
        else:
            return float(arr[-1])
    t = float(time)
    k = int(np.argmin(np.abs(arr - t)))
    if abs(arr[k] - t) > 1e-9 * max(1.0, abs(t)):
        shown = ", ".join(f"{v:g}" for v in arr[:20]) + (" ..." if arr.size > 20 else "")
        msg = f"{where}: no {what} {t:g}; available: {shown}"
        raise ValueError(msg)
    return float(arr[k])


def select_patches(surface: Surface, patches: Sequence[str] | None) -> Surface:
    """The surface restricted to ``patches`` (None keeps all); unknown names raise."""
    if patches is None:
        return surface
    if isinstance(patches, str):
        patches = [p for p in patches.split(",") if p]
    return surface.select_patches(list(patches))


def unknown_patch_error(where: str, wanted: Sequence[str], available: Sequence[str]):
    """The error for patch names that are not in the file."""
    missing = [w for w in wanted if w not in available]
    return UnknownPatchError(
        f"{where}: unknown patch(es) {', '.join(map(repr, missing))}; available: "
        f"{', '.join(map(repr, available))}"
    )


# --------------------------------------------------------------- OpenFOAM bits
def find_case_root(path: str | os.PathLike[str]) -> Path | None:
    """The OpenFOAM case directory a file belongs to (has ``system/controlDict``)."""
    p = Path(path).resolve()
    for parent in [p, *p.parents][:8]:
        if (parent / "system" / "controlDict").is_file():
            return parent
    return None


_DIMS_RE = re.compile(r"^\s*dimensions\s+\[([^\]]*)\]\s*;", re.MULTILINE)
_VERSION_RE = re.compile(r"Version:\s*([^\s|]+)|version\s+([0-9.]+)\s*;")


def _head_text(path: Path, n: int = 4096) -> str:
    return head_bytes(path, n).decode("latin-1")


def _field_file(directory: Path, field: str) -> Path | None:
    for name in (field, field + ".gz"):
        if (directory / name).is_file():
            return directory / name
    return None


def foam_pressure_dimensions(case: Path, field: str, time_names: Sequence[str]) -> str | None:
    """``"pressure"`` [Pa] or ``"kinematic"`` [m²/s²] from a field file's ``dimensions``.

    Looks in the given time directories (first found wins), then ``0`` and
    ``0.orig``, in the case and in ``processor0``.  Returns None when no field
    file is found; raises :class:`FormatError` on other dimensions.
    """
    roots = [case, case / "processor0"]
    names = [*time_names, "0", "0.orig"]
    for root in roots:
        for name in names:
            f = _field_file(root / name, field)
            if f is None:
                continue
            text = _head_text(f, 8192)
            m = _DIMS_RE.search(text)
            if m is None:
                continue
            dims = [float(v) for v in m.group(1).split()]
            if len(dims) < 3:
                raise FormatError(f, f"bad dimensions of field {field!r}", text=m.group(0))
            mass, length, t = dims[:3]
            if (mass, length, t) == (1, -1, -2):
                return "pressure"
            if (mass, length, t) == (0, 2, -2):
                return "kinematic"
            raise FormatError(
                f,
                f"field {field!r} has dimensions {m.group(1).strip()!r}, neither pressure "
                "[1 -1 -2 0 0 0 0] nor kinematic pressure [0 2 -2 0 0 0 0]",
                hint="name the pressure field with pressure_field=",
            )
    return None


def foam_header_version(path: Path) -> str | None:
    """The OpenFOAM version in a file's banner (``Version:  v1912``), if any."""
    try:
        m = _VERSION_RE.search(_head_text(path, 2048))
    except OSError:
        return None
    if m is None:
        return None
    return m.group(1) or None


class PressureConversion:
    """How to turn the values in a file into Pa, and what to record about it.

    Attributes
    ----------
    factor : float
        Multiply the file's values by this to get Pa (ρ∞ for kinematic pressure).
    kind : {"absolute", "gauge"}
        Kind of the converted pressure.
    metadata : dict
        ``pressure_units_in_file``, ``rho_inf`` ... for SourceInfo.metadata.
    """

    def __init__(self, factor: float, kind: str, metadata: dict[str, Any]):
        self.factor = factor
        self.kind = kind
        self.metadata = metadata


def pressure_conversion(
    dims: str | None, rho_inf: float | None, where: str, field: str
) -> PressureConversion:
    """The conversion for OpenFOAM pressure of the given dimensions.

    Compressible solvers write ``p`` in Pa, absolute; incompressible ones write
    p/ρ [m²/s²] relative to an arbitrary level, which needs ``rho_inf`` and is
    then a gauge pressure.  Unknown dimensions (no field file next to the data)
    are taken as Pa and recorded as an assumption.
    """
    if dims == "kinematic":
        if rho_inf is None:
            raise MissingFieldError(
                f"{where}: pressure {field!r} is kinematic (p/rho, m^2/s^2, an "
                "incompressible solver); give rho_inf= (free-stream density, kg/m^3) "
                "to convert it to Pa"
            )
        if not np.isfinite(rho_inf) or rho_inf <= 0:
            msg = f"{where}: rho_inf must be a positive density in kg/m^3, got {rho_inf!r}"
            raise ValueError(msg)
        return PressureConversion(
            float(rho_inf),
            "gauge",
            {
                "pressure_units_in_file": "m^2/s^2 (kinematic p/rho)",
                "rho_inf": float(rho_inf),
                "pressure_note": "incompressible p is relative to an arbitrary level: gauge",
            },
        )
    meta: dict[str, Any] = {"pressure_units_in_file": "Pa"}
    if dims is None:
        meta["pressure_note"] = (
            "no field file found to check the dimensions of p: taken as Pa, absolute "
            "(compressible solver)"
        )
    return PressureConversion(1.0, "absolute", meta)


# ------------------------------------------------------------ numeric tables
def split_lines(text: str) -> list[str]:
    """Lines of a text, without line ends (CRLF and CR too)."""
    return text.splitlines()


def parse_rows(
    rows: list[tuple[int, str]],
    path: str | os.PathLike[str],
    *,
    ncols: int | None = None,
    what: str = "values",
) -> np.ndarray:
    """Whitespace-separated numeric rows -> ``(n, ncols)`` float array.

    ``rows`` are ``(1-based line number, text)``.  A short last row is a
    :class:`TruncatedFileError`; a short or non-numeric row elsewhere a
    :class:`FormatError` naming the line; NaN/inf a :class:`NonFiniteDataError`.
    """
    from ..errors import NonFiniteDataError

    if not rows:
        raise FormatError(path, f"no {what} rows found", hint="is the file complete?")
    tokens = [r[1].split() for r in rows]
    if ncols is None:
        ncols = len(tokens[0])
    counts = np.fromiter((len(t) for t in tokens), dtype=np.int64, count=len(tokens))
    bad = np.flatnonzero(counts != ncols)
    if bad.size:
        k = int(bad[0])
        line, text = rows[k]
        if k == len(rows) - 1 and counts[k] < ncols:
            raise TruncatedFileError(
                path,
                f"the last row has {counts[k]} of {ncols} {what}",
                line=line,
                text=text,
                hint="the file was cut off (run still writing, or copy interrupted)",
            )
        raise FormatError(
            path, f"expected {ncols} {what}, found {counts[k]}", line=line, text=text
        )
    flat = [tok for t in tokens for tok in t]
    try:
        arr = np.array(flat, dtype=np.float64).reshape(len(rows), ncols)
    except ValueError:
        for (line, text), t in zip(rows, tokens, strict=True):
            for tok in t:
                try:
                    float(tok)
                except ValueError:
                    raise FormatError(
                        path, f"not a number: {tok!r}", line=line, text=text
                    ) from None
        raise
    nonfinite = ~np.isfinite(arr)
    if nonfinite.any():
        k = int(np.flatnonzero(nonfinite.any(axis=1))[0])
        line, text = rows[k]
        raise NonFiniteDataError(
            f"{path}, line {line}: NaN or inf in the {what}: {text.strip()[:120]!r}; "
            "the solver diverged or the export is damaged"
        )
    return arr
