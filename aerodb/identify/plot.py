"""Figure of the identification: the pitch angle and its fitted damped sine (paper Fig 21).

One row per test: α(t) measured (points) and the fitted model over the
window (line), with the window's limits; with β, a polar plot β–α of the
motion and the epicyclic fit beside it (paper Fig 20).  Matplotlib's Agg
backend; PNG or SVG by the file's suffix.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

from aerodb.identify.attitude_record import AttitudeRecord  # noqa: E402
from aerodb.identify.result import IdentificationResult  # noqa: E402
from aerodb.stereo.attitude.plots import save_figure  # noqa: E402

__all__ = ["draw_fit", "draw_residuals", "plot_fits"]


def draw_fit(ax: Axes, res: IdentificationResult, t_s: ArrayLike, alpha_deg: ArrayLike) -> None:
    """Draw one test's fit into ``ax``: measured α [deg] (points) against t [s], the fitted
    model over the window (Eq 12, or Im ξ of the two-arm model), the window's limits, and a
    title with f, A and the coefficients.  The one drawing of a fit, used by
    :func:`plot_fits` and the study's report.
    """
    pfit = res.fits["planar"]
    alpha_deg = np.asarray(alpha_deg, float)
    ax.plot(t_s, alpha_deg, ".", ms=1.5, color="0.55", label="measured α")
    tt = np.linspace(pfit.t[0], pfit.t[-1], 4000)
    epi = res.fits.get("epicyclic")
    if res.model == "epicyclic" and epi is not None:
        ax.plot(
            tt,
            np.rad2deg(epi.model(tt).imag),
            "-",
            lw=1.2,
            color="C0",
            label="fit, two-arm model: Im ξ",
        )
    else:
        ax.plot(
            tt,
            np.rad2deg(pfit.model(tt)),
            "-",
            lw=1.2,
            color="C3",
            label=r"fit, Eq 12: $\alpha_{max}\,e^{At}\sin(Bt+\varphi_0)+\alpha_0$",
        )
    for x in (pfit.window.t_start_s, pfit.window.t_end_s):
        ax.axvline(x, color="0.3", lw=0.6, ls=":")
    e = res.estimates
    title = (
        f"{res.label} ({res.model}): f = {e['frequency_hz'].value:.3f} Hz, "
        f"A = {e['A_per_s'].value:.2f} 1/s, Cmα = {e['cm_alpha'].value:.3f}, "
        f"Cmq+Cmα̇ = {e['cm_q'].value:.1f}"
    )
    if res.model == "planar" and (res.planarity or {}).get("planar_fit_adequate") is False:
        title += "\nplanar fit INADEQUATE: the motion is not planar (use --model epicyclic)"
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("angle of attack α = pitch θ [deg]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")


def draw_residuals(ax: Axes, res: IdentificationResult, t_s: ArrayLike,
                   alpha_deg: ArrayLike) -> None:
    """Draw the residuals α_measured − α_model [deg] of the fit over its window into ``ax``.

    A good fit leaves noise without structure; a trend or a beat left over says
    the model (Eq 12, a linear damped sine) misses part of the motion.
    """
    epi = res.fits.get("epicyclic")
    pfit = res.fits["planar"]
    t = np.asarray(t_s, float)
    a = np.asarray(alpha_deg, float)
    w = pfit.window
    sel = (t >= w.t_start_s) & (t <= w.t_end_s) & np.isfinite(a)
    if res.model == "epicyclic" and epi is not None:
        model = np.rad2deg(epi.model(t[sel]).imag)
    else:
        model = np.rad2deg(pfit.model(t[sel]))
    r = a[sel] - model
    ax.plot(t[sel], r, ".", ms=1.2, color="0.35")
    ax.axhline(0.0, color="C3", lw=0.8)
    rms = float(np.sqrt(np.mean(r * r))) if r.size else float("nan")
    ax.set_ylabel("residual [deg]")
    ax.set_xlabel("time t [s]")
    ax.set_title(f"residuals over the window: RMS {rms:.3g}°", fontsize=8)
    ax.grid(alpha=0.3)


def plot_fits(
    results: Sequence[IdentificationResult],
    records: Sequence[AttitudeRecord],
    path: str | PathLike[str],
) -> Path:
    """Write the figure of the fits of several tests.

    Parameters
    ----------
    results : sequence of IdentificationResult
    records : sequence of AttitudeRecord
        The records the results were identified from, same order.
    path : path-like
        Output file (``.png`` or ``.svg``).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    ValueError
        A suffix other than ``.png`` or ``.svg``.
    """
    path = Path(path)
    n = len(results)
    polar = any(r.fits.get("epicyclic") is not None for r in results)
    ncols = 2 if polar else 1
    fig, axes = plt.subplots(
        n,
        ncols,
        figsize=(9 if polar else 7.5, 3.0 * n),
        squeeze=False,
        gridspec_kw={"width_ratios": [2.2, 1]} if polar else None,
    )
    for row, (res, rec) in enumerate(zip(results, records, strict=True)):
        draw_fit(axes[row, 0], res, rec.t_s, np.rad2deg(rec.alpha_rad))
        if polar:
            axp = axes[row, 1]
            epi = res.fits.get("epicyclic")
            if rec.beta_rad is not None:
                axp.plot(
                    np.rad2deg(rec.beta_rad), np.rad2deg(rec.alpha_rad), ".", ms=1, color="0.6"
                )
            if epi is not None:
                xi = epi.model(np.linspace(epi.t[0], epi.t[-1], 4000))
                axp.plot(
                    np.rad2deg(xi.real),
                    np.rad2deg(xi.imag),
                    "-",
                    lw=0.8,
                    color="C0",
                    label="epicyclic fit",
                )
                pl = res.planarity or {}
                axp.set_title(
                    f"nonplanarity {pl.get('max_nonplanarity', float('nan')):.2f}", fontsize=9
                )
                axp.legend(fontsize=7)
            axp.set_xlabel("sideslip β [deg]")
            axp.set_ylabel("angle of attack α [deg]")
            axp.set_aspect("equal", adjustable="datalim")
            axp.grid(alpha=0.3)
    fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=130)
    finally:
        plt.close(fig)
