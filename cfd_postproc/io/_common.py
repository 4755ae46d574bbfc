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
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import (
    CorruptDataError,
    EncodingError,
    FormatError,
    ImplausibleValueError,
    InvalidArgumentError,
    MissingFieldError,
    MissingInputError,
    NonFiniteDataError,
    NotAFileError,
    TruncatedFileError,
    UnknownPatchError,
)
from ..surface import Surface

__all__ = [
    "AREA_LIMIT",
    "COORDINATE_LIMIT",
    "GZIP_MAGIC",
    "PRESSURE_LIMIT",
    "VALUE_LIMIT",
    "PressureConversion",
    "check_bounds",
    "check_file",
    "check_rho_inf",
    "choose_time",
    "column_limits",
    "decode_text",
    "find_case_root",
    "foam_header_version",
    "foam_pressure_dimensions",
    "head_bytes",
    "is_time_name",
    "open_text",
    "parse_rows",
    "pressure_conversion",
    "read_bytes",
    "read_first_line",
    "read_text",
    "require_complete_last_line",
    "select_patches",
    "split_lines",
    "unknown_patch_error",
    "strict_floats",
    "strip_gz",
]

GZIP_MAGIC = b"\x1f\x8b"

COORDINATE_LIMIT = 1.0e6
"""Largest plausible coordinate magnitude [m] (1000 km; also 1e6 mm = 1 km)."""
PRESSURE_LIMIT = 1.0e9
"""Largest plausible pressure magnitude [Pa] (or kinematic [m²/s²]): 1 GPa."""
AREA_LIMIT = 1.0e12
"""Largest plausible face area (vector component) magnitude [m²]."""
VALUE_LIMIT = 1.0e15
"""Largest plausible magnitude of any other quantity in an export (forces [N],
moments [N m], coefficients, times [s], iterations, velocities, temperatures)."""


def strip_gz(path: str | os.PathLike[str]) -> str:
    """The file name without a trailing ``.gz`` (case kept)."""
    name = Path(path).name
    return name[:-3] if name.lower().endswith(".gz") else name


def check_file(path: str | os.PathLike[str]) -> Path:
    """Path of an existing, non-empty file; a clear error otherwise."""
    p = Path(path)
    if not p.exists():
        msg = f"{p}: no such file or directory"
        raise MissingInputError(msg)
    if p.is_dir():
        msg = f"{p}: is a directory, a file was expected"
        raise NotAFileError(msg)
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
    """Open a text file for reading (strict UTF-8), transparently gunzipping ``.gz`` content.

    Decoding errors surface as :class:`UnicodeDecodeError` while reading; prefer
    :func:`read_text` or :func:`read_first_line`, which turn them into
    :class:`~cfd_postproc.errors.EncodingError`.
    """
    p = check_file(path)
    with open(p, "rb") as fh:
        magic = fh.read(2)
    if magic == GZIP_MAGIC:
        return io.TextIOWrapper(gzip.open(p, "rb"), encoding="utf-8", errors="strict")
    return open(p, encoding="utf-8", errors="strict", newline=None)


def read_bytes(path: str | os.PathLike[str]) -> bytes:
    """The whole content of a (possibly gzipped) file; damaged gzip is a typed error."""
    p = check_file(path)
    raw = p.read_bytes()
    if raw[:2] != GZIP_MAGIC:
        return raw
    try:
        return gzip.decompress(raw)
    except EOFError as exc:
        raise TruncatedFileError(
            p, "the gzip stream ends early", hint="the file was cut while being copied",
            check="gzip integrity",
        ) from exc
    except (gzip.BadGzipFile, OSError, ValueError) as exc:  # zlib.error is not an OSError
        raise CorruptDataError(p, f"not a valid gzip file ({exc})",
                               check="gzip integrity") from exc
    except Exception as exc:  # zlib.error
        raise CorruptDataError(p, f"the gzip stream is damaged ({exc})",
                               check="gzip integrity") from exc


_BOMS = (
    (b"\xff\xfe\x00\x00", "UTF-32-LE"),
    (b"\x00\x00\xfe\xff", "UTF-32-BE"),
    (b"\xff\xfe", "UTF-16-LE"),
    (b"\xfe\xff", "UTF-16-BE"),
)


def decode_text(raw: bytes, path: str | os.PathLike[str]) -> str:
    """UTF-8 text of a file's bytes (a UTF-8 byte-order mark is dropped).

    Raises
    ------
    EncodingError
        UTF-16/32 content (byte-order mark or NUL bytes), or bytes that are not
        UTF-8; the message names the byte offset and how to convert the file.
    """
    for bom, name in _BOMS:
        if raw.startswith(bom):
            raise EncodingError(
                path, f"the file is {name} (byte-order mark), UTF-8 is required", byte=0,
                check="encoding",
                hint=f"convert it: iconv -f {name} -t UTF-8 in > out (or re-export as UTF-8)",
            )
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    nul = raw.find(b"\x00")
    if nul >= 0:
        line = raw.count(b"\n", 0, nul) + 1
        raise EncodingError(
            path, "a NUL byte in a text file (UTF-16 without byte-order mark, or a damaged "
            "file)", byte=nul, line=line, check="encoding",
            hint="re-export the file as UTF-8 text; if it was cut or overwritten, copy it again",
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        bad = raw[exc.start : exc.start + 4]
        raise EncodingError(
            path, f"not UTF-8: byte {bad[:1]!r} ({exc.reason}) in {bad!r}", byte=exc.start,
            line=line, check="encoding",
            hint="convert the file to UTF-8 (e.g. iconv -f latin1 -t UTF-8 in > out) or "
            "re-export it with UTF-8 encoding",
        ) from None


def read_text(
    path: str | os.PathLike[str], *, complete_last_line: bool = False
) -> str:
    """The whole text of a (possibly gzipped) UTF-8 file.

    Parameters
    ----------
    path : path-like
        The file.
    complete_last_line : bool
        For formats whose writers end every line: a last line without its line
        end that ends in a number (which may be cut short) is a
        :class:`TruncatedFileError`.

    Raises
    ------
    FormatError
        Empty, damaged gzip, not UTF-8 (:class:`EncodingError`) or a cut last line.
    """
    text = decode_text(read_bytes(path), path)
    if not text.strip():
        raise FormatError(path, "the file is empty", hint="re-export it from the solver")
    if complete_last_line:
        require_complete_last_line(text, path)
    return text


def require_complete_last_line(text: str, path: str | os.PathLike[str]) -> None:
    """Raise :class:`TruncatedFileError` when the text's last line has no line end and
    ends in a number (the writer ends every line, so the number may be cut short).
    """
    if text.endswith(("\n", "\r")):
        return
    stripped = text.rstrip(" \t")
    if stripped and (stripped[-1].isdigit() or stripped[-1] in ".eE+-"):
        last = stripped.rsplit("\n", 1)[-1]
        raise TruncatedFileError(
            path, "the last line has no line end and ends in a number that may be cut short",
            line=text.count("\n") + 1, text=last, check="complete last line",
            hint="the file was cut off (run still writing, or copy interrupted): wait for the "
            "run or copy it again",
        )


def read_first_line(path: str | os.PathLike[str], limit: int = 1 << 20) -> str:
    """The first line of a (possibly gzipped) UTF-8 file, without reading the rest."""
    p = check_file(path)
    with open(p, "rb") as fh:
        gz = fh.read(2) == GZIP_MAGIC
    try:
        with (gzip.open(p, "rb") if gz else open(p, "rb")) as fh:
            raw = fh.readline(limit)
    except (OSError, EOFError) as exc:
        raise FormatError(p, f"cannot read the first line ({exc})") from exc
    return decode_text(raw, p)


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
    InvalidArgumentError
        When the requested time is not a finite number or not among ``times``
        (the message lists them).
    """
    if len(times) == 0:
        msg = f"{where}: no {what} directories found"
        raise MissingInputError(msg)
    arr = np.asarray(sorted(times), dtype=float)
    if isinstance(time, str):
        if time != "latest":
            try:
                time = float(time)
            except ValueError:
                msg = f"{where}: time must be 'latest' or a number, got {time!r}"
                raise InvalidArgumentError(msg) from None
        else:
            return float(arr[-1])
    t = float(time)
    if not np.isfinite(t):
        msg = f"{where}: time must be 'latest' or a finite number, got {time!r}"
        raise InvalidArgumentError(msg)
    k = int(np.argmin(np.abs(arr - t)))
    if abs(arr[k] - t) > 1e-9 * max(1.0, abs(t)):
        shown = ", ".join(f"{v:g}" for v in arr[:20]) + (" ..." if arr.size > 20 else "")
        msg = f"{where}: no {what} {t:g}; available: {shown}"
        raise InvalidArgumentError(msg)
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
            try:
                dims = [float(v) for v in m.group(1).split()]
            except ValueError:
                dims = []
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


def check_rho_inf(rho_inf: float, where: str) -> float:
    """``rho_inf`` as a float: a finite, positive density [kg/m³] (the one rule of every
    reader that multiplies kinematic pressure by it).
    """
    try:
        value = float(rho_inf)
    except (TypeError, ValueError):
        value = float("nan")
    if not np.isfinite(value) or value <= 0:
        msg = f"{where}: rho_inf must be a positive density in kg/m^3, got {rho_inf!r}"
        raise InvalidArgumentError(msg)
    return value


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
        return PressureConversion(
            check_rho_inf(rho_inf, where),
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
_NUMBER_CHARS = re.compile(r"[^0-9eE+\-. \n]")
"""Characters that a strict number (or nan/inf, rejected later) never holds."""
_NONFINITE_WORDS = re.compile(r"^[-+]?(nan|inf|infinity)$", re.IGNORECASE)

_COORD_NAMES = re.compile(r"^(x|y|z|distance|[xyz]-coordinate|points?_[xyz0-2])$", re.I)
_PRESSURE_NAMES = re.compile(
    r"^(p|p_rgh|pressure|static[-_ ]?pressure|absolute[-_ ]?pressure|total[-_ ]?pressure|"
    r"sv_p|pmean|p_mean)$", re.I)
_AREA_NAMES = re.compile(r"^(area_[xyz]|[xyz]-face-area)$", re.I)


def column_limits(names: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """Per-column magnitude bounds and their names, from the column names:
    coordinates :data:`COORDINATE_LIMIT`, pressures :data:`PRESSURE_LIMIT`, face
    areas :data:`AREA_LIMIT`, anything else :data:`VALUE_LIMIT`.
    """
    limits, kinds = [], []
    for n in names:
        if _COORD_NAMES.match(n):
            limits.append(COORDINATE_LIMIT)
            kinds.append("coordinate bound, m")
        elif _PRESSURE_NAMES.match(n):
            limits.append(PRESSURE_LIMIT)
            kinds.append("pressure bound, Pa")
        elif _AREA_NAMES.match(n):
            limits.append(AREA_LIMIT)
            kinds.append("area bound, m^2")
        else:
            limits.append(VALUE_LIMIT)
            kinds.append("bound of any exported quantity")
    return np.asarray(limits, dtype=np.float64), kinds


def check_bounds(
    arr: np.ndarray,
    limit: float | np.ndarray,
    path: str | os.PathLike[str],
    what: str,
    *,
    kinds: Sequence[str] | str = "bound",
    names: Sequence[str] | None = None,
    lines: Sequence[int] | None = None,
) -> None:
    """Raise :class:`ImplausibleValueError` when ``|arr| > limit`` anywhere.

    ``arr`` is 1-D or ``(n, ncols)`` with ``limit`` a scalar or one per column;
    ``lines`` (1-based line of each row) lets the error name the line.
    """
    a = np.asarray(arr)
    if a.size == 0:
        return
    bad = np.abs(a) > limit
    if not bad.any():
        return
    flat = int(np.flatnonzero(bad.ravel())[0])
    row, col = (flat, 0) if a.ndim == 1 else divmod(flat, a.shape[1])
    kind = kinds if isinstance(kinds, str) else kinds[col]
    lim = float(limit if np.ndim(limit) == 0 else np.asarray(limit)[col])
    column = f" column {names[col]!r}" if names is not None else ""
    entry = "" if lines is not None else f" (entry {row})"
    raise ImplausibleValueError(
        path, f"{what}{column}: value {a.ravel()[flat]:g}{entry} is outside +-{lim:g} ({kind})",
        line=None if lines is None else lines[row], check="bounds",
        hint="a damaged export (a value like 1e308 is no physical result): re-export the file",
    )


def split_lines(text: str) -> list[str]:
    """Lines of a text, without line ends (CRLF and CR too)."""
    return text.splitlines()


def parse_rows(
    rows: list[tuple[int, str]],
    path: str | os.PathLike[str],
    *,
    ncols: int | None = None,
    what: str = "values",
    names: Sequence[str] | None = None,
) -> np.ndarray:
    """Whitespace-separated numeric rows -> ``(n, ncols)`` float array.

    ``rows`` are ``(1-based line number, text)``.  A short last row is a
    :class:`TruncatedFileError`; a short or non-numeric row elsewhere a
    :class:`FormatError` naming the line.  Numbers are parsed strictly (ASCII
    decimal or exponent notation, nothing else: ``5.0e-0Z``, ``1_000`` are
    :class:`CorruptDataError`); NaN/inf give a :class:`NonFiniteDataError`;
    magnitudes beyond the bounds of :func:`column_limits` (from ``names``; else
    :data:`VALUE_LIMIT`) an :class:`ImplausibleValueError`.
    """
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
                check="row length",
            )
        raise FormatError(
            path, f"expected {ncols} {what}, found {counts[k]}", line=line, text=text,
            check="row length",
        )
    flat = [tok for t in tokens for tok in t]
    starts = np.concatenate([[0], np.cumsum(counts)])

    def locate(k: int) -> tuple[int, str]:
        return rows[int(np.searchsorted(starts, k, side="right")) - 1]

    arr = strict_floats(flat, path, f"the {what}", locate).reshape(len(rows), ncols)
    nonfinite = ~np.isfinite(arr)
    if nonfinite.any():
        k = int(np.flatnonzero(nonfinite.any(axis=1))[0])
        line, text = rows[k]
        raise NonFiniteDataError(
            f"{path}, line {line}: NaN or inf in the {what}: "
            f"{text.strip()[:120]!r}; the solver diverged or the export is damaged "
            "[check: finite values]"
        )
    if names is not None and len(names) == ncols:
        limits, kinds = column_limits(names)
    else:
        limits, kinds = np.full(ncols, VALUE_LIMIT), ["bound of any exported quantity"] * ncols
    check_bounds(arr, limits, path, what, kinds=kinds,
                 names=list(names) if names is not None and len(names) == ncols else None,
                 lines=[r[0] for r in rows])
    return arr


def strict_floats(
    tokens: Sequence[str],
    path: str | os.PathLike[str],
    what: str,
    locate: Callable[[int], tuple[int | None, str | None]] | None = None,
) -> np.ndarray:
    """Number tokens as float64, parsed strictly.

    Only ASCII decimal and exponent notation is a number (``5.0e-0Z``, ``1_000``,
    ``0x10`` and non-ASCII digits are a :class:`CorruptDataError`); ``nan``/``inf``
    words are a :class:`NonFiniteDataError`.  ``locate(k)`` gives the (line, text)
    of token ``k`` for the message.  One regex pass and one numpy conversion on
    good input; the token loop runs only to name a bad token.
    """
    if not tokens:
        return np.zeros(0)
    if _NUMBER_CHARS.search(" ".join(tokens)) is None:
        try:
            return np.array(tokens, dtype=np.float64)
        except ValueError:
            pass
    for k, tok in enumerate(tokens):
        if _NUMBER_CHARS.search(tok) is None:
            try:
                float(tok)
                continue
            except ValueError:
                pass
        line, text = locate(k) if locate is not None else (None, None)
        if _NONFINITE_WORDS.match(tok):
            where = f"{path}" + (f", line {line}" if line is not None else "")
            shown = f": {text.strip()[:120]!r}" if text else ""
            raise NonFiniteDataError(
                f"{where}: NaN or inf ({tok!r}) in {what}{shown}; the solver diverged or the "
                "export is damaged"
            )
        raise CorruptDataError(path, f"not a number: {tok[:40]!r}", line=line, text=text,
                               check="number syntax")
    raise CorruptDataError(path, f"{what} do not parse as numbers",  # pragma: no cover
                           check="number syntax")
