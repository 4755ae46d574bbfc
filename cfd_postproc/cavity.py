"""The cavity effect: the paper's area-between-profiles metric and configuration comparisons.

Area between profiles (paper §3.2)
    For an upper and a lower profile on the same stretch of wall,

        A = ∫ (p_l − p_u) / p∞  d(x/d)

    over the stretch both cover (trapezoidal rule on the union of their
    samples, each profile linearly interpolated).  The paper compares A on the
    outer body with A inside the cavity and finds a ratio of about 1 %: the
    cavity's upper/lower pressure difference, which could tilt the model, is
    small against the outer body's.  The signed value is reported with the
    absolute one (∫ |p_l − p_u| …), which shows whether the sign alternates.

Configuration comparison (:func:`compare_configurations`)
    The Table 1 shape: one row per coefficient (CX0, CNα, Cmα about the base,
    Cmα about the centre of gravity), one column per configuration, the
    relative difference of each configuration to the baseline in %, and any
    reference values beside them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from .errors import ProfileError, UnknownConfigurationError
from .surface import Profile

__all__ = [
    "AreaBetween",
    "CavityMetric",
    "area_between",
    "cavity_metric",
    "compare_configurations",
]


def _monotone(profile: Profile) -> tuple[NDArray, NDArray]:
    """Sorted x and pressure with duplicate stations averaged."""
    prof = profile.sorted()
    x, inverse = np.unique(prof.x, return_inverse=True)
    p = np.bincount(inverse, weights=prof.absolute_pressure()) / np.bincount(inverse)
    if x.size < 2:
        msg = f"{profile.source.describe()}: profile {profile.label!r} has fewer than 2 stations"
        raise ProfileError(msg)
    return x, p


@dataclass(frozen=True)
class AreaBetween:
    """Area between a lower and an upper profile.

    Attributes
    ----------
    signed : float
        ∫ (p_l − p_u)/p∞ d(x/d) [-].
    absolute : float
        ∫ |p_l − p_u|/p∞ d(x/d) [-].
    x_min_m, x_max_m : float
        The common stretch integrated [m].
    n : int
        Stations used.
    """

    signed: float
    absolute: float
    x_min_m: float
    x_max_m: float
    n: int


def area_between(
    upper: Profile,
    lower: Profile,
    *,
    p_inf: float,
    d_m: float,
    x_min_m: float | None = None,
    x_max_m: float | None = None,
) -> AreaBetween:
    """Area between two profiles in the paper's units (p/p∞ against x/d).

    Parameters
    ----------
    upper, lower : Profile
        Profiles on the same coordinate (e.g. both axial).
    p_inf : float
        Free-stream static pressure [Pa].
    d_m : float
        Calibre [m].
    x_min_m, x_max_m : float, optional
        Restrict the stretch [m].

    Raises
    ------
    ProfileError
        Different coordinates or no common stretch.
    """
    if upper.coordinate != lower.coordinate:
        msg = (
            f"profiles {upper.label!r} ({upper.coordinate}) and {lower.label!r} "
            f"({lower.coordinate}) are on different coordinates"
        )
        raise ProfileError(msg)
    xu, pu = _monotone(upper)
    xl, pl = _monotone(lower)
    lo = max(xu[0], xl[0], -np.inf if x_min_m is None else x_min_m)
    hi = min(xu[-1], xl[-1], np.inf if x_max_m is None else x_max_m)
    if not hi > lo:
        msg = (
            f"profiles {upper.label!r} [{xu[0]:.6g}, {xu[-1]:.6g}] m and {lower.label!r} "
            f"[{xl[0]:.6g}, {xl[-1]:.6g}] m do not overlap"
            + ("" if x_min_m is None and x_max_m is None else " within the requested range")
        )
        raise ProfileError(msg)
    x = np.union1d(xu, xl)
    x = np.union1d(x[(x > lo) & (x < hi)], [lo, hi])
    dp = (np.interp(x, xl, pl) - np.interp(x, xu, pu)) / p_inf
    xd = x / d_m
    return AreaBetween(
        signed=float(np.trapezoid(dp, xd)),
        absolute=float(np.trapezoid(np.abs(dp), xd)),
        x_min_m=float(lo),
        x_max_m=float(hi),
        n=int(x.size),
    )


@dataclass(frozen=True)
class CavityMetric:
    """The paper's cavity metric: cavity area between profiles relative to the outer one.

    Attributes
    ----------
    outer, cavity : AreaBetween
        Areas on the outer body and inside the cavity.
    ratio : float
        cavity.signed / outer.signed (the paper: about 0.01).
    ratio_absolute : float
        Same with the absolute areas.
    """

    outer: AreaBetween
    cavity: AreaBetween
    ratio: float
    ratio_absolute: float

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "outer_area": self.outer.signed,
            "outer_area_abs": self.outer.absolute,
            "cavity_area": self.cavity.signed,
            "cavity_area_abs": self.cavity.absolute,
            "ratio": self.ratio,
            "ratio_abs": self.ratio_absolute,
            "outer_x_m": [self.outer.x_min_m, self.outer.x_max_m],
            "cavity_x_m": [self.cavity.x_min_m, self.cavity.x_max_m],
        }


def cavity_metric(
    outer_upper: Profile,
    outer_lower: Profile,
    cavity_upper: Profile,
    cavity_lower: Profile,
    *,
    p_inf: float,
    d_m: float,
) -> CavityMetric:
    """Area between the upper and lower profiles inside the cavity, relative to the outer body."""
    outer = area_between(outer_upper, outer_lower, p_inf=p_inf, d_m=d_m)
    cav = area_between(cavity_upper, cavity_lower, p_inf=p_inf, d_m=d_m)
    if outer.signed == 0.0 or outer.absolute == 0.0:
        msg = (
            "the outer upper and lower profiles coincide (α = 0?): the cavity ratio "
            "is defined at non-zero angle of attack"
        )
        raise ProfileError(msg)
    return CavityMetric(outer, cav, cav.signed / outer.signed, cav.absolute / outer.absolute)


_ROWS = (
    ("CX0", "cx0", "-"),
    ("CNα", "cn_alpha", "1/rad"),
    ("Cmα (base)", "cm_alpha_base", "1/rad"),
    ("Cmα (CG)", "cm_alpha_cg", "1/rad"),
)


def compare_configurations(
    values: Mapping[str, Mapping[str, float]],
    *,
    baseline: str,
    references: Mapping[str, Mapping[str, float]] | None = None,
    pairs: list[tuple[str, str]] | None = None,
) -> pd.DataFrame:
    """The Table 1 shape: coefficients per configuration, differences in %, references.

    Parameters
    ----------
    values : mapping
        ``{configuration: {"cx0": ..., "cn_alpha": ..., "cm_alpha_base": ...,
        "cm_alpha_cg": ...}}`` (missing keys give NaN cells).
    baseline : str
        Configuration the differences are relative to (e.g. ``"reference"``).
    references : mapping, optional
        ``{column label: {key: value}}`` printed beside ours (e.g. the paper's
        "CFD with cavity", "wind tunnel [9]").
    pairs : list of (str, str), optional
        The differences to show, ``(a, b)`` giving ``"Δ a vs b [%]"``; default
        every other configuration against ``baseline``.

    Returns
    -------
    pandas.DataFrame
        Index: coefficient labels; columns: each configuration, then
        ``"Δ <config> vs <baseline> [%]"`` for the others, then the references;
        a ``unit`` column first.
    """
    if baseline not in values:
        msg = f"baseline configuration {baseline!r} not among {sorted(values)}"
        raise UnknownConfigurationError(msg)
    rows = {}
    for label, key, unit in _ROWS:
        row: dict[str, float | str] = {"unit": unit}
        for name, vals in values.items():
            row[name] = float(vals.get(key, np.nan))
        for a, b in pairs if pairs is not None else [(n, baseline) for n in values
                                                       if n != baseline]:
            base, other = row[b], row[a]
            row[f"Δ {a} vs {b} [%]"] = (
                100.0 * (other - base) / abs(base) if base not in (0.0,) else np.nan
            )
        for ref_label, ref_vals in (references or {}).items():
            row[ref_label] = float(ref_vals.get(key, np.nan))
        rows[label] = row
    return pd.DataFrame.from_dict(rows, orient="index")
