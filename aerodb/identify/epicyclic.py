"""Non-planar motion: the two-arm (epicyclic) model of linear theory.

With the complex angle ξ = β + iα (sideslip plus i·angle of attack), the
linearised pitch–yaw motion of a symmetric model on a fixed pivot is a sum of
two rotating, decaying arms (McCoy, *Modern Exterior Ballistics*, ch. 9–10;
time form)::

    ξ(t) = K1·e^{(λ1 + iω1)τ} + K2·e^{(λ2 + iω2)τ} + ξ0,   τ = t − t_ref

K1, K2, ξ0 complex.  The characteristic roots s1,2 = λ + iω of
Iy s² − (q S d²/V)(Cmq + Cmα̇)·s − q S d Cmα − i·(spin terms) = 0 give, for any
spin,

* λ1 + λ2 = 2A, A of Eq 13  →  Cmq + Cmα̇;
* λ1λ2 − ω1ω2 = ω0² = −ρ S V² d Cmα / (2 Iy)  (Eq 14, exact form);
  the paper's approximation is B² = −ω1ω2.

At zero spin ω1 = −ω2 = B and λ1 = λ2 = A: the motion is an ellipse whose
axes decay together, planar when |K1| = |K2|.  A slow roll splits the two
arms; the pitch channel alone then beats and the damped sine of Eq 12 no
longer fits it.  The fit is free in all four (λ, ω), so both cases are
covered, and the planarity of the motion is reported.

The two channels are fitted together (residuals [β, α]), by Levenberg–Marquardt
from FFT start values (the peaks at positive and negative frequency of ξ are
the two arms); the covariance is corrected for coloured residuals like the
planar fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from aerodb.errors import FitConvergenceError, IdentificationError
from aerodb.identify.planar import check_series, fit_planar
from aerodb.identify.spectral import Window, fft_frequency, select_window
from aerodb.identify.uncertainty import coloured_covariance, white_covariance

__all__ = [
    "EPI_PARAM_NAMES",
    "PLANARITY_LIMIT",
    "EpicyclicFit",
    "epicyclic",
    "epicyclic_jacobian",
    "fit_epicyclic",
]

EPI_PARAM_NAMES = (
    "lambda1",
    "omega1",
    "lambda2",
    "omega2",
    "k1_re",
    "k1_im",
    "k2_re",
    "k2_im",
    "xi0_re",
    "xi0_im",
)
"""Order of the fitted parameters ([1/s], [rad/s], and the angle unit)."""

PLANARITY_LIMIT = 0.1
"""Motion is called planar when the minor axis stays below this fraction of the major."""

ADEQUACY_RMS_RATIO = 1.2
"""The planar fit of α is inadequate when its residual RMS exceeds the epicyclic one by this."""


def _arms(tau: NDArray, theta: NDArray) -> tuple[NDArray, NDArray]:
    l1, w1, l2, w2 = theta[:4]
    e1 = np.exp((l1 + 1j * w1) * tau)
    e2 = np.exp((l2 + 1j * w2) * tau)
    return e1, e2


def epicyclic(tau: ArrayLike, theta: ArrayLike) -> NDArray:
    """ξ(τ) of the two-arm model; ``theta`` in the order of :data:`EPI_PARAM_NAMES`."""
    tau = np.asarray(tau, float)
    theta = np.asarray(theta, float)
    e1, e2 = _arms(tau, theta)
    k1 = theta[4] + 1j * theta[5]
    k2 = theta[6] + 1j * theta[7]
    return k1 * e1 + k2 * e2 + (theta[8] + 1j * theta[9])


def epicyclic_jacobian(tau: ArrayLike, theta: ArrayLike) -> NDArray:
    """Jacobian of [Re ξ, Im ξ] by the 10 parameters, shape (N, 2, 10)."""
    tau = np.asarray(tau, float)
    theta = np.asarray(theta, float)
    e1, e2 = _arms(tau, theta)
    k1 = theta[4] + 1j * theta[5]
    k2 = theta[6] + 1j * theta[7]
    one = np.ones_like(tau)
    cols = [
        tau * k1 * e1,
        1j * tau * k1 * e1,
        tau * k2 * e2,
        1j * tau * k2 * e2,
        e1,
        1j * e1,
        e2,
        1j * e2,
        one + 0j,
        1j * one,
    ]
    d = np.stack(cols, axis=-1)  # (N, 10) complex
    return np.stack((d.real, d.imag), axis=1)


@dataclass(frozen=True, eq=False)
class EpicyclicFit:
    """Result of :func:`fit_epicyclic` (angles in the input unit, radians normally).

    Attributes
    ----------
    theta : (10,) ndarray
        Parameters, order :data:`EPI_PARAM_NAMES`; arm 1 is the one with ω > 0.
    cov, cov_white : (10, 10) ndarray
        Covariance corrected for coloured residuals / white-residual covariance.
    cov_method : str
    t_ref_s : float
    window : Window
    n : int
        Samples (each with β and α).
    rss : float
        Residual sum of squares over both channels.
    t, xi, residual : ndarray
        Fitted times, ξ = β + iα and the (N, 2) residuals [β, α].
    planar_rms_ratio : float
        Residual RMS of the planar fit of α over the α-channel RMS of this fit.
    planar_a_per_s, planar_b_rad_per_s : float
        A and B of the planar fit of α on the same window.
    """

    theta: NDArray
    cov: NDArray
    cov_white: NDArray
    cov_method: str
    t_ref_s: float
    window: Window
    n: int
    rss: float
    t: NDArray = field(repr=False)
    xi: NDArray = field(repr=False)
    residual: NDArray = field(repr=False)
    planar_rms_ratio: float = float("nan")
    planar_a_per_s: float = float("nan")
    planar_b_rad_per_s: float = float("nan")

    @property
    def lambdas(self) -> NDArray:
        """Damping exponents λ1, λ2 of the arms [1/s]."""
        return self.theta[[0, 2]]

    @property
    def omegas(self) -> NDArray:
        """Signed angular rates ω1 > 0, ω2 of the arms [rad/s]."""
        return self.theta[[1, 3]]

    @property
    def magnitudes(self) -> NDArray:
        """|K1|, |K2| at t_ref (input unit)."""
        return np.hypot(self.theta[[4, 6]], self.theta[[5, 7]])

    @property
    def a_per_s(self) -> float:
        """A = (λ1 + λ2)/2 [1/s], the damping of Eq 13."""
        return float(0.5 * (self.theta[0] + self.theta[2]))

    @property
    def b_rad_per_s(self) -> float:
        """B = √(−ω1ω2) [rad/s], the frequency of Eq 14 (paper's form)."""
        return float(np.sqrt(max(-self.theta[1] * self.theta[3], 0.0)))

    @property
    def omega0_sq(self) -> float:
        """ω0² = λ1λ2 − ω1ω2 [rad²/s²] (exact form of Eq 14)."""
        l1, w1, l2, w2 = self.theta[:4]
        return float(l1 * l2 - w1 * w2)

    def nonplanarity(self, t: ArrayLike | None = None) -> NDArray:
        """Minor over major axis of the instantaneous ellipse, at ``t`` [s] (default: the fit's)."""
        tau = (self.t if t is None else np.asarray(t, float)) - self.t_ref_s
        m1 = self.magnitudes[0] * np.exp(self.theta[0] * tau)
        m2 = self.magnitudes[1] * np.exp(self.theta[2] * tau)
        return np.abs(m1 - m2) / (m1 + m2)

    @property
    def max_nonplanarity(self) -> float:
        """Largest minor/major axis ratio over the window (0: planar, 1: circular)."""
        return float(np.max(self.nonplanarity()))

    @property
    def is_planar(self) -> bool:
        """The motion stays within :data:`PLANARITY_LIMIT` of a plane."""
        return self.max_nonplanarity <= PLANARITY_LIMIT

    @property
    def planar_fit_adequate(self) -> bool:
        """The damped sine of Eq 12 describes α as well as the two-arm model does."""
        return bool(self.planar_rms_ratio <= ADEQUACY_RMS_RATIO)

    def model(self, t: ArrayLike) -> NDArray:
        """ξ of the fit at times ``t`` [s]."""
        return epicyclic(np.asarray(t, float) - self.t_ref_s, self.theta)


def _linear_amplitudes(tau: NDArray, xi: NDArray, theta4: NDArray) -> NDArray:
    e1, e2 = _arms(tau, np.concatenate((theta4, np.zeros(6))))
    basis = np.column_stack((e1, e2, np.ones_like(tau) + 0j))
    coef = np.linalg.lstsq(basis, xi, rcond=None)[0]
    return np.array(
        [coef[0].real, coef[0].imag, coef[1].real, coef[1].imag, coef[2].real, coef[2].imag]
    )


def fit_epicyclic(
    t: ArrayLike,
    alpha: ArrayLike,
    beta: ArrayLike,
    *,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    cov_method: str = "ar",
    name: str = "signal",
) -> EpicyclicFit:
    """Fit the two-arm model to ξ = β + iα.

    Parameters
    ----------
    t : (N,) array_like
        Times [s].
    alpha, beta : (N,) array_like
        Angle of attack and sideslip [rad].
    t_start_s, t_end_s : float, optional
        Window; automatic from the envelope of |ξ − median| when not given.
    cov_method : {"ar", "parzen"}
        Coloured-residual correction.
    name : str
        For messages.

    Returns
    -------
    EpicyclicFit

    Raises
    ------
    IdentificationError
        Bad samples, too short, or only one arm visible (circular motion).
    FitConvergenceError
        The fit did not converge.
    """
    t_all, alpha_all = check_series(t, alpha, name=name)
    _, beta_all = check_series(t_all, beta, name=name)
    alpha_all = np.asarray(alpha_all, float)
    beta_all = np.asarray(beta_all, float)
    # the window follows the larger of the two channels' swings
    swing_a = np.ptp(alpha_all)
    swing_b = np.ptp(beta_all)
    lead = alpha_all if swing_a >= swing_b else beta_all
    window = select_window(t_all, lead, t_start_s=t_start_s, t_end_s=t_end_s)
    sel = (t_all >= window.t_start_s) & (t_all <= window.t_end_s)
    tw = t_all[sel]
    xi = beta_all[sel] + 1j * alpha_all[sel]
    # planar fits of each channel give the damping start value and the adequacy check
    p_alpha = fit_planar(tw, alpha_all[sel], t_start_s=tw[0], t_end_s=tw[-1], name=f"{name} α")
    f_lo = 0.25 * p_alpha.fft.frequency_hz
    f_pos = fft_frequency(tw, xi, f_min_hz=f_lo, positive_only=True)
    f_neg = fft_frequency(tw, np.conj(xi), f_min_hz=f_lo, positive_only=True)
    # f_pos of conj(ξ) is the negative-frequency arm of ξ
    for est, label in ((f_pos, "positive"), (f_neg, "negative")):
        if est.peak_to_floor < 8.0:
            msg = (
                f"{name}: no arm at {label} frequency in ξ = β + iα (peak only "
                f"{est.peak_to_floor:.1f}× the floor): the motion is circular or one channel is "
                "flat; fit α alone with the planar model"
            )
            raise IdentificationError(msg)
    w1 = 2.0 * np.pi * abs(f_pos.frequency_hz)
    w2 = -2.0 * np.pi * abs(f_neg.frequency_hz)
    t_ref = float(tw[0])
    tau = tw - t_ref
    lam = p_alpha.a_per_s
    theta4 = np.array([lam, w1, lam, w2])
    theta0 = np.concatenate((theta4, _linear_amplitudes(tau, xi, theta4)))

    def fun(th: NDArray) -> NDArray:
        d = epicyclic(tau, th) - xi
        return np.concatenate((d.real, d.imag))

    def jac(th: NDArray) -> NDArray:
        jm = epicyclic_jacobian(tau, th)
        return np.concatenate((jm[:, 0, :], jm[:, 1, :]), axis=0)

    sol = least_squares(
        fun,
        theta0,
        jac=jac,
        method="lm",
        x_scale="jac",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=2000,
    )
    theta = sol.x
    if sol.status <= 0 or not np.all(np.isfinite(theta)):
        msg = f"{name}: epicyclic fit did not converge ({sol.message})"
        raise FitConvergenceError(msg)
    if theta[1] < theta[3]:  # arm 1 is the one turning the positive way
        theta = theta[[2, 3, 0, 1, 6, 7, 4, 5, 8, 9]]
    if theta[1] * theta[3] >= 0:
        msg = (
            f"{name}: the epicyclic fit gave two arms turning the same way "
            f"(ω = {theta[1]:.4g}, {theta[3]:.4g} rad/s); the motion is not the "
            "oscillation of a statically stable model"
        )
        raise FitConvergenceError(msg)
    model = epicyclic(tau, theta)
    resid = np.column_stack(((xi - model).real, (xi - model).imag))
    jmat = epicyclic_jacobian(tau, theta)
    try:
        cov_w = white_covariance(jmat, resid)
        cov, _ = coloured_covariance(jmat, resid, method=cov_method)
    except np.linalg.LinAlgError as exc:
        msg = f"{name}: singular Jacobian of the epicyclic fit ({exc}); one arm is not visible"
        raise FitConvergenceError(msg) from exc
    rms_alpha_epi = float(np.sqrt(np.mean(resid[:, 1] ** 2)))
    ratio = p_alpha.residual_rms / rms_alpha_epi if rms_alpha_epi > 0 else float("inf")
    return EpicyclicFit(
        theta=theta,
        cov=cov,
        cov_white=cov_w,
        cov_method=cov_method,
        t_ref_s=t_ref,
        window=window,
        n=int(tw.size),
        rss=float(np.sum(resid**2)),
        t=tw,
        xi=xi,
        residual=resid,
        planar_rms_ratio=float(ratio),
        planar_a_per_s=p_alpha.a_per_s,
        planar_b_rad_per_s=p_alpha.b_rad_per_s,
    )
