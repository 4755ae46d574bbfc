"""Convergence of a solver's force and coefficient histories: mean, drift and range.

The solver's own monitors (OpenFOAM ``forces``/``forceCoeffs``, Fluent report
files and monitor CSV) are the first thing to look at before trusting a
coefficient: has it settled, and how much does it still move?
:func:`history_frame` turns a history into a DataFrame (one row per time step
or iteration, column ``time``), and :func:`window_stats` gives, per quantity,
over a window of the history:

* ``mean`` and ``std`` of the samples;
* ``min``, ``max`` and ``range = max − min`` (an oscillating cavity shows here);
* ``drift``: the change over the window of the least-squares line through the
  samples (slope × window length), and ``drift_rel = drift / |mean|`` — a
  settled history has a drift small against its range and its mean.

The window is the last fraction of the samples (default 20 %) or starts at a
given time.  Pure functions; the command ``cfd-postproc history`` reads the
files and plots.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .errors import InsufficientDataError, InvalidArgumentError

__all__ = ["history_frame", "window_stats"]


def history_frame(history) -> pd.DataFrame:
    """A force history, a coefficient history or a report table as a DataFrame.

    Columns: ``time`` (solver time [s] or iteration), then the quantities: for
    a force history ``Fx_N … Mz_Nm`` (total), ``Fx_p_N …`` (pressure) and
    ``Fx_v_N …`` (viscous); for a coefficient history its coefficients by
    name; a report keeps its columns, its first column becoming ``time``.
    """
    if isinstance(history, pd.DataFrame):
        df = history.copy()
        return df.rename(columns={df.columns[0]: "time"})
    if hasattr(history, "coefficients"):
        out = {"time": np.asarray(history.time, float)}
        out.update({k: np.asarray(v, float) for k, v in history.coefficients.items()})
        return pd.DataFrame(out)
    out = {"time": np.asarray(history.time, float)}
    for label, arr, unit in (("", history.force, "N"), ("_p", history.force_pressure, "N"),
                             ("_v", history.force_viscous, "N")):
        for k, axis in enumerate("xyz"):
            out[f"F{axis}{label}_{unit}"] = np.asarray(arr, float)[:, k]
    for label, arr in (("", history.moment), ("_p", history.moment_pressure),
                       ("_v", history.moment_viscous)):
        if arr is not None:
            for k, axis in enumerate("xyz"):
                out[f"M{axis}{label}_Nm"] = np.asarray(arr, float)[:, k]
    return pd.DataFrame(out)


def window_stats(
    frame: pd.DataFrame,
    *,
    last: float = 0.2,
    start: float | None = None,
    columns: list[str] | None = None,
) -> pd.DataFrame:
    """Mean, spread and drift of each quantity over a window of the history.

    Parameters
    ----------
    frame : DataFrame
        From :func:`history_frame` (a ``time`` column and the quantities).
    last : float
        Fraction of the samples at the end that form the window, in (0, 1].
    start : float, optional
        Instead, the window is every sample with ``time >= start``.
    columns : list of str, optional
        The quantities to report (default: all but ``time``).

    Returns
    -------
    DataFrame
        One row per quantity: ``mean, std, min, max, range, drift, drift_rel,
        n, t_start, t_end``.

    Raises
    ------
    InvalidArgumentError
        A fraction outside (0, 1] or an unknown column (the message lists them).
    InsufficientDataError
        Fewer than 3 samples in the window.
    """
    if not 0.0 < last <= 1.0:
        raise InvalidArgumentError(f"the window fraction must be in (0, 1], got {last!r}")
    names = [c for c in frame.columns if c != "time"] if columns is None else list(columns)
    unknown = [c for c in names if c not in frame.columns]
    if unknown:
        have = ", ".join(c for c in frame.columns if c != "time")
        raise InvalidArgumentError(f"no column(s) {', '.join(unknown)}; the history has {have}")
    t_all = frame["time"].to_numpy(float)
    if start is not None:
        sel = t_all >= float(start)
    else:
        n0 = len(frame) - max(1, int(round(last * len(frame))))
        sel = np.arange(len(frame)) >= n0
    t = t_all[sel]
    if t.size < 3:
        raise InsufficientDataError(f"{t.size} samples in the window: at least 3 are needed")
    tc = t - t.mean()
    span = float(t[-1] - t[0])
    rows = []
    for name in names:
        y = frame[name].to_numpy(float)[sel]
        mean = float(y.mean())
        slope = float((tc * (y - mean)).sum() / (tc * tc).sum()) if span > 0 else 0.0
        drift = slope * span
        rows.append({"quantity": name, "mean": mean, "std": float(y.std(ddof=1)),
                     "min": float(y.min()), "max": float(y.max()),
                     "range": float(y.max() - y.min()), "drift": drift,
                     "drift_rel": drift / abs(mean) if mean != 0 else float("inf"),
                     "n": int(t.size), "t_start": float(t[0]), "t_end": float(t[-1])})
    return pd.DataFrame(rows).set_index("quantity")
