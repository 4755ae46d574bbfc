"""Start values and window selection for the damped-sine fit.

* :func:`fft_frequency`: the paper's way of getting the frequency (§4.4, "a
  Fourier transform performed on the pitch angle signal"), with a Hann window,
  zero padding and a Gaussian (log-parabolic) interpolation of the peak.
* :func:`log_decrement`: the damping exponent A from the slope of the
  logarithm of the peak amplitudes (δ = |A|·T per cycle).
* :func:`select_window`: skip the perturbation transient (start at the largest
  swing, after which the motion is a free decay) and stop where the envelope
  has sunk into the noise.

All functions take times [s] and angles [rad] (any unit for angles, in fact:
they are linear in them) as arrays and return floats or small dataclasses.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import fft as sp_fft
from scipy.signal import butter, sosfiltfilt

from ..errors import IdentificationError

__all__ = [
    "FftEstimate",
    "LogDecrement",
    "Window",
    "extrema",
    "fft_frequency",
    "log_decrement",
    "noise_sigma",
    "select_window",
    "smooth",
    "uniform_resample",
]

MIN_PERIODS = 2.0
"""Fewer periods than this in the fitted window cannot give a frequency."""


@dataclass(frozen=True)
class FftEstimate:
    """Frequency of the spectral peak.

    Attributes
    ----------
    frequency_hz : float
        Interpolated peak frequency [Hz].
    resolution_hz : float
        Bin width of the unpadded transform, 1/T [Hz].
    peak_to_floor : float
        Peak magnitude over the median magnitude of the spectrum: a measure of
        how clearly there is an oscillation (white noise gives a few units).
    """

    frequency_hz: float
    resolution_hz: float
    peak_to_floor: float


@dataclass(frozen=True)
class LogDecrement:
    """Damping from the decay of the peaks.

    Attributes
    ----------
    a_per_s : float
        Slope of ln|peak − offset| against time, the damping exponent A [1/s].
    n_peaks : int
        Number of extrema (maxima and minima) used.
    offset : float
        Offset (trim angle) estimated from the extrema, same unit as the input.
    """

    a_per_s: float
    n_peaks: int
    offset: float


@dataclass(frozen=True)
class Window:
    """The time window of a fit.

    Attributes
    ----------
    t_start_s, t_end_s : float
        First and last time used [s].
    method : str
        ``"given"``, ``"auto"`` or ``"given start, auto end"`` etc.
    """

    t_start_s: float
    t_end_s: float
    method: str

    def as_dict(self) -> dict[str, float | str]:
        """Return the window, for provenance."""
        return {"t_start_s": self.t_start_s, "t_end_s": self.t_end_s, "method": self.method}


def uniform_resample(t: ArrayLike, y: ArrayLike) -> tuple[NDArray, NDArray]:
    """Linear interpolation of ``y(t)`` on a uniform grid of the median step.

    Gaps (skipped samples) are bridged linearly; used only for the spectral
    start values, never for the fit itself.
    """
    t = np.asarray(t, float)
    y = np.asarray(y)
    dt = float(np.median(np.diff(t)))
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    tu = t[0] + dt * np.arange(n)
    if np.iscomplexobj(y):
        yu = np.interp(tu, t, y.real) + 1j * np.interp(tu, t, y.imag)
    else:
        yu = np.interp(tu, t, y)
    return tu, yu


def fft_frequency(
    t: ArrayLike,
    y: ArrayLike,
    *,
    f_min_hz: float | None = None,
    f_max_hz: float | None = None,
    pad: int = 4,
    positive_only: bool = False,
) -> FftEstimate:
    """Find the frequency of the largest spectral peak, interpolated between bins.

    The mean is removed, a Hann window applied and the signal zero padded to
    ``pad`` times its length (next power of two); the peak of the magnitude is
    refined by a parabola through the logarithms of the three bins around it
    (exact for a Gaussian peak, the shape a Hann-windowed line nearly has).

    Parameters
    ----------
    t : (N,) array_like
        Times [s], increasing (gaps are bridged by linear interpolation).
    y : (N,) array_like
        The signal.  A complex signal (ξ = β + iα) gives the peak of either sign
        of frequency; the sign is returned.
    f_min_hz, f_max_hz : float, optional
        Band searched; default from 1.5/T to 0.45 of the sampling rate.
    pad : int
        Zero-padding factor.
    positive_only : bool
        For a complex signal, search the positive frequencies only (the arm
        turning the positive way; pass the conjugate for the other one).

    Returns
    -------
    FftEstimate
    """
    tu, yu = uniform_resample(t, y)
    n = tu.size
    dt = float(tu[1] - tu[0])
    duration = n * dt
    yu = (yu - yu.mean()) * np.hanning(n)
    nfft = 1 << int(np.ceil(np.log2(max(n * pad, 16))))
    if np.iscomplexobj(y):
        spec = np.abs(sp_fft.fft(yu, nfft))
        freq = np.fft.fftfreq(nfft, dt)
        if positive_only:
            keep = freq >= 0
            spec, freq = spec[keep], freq[keep]
    else:
        spec = np.abs(sp_fft.rfft(yu, nfft))
        freq = np.fft.rfftfreq(nfft, dt)
    f_lo = 1.5 / duration if f_min_hz is None else f_min_hz
    f_hi = 0.45 / dt if f_max_hz is None else f_max_hz
    band = (np.abs(freq) >= f_lo) & (np.abs(freq) <= f_hi)
    if not band.any():
        msg = f"no frequency band left between {f_lo:.3g} and {f_hi:.3g} Hz"
        raise IdentificationError(msg)
    idx = np.flatnonzero(band)
    k = idx[np.argmax(spec[idx])]
    df = freq[1] - freq[0] if freq.size > 1 else 1.0 / (nfft * dt)
    shift = 0.0
    if 0 < k < spec.size - 1 and spec[k - 1] > 0 and spec[k + 1] > 0:
        lm, l0, lp = np.log(spec[k - 1 : k + 2])
        denom = lm - 2.0 * l0 + lp
        if denom < 0:
            shift = 0.5 * (lm - lp) / denom
    floor = float(np.median(spec[band]))
    return FftEstimate(
        frequency_hz=float(freq[k] + shift * abs(df)),
        resolution_hz=1.0 / duration,
        peak_to_floor=float(spec[k] / floor) if floor > 0 else float("inf"),
    )


def smooth(t: ArrayLike, y: ArrayLike, f_cut_hz: float) -> NDArray:
    """Zero-phase 4th-order Butterworth low-pass of a (near-)uniformly sampled signal."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    fs = 1.0 / float(np.median(np.diff(t)))
    wn = f_cut_hz / (0.5 * fs)
    if wn >= 1.0 or y.size < 30:
        return y.copy()
    return sosfiltfilt(_butter_sos(round(wn, 5)), y)


@lru_cache(maxsize=64)
def _butter_sos(wn: float) -> NDArray:
    # the design is slow next to the filtering; bootstrap and Monte-Carlo loops repeat it
    return butter(4, wn, output="sos")


def extrema(t: ArrayLike, y: ArrayLike, frequency_hz: float) -> tuple[NDArray, NDArray]:
    """Find the alternating extrema (times, values) of a smoothed oscillation.

    The signal is low-passed at twice ``frequency_hz`` and split into half
    periods at the crossings of its mean; each half period gives its extremum.
    Returns ``(t_k, y_k)`` of the extrema of the *smoothed* signal.
    """
    t = np.asarray(t, float)
    ys = smooth(t, y, 2.0 * frequency_hz)
    centre = np.median(ys)
    sign = np.signbit(ys - centre)
    cross = np.flatnonzero(sign[1:] != sign[:-1]) + 1
    if cross.size < 2:
        return np.empty(0), np.empty(0)
    bounds = np.concatenate(([0], cross, [ys.size]))
    tk, yk = [], []
    # one extremum per half period: a loop over half periods (tens), not samples
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        seg = ys[lo:hi] - centre
        j = lo + int(np.argmax(np.abs(seg)))
        tk.append(t[j])
        yk.append(ys[j])
    return np.asarray(tk), np.asarray(yk)


def log_decrement(t: ArrayLike, y: ArrayLike, frequency_hz: float) -> LogDecrement:
    """Damping exponent A [1/s] from the decay of the extrema.

    The offset is taken from the extrema as the median of
    (e_k + 2e_{k+1} + e_{k+2})/4, which cancels the alternating swing to second
    order in the decay per half period; then A is the least-squares slope of
    ln|e_k − offset| against t_k.  The first and last half periods (cut by the
    window) are dropped.

    Raises
    ------
    IdentificationError
        Fewer than three usable extrema.
    """
    tk, yk = extrema(t, y, frequency_hz)
    tk, yk = tk[1:-1], yk[1:-1]
    if tk.size < 3:
        msg = (
            f"only {tk.size} full half periods in the window: cannot estimate the decay; "
            "give a longer record or a wider window"
        )
        raise IdentificationError(msg)
    offset = float(np.median((yk[:-2] + 2.0 * yk[1:-1] + yk[2:]) / 4.0))
    amp = np.abs(yk - offset)
    ok = amp > 0
    slope = np.polyfit(tk[ok], np.log(amp[ok]), 1)[0]
    return LogDecrement(a_per_s=float(slope), n_peaks=int(ok.sum()), offset=offset)


def noise_sigma(y: ArrayLike) -> float:
    """Robust white-noise level from second differences (MAD), same unit as ``y``.

    A smooth oscillation sampled well above its frequency contributes little
    to the second difference, so this measures the sample-to-sample noise.
    """
    d2 = np.diff(np.asarray(y, float), 2)
    if d2.size == 0:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / np.sqrt(6.0)


def _past_transient(yk: NDArray, k0: int, k_end: int, max_skip: int = 3) -> int:
    """First extremum from ``k0`` on where the free decay has become regular.

    A free linear decay shrinks the half peak-to-peak amplitude between
    successive extrema by a constant ratio e^{A·T/2}.  Extrema still under the
    release transient break that ratio; the start skips (at most ``max_skip``)
    leading ones until two successive ratios are within max(5 %, 3 robust σ)
    of the median ratio of the window: a transient still adding to the first
    swings moves them by ~10 %; smoothing the release kink, by ~4 %.
    """
    amp = 0.5 * np.abs(np.diff(yk[k0 : k_end + 1]))  # insensitive to a slow offset
    if amp.size < 6 or np.any(amp <= 0):
        return k0
    ratio = amp[1:] / amp[:-1]
    later = ratio[1:]
    rho = float(np.median(later))
    tol = max(0.05 * rho, 3.0 * 1.4826 * float(np.median(np.abs(later - rho))))
    off = np.abs(ratio - rho) > tol
    k = 0
    # start where two successive ratios are regular: the transient can spoil the
    # second swing while leaving the first ratio plausible
    while k < min(max_skip, ratio.size - 4) and (off[k] or off[k + 1]):
        k += 1
    return k0 + k


def select_window(
    t: ArrayLike,
    y: ArrayLike,
    *,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    end_fraction: float = 0.05,
    noise_factor: float = 3.0,
) -> Window:
    """Choose the fitted window.

    Automatic start: the largest extremum of the smoothed signal, measured
    from its median.  The perturbation device pushes the model to its largest
    angle and lets go; from there on the motion is a free decay (the paper
    skips "the first few milliseconds" for this reason).  When the device's
    transient still overlaps the first swings (the largest swing is then
    inflated by it), the start moves on to the first extremum from which the
    decay is regular (:func:`_past_transient`).

    Automatic end: the last extremum whose swing is still above both
    ``end_fraction`` of the largest one and ``noise_factor`` times the noise
    level (:func:`noise_sigma`), plus half a period; or the end of the record.

    Parameters
    ----------
    t, y : (N,) array_like
        Times [s] and the signal.
    t_start_s, t_end_s : float, optional
        Given limits; ``None`` chooses automatically.

    Returns
    -------
    Window
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    lo = t[0] if t_start_s is None else max(float(t_start_s), t[0])
    hi = t[-1] if t_end_s is None else min(float(t_end_s), t[-1])
    if hi <= lo:
        msg = (
            f"empty window: t_start {lo:.6g} s is not before t_end {hi:.6g} s "
            f"(record spans {t[0]:.6g} to {t[-1]:.6g} s)"
        )
        raise IdentificationError(msg)
    parts = (
        "given" if t_start_s is not None else "auto",
        "given" if t_end_s is not None else "auto",
    )
    if t_start_s is None or t_end_s is None:
        sel = (t >= lo) & (t <= hi)
        est = fft_frequency(t[sel], y[sel])
        tk, yk = extrema(t[sel], y[sel], est.frequency_hz)
        if tk.size >= 3:
            swing = np.abs(yk - np.median(y[sel]))
            k0 = int(np.argmax(swing)) if t_start_s is None else 0
            level = max(end_fraction * swing.max(), noise_factor * noise_sigma(y[sel]))
            above = np.flatnonzero(swing[k0:] >= level) + k0
            if t_start_s is None:
                if k0 == 0 and tk[0] <= t[sel][0]:
                    # the record begins on this "extremum": a cut, not a swing (the
                    # release came before the record or is still under way)
                    k0 = 1
                k0 = _past_transient(yk, k0, int(above[-1]) if above.size else tk.size - 1)
                lo = float(tk[k0])
            if t_end_s is None and above.size:
                hi = min(hi, float(tk[above[-1]]) + 0.5 / est.frequency_hz)
    method = parts[0] if parts[0] == parts[1] else f"{parts[0]} start, {parts[1]} end"
    return Window(float(lo), float(hi), method)
