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
    "base_pressure",
    "coefficients_vs_alpha",
    "pressure_profiles",
]

_STYLES = {"upper": "-", "lower": "--", "base": "-", "unknown": ":"}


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
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (group, profs) in enumerate(curves.items()):
        for side in ("upper", "lower"):
            mine = [p for p in profs if p.side == side]
            if not mine:
                continue
            x = np.concatenate([p.x for p in mine])
            pr = np.concatenate([p.absolute_pressure() for p in mine])
            order = np.argsort(x, kind="stable")
            ax.plot(x[order] / d_m, pr[order] / p_inf, _STYLES[side], color=colours[i % 10],
                    lw=1.3, label=f"{group}, {side}")
    if x_range_over_d is not None:
        ax.set_xlim(*x_range_over_d)
    ax.set_xlabel("x/d (from the nose) [-]")
    ax.set_ylabel("p/p∞ [-]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig


def base_pressure(curves: Mapping[str, Profile], *, p_inf: float, d_m: float,
                  title: str) -> Figure:
    """Pressure across the base, p/p∞ against the radial station r/d (Fig 13)."""
    fig, ax = _fig()
    for group, prof in curves.items():
        ax.plot(prof.x / d_m, prof.absolute_pressure() / p_inf, ".-", ms=3, lw=1.1, label=group)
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
        line = axes[0].plot(a_deg, sw.cx, "o", label=name)[0]
        axes[1].plot(a_deg, sw.cn, "o", color=line.get_color())
        axes[1].plot(np.degrees(grid), sw.cn_fit.intercept + sw.cn_fit.slope * grid, "-",
                     color=line.get_color(), lw=1, label=f"CNα = {sw.cn_alpha:.3f}/rad")
        axes[2].plot(a_deg, sw.cm, "o", color=line.get_color())
        axes[2].plot(np.degrees(grid), sw.cm_fit.intercept + sw.cm_fit.slope * grid, "-",
                     color=line.get_color(), lw=1, label=f"Cmα = {sw.cm_alpha:.3f}/rad")
    for ax, lab in zip(axes, ("CX [-]", "CN [-]", f"Cm {moment_label} [-]"), strict=True):
        ax.set_xlabel("α [deg]")
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return fig
