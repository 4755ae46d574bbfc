"""Histories of OpenFOAM's ``forces`` and ``forceCoeffs`` function objects.

Layouts read (columns are always found by NAME from the ``# Time`` header line):

* ESI (openfoam.com) ``force.dat`` + ``moment.dat``: ``total_x total_y total_z
  pressure_x ... viscous_x ... [porous_x ...]``, plain (v2006+) or grouped in
  parentheses (v1912: ``(total_x total_y total_z)``, rows ``(1 2 3)``);
  ``coefficient.dat`` with ``Cd Cs Cl CmRoll CmPitch CmYaw`` and the front/rear
  variants in any order (v2006 fixed order, v2206+ alphabetical).
* Foundation (openfoam.org, v4 .. dev) and older ESI: one ``forces.dat`` with
  ``forces(pressure viscous [porous]) moment(pressure viscous [porous])`` and
  parenthesised rows (no total column: total = pressure + viscous + porous);
  ``forceCoeffs.dat`` with ``Cm Cd Cl Cl(f) Cl(r)`` (pitchAxis user-given).

Restarts are merged: every ``<startTime>/`` directory of
``postProcessing/<name>/`` and every suffix (``force.dat``, ``force_0.dat``,
``force_1.dat``; Foundation ``forces_1.dat``) is read, in the order (start
time, suffix); where a later file starts at or before the end of what was read
so far, the later file wins from its first time on.  Gzipped files are read.

Forces are in N, moments in N m about ``CofR``, as the solver wrote them: for
incompressible solvers already multiplied by ``rhoInf``; ``pRef`` is not written
by OpenFOAM and cannot be recovered from these files.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import (
    FormatError,
    InvalidArgumentError,
    MissingFieldError,
    MissingInputError,
    NonFiniteDataError,
)
from ..surface import SourceInfo
from ._common import (
    VALUE_LIMIT,
    check_bounds,
    check_file,
    is_time_name,
    parse_rows,
    read_text,
    strip_gz,
)

__all__ = [
    "CoefficientHistory",
    "ForceHistory",
    "ForceSample",
    "parse_header",
    "read_force_coefficients",
    "read_forces",
]

_AXES = ("x", "y", "z")
_PARTS = ("total", "pressure", "viscous", "porous")


# ----------------------------------------------------------------- types
@dataclass(frozen=True, eq=False)
class ForceSample:
    """Forces [N] and moments [N m] at one time (``None`` where not written)."""

    time: float
    force: NDArray
    force_pressure: NDArray
    force_viscous: NDArray
    force_porous: NDArray | None
    moment: NDArray | None
    moment_pressure: NDArray | None
    moment_viscous: NDArray | None
    moment_porous: NDArray | None


@dataclass(frozen=True, eq=False)
class ForceHistory:
    """A ``forces`` function object's history, restarts merged.

    Attributes
    ----------
    time : (T,) ndarray
        Solution time [s] or iteration, increasing.
    force, force_pressure, force_viscous : (T, 3) ndarray
        Total, pressure and viscous force [N] (total = pressure + viscous
        (+ porous) when the file has no total column).
    force_porous : (T, 3) ndarray or None
        Porous-zone force [N], when written.
    moment, moment_pressure, moment_viscous, moment_porous : (T, 3) ndarray or None
        Moments [N m] about ``cofr`` (None without a moment file).
    cofr : (3,) ndarray or None
        Centre of rotation [m] from the header.
    layout : {"esi", "foundation"}
        File layout.
    source : SourceInfo
        ``metadata`` holds ``files`` (in merge order) and ``header``.
    """

    time: NDArray
    force: NDArray
    force_pressure: NDArray
    force_viscous: NDArray
    force_porous: NDArray | None = None
    moment: NDArray | None = None
    moment_pressure: NDArray | None = None
    moment_viscous: NDArray | None = None
    moment_porous: NDArray | None = None
    cofr: NDArray | None = None
    layout: str = "esi"
    source: SourceInfo = field(default_factory=SourceInfo)

    def __len__(self) -> int:
        return len(self.time)

    def _sample(self, k: int) -> ForceSample:
        def pick(a):
            return None if a is None else a[k].copy()

        return ForceSample(
            float(self.time[k]),
            self.force[k].copy(),
            self.force_pressure[k].copy(),
            self.force_viscous[k].copy(),
            pick(self.force_porous),
            pick(self.moment),
            pick(self.moment_pressure),
            pick(self.moment_viscous),
            pick(self.moment_porous),
        )

    def last(self) -> ForceSample:
        """The last written time."""
        return self._sample(len(self.time) - 1)

    def at(self, time: float) -> ForceSample:
        """The sample at ``time`` (within 1e-9 relative); InvalidArgumentError (a ValueError)
        if not written.
        """
        k = int(np.argmin(np.abs(self.time - time)))
        if abs(self.time[k] - time) > 1e-9 * max(1.0, abs(time)):
            msg = (
                f"{self.source.describe()}: no forces written at time {time:g} "
                f"(nearest {self.time[k]:g}; range {self.time[0]:g} .. {self.time[-1]:g})"
            )
            raise InvalidArgumentError(msg)
        return self._sample(k)

    def to_dataframe(self) -> pd.DataFrame:
        """One row per time: ``time``, ``force_x`` ..., ``force_pressure_x``, ``moment_x`` ..."""
        cols: dict[str, NDArray] = {"time": self.time}
        for name in (
            "force",
            "force_pressure",
            "force_viscous",
            "force_porous",
            "moment",
            "moment_pressure",
            "moment_viscous",
            "moment_porous",
        ):
            arr = getattr(self, name)
            if arr is not None:
                for i, c in enumerate(_AXES):
                    cols[f"{name}_{c}"] = arr[:, i]
        df = pd.DataFrame(cols)
        df.attrs["source"] = self.source.path
        return df


@dataclass(frozen=True, eq=False)
class CoefficientHistory:
    """A ``forceCoeffs`` function object's history, restarts merged.

    Attributes
    ----------
    time : (T,) ndarray
        Solution time [s] or iteration.
    coefficients : Mapping[str, (T,) ndarray]
        By the file's column names (``Cd``, ``Cl``, ``CmPitch``, ``Cm``, ``Cl(f)`` ...).
    axes : Mapping[str, (3,) ndarray]
        Header directions: ``dragDir``, ``liftDir``, ``pitchAxis`` (and ESI's
        ``sideDir``, ``rollAxis``, ``yawAxis``) as written.
    reference : Mapping[str, float]
        ``magUInf`` [m/s], ``lRef`` [m], ``Aref`` [m²] as written.
    cofr : (3,) ndarray or None
        Moment reference point [m].
    layout : {"esi", "foundation"}
        ESI derives pitchAxis = liftDir × dragDir; Foundation takes it from the user.
    source : SourceInfo
        ``metadata`` holds ``files``.
    """

    time: NDArray
    coefficients: Mapping[str, NDArray]
    axes: Mapping[str, NDArray] = field(default_factory=lambda: MappingProxyType({}))
    reference: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    cofr: NDArray | None = None
    layout: str = "esi"
    source: SourceInfo = field(default_factory=SourceInfo)

    def __len__(self) -> int:
        return len(self.time)

    def __getitem__(self, name: str) -> NDArray:
        try:
            return self.coefficients[name]
        except KeyError:
            raise MissingFieldError(
                f"{self.source.describe()}: no coefficient {name!r}; columns: "
                f"{', '.join(self.coefficients)}"
            ) from None

    @property
    def names(self) -> tuple[str, ...]:
        """Coefficient names in file order."""
        return tuple(self.coefficients)

    def last(self) -> dict[str, float]:
        """``{"time": t, name: value, ...}`` at the last written time."""
        out = {"time": float(self.time[-1])}
        out.update({k: float(v[-1]) for k, v in self.coefficients.items()})
        return out

    def to_dataframe(self) -> pd.DataFrame:
        """One row per time: ``time`` and one column per coefficient."""
        df = pd.DataFrame({"time": self.time, **self.coefficients})
        df.attrs.update({"source": self.source.path, **{k: v for k, v in self.reference.items()}})
        return df


# ----------------------------------------------------------------- parsing
_KV_RE = re.compile(r"^#\s*([A-Za-z][\w]*)\s*:\s*(.*?)\s*$")
_TOKEN_RE = re.compile(r"(\w+)\(([^()]*)\)|\(([^()]*)\)|([^\s()]+)")


_HEADER_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(nan|inf|infinity)$",
                            re.IGNORECASE)


def _value(text: str, path: Any = None, line: int | None = None) -> Any:
    """A header value: a number, a vector ``(x y z)`` or the text.

    Values that look numeric are parsed strictly; NaN/inf or a magnitude beyond
    :data:`~._common.VALUE_LIMIT` (a damaged ``CofR``, ``magUInf`` ...) raise,
    so a damaged reference value is never silently "not given".
    """
    t = text.strip()
    inner = t[1:-1].split() if t.startswith("(") and t.endswith(")") else [t]
    if not inner or not all(_HEADER_NUMBER.match(v) for v in inner):
        return t
    arr = np.array([float(v) for v in inner])
    if not np.isfinite(arr).all():
        raise NonFiniteDataError(f"{path}, line {line}: NaN or inf in the header value "
                                 f"{t!r} [check: finite values]")
    check_bounds(arr, VALUE_LIMIT, path, f"header value {t!r}",
                 kinds="bound of any exported quantity", lines=[line] * arr.size)
    return arr if t.startswith("(") else float(arr[0])


def parse_header(
    lines: list[str], path: str | os.PathLike[str] | None = None
) -> tuple[str, dict[str, Any], str | None, int]:
    """(title, ``# key : value`` entries, ``# Time`` line, index of first data line).

    ``path`` names the file in the errors of damaged numeric header values.
    """
    title = ""
    meta: dict[str, Any] = {}
    time_line = None
    k = 0
    for k, ln in enumerate(lines):
        s = ln.strip()
        if not s:
            continue
        if not s.startswith("#"):
            return title, meta, time_line, k
        body = s[1:].strip()
        m = _KV_RE.match(s)
        if m:
            meta[m.group(1)] = _value(m.group(2), path, k + 1)
        elif re.match(r"^Time\b", body, re.IGNORECASE) or body.lower().startswith("iteration"):
            time_line = body
        elif body and not title:
            title = body
    return title, meta, time_line, len(lines)


def _force_columns(time_line: str) -> list[str]:
    """Column names of a forces header (after 'Time'); grouped names as 'group:part_x'."""
    cols: list[str] = []
    for m in _TOKEN_RE.finditer(time_line):
        if m.group(1):
            for sub in m.group(2).split():
                cols += [f"{m.group(1).lower()}:{sub}_{c}" for c in _AXES]
        elif m.group(3) is not None:
            cols += m.group(3).split()
        else:
            cols.append(m.group(4))
    return cols


def _data_rows(lines: list[str], start: int, strip_parens: bool) -> list[tuple[int, str]]:
    rows = []
    for i in range(start, len(lines)):
        ln = lines[i]
        s = ln.strip()
        if not s or s.startswith("#"):
            continue
        if strip_parens:
            s = s.replace("(", " ").replace(")", " ")
        rows.append((i + 1, s))
    return rows


@dataclass
class _Table:
    path: Path
    title: str
    meta: dict[str, Any]
    columns: list[str]
    data: NDArray  # (n, 1 + ncols), column 0 = time


def _read_table(path: Path, *, coefficients: bool) -> _Table:
    p = check_file(path)
    lines = read_text(p, complete_last_line=True).splitlines()
    title, meta, time_line, start = parse_header(lines, p)
    if time_line is None:
        raise FormatError(
            p,
            "no '# Time ...' column header found",
            line=1,
            text=lines[0] if lines else "",
            hint="an OpenFOAM forces/forceCoeffs file starts with '# Force...' comment lines",
        )
    if coefficients:
        cols = time_line.split()[1:]
    else:
        cols = _force_columns(time_line)[1:]
    rows = _data_rows(lines, start, strip_parens=not coefficients)
    if not rows:
        raise FormatError(p, "the file has a header but no data rows", hint="has the run started?")
    data = parse_rows(rows, p, ncols=1 + len(cols), what="columns", names=["Time", *cols])
    return _Table(p, title, meta, cols, data)


_SUFFIX_RE = re.compile(r"^(?P<base>[A-Za-z]+)(?:_(?P<n>\d+))?\.dat$")


def _gather(path: str | os.PathLike[str], bases: tuple[str, ...]) -> list[Path]:
    """Files with these base names (``force``, ``force_0`` ...) in merge order."""
    p = Path(path)
    if not p.exists():
        msg = f"{p}: no such file or directory"
        raise MissingInputError(msg)
    if p.is_file():
        return [p]
    dirs = [d for d in p.iterdir() if d.is_dir() and is_time_name(d.name)]
    dirs = sorted(dirs, key=lambda d: float(d.name)) if dirs else [p]
    out: list[tuple[float, int, Path]] = []
    for k, d in enumerate(dirs):
        for f in d.iterdir():
            m = _SUFFIX_RE.match(strip_gz(f))
            if f.is_file() and m and m.group("base").lower() in bases:
                out.append((k, -1 if m.group("n") is None else int(m.group("n")), f))
    return [f for _, _, f in sorted(out, key=lambda t: (t[0], t[1]))]


def _merge(parts: list[tuple[NDArray, NDArray]]) -> tuple[NDArray, NDArray]:
    """Concatenate (time, values) in order; a later part wins from its first time on."""
    t, v = parts[0]
    for t2, v2 in parts[1:]:
        if len(t2) == 0:
            continue
        tol = 1e-12 * max(1.0, abs(t2[0]))
        keep = t < t2[0] - tol
        t = np.concatenate([t[keep], t2])
        v = np.concatenate([v[keep], v2])
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def _vectors(table: _Table, kind: str) -> dict[str, NDArray]:
    """Part -> (n, 3) for 'force' or 'moment' from one table."""
    cols = table.columns
    out: dict[str, NDArray] = {}
    for part in _PARTS:
        for prefix in ("", f"{kind}:", f"{kind}s:"):
            names = [f"{prefix}{part}_{c}" for c in _AXES]
            if all(n in cols for n in names):
                idx = [1 + cols.index(n) for n in names]
                out[part] = table.data[:, idx]
                break
    return out


def _sibling(force_file: Path) -> Path | None:
    name = force_file.name.replace("force", "moment", 1)
    cand = force_file.with_name(name)
    return cand if cand.is_file() else None


def read_forces(path: str | os.PathLike[str]) -> ForceHistory:
    """Read a ``forces`` history: a file or a ``postProcessing/<name>`` directory.

    Parameters
    ----------
    path : path-like
        ``force.dat`` (its ``moment.dat`` sibling is read too), ``forces.dat``,
        a start-time directory or the function object's directory.

    Returns
    -------
    ForceHistory
    """
    files = _gather(path, ("force", "forces"))
    if not files:
        raise FormatError(
            path, "no force.dat / forces.dat files found",
            hint="point at postProcessing/<forcesName> or at a force file",
        )
    parts_f: list[tuple[NDArray, NDArray]] = []
    parts_m: list[tuple[NDArray, NDArray]] = []
    has_porous = False
    has_moment = True
    cofr = None
    layout = "esi"
    used: list[str] = []
    for f in files:
        tab = _read_table(f, coefficients=False)
        used.append(str(f))
        if "CofR" in tab.meta and isinstance(tab.meta["CofR"], np.ndarray):
            cofr = tab.meta["CofR"]
        title = tab.title.lower()
        if title.startswith("moment"):
            raise FormatError(f, "this is a moment file; give its force file or the directory")
        fv = _vectors(tab, "force")
        mv = _vectors(tab, "moment") if title.startswith("forces") or any(
            c.startswith("moment") for c in tab.columns) else {}
        if any(":" in c for c in tab.columns):
            layout = "foundation"
        if not mv:
            mf = _sibling(f)
            if mf is not None:
                mtab = _read_table(mf, coefficients=False)
                used.append(str(mf))
                mv = _vectors(mtab, "force") or _vectors(mtab, "moment")
                mv = _align(mtab, tab, mv, mf)
            else:
                has_moment = False
        if "pressure" not in fv or "viscous" not in fv:
            raise MissingFieldError(
                f"{f}: pressure and viscous force columns not found; columns: "
                f"{', '.join(tab.columns)}"
            )
        has_porous = has_porous or "porous" in fv
        parts_f.append((tab.data[:, 0], _stack(fv)))
        if mv:
            parts_m.append((tab.data[:, 0], _stack(mv)))
    t, fa = _merge(parts_f)
    force = {k: fa[:, 3 * i : 3 * i + 3] for i, k in enumerate(_PARTS)}
    moment: dict[str, NDArray | None] = dict.fromkeys(_PARTS)
    if has_moment and len(parts_m) == len(parts_f):
        tm, ma = _merge(parts_m)
        if len(tm) == len(t) and np.allclose(tm, t, rtol=1e-12, atol=0):
            moment = {k: ma[:, 3 * i : 3 * i + 3] for i, k in enumerate(_PARTS)}
    src = SourceInfo(
        Path(path), "openfoam-forces", float(t[-1]), None,
        {"files": used, "layout": layout, "cofr": None if cofr is None else cofr.tolist()},
    )
    return ForceHistory(
        time=t,
        force=force["total"],
        force_pressure=force["pressure"],
        force_viscous=force["viscous"],
        force_porous=force["porous"] if has_porous else None,
        moment=moment["total"],
        moment_pressure=moment["pressure"],
        moment_viscous=moment["viscous"],
        moment_porous=moment["porous"] if has_porous else None,
        cofr=cofr,
        layout=layout,
        source=src,
    )


def _stack(parts: dict[str, NDArray]) -> NDArray:
    """(n, 12): total, pressure, viscous, porous (total computed if absent, porous 0)."""
    n = len(parts["pressure"])
    porous = parts.get("porous", np.zeros((n, 3)))
    total = parts.get("total", parts["pressure"] + parts["viscous"] + porous)
    return np.hstack([total, parts["pressure"], parts["viscous"], porous])


def _align(mtab: _Table, ftab: _Table, mv: dict[str, NDArray], mf: Path) -> dict[str, NDArray]:
    """Moments on the force file's times (a moment file cut one row short is trimmed)."""
    tf, tm = ftab.data[:, 0], mtab.data[:, 0]
    if len(tf) == len(tm) and np.array_equal(tf, tm):
        return mv
    raise FormatError(
        mf,
        f"{len(tm)} moment rows for {len(tf)} force rows in {ftab.path.name}: the files do "
        "not cover the same times",
        hint="one of them was cut off; re-run or trim both to the same last time",
    )


def read_force_coefficients(path: str | os.PathLike[str]) -> CoefficientHistory:
    """Read a ``forceCoeffs`` history: a file or a ``postProcessing/<name>`` directory.

    Returns
    -------
    CoefficientHistory
        Columns by name; header axes and reference values as written.
    """
    files = _gather(path, ("coefficient", "forcecoeffs"))
    if not files:
        raise FormatError(
            path, "no coefficient.dat / forceCoeffs.dat files found",
            hint="point at postProcessing/<forceCoeffsName> or at a coefficient file",
        )
    names: list[str] | None = None
    parts: list[tuple[NDArray, NDArray]] = []
    axes: dict[str, NDArray] = {}
    ref: dict[str, float] = {}
    cofr = None
    for f in files:
        tab = _read_table(f, coefficients=True)
        if not tab.title.lower().startswith("force"):
            raise FormatError(f, f"not a force-coefficient file (title {tab.title!r})", line=1)
        if names is None:
            names = tab.columns
        elif set(tab.columns) != set(names):
            raise FormatError(
                f, f"columns {tab.columns} differ from those of {files[0]} ({names})",
                hint="the coefficients list changed between restarts: read the files separately",
            )
        idx = [1 + tab.columns.index(n) for n in names]
        parts.append((tab.data[:, 0], tab.data[:, idx]))
        for k, v in tab.meta.items():
            if isinstance(v, np.ndarray) and k != "CofR":
                axes[k] = v
            elif k == "CofR" and isinstance(v, np.ndarray):
                cofr = v
            elif isinstance(v, float):
                ref[k] = v
    assert names is not None
    t, data = _merge(parts)
    layout = "esi" if any(n.startswith("CmPitch") or n == "Cs" for n in names) else "foundation"
    src = SourceInfo(
        Path(path), "openfoam-coeffs", float(t[-1]), None,
        {"files": [str(f) for f in files], "layout": layout,
         "pitch_axis": "liftDir x dragDir (derived by ESI)" if layout == "esi"
         else "user-given pitchAxis (Foundation)"},
    )
    return CoefficientHistory(
        time=t,
        coefficients=MappingProxyType({n: data[:, i] for i, n in enumerate(names)}),
        axes=MappingProxyType(axes),
        reference=MappingProxyType(ref),
        cofr=cofr,
        layout=layout,
        source=src,
    )
