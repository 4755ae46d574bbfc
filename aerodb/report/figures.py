"""The report's figures (matplotlib, Agg), one function per figure of the paper.

Each function takes plain data (profiles, sweep results)
and returns a :class:`matplotlib.figure.Figure`; nothing here reads files.
Axes are labelled with units; angles in degrees, positions in mm, pressures as
p/p∞ against x/d like the paper's Figs 10–13.  The attitude figures (Figs 16–20)
are the stereo pipeline's own (:mod:`aerodb.stereo.attitude.plots`), the fit's
(Fig 21) the identification's (:func:`aerodb.identify.plot.draw_fit`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from cfd_postproc.coefficients import SweepResult  # noqa: E402
from cfd_postproc.surface import Profile  # noqa: E402

__all__ = [
    "CONFIGURATION_COLOURS",
    "configuration_colour",
    "base_pressure",
    "coefficients_vs_alpha",
    "pressure_profiles",
]

_STYLES = {"upper": "-", "lower": "--", "base": "-", "unknown": ":"}

CONFIGURATION_COLOURS = {"reference": "tab:blue", "cavity": "tab:orange"}
"""One colour per configuration in every figure of the report (the legend names it)."""

_OTHER_COLOURS = ("tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
                  "tab:cyan", "tab:gray")


def configuration_colour(label: str) -> str:
    """The colour of the configuration a curve label starts with (``"cavity α=2°"`` → cavity's).

    Known configurations have fixed colours (:data:`CONFIGURATION_COLOURS`); any
    other name gets one of a fixed palette by a digest of its name, so the same
    configuration has the same colour in every figure and every report.
    """
    import zlib

    name = label.replace(":", " ").split()[0] if label.strip() else label
    if name in CONFIGURATION_COLOURS:
        return CONFIGURATION_COLOURS[name]
    return _OTHER_COLOURS[zlib.crc32(name.encode()) % len(_OTHER_COLOURS)]


def _fig(width: float = 7.0, height: float = 4.2) -> tuple[Figure, plt.Axes]:
    fig, ax = plt.subplots(figsize=(width, height), dpi=110, layout="constrained")
    ax.grid(True, alpha=0.3)
    return fig, ax


def pressure_profiles(
    curves: Mapping[str, Sequence[Profile]],
    *,
    p_inf: float,
    d_m: float,
    title: str,
    x_range_over_d: tuple[float, float] | None = None,
) -> Figure:
    """Upper and lower wall pressure p/p∞ against x/d (the paper's Figs 10–12).

    Parameters
    ----------
    curves : mapping
        Legend group (e.g. ``"reference"``, ``"cavity"``) → its profiles
        (upper, lower; several patches are drawn as one curve per side).
    p_inf : float
        Free-stream pressure [Pa].
    d_m : float
        Calibre [m].
    title : str
        Figure title.
    x_range_over_d : (float, float), optional
        Restrict the x/d axis.
    """
    fig, ax = _fig()
    seen: dict[str, int] = {}
    for group, profs in curves.items():
        colour = configuration_colour(group)
        shade = 1.0 if seen.setdefault(colour, 0) == 0 else 0.5  # a second group of a colour
        seen[colour] += 1
        for side in ("upper", "lower"):
            mine = [p for p in profs if p.side == side]
            if not mine:
                continue
            x = np.concatenate([p.x for p in mine])
            pr = np.concatenate([p.absolute_pressure() for p in mine])
            order = np.argsort(x, kind="stable")
            ax.plot(x[order] / d_m, pr[order] / p_inf, _STYLES[side], color=colour,
                    alpha=shade, lw=1.3, label=f"{group}, {side}")
    if x_range_over_d is not None:
        ax.set_xlim(*x_range_over_d)
    ax.set_xlabel("x/d (from the nose) [-]")
    ax.set_ylabel("p/p∞ [-]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig


def _with_gaps(x: np.ndarray, y: np.ndarray, factor: float = 4.0) -> tuple[np.ndarray, ...]:
    """x, y sorted by x with NaN where samples are ``factor`` × the median spacing apart,
    so a line is not drawn across a region without samples (the cavity's open mouth).
    """
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    if x.size < 3:
        return x, y
    dx = np.diff(x)
    med = np.median(dx[dx > 0]) if (dx > 0).any() else 0.0
    cut = np.flatnonzero(dx > factor * med) + 1 if med > 0 else np.array([], int)
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)


def base_pressure(curves: Mapping[str, Profile], *, p_inf: float, d_m: float,
                  title: str) -> Figure:
    """Pressure across the base, p/p∞ against the radial station r/d (Fig 13).

    Only samples on the base disc are drawn, ``|r| ≤ d/2`` (the fins' trailing
    edges, in the base patch of some meshes, lie outside it), and the line is
    broken where there are no samples (the open mouth of a cavity).
    """
    fig, ax = _fig()
    for group, prof in curves.items():
        on_disc = np.abs(prof.x) <= 0.5 * d_m * (1 + 1e-6)
        x, y = _with_gaps(prof.x[on_disc] / d_m, prof.absolute_pressure()[on_disc] / p_inf)
        ax.plot(x, y, ".-", ms=3, lw=1.1, label=group, color=configuration_colour(group))
    ax.set_xlabel("r/d (signed, + upper side) [-]")
    ax.set_ylabel("p/p∞ [-]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig


def coefficients_vs_alpha(sweeps: Mapping[str, SweepResult], *, moment_label: str) -> Figure:
    """CX, CN and Cm against α with the fitted lines (slopes per radian)."""
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.6), dpi=110, layout="constrained")
    for name, sw in sweeps.items():
        a_deg = np.degrees(sw.alpha_rad)
        grid = np.linspace(sw.alpha_rad.min(), sw.alpha_rad.max(), 20)
        colour = configuration_colour(name)
        axes[0].plot(a_deg, sw.cx, "o", label=name, color=colour)
        for ax, values, fit, what in ((axes[1], sw.cn, sw.cn_fit, "CNα"),
                                      (axes[2], sw.cm, sw.cm_fit, "Cmα")):
            ax.plot(a_deg, values, "o", color=colour)
            line = fit.intercept + fit.slope * grid
            ax.plot(np.degrees(grid), line, "-", color=colour, lw=1,
                    label=f"{what} = {fit.slope:.3f}" + (
                        f" ± {fit.slope_stderr:.2g}" if fit.slope_stderr else "") + "/rad")
            if fit.slope_stderr:  # the slope's standard error as a band about the line
                band = fit.slope_stderr * np.abs(grid - grid.mean())
                ax.fill_between(np.degrees(grid), line - band, line + band, color=colour,
                                alpha=0.15, lw=0)
    for ax, lab in zip(axes, ("CX [-]", "CN [-]", f"Cm {moment_label} [-]"), strict=True):
        ax.set_xlabel("α [deg]")
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return fig
