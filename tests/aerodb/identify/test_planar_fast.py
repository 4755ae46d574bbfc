"""The fast bootstrap refits against straightforward references.

The refits start with one matrix product (the gradient at the estimate),
compute the phase by angle sums with Taylor series of the small phase change,
and share their start between chunks.  Each shortcut is checked here against
the plain computation: numpy's sin and cos, and scipy's Levenberg–Marquardt
(``least_squares``) on the same resamples, one by one.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from aerodb.identify import planar
from aerodb.identify.planar import damped_sine, fit_planar, refit_batch
from aerodb.identify.uncertainty import block_indices, block_length

from .conftest import paper_ab


@pytest.mark.parametrize("scale", [1e-6, 1e-3, 0.05, 0.4, 1.0, 3.0])
def test_small_angle_sine_and_cosine_equal_numpy(scale):
    x = np.linspace(-scale, scale, 10_001)
    s, c, scratch = np.empty_like(x), np.empty_like(x), np.empty_like(x)
    planar._sin_cos_small(x, s, c, scratch)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=4e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=4e-16)


def _fit(signal, seed=3, duration=0.6, fs=20_000.0):
    a, b = paper_ab(-4.55, -37.1)
    t, y = signal(np.random.default_rng(seed), a=a, b=b, fs=fs, duration=duration, phi=0.5)
    return fit_planar(t, np.deg2rad(y), t_start_s=0.0, t_end_s=t[-1])


def _least_squares(tau, yk, theta0):
    return least_squares(
        lambda th: damped_sine(tau, th) - yk, theta0, method="lm",
        xtol=1e-15, ftol=1e-15, gtol=1e-15,
    ).x


def test_refits_equal_scipy_least_squares_to_a_millionth_of_a_standard_error(signal):
    fit = _fit(signal)
    tau = fit.t - fit.t_ref_s
    sd = np.sqrt(np.diag(fit.cov))
    idx = block_indices(tau.size, 5, block_length(fit.residual), np.random.default_rng(4))
    ys = damped_sine(tau, fit.theta) + (fit.residual - fit.residual.mean())[idx]
    theta, ok = refit_batch(tau, ys, fit.theta, 1e-9 * sd)
    assert ok.all()
    for k in range(ys.shape[0]):
        ref = _least_squares(tau, ys[k], fit.theta)
        assert np.all(np.abs(theta[k] - ref) <= 1e-6 * sd), (theta[k] - ref) / sd


def test_bootstrap_equals_scipy_refits_of_the_same_resamples(signal):
    fit = _fit(signal, seed=8, duration=0.3, fs=10_000.0)
    boot = fit_planar(fit.t, fit.y, t_start_s=0.0, t_end_s=fit.t[-1], n_bootstrap=24, rng=7)
    tau = boot.t - boot.t_ref_s
    # the same draws, in the same order and chunks, as fit_planar makes them
    rng = np.random.default_rng(7)
    chunk = max(1, 500_000 // (5 * tau.size))
    centred = boot.residual - boot.residual.mean()
    rows = []
    for lo in range(0, 24, chunk):
        idx = block_indices(tau.size, min(chunk, 24 - lo), boot.block, rng)
        rows.append(damped_sine(tau, boot.theta) + centred[idx])
    ys = np.concatenate(rows)
    sd = np.sqrt(np.diag(boot.cov))
    assert boot.bootstrap.shape == (24, 5)
    for k in range(24):
        ref = _least_squares(tau, ys[k], boot.theta)
        # fit_planar stops at 1e-4 of a standard error; the linear rate leaves less than that
        assert np.all(np.abs(boot.bootstrap[k] - ref) <= 1e-4 * sd), (boot.bootstrap[k] - ref) / sd


def test_a_large_phase_change_falls_back_to_numpy(signal):
    fit = _fit(signal, duration=0.3, fs=5000.0)
    tau = fit.t - fit.t_ref_s
    far = fit.theta.copy()
    far[1] += 5.0 / tau[-1]  # 5 rad of phase at the end of the window
    ys = damped_sine(tau, far)[None, :]
    base = (float(fit.theta[1]), np.sin(fit.theta[1] * tau), np.cos(fit.theta[1] * tau))
    fast = planar._gradient(tau, ys, far[None, :] * 1.0001, base)
    plain = planar._gradient(tau, ys, far[None, :] * 1.0001)
    np.testing.assert_allclose(fast, plain, rtol=1e-10, atol=1e-14 * np.abs(plain).max())
