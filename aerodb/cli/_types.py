"""Command-line numbers checked at the edge: finite, in range, in plausible units.

Every float option of the ``aerodb`` commands is a :class:`FiniteFloat`: ``nan``,
``inf``, ``1e400`` and a value outside the option's range are a one-line usage
error (exit 2) that names the option, the range and its unit, before any file
is opened.  click's own :class:`click.FloatRange` lets ``nan`` through (every
comparison with NaN is false), hence this type.

Ranges are those of the quantity, wide enough for any real test and narrow
enough to catch a wrong unit: a frame rate of 10 Hz to 1 MHz, a Mach number
of 0 to 50, a length in metres below 100.
"""

from __future__ import annotations

import math
from typing import Any

import click

__all__ = [
    "FRAME_RATE",
    "LENGTH_M",
    "MACH",
    "POSITIVE_LENGTH_M",
    "TIME_S",
    "TOLERANCE",
    "FiniteFloat",
    "finite_vector",
]


class FiniteFloat(click.ParamType):
    """A finite float, optionally within ``[lo, hi]`` (either end open, either absent).

    Parameters
    ----------
    lo, hi : float, optional
        Bounds; ``None`` for none.
    lo_open, hi_open : bool
        Exclude the bound itself.
    unit : str
        Shown in the error (``"m"``, ``"Hz"``), to say what the number is in.
    """

    name = "number"

    def __init__(
        self,
        lo: float | None = None,
        hi: float | None = None,
        *,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
    ) -> None:
        self.lo, self.hi, self.lo_open, self.hi_open, self.unit = lo, hi, lo_open, hi_open, unit

    def describe(self) -> str:
        """The range as text: ``0 < x <= 1 m``, ``x >= 0``, ``a finite number``."""
        u = f" {self.unit}" if self.unit else ""
        if self.lo is not None and self.hi is not None:
            a, b = ("<" if self.lo_open else "<="), ("<" if self.hi_open else "<=")
            return f"{self.lo:g} {a} x {b} {self.hi:g}{u}"
        if self.lo is not None:
            return f"x {'>' if self.lo_open else '>='} {self.lo:g}{u}"
        if self.hi is not None:
            return f"x {'<' if self.hi_open else '<='} {self.hi:g}{u}"
        return f"a finite number{u}"

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "FLOAT"

    def convert(
        self, value: Any, param: click.Parameter | None, ctx: click.Context | None
    ) -> float:
        if isinstance(value, float) and math.isfinite(value) and self._inside(value):
            return value
        text = str(value).strip()
        try:
            x = float(text)
        except (TypeError, ValueError):
            self.fail(f"{text!r} is not a number (expected {self.describe()})", param, ctx)
        if not math.isfinite(x):
            self.fail(f"{text!r} is not a finite number (expected {self.describe()})", param, ctx)
        if not self._inside(x):
            self.fail(f"{text} is outside {self.describe()}", param, ctx)
        return x

    def _inside(self, x: float) -> bool:
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            return False
        return not (self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)))


MACH = FiniteFloat(0.0, 50.0)
"""A free-stream Mach number."""

TOLERANCE = FiniteFloat(0.0)
"""An absolute or relative tolerance (>= 0, finite)."""

LENGTH_M = FiniteFloat(-100.0, 100.0, unit="m")
"""A position or length on a model or rig [m] (a value in mm would be out of range)."""

FRAME_RATE = FiniteFloat(10.0, 1e6, unit="Hz")
"""A camera frame rate [1/s]: 10 Hz to 1 MHz."""

POSITIVE_LENGTH_M = FiniteFloat(0.0, 100.0, lo_open=True, unit="m")
"""A size (calibre, reference length) [m]."""

TIME_S = FiniteFloat(-1e6, 1e6, unit="s")
"""A time of a recording [s] (a recording may start before its trigger, t < 0)."""


def finite_vector(value: str | None, name: str, n: int = 3) -> tuple[float, ...] | None:
    """``"X,Y,Z"`` as ``n`` finite floats (``None`` stays ``None``); else a usage error."""
    if value is None:
        return None
    what = "three numbers X,Y,Z" if n == 3 else f"{n} numbers separated by commas"
    try:
        v = tuple(float(x) for x in value.split(","))
    except ValueError:
        raise click.BadParameter(f"{name} {value!r}: expected {what}") from None
    if len(v) != n:
        raise click.BadParameter(f"{name} {value!r}: expected {what}")
    if not all(math.isfinite(x) for x in v):
        raise click.BadParameter(f"{name} {value!r}: the numbers must be finite")
    return v
