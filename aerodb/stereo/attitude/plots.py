"""Figures of the attitude table, after the paper's Figs 16–20 and 22–24.

* :func:`plot_centre_position`: centre of rotation x, y, z [mm] vs time (Figs 16, 23);
* :func:`plot_euler_angles`: roll, pitch, yaw [deg] vs time (Figs 17, 19, 22, 24);
* :func:`plot_pitch`: pitch [deg] vs time, optionally with a model curve (Figs 18, 21);
* :func:`plot_angular_polar`: α vs β [deg], equal scales (Fig 20);
* :func:`attitude_figures`: all of them written to a folder.

They take an attitude table (:func:`aerodb.stereo.attitude.table.attitude_table`) and
return a :class:`matplotlib.figure.Figure` built without pyplot (no global
state, the Agg canvas for PNG, the SVG backend for SVG), with axes labelled in
units.  Frames without a pose are NaN and show as gaps.  :func:`save_figure`
writes PNG or SVG by the file's suffix.

They live in :mod:`aerodb.stereo` beside the table they draw; the study
report (:mod:`aerodb.report`) can call them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from aerodb.errors import ArgumentError
from aerodb.stereo.attitude.pose import angular_polar
from aerodb.stereo.attitude.table import check_attitude_table

__all__ = [
    "FIGURE_FORMATS",
    "attitude_figures",
    "plot_angular_polar",
    "plot_centre_position",
    "plot_euler_angles",
    "plot_pitch",
    "save_figure",
]

FIGURE_FORMATS = (".png", ".svg")
"""File formats :func:`save_figure` writes."""

_COLOURS = {
    "x": "tab:blue",
    "y": "tab:green",
    "z": "tab:red",
    "roll": "tab:blue",
    "pitch": "tab:green",
    "yaw": "tab:red",
}


def _axes(ax: Axes | None, size: tuple[float, float] = (7.0, 4.0)) -> tuple[Figure, Axes]:
    if ax is not None:
        return ax.figure, ax  # type: ignore[return-value]
    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.add_subplot()


def _time(table: pd.DataFrame) -> tuple[np.ndarray, str]:
    t = table["t_s"].to_numpy(dtype=float)
    return t, "time t [s]"


def _finish(ax: Axes, xlabel: str, ylabel: str, title: str | None, legend: bool) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if legend:
        ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)


def plot_centre_position(
    table: pd.DataFrame,
    *,
    ax: Axes | None = None,
    relative: bool = False,
    title: str | None = "Centre of rotation",
) -> Figure:
    """Centre of rotation x, y, z (tunnel axes) [mm] against time [s].

    Parameters
    ----------
    table : pandas.DataFrame
        Attitude table.
    ax : matplotlib Axes, optional
        Draw into these axes (default: a new figure).
    relative : bool, default False
        Subtract each coordinate's mean (shows the displacement, as Fig 16).
    title : str or None
        Axes title.
    """
    table = check_attitude_table(table)
    fig, ax = _axes(ax)
    t, tlabel = _time(table)
    for c in ("x", "y", "z"):
        v = table[f"{c}_m"].to_numpy(dtype=float) * 1e3
        if relative and np.isfinite(v).any():
            v = v - np.nanmean(v)
        ax.plot(t, v, lw=0.8, color=_COLOURS[c], label=f"{c}")
    _finish(ax, tlabel, ("displacement" if relative else "position") + " [mm]", title, True)
    return fig


def plot_euler_angles(
    table: pd.DataFrame,
    *,
    ax: Axes | None = None,
    roll: bool = True,
    title: str | None = "Euler angles (yaw–pitch–roll)",
) -> Figure:
    """Roll φ, pitch θ and yaw ψ [deg] against time [s].

    Parameters
    ----------
    table : pandas.DataFrame
        Attitude table.
    ax : matplotlib Axes, optional
        Draw into these axes.
    roll : bool, default True
        Include roll (leave it out when its drift dwarfs pitch and yaw).
    title : str or None
        Axes title.
    """
    table = check_attitude_table(table)
    fig, ax = _axes(ax)
    t, tlabel = _time(table)
    names = [("roll", "roll φ")] if roll else []
    names += [("pitch", "pitch θ"), ("yaw", "yaw ψ")]
    for key, label in names:
        ax.plot(
            t, table[f"{key}_deg"].to_numpy(dtype=float), lw=0.8, color=_COLOURS[key], label=label
        )
    _finish(ax, tlabel, "angle [deg]", title, True)
    return fig


def plot_pitch(
    table: pd.DataFrame,
    *,
    ax: Axes | None = None,
    model: tuple[ArrayLike, ArrayLike] | None = None,
    model_label: str = "model (Eq 12)",
    title: str | None = "Pitching motion",
) -> Figure:
    """Pitch θ [deg] against time [s], optionally with a model curve.

    Parameters
    ----------
    table : pandas.DataFrame
        Attitude table.
    ax : matplotlib Axes, optional
        Draw into these axes.
    model : (t_s, pitch_deg) pair of arrays, optional
        A curve to overlay, e.g. the damped oscillation fitted by
        :mod:`aerodb.identify` (paper Fig 21).
    model_label : str
        Legend of the model curve.
    title : str or None
        Axes title.
    """
    table = check_attitude_table(table)
    fig, ax = _axes(ax)
    t, tlabel = _time(table)
    ax.plot(
        t,
        table["pitch_deg"].to_numpy(dtype=float),
        lw=0.8,
        color=_COLOURS["pitch"],
        label="measured pitch θ",
    )
    if model is not None:
        mt, mv = (np.asarray(a, dtype=float) for a in model)
        ax.plot(mt, mv, lw=1.2, ls="--", color="black", label=model_label)
    _finish(ax, tlabel, "pitch θ [deg]", title, model is not None)
    return fig


def plot_angular_polar(
    table: pd.DataFrame,
    *,
    ax: Axes | None = None,
    title: str | None = "Angular polar",
) -> Figure:
    """Angle of attack α [deg] against sideslip β [deg], equal scales (Fig 20).

    The principal axis of the motion (:func:`aerodb.stereo.attitude.pose.angular_polar`)
    is drawn and its planarity given in the legend when there are enough frames.
    """
    table = check_attitude_table(table)
    fig, ax = _axes(ax, (5.5, 5.0))
    a = table["alpha_deg"].to_numpy(dtype=float)
    b = table["beta_deg"].to_numpy(dtype=float)
    ax.plot(b, a, lw=0.6, color="tab:blue", label="motion")
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() >= 3:
        polar = angular_polar(np.radians(a), np.radians(b))
        if polar.amplitude_major > 0:
            d = np.array([np.sin(polar.plane_angle), np.cos(polar.plane_angle)])  # (β, α)
            c = np.degrees(polar.centre)
            half = np.max(np.abs((np.stack([b[ok], a[ok]], axis=1) - c) @ d))  # data extent
            ends = np.stack([c - half * d, c + half * d])
            ax.plot(
                ends[:, 0],
                ends[:, 1],
                lw=1.0,
                ls="--",
                color="black",
                label=f"principal axis ({np.degrees(polar.plane_angle):.1f}° from α; "
                f"planarity {polar.planarity:.2f})",
            )
    ax.set_aspect("equal", adjustable="datalim")
    ax.axhline(0.0, color="grey", lw=0.5)
    ax.axvline(0.0, color="grey", lw=0.5)
    _finish(ax, "sideslip β [deg]", "angle of attack α [deg]", title, ok.sum() >= 3)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 150) -> Path:
    """Write ``fig`` as PNG or SVG (by the suffix of ``path``).

    Raises
    ------
    ValueError
        Another suffix (the message lists the supported ones).
    """
    p = Path(path)
    if p.suffix.lower() not in FIGURE_FORMATS:
        raise ArgumentError(
            f"{p}: figure format {p.suffix or '(none)'!r} is not supported; "
            f"use {' or '.join(FIGURE_FORMATS)}"
        )
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=dpi, metadata={"Software": "aerodb"} if p.suffix.lower() == ".png" else None)
    return p


def attitude_figures(
    table: pd.DataFrame,
    folder: str | os.PathLike[str],
    *,
    fmt: str = "png",
    prefix: str = "",
    titles: Mapping[str, str] | None = None,
) -> dict[str, Path]:
    """Write the four attitude figures to ``folder``.

    Returns
    -------
    dict of str to Path
        ``{"centre": …, "euler": …, "pitch": …, "polar": …}``.
    """
    titles = dict(titles or {})
    out = Path(folder)
    figs = {
        "centre": plot_centre_position(table, title=titles.get("centre", "Centre of rotation")),
        "euler": plot_euler_angles(table, title=titles.get("euler", "Euler angles")),
        "pitch": plot_pitch(table, title=titles.get("pitch", "Pitching motion")),
        "polar": plot_angular_polar(table, title=titles.get("polar", "Angular polar")),
    }
    return {k: save_figure(f, out / f"{prefix}{k}.{fmt.lstrip('.')}") for k, f in figs.items()}
