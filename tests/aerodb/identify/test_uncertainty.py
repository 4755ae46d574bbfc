"""Coloured-residual covariance and block bootstrap; Monte-Carlo coverage of the intervals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import toeplitz

from aerodb.identify import AttitudeRecord, identify
from aerodb.identify.uncertainty import (
    ar_autocovariance,
    ar_fit,
    block_indices,
    block_length,
    coloured_covariance,
    parzen_weights,
    white_covariance,
)

from .conftest import coloured, paper_ab

CMA_TRUE, CMQ_TRUE = -4.55, -37.1


def _explicit(jac, gamma):
    """(JᵀJ)⁻¹ Jᵀ Γ J (JᵀJ)⁻¹ with the N×N Toeplitz Γ: the formula written out."""
    big = toeplitz(gamma)
    h_inv = np.linalg.inv(jac.T @ jac)
    return h_inv @ jac.T @ big @ jac @ h_inv


@pytest.fixture
def small_problem():
    rng = np.random.default_rng(0)
    n = 240
    jac = rng.standard_normal((n, 3)) + np.linspace(0, 1, n)[:, None]
    resid = coloured(rng, n, 0.7)
    return jac, resid


def test_parzen_matches_explicit_double_sum(small_problem):
    jac, resid = small_problem
    n, p = jac.shape
    bw = 12.5
    cov, used = coloured_covariance(jac, resid, method="parzen", bandwidth=bw)
    assert used == bw
    w = parzen_weights(bw)
    lag = (w.size - 1) // 2
    acov = np.array([resid[: n - k] @ resid[k:] for k in range(lag + 1)]) / n
    gamma = np.zeros(n)
    gamma[: lag + 1] = acov * w[lag:] * n / (n - p)
    assert np.allclose(cov, _explicit(jac, gamma), rtol=1e-10, atol=0)


def test_ar_matches_explicit_double_sum(small_problem):
    jac, resid = small_problem
    n, p = jac.shape
    cov, order = coloured_covariance(jac, resid, method="ar")
    coeffs, s2 = ar_fit(resid)
    assert order == coeffs.size >= 1
    gamma = ar_autocovariance(coeffs, s2 * n / (n - p), n)
    assert np.allclose(cov, _explicit(jac, gamma), rtol=1e-10, atol=0)


def test_ar1_autocovariance_closed_form():
    phi, s2 = 0.85, 2.0
    g = ar_autocovariance(np.array([phi]), s2, 50)
    assert np.allclose(g, s2 * phi ** np.arange(50) / (1 - phi**2), rtol=1e-8)


def test_ar_fit_recovers_an_ar2_process():
    from scipy.signal import lfilter

    rng = np.random.default_rng(1)
    a1, a2 = 1.5, -0.7
    x = lfilter([1.0], [1.0, -a1, -a2], rng.standard_normal(40000))
    coeffs, s2 = ar_fit(x)
    assert coeffs.size >= 2
    assert coeffs[:2] == pytest.approx([a1, a2], abs=0.02)
    assert s2 == pytest.approx(1.0, rel=0.03)


def test_white_limit_is_the_textbook_covariance(small_problem):
    jac, _ = small_problem
    resid = np.random.default_rng(2).standard_normal(jac.shape[0])
    cov, _ = coloured_covariance(jac, resid, method="parzen", bandwidth=0.5)
    assert np.allclose(cov, white_covariance(jac, resid), rtol=1e-12)
    with pytest.raises(ValueError, match="unknown method"):
        coloured_covariance(jac, resid, method="magic")


def test_block_bootstrap_indices():
    rng = np.random.default_rng(0)
    idx = block_indices(100, 7, 10, rng)
    assert idx.shape == (7, 100)
    steps = np.diff(idx[:, :10], axis=1) % 100
    assert np.all(steps == 1)  # inside a block, consecutive (circularly)
    assert block_length(rng.standard_normal(2000)) == 1
    assert block_length(coloured(rng, 2000, 0.9)) > 50


def _coverage(signal, paper_flow, paper_ref, phi, n_trials=200, seed=20240):
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    truth = {"A_per_s": a, "B_rad_per_s": b, "cm_alpha": CMA_TRUE, "cm_q": CMQ_TRUE}
    rng = np.random.default_rng(seed)
    hits = {q: 0 for q in truth}
    hits_white = {q: 0 for q in truth}
    for _ in range(n_trials):
        t, y = signal(rng, a=a, b=b, fs=5000, duration=0.3, sigma_deg=0.1, phi=phi)
        res = identify(
            AttitudeRecord.from_arrays(t, y), paper_flow, paper_ref, t_start_s=0.0, n_bootstrap=0
        )
        for q, v in truth.items():
            lo, hi = res[q].ci95
            hits[q] += lo <= v <= hi
            hits_white[q] += abs(res[q].value - v) <= 1.96 * res[q].sigma_white
    return (
        {q: h / n_trials for q, h in hits.items()},
        {q: h / n_trials for q, h in hits_white.items()},
    )


@pytest.mark.parametrize("phi", [0.0, 0.9])
def test_monte_carlo_coverage_of_reported_intervals(signal, paper_flow, paper_ref, phi):
    """200 trials: the reported 95 % intervals cover the truth in 90-98 % of them.

    Paper-like signal (Cmα -4.55, Cmq -37.1, 2 deg, 0.1 deg noise) at 5 kHz for
    0.3 s, white noise and AR(1) noise with lag-one correlation 0.9 (a
    correlation time of 19 samples, 4 ms).  With coloured noise the textbook
    white-residual intervals are far too narrow; the corrected ones are not.
    """
    cover, cover_white = _coverage(signal, paper_flow, paper_ref, phi)
    for q, c in cover.items():
        assert 0.90 <= c <= 0.98, (q, c)
    if phi:
        assert max(cover_white.values()) < 0.75, cover_white


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "phi", "lowest"),
    [("block", 0.0, 0.90), ("block", 0.8, 0.85), ("sieve", 0.8, 0.90)],
)
def test_monte_carlo_coverage_of_bootstrap(signal, paper_flow, paper_ref, kind, phi, lowest):
    """The bootstrap's percentile intervals, 200 trials × 200 refitted resamples.

    Both kinds are calibrated for white noise.  On short, strongly coloured
    records (2.5 kHz, 750 samples, lag-one correlation 0.8) the block
    bootstrap is a few per cent narrow (86–90 % measured over two seeds: the
    blocks cut the correlation at their joins), while the AR-sieve bootstrap
    covers 90–92 %, like the corrected-covariance intervals (91–93 %) on the
    same trials.  The reported ``ci95`` comes from the corrected covariance;
    this test bounds the block bootstrap's shortfall and checks the sieve.
    """
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    truth = {"A_per_s": a, "B_rad_per_s": b, "cm_alpha": CMA_TRUE, "cm_q": CMQ_TRUE}
    rng = np.random.default_rng(777)
    hits = dict.fromkeys(truth, 0)
    n_trials = 200
    for k in range(n_trials):
        t, y = signal(rng, a=a, b=b, fs=2500, duration=0.3, sigma_deg=0.1, phi=phi)
        res = identify(
            AttitudeRecord.from_arrays(t, y),
            paper_flow,
            paper_ref,
            t_start_s=0.0,
            n_bootstrap=200,
            bootstrap_kind=kind,
            seed=k,
        )
        for q, v in truth.items():
            lo, hi = res[q].ci95_bootstrap
            hits[q] += lo <= v <= hi
    for q, h in hits.items():
        assert lowest <= h / n_trials <= 0.98, (q, h / n_trials)


def test_sieve_resamples_keep_the_autocorrelation():
    from aerodb.identify.uncertainty import sieve_resamples

    rng = np.random.default_rng(4)
    resid = coloured(rng, 5000, 0.8)
    draws = sieve_resamples(resid, 50, rng)
    assert draws.shape == (50, 5000)
    x = draws - draws.mean(axis=1, keepdims=True)
    lag1 = np.sum(x[:, 1:] * x[:, :-1], axis=1) / np.sum(x * x, axis=1)
    assert lag1.mean() == pytest.approx(0.8, abs=0.02)
    assert draws.std() == pytest.approx(resid.std(), rel=0.05)


def test_bootstrap_kind_reaches_the_provenance(signal, paper_flow, paper_ref):
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    t, y = signal(np.random.default_rng(3), a=a, b=b, phi=0.8)
    rec = AttitudeRecord.from_arrays(t, y)
    kinds = {}
    for kind in ("block", "sieve"):
        res = identify(rec, paper_flow, paper_ref, n_bootstrap=100, bootstrap_kind=kind)
        boot = res.provenance.method["bootstrap"]
        assert kind in boot["kind"] and boot["n"] == 100
        assert (boot["block_samples"] > 1) == (kind == "block")
        kinds[kind] = res["A_per_s"].ci95_bootstrap
    assert kinds["block"] != kinds["sieve"]
    from aerodb.errors import IdentificationError

    with pytest.raises(IdentificationError, match="unknown bootstrap kind"):
        identify(rec, paper_flow, paper_ref, n_bootstrap=10, bootstrap_kind="wild")
