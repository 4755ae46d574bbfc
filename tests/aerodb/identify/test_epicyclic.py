"""The two-arm fit of ξ = β + iα: recovery of both modes, planarity and the planar-fit verdict."""

from __future__ import annotations

import numpy as np
import pytest

from aerodb.errors import IdentificationError
from aerodb.identify import AttitudeRecord, fit_epicyclic, identify
from aerodb.identify.epicyclic import epicyclic, epicyclic_jacobian


def _two_arm(t, l1, w1, l2, w2, k1, k2, xi0=0.0):
    """ξ(t) written out: K1 e^{(λ1+iω1)t} + K2 e^{(λ2+iω2)t} + ξ0."""
    return k1 * np.exp((l1 + 1j * w1) * t) + k2 * np.exp((l2 + 1j * w2) * t) + xi0


@pytest.fixture
def slow_roll():
    """Slowly rolling model: the arms split to 31 and -28.5 Hz, with different damping."""
    fs = 5000
    t = np.arange(int(0.4 * fs)) / fs
    truth = (-9.0, 2 * np.pi * 31.0, -13.0, -2 * np.pi * 28.5)
    k1 = np.deg2rad(1.2) * np.exp(0.4j)
    k2 = np.deg2rad(0.8) * np.exp(-1.1j)
    xi = _two_arm(t, *truth, k1, k2, (0.05 + 0.1j) * np.pi / 180)
    rng = np.random.default_rng(0)
    xi = xi + np.deg2rad(0.02) * (rng.standard_normal(t.size) + 1j * rng.standard_normal(t.size))
    return t, xi, truth


def test_recovers_both_modes_within_one_percent(slow_roll):
    t, xi, truth = slow_roll
    fit = fit_epicyclic(t, xi.imag, xi.real, t_start_s=0.0, t_end_s=t[-1])
    assert fit.lambdas == pytest.approx([truth[0], truth[2]], rel=0.01)
    assert fit.omegas == pytest.approx([truth[1], truth[3]], rel=0.01)
    # the motion is far from planar and the damped sine cannot describe α
    assert fit.max_nonplanarity > 0.1 and not fit.is_planar
    assert not fit.planar_fit_adequate
    assert fit.planar_rms_ratio > 2


def test_planar_fit_flagged_in_the_result(slow_roll, paper_flow, paper_ref):
    t, xi, truth = slow_roll
    rec = AttitudeRecord.from_arrays(t, np.rad2deg(xi.imag), np.rad2deg(xi.real))
    res = identify(rec, paper_flow, paper_ref, t_start_s=0.0, n_bootstrap=0)
    assert res.planarity["planar_fit_adequate"] is False
    assert res.planarity["is_planar"] is False
    epi = identify(rec, paper_flow, paper_ref, model="epicyclic", t_start_s=0.0)
    # linear theory: A = (λ1+λ2)/2, B² = -ω1ω2
    assert epi["A_per_s"].value == pytest.approx(0.5 * (truth[0] + truth[2]), rel=0.01)
    assert epi["B_rad_per_s"].value == pytest.approx(np.sqrt(-truth[1] * truth[3]), rel=0.001)
    arms = epi.planarity["arms"]
    assert arms[0]["frequency_hz"] == pytest.approx(31.0, rel=0.01)
    assert arms[1]["frequency_hz"] == pytest.approx(-28.5, rel=0.01)


def test_planar_zero_spin_motion(paper_flow, paper_ref):
    # zero spin: ω1 = -ω2 = B, λ1 = λ2 = A; |K1| = |K2| gives a line at 20 deg
    fs = 5000
    t = np.arange(int(0.35 * fs)) / fs
    a, b = -11.09, 2 * np.pi * 29.86
    line = np.exp(1j * np.deg2rad(70.0))
    xi = np.deg2rad(1.8) * np.exp(a * t) * np.sin(b * t + 0.3) * line
    rng = np.random.default_rng(1)
    xi = xi + np.deg2rad(0.03) * (rng.standard_normal(t.size) + 1j * rng.standard_normal(t.size))
    fit = fit_epicyclic(t, xi.imag, xi.real, t_start_s=0.0, t_end_s=t[-1])
    assert fit.is_planar and fit.planar_fit_adequate
    assert fit.a_per_s == pytest.approx(a, rel=0.01)
    assert fit.b_rad_per_s == pytest.approx(b, rel=0.001)
    assert fit.omega0_sq == pytest.approx(b**2 + a**2, rel=0.002)
    rec = AttitudeRecord.from_arrays(t, np.rad2deg(xi.imag), np.rad2deg(xi.real))
    pl = identify(rec, paper_flow, paper_ref, t_start_s=0.0, n_bootstrap=0)
    ep = identify(rec, paper_flow, paper_ref, t_start_s=0.0, model="epicyclic")
    assert pl.planarity["is_planar"] is True
    # both models agree on the coefficients within their uncertainty
    for q in ("cm_alpha", "cm_q"):
        gap = abs(pl[q].value - ep[q].value)
        assert gap < 3 * np.hypot(pl[q].sigma, ep[q].sigma)


def test_jacobian_matches_finite_differences():
    t = np.linspace(0, 0.2, 300)
    theta = np.array([-9.0, 190.0, -12.0, -180.0, 0.02, 0.01, -0.01, 0.015, 0.001, -0.002])
    jac = epicyclic_jacobian(t, theta)
    h = 1e-7
    for k in range(theta.size):
        d = np.zeros_like(theta)
        d[k] = h * max(1.0, abs(theta[k]))
        num = (epicyclic(t, theta + d) - epicyclic(t, theta - d)) / (2 * d[k])
        assert np.allclose(jac[:, 0, k], num.real, atol=1e-6)
        assert np.allclose(jac[:, 1, k], num.imag, atol=1e-6)


def test_circular_motion_is_refused():
    fs = 5000
    t = np.arange(int(0.3 * fs)) / fs
    xi = np.deg2rad(1.5) * np.exp((-11 + 1j * 2 * np.pi * 30) * t)
    xi = xi + np.deg2rad(0.01) * np.random.default_rng(2).standard_normal(t.size)
    with pytest.raises(IdentificationError, match="circular"):
        fit_epicyclic(t, xi.imag, xi.real, t_start_s=0.0)


def test_epicyclic_needs_beta(paper_flow, paper_ref):
    t = np.arange(1500) / 5000
    rec = AttitudeRecord.from_arrays(t, np.exp(-11 * t) * np.sin(187 * t))
    with pytest.raises(IdentificationError, match="needs beta_deg"):
        identify(rec, paper_flow, paper_ref, model="epicyclic")
    with pytest.raises(IdentificationError, match="unknown model"):
        identify(rec, paper_flow, paper_ref, model="tricyclic")


@pytest.mark.slow
@pytest.mark.parametrize("phi", [0.0, 0.8])
def test_epicyclic_intervals_cover_the_truth(phi):
    """150 trials of the slow-roll motion: 95 % intervals of λ, ω of both arms cover 90–98 %."""
    from .conftest import coloured

    fs = 5000
    t = np.arange(int(0.4 * fs)) / fs
    truth = np.array([-9.0, 2 * np.pi * 31.0, -13.0, -2 * np.pi * 28.5])
    k1 = np.deg2rad(1.2) * np.exp(0.4j)
    k2 = np.deg2rad(0.8) * np.exp(-1.1j)
    clean = _two_arm(t, *truth, k1, k2)
    rng = np.random.default_rng(5)
    hits = np.zeros(4)
    n = 150
    for _ in range(n):
        noise = coloured(rng, t.size, phi) + 1j * coloured(rng, t.size, phi)
        xi = clean + np.deg2rad(0.05) * noise
        fit = fit_epicyclic(t, xi.imag, xi.real, t_start_s=0.0, t_end_s=t[-1])
        hits += np.abs(fit.theta[:4] - truth) <= 1.96 * np.sqrt(np.diag(fit.cov)[:4])
    assert np.all((0.90 <= hits / n) & (hits / n <= 0.98)), hits / n
