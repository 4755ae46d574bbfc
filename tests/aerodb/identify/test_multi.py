"""Several tests: pooled estimate, joint fit (against curve_fit), Table 2 from the printed f and A."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.stats import t as student_t

from aerodb.identify import AttitudeRecord, identify, joint_fit, pool, table2
from aerodb.identify.coefficients import ModelReference
from cfd_postproc.flow import FreeStream

from .conftest import IY, D, paper_ab

CMA_TRUE, CMQ_TRUE = -4.50, -37.2


@pytest.fixture(scope="module")
def three_tests():
    """Three tests with the same coefficients at three free streams, like Table 2.

    Made through conftest.paper_ab (Eqs 13/14 written in the tests), so what uses them
    is a closure test of pooling and joint fitting, or a comparison with a peer fit.
    """
    out = []
    rng = np.random.default_rng(42)
    fs = 5000
    for k, p in enumerate((51122.0, 49000.0, 53500.0)):
        flow = FreeStream.from_static(2.0, p, 166.7)
        a, b = paper_ab(CMA_TRUE, CMQ_TRUE, p=p)
        t = np.arange(int(0.3 * fs)) / fs
        sigma = (0.1, 0.05, 0.08)[k]
        y = 2.0 * np.exp(a * t) * np.sin(b * t + 0.2 * k) + 0.05 * k
        y = y + sigma * rng.standard_normal(t.size)
        rec = AttitudeRecord.from_arrays(t, y, source=f"test{k + 1}.csv")
        res = identify(rec, flow, ModelReference(D, IY), t_start_s=0.0, t_end_s=0.3, n_bootstrap=0)
        out.append((res, t, np.deg2rad(y), flow, sigma))
    return out


def test_pool_mean_scatter_interval(three_tests):
    results = [r for r, *_ in three_tests]
    pooled = pool(results)
    values = np.array([r["cm_alpha"].value for r in results])
    p = pooled["cm_alpha"]
    assert p.n == 3
    assert p.value == pytest.approx(values.mean())
    assert p.scatter == pytest.approx(np.std(values, ddof=1))
    half = student_t.ppf(0.975, 2) * np.std(values, ddof=1) / math.sqrt(3)
    assert p.ci95 == pytest.approx((values.mean() - half, values.mean() + half))
    assert p.sigma_within == pytest.approx(
        math.sqrt(np.mean([r["cm_alpha"].sigma ** 2 for r in results]))
    )
    single = pool(results[:1])["cm_q"]
    assert single.n == 1 and single.ci95 == results[0]["cm_q"].ci95


def test_joint_fit_matches_curve_fit_peer(three_tests):
    results = [r for r, *_ in three_tests]
    joint = joint_fit(results)
    # the peer: one curve_fit over the concatenated tests, Eqs 13-14 written out here
    ts = [t for _, t, *_ in three_tests]
    ys = [y for _, _, y, *_ in three_tests]
    flows = [f for *_, f, _ in three_tests]
    sig = [r.fits["planar"].residual_rms for r in results]
    s_ref = math.pi * D**2 / 4
    n = [t.size for t in ts]

    def model(_, cma, cmq, *amp):
        out = []
        for k, (t, fl) in enumerate(zip(ts, flows, strict=True)):
            a = fl.rho * s_ref * fl.velocity * D**2 * cmq / (4 * IY)
            b = math.sqrt(-fl.rho * s_ref * fl.velocity**2 * D * cma / (2 * IY))
            c, s, off = amp[3 * k : 3 * k + 3]
            out.append(np.exp(a * t) * (c * np.sin(b * t) + s * np.cos(b * t)) + off)
        return np.concatenate(out)

    p0 = [CMA_TRUE * 1.01, CMQ_TRUE * 0.97]
    for r in results:
        p0.extend(r.fits["planar"].theta[2:])
    sigma = np.concatenate([np.full(k, s) for k, s in zip(n, sig, strict=True)])
    popt, pcov = curve_fit(
        model, None, np.concatenate(ys), p0=p0, sigma=sigma, xtol=1e-14, ftol=1e-14, gtol=1e-14
    )
    assert joint["cm_alpha"].value == pytest.approx(popt[0], rel=1e-7)
    assert joint["cm_q"].value == pytest.approx(popt[1], rel=1e-6)
    # white-residual σ of the joint fit = curve_fit's (absolute_sigma=False)
    assert joint["cm_q"].sigma_white == pytest.approx(math.sqrt(pcov[1, 1]), rel=1e-3)
    # the truth is recovered and the joint fit is tighter than any single test
    assert abs(joint["cm_alpha"].value - CMA_TRUE) < 3 * joint["cm_alpha"].sigma
    assert abs(joint["cm_q"].value - CMQ_TRUE) < 3 * joint["cm_q"].sigma
    assert joint["cm_q"].sigma < min(r["cm_q"].sigma for r in results)
    assert "A_per_s" not in joint.estimates  # three free streams: no shared A


def test_closure_joint_fit_with_shared_conditions_gives_a_and_b(three_tests, paper_flow, paper_ref):
    """Closure test: records made with conftest.paper_ab's A and B come back as that A.

    It checks that the joint fit reports the shared A and B (and B² = ω0² − A²), not
    the equations, which both sides share.
    """
    a, b = paper_ab(CMA_TRUE, CMQ_TRUE)
    rng = np.random.default_rng(3)
    res = []
    for k in range(2):
        t = np.arange(1500) / 5000
        y = 2.0 * np.exp(a * t) * np.sin(b * t + k) + 0.1 * rng.standard_normal(t.size)
        res.append(
            identify(
                AttitudeRecord.from_arrays(t, y),
                paper_flow,
                paper_ref,
                t_start_s=0.0,
                n_bootstrap=0,
                label=f"#{k}",
            )
        )
    joint = joint_fit(res, exact=True)
    assert joint.method["shared_conditions"] is True
    assert joint["A_per_s"].value == pytest.approx(a, rel=0.02)
    # exact relation: B² = ω0² − A²
    om2 = -joint["cm_alpha"].value / (
        2 * IY / (paper_flow.rho * math.pi * D**2 / 4 * paper_flow.velocity**2 * D)
    )
    assert joint["B_rad_per_s"].value == pytest.approx(math.sqrt(om2 - joint["A_per_s"].value ** 2))


def test_table2_shape(three_tests):
    results = [r for r, *_ in three_tests]
    df = table2(results, pool(results), joint_fit(results))
    assert list(df.index) == ["test1", "test2", "test3", "pooled", "joint"]
    for q in ("frequency_hz", "cm_alpha", "cm_q"):
        for suffix in ("", "_sigma", "_ci95_low", "_ci95_high"):
            assert f"{q}{suffix}" in df.columns
    assert df.loc["test2", "cm_alpha"] == results[1]["cm_alpha"].value
    assert np.isnan(df.loc["joint", "frequency_hz"])


# The paper's Table 2 as printed (§4.4): frequency f [Hz], Cmα, Cmq (test #1 has none).
PRINTED = {"#1": (29.60, -4.52, None), "#2": (29.86, -4.55, -37.1), "#3": (29.53, -4.45, -37.3)}
# The damping A [1/s] each printed Cmq stands for on the CFD free stream, from
# reference-aero-data.md §1.3 (computed there by its own script, not by this package).
# The paper prints no usable A: its "A = 185 rad/s" is B = 2π·29.6 (see
# test_coefficients.py::test_paper_cm_q_and_a); #1 is given #2's damping.
A_NOTES = {"#1": -11.09, "#2": -11.09, "#3": -11.15}
# Half a unit of the printed digit (Cmα: 0.005; Cmq: 0.05), plus for Cmq the rounding
# of the notes' A (±0.005 1/s) times 37.1/11.09 = 3.35 s, the ratio printed in the notes.
TOL_CMA = 0.005
TOL_CMQ = 0.05 + 0.005 * 37.1 / 11.09


@pytest.fixture(scope="module")
def printed_table2(paper_flow, paper_ref):
    """Table 2 computed by our code from the printed B = 2πf and the notes' A.

    Each test is the motion of Eq 12 with the printed B and A (written out here),
    nearly noise-free, fitted by :func:`identify`, whose Eq 13/14 code turns the fitted
    A and B into Cmq and Cmα; :func:`table2` lays them out.  Nothing of Eq 13 or 14
    is written in the test, so the printed Cmα and Cmq are an independent check.
    """
    rows = []
    t = np.arange(8000) / 20000
    for k, (label, (f_hz, _, _)) in enumerate(PRINTED.items()):
        y = 2.0 * np.exp(A_NOTES[label] * t) * np.sin(2 * np.pi * f_hz * t + 0.3)
        y = y + 0.002 * np.random.default_rng(k).standard_normal(t.size)
        rec = AttitudeRecord.from_arrays(t, y)
        rows.append(identify(rec, paper_flow, paper_ref, n_bootstrap=0, label=label))
    return table2(rows)


@pytest.mark.parametrize(
    "label",
    [
        pytest.param(
            "#1",
            marks=pytest.mark.xfail(
                strict=True,
                reason="known discrepancy of the paper: 29.60 Hz gives Cmα = -4.47, it prints "
                "-4.52 (which needs 29.76 Hz); README 'The paper's Table 2', notes §1.3",
            ),
        ),
        "#2",
        "#3",
    ],
)
def test_table2_cm_alpha_from_the_printed_frequency(printed_table2, label):
    assert printed_table2.loc[label, "cm_alpha"] == pytest.approx(PRINTED[label][1], abs=TOL_CMA)


@pytest.mark.parametrize("label", list(PRINTED))
def test_table2_frequency_is_the_printed_one(printed_table2, label):
    assert printed_table2.loc[label, "frequency_hz"] == pytest.approx(PRINTED[label][0], abs=0.005)


def test_table2_test1_gives_what_the_notes_compute(printed_table2):
    # the discrepancy, pinned: our value is the notes' -4.471 (CFD basis), not -4.52
    assert printed_table2.loc["#1", "cm_alpha"] == pytest.approx(-4.471, abs=TOL_CMA)


@pytest.mark.parametrize("label", ["#2", "#3"])
def test_table2_cm_q_from_the_damping(printed_table2, label):
    assert printed_table2.loc[label, "cm_q"] == pytest.approx(PRINTED[label][2], abs=TOL_CMQ)
