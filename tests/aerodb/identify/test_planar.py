"""The damped-sine fit of Eq 12: recovery, bootstrap refits, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import curve_fit, least_squares

from aerodb.errors import FitConvergenceError, IdentificationError
from aerodb.identify import planar
from aerodb.identify.planar import check_series, damped_sine, fit_planar, refit_batch
from aerodb.identify.uncertainty import block_indices

from .conftest import paper_ab

CMA_TRUE, CMQ_TRUE = -4.55, -37.1  # test #2 of the paper's Table 2


@pytest.mark.parametrize(("phi", "sigma_deg"), [(0.0, 0.1), (0.8, 0.05)])
def test_recovers_paper_coefficients_at_paper_noise(signal, paper_flow, paper_ref, phi, sigma_deg):
    """Cmα within 0.2 %, Cmq within 2 % (the issue's tolerance), white and coloured noise.

    A closure test: the motion is made from CMA_TRUE and CMQ_TRUE through Eqs 13/14
    written out in conftest.paper_ab and recovered through the package's, so it checks
    the fit and its noise handling, not the equations (test_coefficients.py and
    test_multi.py check those against the paper's printed values).

    Paper-like: 2 deg amplitude, 20 kHz, 0.4 s; white noise of 0.1 deg RMS (dot
    markers, the upper end of the paper's Figs 18/22), or AR(1) noise with
    lag-one correlation 0.8 of 0.05 deg RMS (its power at 30 Hz is 9× white's).
    Over 20 seeds the errors' standard deviation was 0.07 % (Cmα), 0.5–0.7 % (Cmq).
    """
    from aerodb.identify import AttitudeRecord, identify

    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    rng = np.random.default_rng(11)
    t, y = signal(rng, a=a, b=b, fs=20000, duration=0.4, sigma_deg=sigma_deg, phi=phi)
    res = identify(AttitudeRecord.from_arrays(t, y), paper_flow, paper_ref, n_bootstrap=0)
    assert res["cm_alpha"].value == pytest.approx(CMA_TRUE, rel=0.002)
    assert res["cm_q"].value == pytest.approx(CMQ_TRUE, rel=0.02)
    assert res["A_per_s"].value == pytest.approx(a, rel=0.02)
    assert res["frequency_hz"].value == pytest.approx(b / (2 * np.pi), rel=0.001)


def test_noise_free_fit_is_exact():
    t = np.arange(4000) / 10000
    theta = np.array([-11.09, 187.6, 0.02, 0.01, 0.003])
    fit = fit_planar(t, damped_sine(t, theta), t_start_s=0.0, t_end_s=t[-1])
    assert np.allclose(fit.theta, theta, rtol=1e-8, atol=1e-12)
    assert fit.window.method == "given"
    assert fit.amplitude == pytest.approx(np.hypot(0.02, 0.01))


def test_matches_scipy_curve_fit_peer(signal):
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    t, y = signal(np.random.default_rng(5), a=a, b=b, fs=5000, duration=0.3, phi=0.5)
    y = np.deg2rad(y)
    fit = fit_planar(t, y, t_start_s=0.0, t_end_s=t[-1])

    def model(tt, aa, bb, amp, ph, off):
        return amp * np.exp(aa * tt) * np.sin(bb * tt + ph) + off

    p, pcov = curve_fit(
        model, t, y, p0=[a * 0.9, b * 1.01, 0.03, 0.3, 0.0], xtol=1e-14, ftol=1e-14, gtol=1e-14
    )
    assert fit.a_per_s == pytest.approx(p[0], rel=1e-6)
    assert fit.b_rad_per_s == pytest.approx(p[1], rel=1e-8)
    # curve_fit's covariance is the white-residual one
    assert np.sqrt(fit.cov_white[0, 0]) == pytest.approx(np.sqrt(pcov[0, 0]), rel=1e-3)
    # coloured noise: the corrected standard error is larger than the white one
    assert fit.cov[0, 0] > 1.5 * fit.cov_white[0, 0]


def test_bootstrap_refits_are_exact_least_squares(signal):
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    t, y = signal(np.random.default_rng(2), a=a, b=b, fs=5000, duration=0.3)
    fit = fit_planar(t, np.deg2rad(y), t_start_s=0.0, t_end_s=t[-1])
    tau = fit.t - fit.t_ref_s
    rng = np.random.default_rng(9)
    idx = block_indices(tau.size, 6, 25, rng)
    ys = damped_sine(tau, fit.theta) + (fit.residual - fit.residual.mean())[idx]
    sd = np.sqrt(np.diag(fit.cov))
    theta, ok = refit_batch(tau, ys, fit.theta, 1e-4 * sd)
    assert ok.all()
    for k in range(ys.shape[0]):
        ref = least_squares(
            lambda th, yk=ys[k]: damped_sine(tau, th) - yk,
            fit.theta,
            method="lm",
            xtol=1e-14,
            ftol=1e-14,
            gtol=1e-14,
        ).x
        assert np.all(np.abs(theta[k] - ref) <= 1e-3 * sd)


def test_bootstrap_spread_matches_white_covariance(signal):
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    t, y = signal(np.random.default_rng(4), a=a, b=b, fs=5000, duration=0.3)
    fit = fit_planar(t, np.deg2rad(y), t_start_s=0.0, t_end_s=t[-1], n_bootstrap=400, rng=1)
    assert fit.block == 1  # white residuals: the ordinary bootstrap
    assert fit.bootstrap.shape == (400, 5)
    sd_boot = fit.bootstrap[:, :2].std(axis=0)
    assert np.allclose(sd_boot, np.sqrt(np.diag(fit.cov_white))[:2], rtol=0.15)


def test_fewer_than_two_periods():
    t = np.arange(300) / 5000  # 60 ms = 1.8 periods of 30 Hz
    with pytest.raises(IdentificationError, match="at least 2 are needed"):
        fit_planar(t, np.exp(-11 * t) * np.sin(2 * np.pi * 30 * t), t_start_s=0.0)


def test_no_oscillation():
    rng = np.random.default_rng(0)
    t = np.arange(3000) / 10000
    with pytest.raises(IdentificationError, match="no oscillation"):
        fit_planar(t, 1e-3 * rng.standard_normal(t.size))


def test_non_monotonic_time_and_nan_are_refused():
    t = np.arange(100) / 1000.0
    y = np.sin(2 * np.pi * 30 * t)
    bad_t = t.copy()
    bad_t[40] = bad_t[39]
    with pytest.raises(IdentificationError, match="not strictly increasing at index 40"):
        check_series(bad_t, y)
    y_nan = y.copy()
    y_nan[7] = np.nan
    with pytest.raises(IdentificationError, match="non-finite sample.*index 7"):
        check_series(t, y_nan)
    with pytest.raises(IdentificationError, match="only 5 samples"):
        check_series(t[:5], y[:5])


def test_non_convergence_raises(monkeypatch, signal):
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    t, y = signal(np.random.default_rng(1), a=a, b=b)
    real = planar.leastsq

    def one_step(*args, **kwargs):
        kwargs["maxfev"] = 2
        return real(*args, **kwargs)

    monkeypatch.setattr(planar, "leastsq", one_step)
    with pytest.raises(FitConvergenceError, match="did not converge"):
        fit_planar(t, np.deg2rad(y), t_start_s=0.0)
