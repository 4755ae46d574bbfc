"""Several tests: pooled estimates, a joint fit and the paper's Table 2.

* :func:`pool`: mean of the per-test values, between-test scatter and the
  95 % interval of the mean (Student t, n − 1 degrees of freedom), next to
  the within-test σ; their ratio tells whether the tests agree as well as
  their fits say they should.
* :func:`joint_fit`: one least-squares fit of all tests' α histories with
  Cmα and Cmq (+Cmα̇) shared, and amplitude, phase and offset per test (the
  "multiple fit" of aeroballistic ranges, DREV-TM-9703 Table IX).  Each test
  is weighted by the inverse of its own residual variance and keeps its own
  flow and model reference; the covariance is the sandwich of the per-test
  coloured-residual brackets.
* :func:`pool_budget`: the pooled value of Cmα and Cmq with the full
  uncertainty budget (:mod:`.budget`): statistical parts by their weights,
  the systematic part once, and the consistency of the tests (χ², Birge ratio).
* :func:`table2`: per test, pooled and joint in one DataFrame, the shape of
  the paper's Table 2.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.stats import chi2 as chi2_dist
from scipy.stats import t as student_t

from aerodb.errors import FitConvergenceError, IdentificationError
from aerodb.identify.budget import COVERAGE_FACTOR
from aerodb.identify.coefficients import cm_alpha_scale, cm_q_scale
from aerodb.identify.planar import damped_sine, damped_sine_jacobian
from aerodb.identify.reduction import derived_estimates
from aerodb.identify.result import (
    QUANTITIES,
    Estimate,
    IdentificationResult,
    JointResult,
    Pooled,
    PooledBudget,
)
from aerodb.identify.uncertainty import coloured_bracket

__all__ = ["joint_fit", "pool", "pool_budget", "table2"]


def pool(results: Sequence[IdentificationResult]) -> dict[str, Pooled]:
    """Pool every quantity over the tests (mean, scatter, 95 % interval of the mean).

    Parameters
    ----------
    results : sequence of IdentificationResult
        Per-test results.

    Returns
    -------
    dict of str to Pooled
        One entry per :data:`~.result.QUANTITIES`.  With one test the test's own
        σ and interval are passed through (no scatter can be estimated).

    Raises
    ------
    IdentificationError
        No results.
    """
    if not results:
        msg = "no test results to pool"
        raise IdentificationError(msg)
    out = {}
    n = len(results)
    for q in QUANTITIES:
        values = np.array([r.estimates[q].value for r in results])
        sigmas = np.array([r.estimates[q].sigma for r in results])
        mean = float(values.mean())
        within = float(np.sqrt(np.mean(sigmas**2)))
        if n == 1:
            est = results[0].estimates[q]
            out[q] = Pooled(mean, est.sigma, est.ci95, float("nan"), within, 1)
            continue
        scatter = float(values.std(ddof=1))
        se = scatter / np.sqrt(n)
        half = float(student_t.ppf(0.975, n - 1)) * se
        out[q] = Pooled(mean, se, (mean - half, mean + half), scatter, within, n)
    return out


def pool_budget(
    results: Sequence[IdentificationResult], *, alpha: float = 0.05
) -> dict[str, PooledBudget]:
    """Pool Cmα and Cmq over tests that carry an uncertainty budget.

    The tests share one set of physical inputs (one case): their systematic
    errors are the same and do not average out, so each input's contribution
    enters once, as the weighted sum of the tests' contributions cᵢⱼ·uⱼ (full
    correlation); the statistical parts (the fits) are independent and are
    pooled by inverse-variance weights wᵢ = 1/u_stat,ᵢ².  The consistency test
    compares the scatter of the tests with their statistical parts only:
    χ² = Σwᵢ(xᵢ − x̄)² on n − 1 degrees of freedom, Birge ratio √(χ²/(n − 1)).

    Parameters
    ----------
    results : sequence of IdentificationResult
        Each with a ``budget``.
    alpha : float
        Significance level of the verdict ``consistent`` (p-value ≥ alpha).

    Raises
    ------
    IdentificationError
        No results, a result without a budget, or a zero statistical part.
    """
    if not results:
        msg = "no test results to pool"
        raise IdentificationError(msg)
    missing = [r.label for r in results if r.budget is None]
    if missing:
        msg = f"no uncertainty budget for {', '.join(missing)}: give the inputs' uncertainties"
        raise IdentificationError(msg)
    out = {}
    n = len(results)
    for q in ("cm_alpha", "cm_q"):
        cb = [r.budget[q] for r in results]
        x = np.array([c.value for c in cb])
        u_stat = np.array([c.u_statistical for c in cb])
        if np.any(~(u_stat > 0)):
            bad = [r.label for r, u in zip(results, u_stat, strict=True) if not u > 0]
            msg = f"{q}: zero statistical uncertainty for {', '.join(bad)}; cannot weight"
            raise IdentificationError(msg)
        w = 1.0 / u_stat**2
        wn = w / w.sum()
        mean = float(wn @ x)
        us = float(1.0 / np.sqrt(w.sum()))
        keys: list[str] = []
        for r in results:
            for key, row in r.budget.table.iterrows():
                if row["part"] == "systematic" and key not in keys:
                    keys.append(key)
        contrib = {}
        for key in keys:
            c = [
                float(r.budget.table.loc[key, f"contribution_{q}"])
                if key in r.budget.table.index
                else 0.0
                for r in results
            ]
            contrib[key] = float(wn @ np.array(c))
        usys = float(np.sqrt(sum(v * v for v in contrib.values())))
        u = float(np.hypot(us, usys))
        notes = []
        if n > 1:
            chi2 = float(w @ (x - mean) ** 2)
            dof = n - 1
            p = float(chi2_dist.sf(chi2, dof))
            rb = float(np.sqrt(chi2 / dof))
            consistent: bool | None = bool(p >= alpha)
            if not consistent:
                notes.append(
                    f"the tests do not agree within their statistical uncertainties "
                    f"(χ² = {chi2:.3g} on {dof}, p = {p:.2g}, Birge ratio {rb:.3g}): "
                    "an effect the fits do not model varies between them"
                )
        else:
            chi2, dof, p, rb, consistent = 0.0, 0, float("nan"), float("nan"), None
        if any(c.flagged for c in cb):
            notes.append(
                "a test's budget used Monte Carlo (linear and MC differ by > 10 %); "
                "the pooled parts are linear"
            )
        u_birge = float(np.hypot(us * max(1.0, rb if np.isfinite(rb) else 1.0), usys))
        out[q] = PooledBudget(
            quantity=q,
            value=mean,
            u_statistical=us,
            u_systematic=usys,
            u=u,
            expanded=COVERAGE_FACTOR * u,
            k=COVERAGE_FACTOR,
            chi2=chi2,
            dof=dof,
            p_value=p,
            birge_ratio=rb,
            consistent=consistent,
            u_birge=u_birge,
            labels=[r.label for r in results],
            weights=[float(v) for v in wn],
            contributions=contrib,
            notes=notes,
        )
    return out


def joint_fit(results: Sequence[IdentificationResult], *, exact: bool = False) -> JointResult:
    """Fit all tests' α histories with shared Cmα and Cmq (+Cmα̇).

    Parameters
    ----------
    results : sequence of IdentificationResult
        Per-test results (their planar fits give the data, window and start values).
    exact : bool
        Use ω0² = B² + A² (else the paper's B² = ω0²).

    Returns
    -------
    JointResult
    """
    if len(results) < 1:
        msg = "the joint fit needs at least one test"
        raise IdentificationError(msg)
    fits = [r.fits["planar"] for r in results]
    k_q = np.array([cm_q_scale(r.flow, r.reference) for r in results])
    k_a = np.array([cm_alpha_scale(r.flow, r.reference) for r in results])
    n_t = len(fits)
    taus = [f.t - f.t_ref_s for f in fits]
    ys = [f.y for f in fits]
    w = np.array([1.0 / max(f.residual_rms, 1e-300) for f in fits])
    cm_a0 = float(np.mean([r.estimates["cm_alpha"].value for r in results]))
    cm_q0 = float(np.mean([r.estimates["cm_q"].value for r in results]))
    x0 = np.concatenate(([cm_a0, cm_q0], *[f.theta[2:] for f in fits]))

    def per_test(x: NDArray, k: int) -> tuple[float, float, NDArray]:
        a = x[1] / k_q[k]
        om2 = -x[0] / k_a[k]
        b2 = om2 - (a * a if exact else 0.0)
        if b2 <= 0:
            b2 = 1e-12
        return a, float(np.sqrt(b2)), np.array([a, np.sqrt(b2), *x[2 + 3 * k : 5 + 3 * k]])

    def fun(x: NDArray) -> NDArray:
        parts = []
        for k in range(n_t):
            th = per_test(x, k)[2]
            parts.append(w[k] * (damped_sine(taus[k], th) - ys[k]))
        return np.concatenate(parts)

    def jac_blocks(x: NDArray) -> list[NDArray]:
        blocks = []
        for k in range(n_t):
            a, b, th = per_test(x, k)
            jk = damped_sine_jacobian(taus[k], th)  # by (A, B, c, s, α0)
            full = np.zeros((taus[k].size, x.size))
            db_dcma = -1.0 / (2.0 * b * k_a[k])
            db_da = -a / b if exact else 0.0
            full[:, 0] = jk[:, 1] * db_dcma
            full[:, 1] = (jk[:, 0] + jk[:, 1] * db_da) / k_q[k]
            full[:, 2 + 3 * k : 5 + 3 * k] = jk[:, 2:]
            blocks.append(w[k] * full)
        return blocks

    def jac(x: NDArray) -> NDArray:
        return np.concatenate(jac_blocks(x), axis=0)

    sol = least_squares(
        fun,
        x0,
        jac=jac,
        method="lm",
        x_scale="jac",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=2000,
    )
    if sol.status <= 0 or not np.all(np.isfinite(sol.x)):
        msg = f"joint fit did not converge ({sol.message})"
        raise FitConvergenceError(msg)
    x = sol.x
    blocks = jac_blocks(x)
    resid = [w[k] * (ys[k] - damped_sine(taus[k], per_test(x, k)[2])) for k in range(n_t)]
    method_cov = fits[0].cov_method
    h = sum(b.T @ b for b in blocks)
    h_inv = np.linalg.inv(h)
    middle = sum(
        coloured_bracket(b, r, method=method_cov, n_params=5)[0]
        for b, r in zip(blocks, resid, strict=True)
    )
    cov = h_inv @ middle @ h_inv
    n_all = sum(t.size for t in taus)
    s2 = float(sum(r @ r for r in resid)) / (n_all - x.size)
    cov_w = s2 * h_inv
    g_a = np.zeros(x.size)
    g_a[0] = 1.0
    g_q = np.zeros(x.size)
    g_q[1] = 1.0
    grads = {"cm_alpha": (float(x[0]), g_a), "cm_q": (float(x[1]), g_q)}
    shared = np.allclose(k_q, k_q[0], rtol=1e-12) and np.allclose(k_a, k_a[0], rtol=1e-12)
    if shared:
        a, b, _ = per_test(x, 0)
        ga = g_q / k_q[0]
        gb = -(g_a / k_a[0] + (2 * a * ga if exact else 0.0)) / (2 * b)
        grads.update(
            {
                "A_per_s": (a, ga),
                "B_rad_per_s": (b, gb),
                "frequency_hz": (b / (2 * np.pi), gb / (2 * np.pi)),
            }
        )
    estimates: dict[str, Estimate] = derived_estimates(grads, cov, cov_w)
    notes = []
    for r in results:
        pl = r.planarity
        if pl is not None and pl.get("planar_fit_adequate") is False:
            notes.append(
                f"{r.label}: the planar fit of α is inadequate (non-planar motion); "
                "its share of the joint fit is biased"
            )
    return JointResult(
        estimates=estimates,
        labels=[r.label for r in results],
        method={
            "model": "damped sine Eq 12 per test, Cmα and Cmq shared",
            "exact_relation": bool(exact),
            "weights": "1/residual variance of each test's own fit",
            "covariance": f"sandwich of per-test coloured-residual brackets ({method_cov})",
            "n_samples": int(n_all),
            "shared_conditions": bool(shared),
        },
        notes=notes,
    )


def table2(
    results: Sequence[IdentificationResult],
    pooled: dict[str, Pooled] | None = None,
    joint: JointResult | None = None,
    pooled_budget: dict[str, PooledBudget] | None = None,
) -> pd.DataFrame:
    """Per test, pooled and joint results in the shape of the paper's Table 2.

    Columns: for each of ``frequency_hz``, ``cm_alpha``, ``cm_q``, ``A_per_s``,
    ``B_rad_per_s`` the value, ``_sigma``, ``_ci95_low`` and ``_ci95_high``;
    plus ``cm_alpha_fft`` (the paper's FFT way) per test.  Index: the test
    labels, then ``"pooled"`` and ``"joint"`` when given.

    When the tests carry an uncertainty budget, also, for ``cm_alpha`` and
    ``cm_q``: ``_u_statistical``, ``_u_systematic``, ``_U`` (expanded, k = 2)
    per test; and with ``pooled_budget`` (:func:`pool_budget`) a row
    ``"pooled (budget)"`` with those and ``_birge_ratio``, ``_chi2_p`` and
    ``_consistent``, the verdict of the tests' agreement.
    """
    rows = {}
    order = ("frequency_hz", "cm_alpha", "cm_q", "A_per_s", "B_rad_per_s")

    def row(src: Mapping[str, Estimate | Pooled]) -> dict[str, float]:
        out = {}
        for q in order:
            e = src.get(q)
            out[q] = np.nan if e is None else e.value
            out[f"{q}_sigma"] = np.nan if e is None else e.sigma
            out[f"{q}_ci95_low"] = np.nan if e is None else e.ci95[0]
            out[f"{q}_ci95_high"] = np.nan if e is None else e.ci95[1]
        return out

    def budget_cols(src: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for q in ("cm_alpha", "cm_q"):
            b = None if src is None else src[q]
            out[f"{q}_u_statistical"] = np.nan if b is None else b.u_statistical
            out[f"{q}_u_systematic"] = np.nan if b is None else b.u_systematic
            out[f"{q}_U"] = np.nan if b is None else b.expanded
        return out

    with_budget = any(r.budget is not None for r in results)
    for r in results:
        rows[r.label] = row(r.estimates) | {"cm_alpha_fft": r.cm_alpha_fft}
        if with_budget:
            rows[r.label] |= budget_cols(r.budget)
    if pooled is not None:
        rows["pooled"] = row(pooled) | {"cm_alpha_fft": np.nan}
    if joint is not None:
        rows["joint"] = row(joint.estimates) | {"cm_alpha_fft": np.nan}
    if pooled_budget is not None:
        pb: dict[str, Any] = {"cm_alpha_fft": np.nan} | budget_cols(pooled_budget)
        for q in ("cm_alpha", "cm_q"):
            p = pooled_budget[q]
            pb[q] = p.value
            pb[f"{q}_birge_ratio"] = p.birge_ratio
            pb[f"{q}_chi2_p"] = p.p_value
            pb[f"{q}_consistent"] = p.consistent
        rows["pooled (budget)"] = pb
    df = pd.DataFrame.from_dict(rows, orient="index")
    df.index.name = "test"
    return df
