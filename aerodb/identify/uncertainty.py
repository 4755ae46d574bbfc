"""Parameter covariance of a least-squares fit with coloured residuals.

The textbook covariance of an output-error fit, s²(JᵀJ)⁻¹ with
s² = RSS/(N − p), assumes white residuals.  Stereo-vision attitude noise is
not white (marker-centre jitter is filtered by the pose fit, the rig
vibrates), and with correlated residuals that covariance is too small.

:func:`coloured_covariance` is the correction of Grauer & Morelli (NASA
NTRS 20160007740; Klein & Morelli, *Aircraft System Identification*, §6.5)::

    Cov = (JᵀJ)⁻¹ · [ Σ_i Σ_j J_i R(i−j) J_jᵀ ] · (JᵀJ)⁻¹

with R(k) the residual autocorrelation at lag k.  Two estimates of R:

* ``"ar"`` (the default): an autoregressive model AR(p) of the residuals,
  order by Akaike's criterion (Levinson–Durbin on the sample autocovariance),
  whose autocovariance is summed over all lags.  Parametric: no truncation
  bias, little variance; a resonance of the rig (an AR(2) line) is captured.
* ``"parzen"``: the sample autocovariance (divided by N) tapered by a Parzen lag
  window, bandwidth by Andrews' (1991) AR(1) plug-in rule
  (:func:`parzen_bandwidth`).  Nonparametric; it also carries the
  cross-correlation of several channels.

Both keep the bracket positive semi-definite and fall back to s²(JᵀJ)⁻¹ for
white residuals.  The double sum is a convolution of the Jacobian's columns
with R (FFT), never an N×N matrix.  Over 200 Monte-Carlo trials per case
(paper-like signal, white, AR(1), moving-average and resonant noise) the 95 %
intervals covered the truth in 89.5–98 % of the trials with the AR estimate
and 88.5–98 % with the Parzen one, against 17–97 % for s²(JᵀJ)⁻¹
(``bench/coverage_identify.py`` reproduces the table of the README).

:func:`block_indices` draws circular moving-block bootstrap resamples of the
residuals (Politis & Romano), block length from the AR(1) correlation time;
:func:`sieve_resamples` draws AR-sieve resamples (Bühlmann 1997: whiten the
residuals with their AR(p) model, resample the innovations, colour them
again), which keep the whole autocorrelation: better than blocks on short
records with AR-like noise, worse on a sharp resonance (README table).

Several channels (the complex angle ξ = β + iα fitted as two real
channels): ``"parzen"`` keeps their cross-correlations R_cd(k), ``"ar"``
models each channel on its own.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import fft as sp_fft
from scipy.signal import fftconvolve

from aerodb.errors import IdentificationError

__all__ = [
    "ar_autocovariance",
    "ar_fit",
    "block_indices",
    "block_length",
    "coloured_bracket",
    "coloured_covariance",
    "parzen_bandwidth",
    "parzen_weights",
    "sieve_resamples",
    "white_covariance",
]


def _as_channels(jac: NDArray, resid: NDArray) -> tuple[NDArray, NDArray]:
    jac = np.asarray(jac, float)
    resid = np.asarray(resid, float)
    if resid.ndim == 1:
        resid = resid[:, None]
        jac = jac[:, None, :]
    return jac, resid


def white_covariance(jac: NDArray, resid: NDArray, n_params: int | None = None) -> NDArray:
    """s²(JᵀJ)⁻¹ with s² = RSS/(N·C − p): the white-residual covariance.

    Parameters
    ----------
    jac : (N, p) or (N, C, p) ndarray
        Jacobian of the model (residual = data − model) by the parameters.
    resid : (N,) or (N, C) ndarray
        Residuals.
    """
    jac, resid = _as_channels(jac, resid)
    n, c, p = jac.shape
    j2 = jac.reshape(n * c, p)
    s2 = float(np.sum(resid**2)) / (n * c - (n_params or p))
    return s2 * np.linalg.inv(j2.T @ j2)


def parzen_weights(bandwidth: float) -> NDArray:
    """Parzen lag window w_k for k = −L..L, L = floor(bandwidth)."""
    big_l = int(np.floor(bandwidth))
    if big_l < 1:
        return np.ones(1)
    x = np.abs(np.arange(-big_l, big_l + 1)) / bandwidth
    return np.where(x <= 0.5, 1.0 - 6.0 * x**2 + 6.0 * x**3, 2.0 * (1.0 - x) ** 3)


def _lag1(resid: NDArray) -> NDArray:
    r = resid - resid.mean(axis=0)
    num = np.sum(r[1:] * r[:-1], axis=0)
    den = np.sum(r * r, axis=0)
    return np.clip(num / np.where(den > 0, den, 1.0), -0.99, 0.99)


def parzen_bandwidth(resid: NDArray) -> float:
    """Andrews' plug-in bandwidth for the Parzen kernel, AR(1) approximation.

    S = 2.6614·(α̂·N)^{1/5}, α̂ = 4ρ²/(1 − ρ)⁴ averaged over the channels, ρ
    the lag-one autocorrelation of the residuals; capped at N/4.
    """
    resid = np.asarray(resid, float)
    if resid.ndim == 1:
        resid = resid[:, None]
    n = resid.shape[0]
    rho = _lag1(resid)
    alpha = float(np.mean(4.0 * rho**2 / (1.0 - rho) ** 4))
    return float(min(2.6614 * (alpha * n) ** 0.2, n / 4.0))


def block_length(resid: NDArray) -> int:
    """Block length of the residual block bootstrap [samples].

    Politis & White's rate N^{1/3} scaled by the AR(1) correlation time
    (1 + ρ)/(1 − ρ) of the residuals; 1 (the ordinary bootstrap) for white
    residuals, at most N/8.
    """
    resid = np.asarray(resid, float)
    if resid.ndim == 1:
        resid = resid[:, None]
    n = resid.shape[0]
    rho = float(np.max(np.abs(_lag1(resid))))
    tau = (1.0 + rho) / (1.0 - rho)
    if rho < 2.0 / np.sqrt(n):
        return 1
    return int(max(1, min(np.ceil(tau * n ** (1.0 / 3.0)), n // 8)))


def ar_fit(resid: NDArray, p_max: int | None = None) -> tuple[NDArray, float]:
    """AR(p) model of a residual series, order p ≤ ``p_max`` by Akaike's criterion.

    Yule–Walker equations solved by the Levinson–Durbin recursion on the
    biased sample autocovariance (always a stable model).

    Parameters
    ----------
    resid : (N,) ndarray
    p_max : int, optional
        Largest order tried; default min(40, N // 10).

    Returns
    -------
    coeffs : (p,) ndarray
        a_j of r_t = Σ_j a_j r_{t−j} + e_t.
    sigma2 : float
        Innovation variance.
    """
    x = np.asarray(resid, float) - np.mean(resid)
    n = x.size
    p_max = int(min(40, n // 10)) if p_max is None else int(p_max)
    nfft = sp_fft.next_fast_len(2 * n, real=True)
    f = sp_fft.rfft(x, nfft)
    acov = sp_fft.irfft(f.real**2 + f.imag**2, nfft)[: p_max + 1] / n
    if acov[0] <= 0:
        return np.zeros(0), 0.0
    best_aic, best_a, best_e = n * np.log(acov[0]), np.zeros(0), float(acov[0])
    a = np.zeros(0)
    err = float(acov[0])
    # Levinson-Durbin: a loop over the model order (≤ 40), not over samples
    for k in range(1, p_max + 1):
        lam = (acov[k] - a @ acov[k - 1 : 0 : -1]) / err
        a = np.concatenate((a - lam * a[::-1], [lam]))
        err *= 1.0 - lam**2
        if err <= 0:
            break
        aic = n * np.log(err) + 2.0 * k
        if aic < best_aic:
            best_aic, best_a, best_e = aic, a.copy(), err
    return best_a, best_e


def ar_autocovariance(coeffs: NDArray, sigma2: float, n_lags: int) -> NDArray:
    """Autocovariance γ(0..n_lags−1) of an AR model, from its spectrum by inverse FFT.

    Lags where the model's slowest pole has decayed below 1e-13 are zero (the
    transform is sized to the decay, not to ``n_lags``).
    """
    coeffs = np.asarray(coeffs, float)
    decay = n_lags
    if coeffs.size:
        r = float(np.max(np.abs(np.roots(np.concatenate(([1.0], -coeffs))))))
        if r < 1.0:
            decay = min(n_lags, int(np.ceil(np.log(1e-13) / np.log(max(r, 1e-3)))) + coeffs.size)
    else:
        decay = 1
    nfft = sp_fft.next_fast_len(max(4 * decay, 64), real=True)
    poly = np.zeros(nfft)
    poly[0] = 1.0
    poly[1 : coeffs.size + 1] = -coeffs
    spec = sigma2 / np.abs(sp_fft.rfft(poly)) ** 2
    out = np.zeros(n_lags)
    m = min(decay, n_lags)
    out[:m] = sp_fft.irfft(spec, nfft)[:m]
    return out


def coloured_covariance(
    jac: NDArray,
    resid: NDArray,
    *,
    method: str = "ar",
    bandwidth: float | None = None,
    n_params: int | None = None,
) -> tuple[NDArray, float]:
    """Parameter covariance corrected for coloured residuals (Grauer & Morelli).

    Parameters
    ----------
    jac : (N, p) or (N, C, p) ndarray
        Jacobian of the model by the p parameters at the estimate, N samples
        (consecutive in time), C channels.
    resid : (N,) or (N, C) ndarray
        Residuals at the estimate.
    method : {"ar", "parzen"}
        How R(k) is estimated (see the module notes).  With several channels
        ``"ar"`` models each channel on its own and neglects their
        cross-correlation; ``"parzen"`` keeps it.
    bandwidth : float, optional
        Parzen lag window bandwidth [samples]; default :func:`parzen_bandwidth`.
        With ``"ar"`` it is ignored.
    n_params : int, optional
        Number of fitted parameters for the degrees-of-freedom correction
        N·C/(N·C − p) (default p).

    Returns
    -------
    cov : (p, p) ndarray
        Covariance of the parameters.
    scale : float
        ``"parzen"``: the bandwidth used [samples]; ``"ar"``: the largest AR
        order used.
    """
    jac, resid = _as_channels(jac, resid)
    n, c, p = jac.shape
    middle, scale = coloured_bracket(
        jac, resid, method=method, bandwidth=bandwidth, n_params=n_params
    )
    j2 = jac.reshape(n * c, p)
    h_inv = np.linalg.inv(j2.T @ j2)
    cov = h_inv @ middle @ h_inv
    return 0.5 * (cov + cov.T), scale


def coloured_bracket(
    jac: NDArray,
    resid: NDArray,
    *,
    method: str = "ar",
    bandwidth: float | None = None,
    n_params: int | None = None,
) -> tuple[NDArray, float]:
    """Compute the bracket Σ_i Σ_j J_i R(i−j) J_jᵀ of :func:`coloured_covariance`.

    Separate so that independent data sets (several tests of a joint fit)
    can add their brackets.  Arguments and ``scale`` as in
    :func:`coloured_covariance`; returns ``(bracket (p, p), scale)``.
    """
    jac, resid = _as_channels(jac, resid)
    n, c, p = jac.shape
    if method == "ar":
        return _ar_bracket(jac, resid, n_params or p)
    if method != "parzen":
        msg = f"unknown method {method!r}: use 'ar' or 'parzen'"
        raise IdentificationError(msg)
    bw = parzen_bandwidth(resid) if bandwidth is None else float(bandwidth)
    w = parzen_weights(bw)
    big_l = (w.size - 1) // 2
    dof = n * c / (n * c - (n_params or p))
    # R_cd(k) = (1/N) Σ_i r_ic r_{i+k,d}, k = −L..L, from one FFT correlation per pair
    tj = np.zeros_like(jac)
    for ci in range(c):
        for di in range(c):
            full = fftconvolve(resid[:, ci], resid[::-1, di], mode="full") / n
            # full[n - 1 + m] = Σ_i r_ic[i + m] r_d[i] = R_dc(m) = R_cd(−m)
            mid = n - 1
            r_cd = full[mid - big_l : mid + big_l + 1][::-1] if big_l else full[mid : mid + 1]
            h = w * r_cd * dof  # h[L + k] = w_k R_cd(k)
            # (T J)_{i,c} += Σ_k R_cd(k) J_{i+k,d}  = convolution with h reversed
            tj[:, ci, :] += fftconvolve(jac[:, di, :], h[::-1, None], mode="same", axes=0)
    middle = jac.reshape(n * c, p).T @ tj.reshape(n * c, p)
    return 0.5 * (middle + middle.T), bw


def _ar_bracket(jac: NDArray, resid: NDArray, n_params: int) -> tuple[NDArray, float]:
    n, c, p = jac.shape
    dof = n * c / (n * c - n_params)
    tj = np.empty_like(jac)
    order = 0
    for ci in range(c):
        coeffs, s2 = ar_fit(resid[:, ci])
        order = max(order, coeffs.size)
        g = ar_autocovariance(coeffs, s2 * dof, n)
        # γ of a stable AR model decays geometrically: drop the lags below 1e-12 γ(0)
        big = np.flatnonzero(np.abs(g) > 1e-12 * g[0])
        g = g[: big[-1] + 1] if big.size else g[:1]
        if g.size == 1:
            tj[:, ci, :] = g[0] * jac[:, ci, :]
            continue
        # Σ_j γ(i−j) J_j as a convolution with the symmetric γ(−L..L)
        h = np.concatenate((g[:0:-1], g))
        tj[:, ci, :] = fftconvolve(jac[:, ci, :], h[:, None], mode="same", axes=0)
    middle = jac.reshape(n * c, p).T @ tj.reshape(n * c, p)
    return 0.5 * (middle + middle.T), float(order)


def block_indices(
    n: int, n_resamples: int, block: int, rng: np.random.Generator
) -> NDArray[np.intp]:
    """Draw circular moving-block bootstrap indices, shape (n_resamples, n)."""
    n_blocks = -(-n // block)
    starts = rng.integers(0, n, size=(n_resamples, n_blocks))
    idx = (starts[:, :, None] + np.arange(block)) % n
    return idx.reshape(n_resamples, -1)[:, :n]


def sieve_resamples(
    resid: NDArray, n_resamples: int, rng: np.random.Generator, *, n_params: int = 0
) -> NDArray:
    """AR-sieve bootstrap resamples of a residual series, shape (n_resamples, N).

    The residuals are whitened by their AR(p) model (:func:`ar_fit`), the
    centred innovations (inflated by √(N/(N − n_params)) for the fitted
    parameters) are drawn with replacement and filtered by the AR model again,
    after a burn-in of 10 correlation times.
    """
    from scipy.signal import lfilter

    r = np.asarray(resid, float) - np.mean(resid)
    n = r.size
    coeffs, _ = ar_fit(r)
    den = np.concatenate(([1.0], -coeffs))
    innov = lfilter(den, [1.0], r)[coeffs.size :]
    innov = (innov - innov.mean()) * np.sqrt(n / max(n - n_params, 1))
    rho = float(np.clip(np.abs(_lag1(r[:, None]))[0], 0.0, 0.99))
    burn = int(min(10 * (1 + rho) / (1 - rho) + 10 * coeffs.size, 5 * n))
    draws = innov[rng.integers(0, innov.size, size=(n_resamples, n + burn))]
    return lfilter([1.0], den, draws, axis=1)[:, burn:]
