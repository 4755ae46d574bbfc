"""Planar free-oscillation fit: the damped sine of the paper's Eq 12.

Model (Eq 12 plus the trim offset α0 a real rig always has)::

    α(t) = α_max·e^{A τ}·sin(B τ + φ0) + α0,   τ = t − t_ref

fitted by nonlinear least squares (Levenberg–Marquardt, analytic Jacobian) in
the linear form e^{Aτ}(c·sin Bτ + s·cos Bτ), α_max = √(c² + s²),
φ0 = atan2(s, c), with t_ref the start of the window.  Start values: B from
the FFT peak (the paper's estimate, reported on its own), A from the
logarithmic decrement, then (c, s, α0) by linear least squares.

Uncertainty: the white-residual covariance s²(JᵀJ)⁻¹, the coloured-residual
covariance of :func:`~aerodb.identify.uncertainty.coloured_covariance` (the
one the reported intervals use) and, on request, a residual block bootstrap
that refits every resample (vectorised Gauss–Newton over all resamples at
once).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import leastsq

from ..errors import FitConvergenceError, IdentificationError
from .spectral import (
    MIN_PERIODS,
    FftEstimate,
    LogDecrement,
    Window,
    fft_frequency,
    log_decrement,
    select_window,
)
from .uncertainty import (
    block_indices,
    block_length,
    coloured_covariance,
    sieve_resamples,
    white_covariance,
)

__all__ = [
    "PARAM_NAMES",
    "PlanarFit",
    "check_series",
    "damped_sine",
    "damped_sine_jacobian",
    "fit_planar",
    "refit_batch",
]

PARAM_NAMES = ("A", "B", "c", "s", "alpha0")
"""Order of the fitted parameters: A [1/s], B [rad/s], c, s, α0 [signal unit]."""

MIN_PEAK_TO_FLOOR = 8.0
"""FFT peak over spectral median below which a window holds no oscillation."""

MIN_SAMPLES_PER_PERIOD = 4.0


def _unpack(theta: ArrayLike) -> tuple[NDArray, ...]:
    a, b, c, s, off = np.moveaxis(np.asarray(theta, float), -1, 0)
    return tuple(v[..., None] if np.ndim(v) else v for v in (a, b, c, s, off))


def damped_sine(tau: ArrayLike, theta: ArrayLike) -> NDArray:
    """Evaluate α0 + e^{Aτ}(c sin Bτ + s cos Bτ); ``theta = (A, B, c, s, α0)``, rows broadcast."""
    tau = np.asarray(tau, float)
    a, b, c, s, off = _unpack(theta)
    ph = b * tau
    return off + np.exp(a * tau) * (c * np.sin(ph) + s * np.cos(ph))


def damped_sine_jacobian(tau: ArrayLike, theta: ArrayLike) -> NDArray:
    """Jacobian of :func:`damped_sine` by (A, B, c, s, α0), shape (..., N, 5)."""
    return _model_and_jacobian(tau, theta)[1]


def _model_and_jacobian(tau: ArrayLike, theta: ArrayLike) -> tuple[NDArray, NDArray]:
    tau = np.asarray(tau, float)
    a, b, c, s, off = _unpack(theta)
    env = np.exp(a * tau)
    ph = b * tau
    es, ec = env * np.sin(ph), env * np.cos(ph)
    g = c * es + s * ec
    out = np.empty((*g.shape, 5))
    out[..., 0] = tau * g
    out[..., 1] = tau * (c * ec - s * es)
    out[..., 2] = es
    out[..., 3] = ec
    out[..., 4] = 1.0
    return off + g, out


def check_series(t: ArrayLike, y: ArrayLike, *, name: str = "signal") -> tuple[NDArray, NDArray]:
    """Validate a time series: 1-D, same length, finite, strictly increasing time.

    Raises
    ------
    IdentificationError
        With what is wrong and where (first offending index).
    """
    t = np.asarray(t, float)
    y = np.asarray(y)
    if t.ndim != 1 or y.shape != t.shape:
        msg = f"{name}: t and the angle must be 1-D of equal length, got {t.shape} and {y.shape}"
        raise IdentificationError(msg)
    bad = ~np.isfinite(t) | ~np.isfinite(y)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        msg = (
            f"{name}: {int(bad.sum())} non-finite sample(s), first at index {k}; "
            "drop them first (the attitude reader skips and counts NaN gaps)"
        )
        raise IdentificationError(msg)
    if t.size < 16:
        msg = f"{name}: only {t.size} samples; a free-oscillation fit needs a record of periods"
        raise IdentificationError(msg)
    dt = np.diff(t)
    if (dt <= 0).any():
        k = int(np.flatnonzero(dt <= 0)[0])
        msg = (
            f"{name}: time is not strictly increasing at index {k + 1} "
            f"(t = {t[k]:.9g} s then {t[k + 1]:.9g} s); sort the table or remove duplicates"
        )
        raise IdentificationError(msg)
    return t, y


@dataclass(frozen=True, eq=False)
class PlanarFit:
    """Result of :func:`fit_planar` (angles in the unit of the input, radians normally).

    Attributes
    ----------
    theta : (5,) ndarray
        (A [1/s], B [rad/s], c, s, α0).
    cov : (5, 5) ndarray
        Covariance corrected for coloured residuals (used for the intervals).
    cov_white : (5, 5) ndarray
        White-residual covariance s²(JᵀJ)⁻¹, for comparison.
    cov_method : str
        How the residual autocorrelation was estimated (``"ar"`` or ``"parzen"``).
    cov_scale : float
        AR order, or Parzen bandwidth [samples], of the correction.
    t_ref_s : float
        τ = t − t_ref_s in the model [s].
    window : Window
    fft : FftEstimate
        The paper's FFT frequency, on its own.
    logdec : LogDecrement
        The log-decrement damping, on its own.
    n : int
        Samples fitted.
    rss : float
        Residual sum of squares.
    nfev : int
        Model evaluations of the optimiser.
    t, y, residual : (n,) ndarray
        The fitted samples and residuals.
    bootstrap : (n_boot, 5) ndarray or None
        Refitted parameters of the residual bootstrap.
    block : int
        Bootstrap block length [samples] (0 without a block bootstrap).
    bootstrap_kind : str
        ``"block"`` or ``"sieve"`` (see :func:`fit_planar`), ``""`` without.
    """

    theta: NDArray
    cov: NDArray
    cov_white: NDArray
    cov_method: str
    cov_scale: float
    t_ref_s: float
    window: Window
    fft: FftEstimate
    logdec: LogDecrement
    n: int
    rss: float
    nfev: int
    t: NDArray = field(repr=False)
    y: NDArray = field(repr=False)
    residual: NDArray = field(repr=False)
    bootstrap: NDArray | None = field(default=None, repr=False)
    block: int = 0
    bootstrap_kind: str = ""

    @property
    def a_per_s(self) -> float:
        """Damping exponent A [1/s] (Eq 12)."""
        return float(self.theta[0])

    @property
    def b_rad_per_s(self) -> float:
        """Damped angular frequency B [rad/s] (Eq 12)."""
        return float(self.theta[1])

    @property
    def amplitude(self) -> float:
        """α_max at t_ref (input unit)."""
        return float(np.hypot(self.theta[2], self.theta[3]))

    @property
    def phase_rad(self) -> float:
        """φ0 at t_ref [rad]."""
        return float(np.arctan2(self.theta[3], self.theta[2]))

    @property
    def offset(self) -> float:
        """Trim offset α0 (input unit)."""
        return float(self.theta[4])

    @property
    def residual_rms(self) -> float:
        """Root mean square of the residuals (input unit)."""
        return float(np.sqrt(self.rss / self.n))

    @property
    def correlation(self) -> NDArray:
        """Parameter correlation matrix from :attr:`cov`."""
        sd = np.sqrt(np.diag(self.cov))
        return self.cov / np.outer(sd, sd)

    def model(self, t: ArrayLike) -> NDArray:
        """Evaluate the fitted damped sine at times ``t`` [s]."""
        return damped_sine(np.asarray(t, float) - self.t_ref_s, self.theta)


def _linear_start(tau: NDArray, y: NDArray, a: float, b: float) -> NDArray:
    env = np.exp(a * tau)
    basis = np.column_stack((env * np.sin(b * tau), env * np.cos(b * tau), np.ones_like(tau)))
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    return np.array([a, b, *coef])


_SMALL_ANGLE = 1.0  # |x| up to which sin x, cos x come from their Taylor series
_TAYLOR_TOL = 2.0**-56  # truncation error bound of those series (below one rounding)


def _sin_cos_small(x: NDArray, sin_out: NDArray, cos_out: NDArray, x2: NDArray) -> None:
    """Sine and cosine of small angles x [rad] by Horner's rule on their Taylor series.

    numpy's sin and cos take ~15 ns a value, its exp ~1 ns: for the few
    hundredths of a radian a bootstrap resample's B moves τ's phase, a short
    polynomial is cheaper.  The series stops where the alternating remainder
    |x|^{2K}/(2K)! is below 2⁻⁵⁶ of the result; past |x| = 1 numpy is used.
    ``x2`` is scratch space of x's shape.
    """
    x_max = float(np.max(np.abs(x))) if x.size else 0.0
    if x_max > _SMALL_ANGLE:
        np.sin(x, out=sin_out)
        np.cos(x, out=cos_out)
        return
    k = 2
    while x_max ** (2 * k) / math.factorial(2 * k) > _TAYLOR_TOL:
        k += 1
    np.multiply(x, x, out=x2)
    # cos x = Σ_{j<k} (−1)^j x^{2j}/(2j)!,  sin x = x Σ_{j<k} (−1)^j x^{2j}/(2j+1)!
    np.multiply(x2, (-1) ** (k - 1) / math.factorial(2 * k - 2), out=cos_out)
    np.multiply(x2, (-1) ** (k - 1) / math.factorial(2 * k - 1), out=sin_out)
    for j in range(k - 2, -1, -1):
        cos_out += (-1) ** j / math.factorial(2 * j)
        sin_out += (-1) ** j / math.factorial(2 * j + 1)
        if j:
            cos_out *= x2
            sin_out *= x2
    sin_out *= x


def _gradient(
    tau: NDArray,
    ys: NDArray,
    theta: NDArray,
    base: tuple[float, NDArray, NDArray] | None = None,
    work: NDArray | None = None,
) -> NDArray:
    """Jᵀr of every row, without forming the (M, N, 5) Jacobian.

    With eₛ = e^{Aτ} sin Bτ, e_c = e^{Aτ} cos Bτ and r = y − α0 − c eₛ − s e_c,
    Jᵀr = (c Στeₛr + s Στe_c r, c Στe_c r − s Στeₛr, Σeₛr, Σe_c r, Σr): the
    four sums of products come from one batched matrix product.  With
    ``base = (B₀, sin B₀τ, cos B₀τ)`` the phase is B₀τ + (B − B₀)τ, its sine and
    cosine by the angle sums with :func:`_sin_cos_small` of the second part.
    ``work`` is scratch space of shape (8, ≥ M, N), reused between calls.
    """
    m, n = ys.shape
    if work is None:
        work = np.empty((8, m, n))
    w = work[0:2, :m].transpose(1, 0, 2)  # (M, 2, N): eₛ, e_c
    rr = work[2:4, :m].transpose(1, 0, 2)  # (M, 2, N): r, τr
    es, ec, r = work[0, :m], work[1, :m], work[2, :m]
    x, sx, cx, tmp = work[4, :m], work[5, :m], work[6, :m], work[7, :m]
    a, b, off = theta[:, 0:1], theta[:, 1:2], theta[:, 4:5]
    if base is None:
        np.multiply(b, tau, out=es)
        np.cos(es, out=ec)
        np.sin(es, out=es)
    else:
        b0, sin0, cos0 = base
        np.multiply(b - b0, tau, out=x)
        _sin_cos_small(x, sx, cx, tmp)
        np.multiply(sin0, cx, out=es)  # sin(B₀τ + x)
        np.multiply(cos0, sx, out=tmp)
        es += tmp
        np.multiply(cos0, cx, out=ec)  # cos(B₀τ + x)
        np.multiply(sin0, sx, out=tmp)
        ec -= tmp
    np.multiply(a, tau, out=x)
    np.exp(x, out=x)
    es *= x
    ec *= x
    np.subtract(ys, off, out=r)
    np.matmul(theta[:, None, 2:4], w, out=tmp[:, None, :])  # c eₛ + s e_c
    r -= tmp
    np.multiply(r, tau, out=work[3, :m])
    sums = np.matmul(w, rr.transpose(0, 2, 1))  # [[Σeₛr, Στeₛr], [Σe_c r, Στe_c r]]
    c, s = theta[:, 2], theta[:, 3]
    out = np.empty((m, 5))
    out[:, 0] = c * sums[:, 0, 1] + s * sums[:, 1, 1]
    out[:, 1] = c * sums[:, 1, 1] - s * sums[:, 0, 1]
    out[:, 2] = sums[:, 0, 0]
    out[:, 3] = sums[:, 1, 0]
    out[:, 4] = r.sum(axis=1)
    return out


def _refit_start(tau: NDArray, theta0: NDArray) -> tuple:
    """What every refit from ``theta0`` shares: f(θ₀), J₀, (J₀ᵀJ₀)⁻¹ and sin, cos of B₀τ."""
    f0, j0 = _model_and_jacobian(tau, theta0)
    base = (float(theta0[1]), np.sin(theta0[1] * tau), np.cos(theta0[1] * tau))
    return f0, j0, np.linalg.inv(j0.T @ j0), base


def refit_batch(
    tau: NDArray,
    ys: NDArray,
    theta0: NDArray,
    tol: NDArray,
    *,
    max_iter: int = 50,
    start: tuple | None = None,
) -> tuple[NDArray, NDArray]:
    """Refit the damped sine to many signals on one time grid at once.

    Each row is a full nonlinear least-squares refit, all rows together:
    θ ← θ + (J₀ᵀJ₀)⁻¹·J(θ)ᵀr(θ), with the normal matrix frozen at ``theta0``
    but the exact gradient, so the fixed point is the exact least-squares
    solution J(θ)ᵀr(θ) = 0.  Near the estimate (where every bootstrap resample
    starts) it converges linearly at a rate of order 1e-2 per iteration.  The
    first gradient, at ``theta0`` for every row, is one matrix product with
    J₀ (no model evaluation per row).

    Parameters
    ----------
    tau : (N,) ndarray
        τ = t − t_ref [s].
    ys : (M, N) ndarray
        The signals.
    theta0 : (5,) ndarray
        Start for every row (the estimate).
    tol : (5,) ndarray
        Convergence tolerance per parameter (e.g. 1e-4 of its standard error).
    max_iter : int
        Iterations at most.
    start : tuple, optional
        :func:`_refit_start` of ``(tau, theta0)``, when refitting in chunks.

    Returns
    -------
    theta : (M, 5) ndarray
    converged : (M,) bool ndarray
    """
    theta0 = np.asarray(theta0, float)
    tol = np.asarray(tol, float)
    m = ys.shape[0]
    theta = np.tile(theta0, (m, 1))
    f0, j0, h0_inv, base = start if start is not None else _refit_start(tau, theta0)
    conv = np.zeros(m, bool)
    active = np.arange(m)
    grad = (ys - f0) @ j0  # J(θ₀)ᵀr(θ₀) of every row
    work = np.empty((8, m, tau.size))
    for _ in range(max_iter):
        step = grad @ h0_inv
        theta[active] += step
        done = np.all(np.abs(step) <= tol, axis=1)
        conv[active[done]] = True
        active = active[~done & np.all(np.isfinite(step), axis=1)]
        if active.size == 0:
            break
        grad = _gradient(tau, ys[active], theta[active], base, work)
    ok = conv & np.all(np.isfinite(theta), axis=1)
    return theta, ok


def fit_planar(
    t: ArrayLike,
    y: ArrayLike,
    *,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    n_bootstrap: int = 0,
    rng: np.random.Generator | int | None = None,
    bootstrap_kind: str = "block",
    cov_method: str = "ar",
    name: str = "signal",
) -> PlanarFit:
    """Fit the damped sine of Eq 12 (plus offset) to one angle history.

    Parameters
    ----------
    t : (N,) array_like
        Times [s], strictly increasing, finite.
    y : (N,) array_like
        Angle [rad] (any unit works; A and B do not depend on it).
    t_start_s, t_end_s : float, optional
        Window; ``None`` chooses automatically (:func:`~.spectral.select_window`).
    n_bootstrap : int
        Residual bootstrap resamples (0: none); each is refitted.
    rng : numpy Generator or seed, optional
        For the bootstrap.
    bootstrap_kind : {"block", "sieve"}
        ``"block"``: circular moving blocks of the residuals;  ``"sieve"``:
        AR-sieve resamples (:func:`~aerodb.identify.uncertainty.sieve_resamples`).
    cov_method : {"ar", "parzen"}
        Estimate of the residual autocorrelation in the coloured-residual
        correction (:func:`~aerodb.identify.uncertainty.coloured_covariance`).
    name : str
        Name of the signal in messages (e.g. the file).

    Returns
    -------
    PlanarFit

    Raises
    ------
    IdentificationError
        Bad samples, fewer than two periods in the window, no oscillation.
    FitConvergenceError
        The least-squares fit did not converge.
    """
    t_all, y_all = check_series(t, y, name=name)
    y_all = np.asarray(y_all, float)
    window = select_window(t_all, y_all, t_start_s=t_start_s, t_end_s=t_end_s)
    sel = (t_all >= window.t_start_s) & (t_all <= window.t_end_s)
    tw, yw = t_all[sel], y_all[sel]
    if tw.size < 16:
        msg = f"{name}: only {tw.size} samples in the window {window.as_dict()}"
        raise IdentificationError(msg)
    duration = float(tw[-1] - tw[0])
    fft = fft_frequency(tw, yw)
    if fft.peak_to_floor < MIN_PEAK_TO_FLOOR:
        msg = (
            f"{name}: no oscillation in the window {window.t_start_s:.6g}–{window.t_end_s:.6g} s "
            f"(spectral peak only {fft.peak_to_floor:.1f}× the noise floor, need "
            f"{MIN_PEAK_TO_FLOOR:g}); check the channel and the window"
        )
        raise IdentificationError(msg)
    periods = fft.frequency_hz * duration
    if periods < MIN_PERIODS:
        msg = (
            f"{name}: the window {window.t_start_s:.6g}–{window.t_end_s:.6g} s holds "
            f"{periods:.2f} periods of the {fft.frequency_hz:.4g} Hz oscillation; at least "
            f"{MIN_PERIODS:g} are needed: give a longer record or window"
        )
        raise IdentificationError(msg)
    dt = float(np.median(np.diff(tw)))
    if 1.0 / (fft.frequency_hz * dt) < MIN_SAMPLES_PER_PERIOD:
        msg = f"{name}: fewer than {MIN_SAMPLES_PER_PERIOD:g} samples per period"
        raise IdentificationError(msg)
    logdec = log_decrement(tw, yw, fft.frequency_hz)

    t_ref = float(tw[0])
    tau = tw - t_ref
    theta0 = _linear_start(tau, yw, logdec.a_per_s, 2.0 * np.pi * fft.frequency_hz)

    cache: dict[bytes, NDArray] = {}

    def fun(th: NDArray) -> NDArray:
        model, jmat = _model_and_jacobian(tau, th)
        cache.clear()
        cache[th.tobytes()] = jmat  # MINPACK asks for the Jacobian where it evaluated
        return model - yw

    def jac_t(th: NDArray) -> NDArray:
        jmat = cache.get(th.tobytes())
        jmat = jmat if jmat is not None else damped_sine_jacobian(tau, th)
        return jmat.T  # column-major derivatives, what MINPACK's lmder stores

    # MINPACK's lmder (Levenberg-Marquardt, analytic Jacobian), called directly
    theta, _, info, message, ier = leastsq(
        fun,
        theta0,
        Dfun=jac_t,
        col_deriv=True,
        full_output=True,
        xtol=1e-10,
        ftol=1e-10,
        gtol=1e-10,
        maxfev=200 * (theta0.size + 1),
    )
    nfev = int(info["nfev"])
    if ier not in (1, 2, 3, 4) or not np.all(np.isfinite(theta)):
        msg = (
            f"{name}: damped-sine fit did not converge ({message.strip()}); "
            "try a window without the perturbation transient (--t-start)"
        )
        raise FitConvergenceError(msg)
    if theta[1] < 0:  # same curve, B > 0 by convention
        theta[1], theta[2] = -theta[1], -theta[2]
    f_fit = theta[1] / (2 * np.pi)
    if not (0.5 * fft.frequency_hz <= f_fit <= 2.0 * fft.frequency_hz):
        msg = (
            f"{name}: the fit converged to {f_fit:.4g} Hz, far from the spectral peak at "
            f"{fft.frequency_hz:.4g} Hz: the signal is not a damped sine in this window"
        )
        raise FitConvergenceError(msg)
    resid = yw - damped_sine(tau, theta)
    jmat = damped_sine_jacobian(tau, theta)
    try:
        cov_w = white_covariance(jmat, resid)
        cov, scale = coloured_covariance(jmat, resid, method=cov_method)
    except np.linalg.LinAlgError as exc:
        msg = f"{name}: singular Jacobian at the estimate ({exc}); the window is too short"
        raise FitConvergenceError(msg) from exc

    boot = None
    block = 0
    if n_bootstrap > 0:
        if bootstrap_kind not in ("block", "sieve"):
            msg = f"unknown bootstrap kind {bootstrap_kind!r}: use 'block' or 'sieve'"
            raise IdentificationError(msg)
        rng = np.random.default_rng(rng)
        block = block_length(resid) if bootstrap_kind == "block" else 0
        tol = 1e-4 * np.sqrt(np.diag(cov))
        boot = _bootstrap(tau, damped_sine(tau, theta), resid, theta, n_bootstrap, block, rng, tol)
        if boot.shape[0] < 0.9 * n_bootstrap:
            msg = (
                f"{name}: only {boot.shape[0]} of {n_bootstrap} bootstrap refits converged; "
                "the fit is ill-conditioned"
            )
            raise FitConvergenceError(msg)
    return PlanarFit(
        theta=theta,
        cov=cov,
        cov_white=cov_w,
        cov_method=cov_method,
        cov_scale=scale,
        t_ref_s=t_ref,
        window=window,
        fft=fft,
        logdec=logdec,
        n=int(tw.size),
        rss=float(resid @ resid),
        nfev=nfev,
        t=tw,
        y=yw,
        residual=resid,
        bootstrap=boot,
        block=block,
        bootstrap_kind=bootstrap_kind if boot is not None else "",
    )


def _bootstrap(
    tau: NDArray,
    fitted: NDArray,
    resid: NDArray,
    theta: NDArray,
    n_boot: int,
    block: int,
    rng: np.random.Generator,
    tol: NDArray,
    chunk_elements: int = 500_000,
) -> NDArray:
    """Residual bootstrap: refit fitted + resampled residuals (block > 0: blocks; 0: sieve).

    Chunks of a few rows keep the arrays in cache; every chunk starts from
    what :func:`_refit_start` computed once.  (Two threads measured no faster
    on the shared 2-core machine: the element-wise arithmetic is memory bound.)
    """
    centred = resid - resid.mean()
    n = tau.size
    chunk = max(1, chunk_elements // (5 * n))

    def draw(m: int) -> NDArray:
        if block > 0:
            return fitted + centred[block_indices(n, m, block, rng)]
        return fitted + sieve_resamples(centred, m, rng, n_params=5)

    sizes = [min(chunk, n_boot - lo) for lo in range(0, n_boot, chunk)]

    start = _refit_start(tau, theta)

    def refit(ys: NDArray) -> NDArray:
        th, ok = refit_batch(tau, ys, theta, tol, start=start)
        return th[ok]

    return np.concatenate([refit(draw(m)) for m in sizes], axis=0)
