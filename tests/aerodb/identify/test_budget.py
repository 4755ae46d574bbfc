"""The uncertainty budget of Cmα and Cmq (aerodb.identify.budget, issue 17).

Every expectation is derived here, independently of the module: Eqs 13–14 and
the flow relations are written out in :func:`own_model`, the sensitivities are
checked by central differences of that model, the effect of Iy is Eq 14
evaluated twice, and the pooled value and Birge ratio come from their closed
forms.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from aerodb.errors import ConfigError, IdentificationError
from aerodb.identify import (
    AttitudeRecord,
    InputUncertainty,
    ModelReference,
    UncertaintyInputs,
    identify,
    pool,
    pool_budget,
    table2,
    uncertainty_budget,
)
from aerodb.identify.case_io import read_miro_uncertainty
from cfd_postproc.flow import FreeStream

from .conftest import GAMMA, IY, R_GAS, D, damped

P, T, M = 51122.0, 166.7, 2.0
FS = 5000.0
CMA_TRUE, CMQ_TRUE, CNA_TRUE = -4.5, -37.0, 8.0

# Stated standard uncertainties like the bundled case's would be (Type B unless said).
STATED = {
    "iy_kg_m2": 2e-5,  # 2.2 % (pendulum)
    "d_m": 2e-5,
    "p_pa": 500.0,  # 1 %
    "t_k": 1.0,
    "mach": 0.01,
    "frame_rate_hz": 5.0,  # 1e-3 of 5 kHz: a badly known camera clock
    "cg_offset_m": 5e-4,
    "cn_alpha_per_rad": 0.5,
}


def stated_inputs(**over: float) -> UncertaintyInputs:
    u = STATED | over
    items = []
    for key, val in u.items():
        value = {"cn_alpha_per_rad": CNA_TRUE, "frame_rate_hz": FS}.get(key)
        kind = "A" if key == "iy_kg_m2" else "B"
        items.append(InputUncertainty(key, value, val, kind, note="test"))
    return UncertaintyInputs(tuple(items))


def own_model(x: dict, *, basis: str = "static", area: float | None = None, exact=False):
    """Cmα about the centre of gravity and Cmq from Eqs 13–14, written out here.

    ρ = p/(R T), V = M √(γ R T); stagnation: T = T0/r, p = p0 r^(−γ/(γ−1)),
    r = 1 + (γ−1)M²/2.  B and A are scaled by the true over the nominal frame
    rate.  Cm_cg = Cm_pivot − CNα·Δx/d.
    """
    m = x["mach"]
    if basis == "stagnation":
        r = 1 + (GAMMA - 1) / 2 * m * m
        t = x["t0_k"] / r
        p = x["p0_pa"] * r ** (-GAMMA / (GAMMA - 1))
    else:
        p, t = x["p_pa"], x["t_k"]
    rho = p / (R_GAS * t)
    v = m * math.sqrt(GAMMA * R_GAS * t)
    d = x["d_m"]
    s = x["area_m2"] if area is not None else math.pi * d * d / 4
    lam = x["frame_rate_hz"] / FS
    a, b = lam * x["A_per_s"], lam * x["B_rad_per_s"]
    om2 = b * b + (a * a if exact else 0.0)
    cma = (
        -2 * x["iy_kg_m2"] * om2 / (rho * s * v * v * d)
        - x["cn_alpha_per_rad"] * x["cg_offset_m"] / d
    )
    cmq = 4 * x["iy_kg_m2"] * a / (rho * s * v * d * d)
    return cma, cmq


def truth_ab(cma_pivot: float, cmq: float, x: dict) -> tuple[float, float]:
    """A, B of Eqs 13–14 (paper form) at the true inputs ``x`` (static basis, S = πd²/4)."""
    rho = x["p_pa"] / (R_GAS * x["t_k"])
    v = x["mach"] * math.sqrt(GAMMA * R_GAS * x["t_k"])
    d = x["d_m"]
    s = math.pi * d * d / 4
    a = rho * s * v * d * d * cmq / (4 * x["iy_kg_m2"])
    b = math.sqrt(-rho * s * v * v * d * cma_pivot / (2 * x["iy_kg_m2"]))
    return a, b


def record(rng, x_true: dict, *, sigma_deg=0.1, duration=0.3, cg_true=0.0, cna_true=CNA_TRUE):
    """α(t) of a test whose true inputs are ``x_true``, times stamped at the nominal rate."""
    cma_pivot = CMA_TRUE + cna_true * cg_true / x_true["d_m"]
    a, b = truth_ab(cma_pivot, CMQ_TRUE, x_true)
    k = np.arange(int(round(FS * duration)))
    t_true = k / x_true["frame_rate_hz"]
    y = damped(t_true, a, b) + sigma_deg * rng.standard_normal(k.size)
    return AttitudeRecord.from_arrays(k / FS, y, source="synthetic.csv")


def fit(rec, **kw):
    """Identify over the whole 0.3 s record on the stated (nominal) conditions, no bootstrap."""
    return identify(
        rec,
        FreeStream.from_static(M, P, T),
        ModelReference(D, IY),
        t_start_s=0.0,
        t_end_s=0.3,
        n_bootstrap=0,
        **kw,
    )


NOMINAL = {"iy_kg_m2": IY, "d_m": D, "p_pa": P, "t_k": T, "mach": M, "frame_rate_hz": FS}


@pytest.fixture(scope="module")
def one_test():
    rng = np.random.default_rng(5)
    rec = record(rng, NOMINAL)
    flow = FreeStream.from_static(M, P, T)
    ref = ModelReference(D, IY)
    res = fit(rec, uncertainty=stated_inputs())
    return res, flow, ref


def test_iy_by_its_u_moves_the_coefficients_as_the_budget_says(one_test):
    res, _, _ = one_test
    b = res.estimates["B_rad_per_s"].value
    a = res.estimates["A_per_s"].value
    x = NOMINAL | {"A_per_s": a, "B_rad_per_s": b, "cg_offset_m": 0.0, "cn_alpha_per_rad": CNA_TRUE}
    u = STATED["iy_kg_m2"]
    up = own_model(x | {"iy_kg_m2": IY + u})
    down = own_model(x | {"iy_kg_m2": IY - u})
    row = res.budget.table.loc["iy_kg_m2"]
    assert row["contribution_cm_alpha"] == pytest.approx((up[0] - down[0]) / 2, rel=1e-9)
    assert row["contribution_cm_q"] == pytest.approx((up[1] - down[1]) / 2, rel=1e-9)
    assert row["type"] == "A" and row["part"] == "systematic"
    # the budget's value is the identified one (Δx = 0) ...
    assert res.budget["cm_alpha"].value == pytest.approx(res["cm_alpha"].value, rel=1e-12)
    assert res.budget["cm_q"].value == pytest.approx(res["cm_q"].value, rel=1e-12)
    # ... and its statistical part is the fit's own σ
    assert res.budget["cm_alpha"].u_statistical == pytest.approx(res["cm_alpha"].sigma, rel=1e-9)
    assert res.budget["cm_q"].u_statistical == pytest.approx(res["cm_q"].sigma, rel=1e-9)


def test_identified_values_do_not_change_with_a_budget(one_test):
    res, flow, ref = one_test
    rng = np.random.default_rng(5)
    plain = fit(
        record(rng, NOMINAL),
    )
    assert plain.budget is None and "budget" not in plain.to_dict()
    for q in ("cm_alpha", "cm_q", "A_per_s", "B_rad_per_s"):
        assert plain[q].value == res[q].value and plain[q].sigma == res[q].sigma
    doc = res.to_dict()["budget"]
    assert doc["coefficients"]["cm_alpha"]["k"] == 2.0
    assert {r["input"] for r in doc["table"]} >= {"iy_kg_m2", "A_per_s", "B_rad_per_s"}


def test_budget_table_adds_up(one_test):
    res, _, _ = one_test
    tab = res.budget.table
    for q in ("cm_alpha", "cm_q"):
        c = res.budget[q]
        sys_rows = tab[tab["part"] == "systematic"]
        assert c.u_systematic == pytest.approx(
            math.sqrt(float((sys_rows[f"contribution_{q}"] ** 2).sum())), rel=1e-12
        )
        assert c.u_linear == pytest.approx(math.hypot(c.u_statistical, c.u_systematic), rel=1e-12)
        assert float(tab[f"share_{q}"].sum()) == pytest.approx(1.0, abs=1e-9)
        assert c.expanded == pytest.approx(2 * c.u)


def quick_budget(items, *, flow=None, ref=None, cov=None, **kw):
    """The budget of A = −11 1/s, B = 187 rad/s on the paper's conditions."""
    return uncertainty_budget(
        a_per_s=-11.0,
        b_rad_per_s=187.0,
        cov_ab=np.zeros((2, 2)) if cov is None else cov,
        flow=flow or FreeStream.from_static(M, P, T),
        ref=ref or ModelReference(D, IY),
        inputs=UncertaintyInputs(tuple(items)),
        **kw,
    )


@pytest.mark.parametrize("basis", ["static", "stagnation"])
@pytest.mark.parametrize("area", [None, 1.3e-3])
@pytest.mark.parametrize("exact", [False, True])
def test_sensitivities_against_central_differences(basis, area, exact):
    if basis == "stagnation":
        flow = FreeStream.from_stagnation(M, 4.0e5, 300.0)
    else:
        flow = FreeStream.from_static(M, P, T)
    ref = ModelReference(D, IY, area)
    dx, cna = 1.0e-3, CNA_TRUE  # a nonzero offset, so that d and CNα have a say
    a, b = -11.0, 187.0
    inputs = UncertaintyInputs(
        (
            InputUncertainty("cg_offset_m", dx, 1e-4),
            InputUncertainty("cn_alpha_per_rad", cna, 0.5),
            InputUncertainty("frame_rate_hz", FS, 1.0),
        )
    )
    bud = uncertainty_budget(
        a_per_s=a,
        b_rad_per_s=b,
        cov_ab=np.diag([0.01, 0.001]),
        flow=flow,
        ref=ref,
        inputs=inputs,
        exact=exact,
        n_draws=200,
    )
    x = {
        "iy_kg_m2": IY,
        "d_m": D,
        "mach": M,
        "frame_rate_hz": FS,
        "cg_offset_m": dx,
        "cn_alpha_per_rad": cna,
        "A_per_s": a,
        "B_rad_per_s": b,
    }
    if basis == "stagnation":
        x |= {"p0_pa": 4.0e5, "t0_k": 300.0}
    else:
        x |= {"p_pa": P, "t_k": T}
    if area is not None:
        x["area_m2"] = area
    value = own_model(x, basis=basis, area=area, exact=exact)
    assert bud["cm_alpha"].value == pytest.approx(value[0], rel=1e-9)
    assert bud["cm_q"].value == pytest.approx(value[1], rel=1e-9)
    for key, x0 in x.items():
        h = 1e-6 * abs(x0) if x0 else 1e-9
        up = own_model(x | {key: x0 + h}, basis=basis, area=area, exact=exact)
        down = own_model(x | {key: x0 - h}, basis=basis, area=area, exact=exact)
        for i, q in enumerate(("cm_alpha", "cm_q")):
            fd = (up[i] - down[i]) / (2 * h)
            scale = abs(value[i]) / max(abs(x0), 1e-9)
            assert bud.sensitivities[q][key] == pytest.approx(fd, rel=1e-6, abs=1e-7 * scale), (
                key,
                q,
            )


def test_linear_and_monte_carlo_agree_for_bundled_like_inputs(one_test):
    res, _, _ = one_test
    for q in ("cm_alpha", "cm_q"):
        c = res.budget[q]
        assert abs(c.u_mc - c.u_linear) < 0.10 * c.u_linear
        assert not c.flagged and c.method == "linear" and c.u == c.u_linear
        lo, hi = c.mc_interval95
        assert lo < c.value < hi


def test_monte_carlo_is_used_and_flagged_where_linear_is_poor():
    """d of ±25 %: Cmq ∝ d⁻⁴ is far from linear, and the linear u falls short."""
    bud = quick_budget([InputUncertainty("d_m", None, 0.01)], cov=np.diag([0.01, 0.001]))
    c = bud["cm_q"]
    assert c.flagged and c.method == "monte carlo" and c.u == c.u_mc
    assert c.u_mc > 1.1 * c.u_linear
    assert any("Monte Carlo value is used" in n for n in bud.notes)


def test_rectangular_input_has_the_same_linear_u_and_its_own_draws():
    normal = quick_budget([InputUncertainty("p_pa", None, 500.0)], n_draws=20000)
    rect = quick_budget(
        [InputUncertainty("p_pa", None, 500.0, distribution="rectangular")], n_draws=20000
    )
    assert rect["cm_alpha"].u_linear == normal["cm_alpha"].u_linear
    # Cmα ∝ 1/p: u/|Cmα| ≈ u(p)/p = 500/51122 for both distributions
    assert rect["cm_alpha"].u_mc / abs(rect["cm_alpha"].value) == pytest.approx(500 / P, rel=0.03)
    # the rectangular draws stay within ±√3 u
    lo, hi = rect["cm_alpha"].mc_interval95
    c0 = rect["cm_alpha"].value
    assert c0 * P / (P - math.sqrt(3) * 500) <= lo and hi <= c0 * P / (P + math.sqrt(3) * 500)


def test_coverage_of_the_expanded_interval():
    """200 synthetic tests, each with its true inputs drawn from the stated distributions.

    Per draw: Iy, d, p∞, T∞, M, the frame rate, the CG offset and CNα are drawn
    from N(stated value, u); the oscillation is made with those (Eqs 13–14
    written in :func:`truth_ab`, sampled at the true frame rate but stamped at
    the nominal one, pivot moment = CG moment + CNα·Δx/d) plus white noise of
    0.1°; it is identified with the stated values, and value ± U (k = 2) is
    checked against the truth (Cmα about the CG, Cmq).

    The nominal coverage is 95.4 %.  With 200 draws its binomial standard
    deviation is 1.5 %, so the acceptance's 93–97 % is only ±1σ: a calibrated
    interval would fail it one time in three.  This test accepts 90–99 %
    (−3.6σ/+2.4σ), which a calibrated interval passes with probability
    > 0.99; it fails an interval that leaves out an input (Iy alone takes it
    to about 80 % for Cmq).
    """
    rng = np.random.default_rng(2026)
    inputs = stated_inputs()
    n = 200
    hit = {"cm_alpha": 0, "cm_q": 0}
    for _ in range(n):
        x_true = {k: v + STATED[k] * rng.standard_normal() for k, v in NOMINAL.items()}
        cg = STATED["cg_offset_m"] * rng.standard_normal()
        cna = CNA_TRUE + STATED["cn_alpha_per_rad"] * rng.standard_normal()
        rec = record(rng, x_true, cg_true=cg, cna_true=cna)
        res = fit(
            rec,
            uncertainty=inputs,
            n_draws=500,
        )
        for q, truth in (("cm_alpha", CMA_TRUE), ("cm_q", CMQ_TRUE)):
            lo, hi = res.budget[q].interval
            hit[q] += lo <= truth <= hi
    for q in hit:
        assert 0.90 <= hit[q] / n <= 0.99, (q, hit[q] / n)


@pytest.fixture(scope="module")
def two_tests():
    """Two tests of one case: the same stated inputs, noise 0.1° and 0.05°."""
    rng = np.random.default_rng(11)
    out = []
    for k, sigma in enumerate((0.1, 0.05)):
        rec = record(rng, NOMINAL, sigma_deg=sigma)
        out.append(
            fit(
                rec,
                uncertainty=stated_inputs(),
                label=f"t{k}",
            )
        )
    return out


def test_pooled_systematic_part_enters_once(two_tests):
    pooled = pool_budget(two_tests)
    for q in ("cm_alpha", "cm_q"):
        p = pooled[q]
        b1, b2 = (r.budget[q] for r in two_tests)
        w1, w2 = 1 / b1.u_statistical**2, 1 / b2.u_statistical**2
        assert p.value == pytest.approx((w1 * b1.value + w2 * b2.value) / (w1 + w2), rel=1e-12)
        assert p.u_statistical == pytest.approx(1 / math.sqrt(w1 + w2), rel=1e-12)
        # the systematic part does not average out: it stays that of one test
        assert p.u_systematic >= min(b1.u_systematic, b2.u_systematic) * (1 - 1e-12)
        assert p.u_systematic == pytest.approx(b1.u_systematic, rel=0.01)
        assert p.u >= p.u_systematic
        assert p.u == pytest.approx(math.hypot(p.u_statistical, p.u_systematic))
        assert p.expanded == pytest.approx(2 * p.u)


def test_birge_ratio_and_chi2_of_two_tests(two_tests):
    pooled = pool_budget(two_tests)
    for q in ("cm_alpha", "cm_q"):
        b1, b2 = (r.budget[q] for r in two_tests)
        # two values: χ² = (x1 − x2)²/(u1² + u2²) on one degree of freedom
        chi2 = (b1.value - b2.value) ** 2 / (b1.u_statistical**2 + b2.u_statistical**2)
        p = pooled[q]
        assert p.chi2 == pytest.approx(chi2, rel=1e-9)
        assert p.dof == 1
        assert p.birge_ratio == pytest.approx(math.sqrt(chi2), rel=1e-9)
        assert p.p_value == pytest.approx(math.erfc(math.sqrt(chi2 / 2)), rel=1e-9)
        assert p.consistent is (p.p_value >= 0.05)


def test_birge_ratio_flags_tests_that_disagree(two_tests):
    """The second test shifted by 20 of its statistical σ: the verdict must say so."""
    import dataclasses

    r2 = two_tests[1]
    c = r2.budget["cm_alpha"]
    shifted = dataclasses.replace(c, value=c.value + 20 * c.u_statistical)
    bud = dataclasses.replace(
        r2.budget, coefficients=r2.budget.coefficients | {"cm_alpha": shifted}
    )
    r2b = dataclasses.replace(r2, budget=bud)
    p = pool_budget([two_tests[0], r2b])["cm_alpha"]
    assert p.consistent is False and p.birge_ratio > 5  # about 20/√5: the σ differ by 2
    assert p.u_birge > p.u
    assert any("do not agree" in n for n in p.notes)


def test_table2_with_the_budget_and_the_verdict(two_tests):
    pb = pool_budget(two_tests)
    df = table2(two_tests, pool(two_tests), None, pb)
    for r in two_tests:
        for q in ("cm_alpha", "cm_q"):
            assert df.loc[r.label, f"{q}_U"] == 2 * r.budget[q].u
            assert df.loc[r.label, q] == r[q].value
    row = df.loc["pooled (budget)"]
    assert row["cm_alpha"] == pb["cm_alpha"].value
    assert row["cm_q_birge_ratio"] == pb["cm_q"].birge_ratio
    assert row["cm_alpha_consistent"] == pb["cm_alpha"].consistent
    # without budgets, the columns of before
    assert "cm_alpha_U" not in table2([fit(record(np.random.default_rng(4), NOMINAL))]).columns


def test_pool_budget_needs_budgets(two_tests, one_test):
    res, flow, ref = one_test
    rng = np.random.default_rng(1)
    plain = fit(
        record(rng, NOMINAL),
    )
    with pytest.raises(IdentificationError, match="no uncertainty budget"):
        pool_budget([two_tests[0], plain])
    single = pool_budget(two_tests[:1])["cm_q"]
    assert single.consistent is None and single.dof == 0


def test_epicyclic_budget_statistical_part_is_the_fit_sigma():
    rng = np.random.default_rng(3)
    a, b = truth_ab(CMA_TRUE, CMQ_TRUE, NOMINAL)
    t = np.arange(1500) / FS
    alpha = damped(t, a, b) + 0.05 * rng.standard_normal(t.size)
    beta = damped(t, a, b, amp_deg=0.5, phase=1.2) + 0.05 * rng.standard_normal(t.size)
    rec = AttitudeRecord.from_arrays(t, alpha, beta, source="epi.csv")
    res = identify(
        rec,
        FreeStream.from_static(M, P, T),
        ModelReference(D, IY),
        model="epicyclic",
        t_start_s=0.0,
        t_end_s=0.3,
        n_bootstrap=0,
        uncertainty=UncertaintyInputs((InputUncertainty("iy_kg_m2", None, 2e-5),)),
    )
    for q in ("cm_alpha", "cm_q"):
        assert res.budget[q].u_statistical == pytest.approx(res[q].sigma, rel=1e-9)


# --- inputs: case table and validation --------------------------------------------------


def write_case(tmp_path, table: str):
    path = tmp_path / "case.toml"
    path.write_text(
        "[model]\nd_m = 0.04\niy_kg_m2 = 9.3e-4\n[flow]\nmach = 2.0\np_pa = 51122.0\n"
        f"t_k = 166.7\n[miro.uncertainty]\n{table}\n"
    )
    return path


def test_case_table_is_parsed(tmp_path):
    path = write_case(
        tmp_path,
        'iy_kg_m2 = { u = 2e-5, type = "A", note = "pendulum" }\n'
        "mach = 0.01\n"
        'cg_offset_m = { u = 5e-4, distribution = "rectangular" }\n'
        "cn_alpha_per_rad = { value = 8.0, u = 0.5 }\n",
    )
    inp = read_miro_uncertainty(path)
    assert inp["iy_kg_m2"] == InputUncertainty("iy_kg_m2", None, 2e-5, "A", "kg m²", "pendulum")
    assert inp["mach"].u == 0.01 and inp["mach"].kind == "B"
    assert inp["cg_offset_m"].distribution == "rectangular"
    assert inp["cn_alpha_per_rad"].value == 8.0
    with open(path, "rb") as fh:
        assert "uncertainty" in tomllib.load(fh)["miro"]


def test_case_without_table_gives_no_inputs(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text("[model]\nd_m = 0.04\niy_kg_m2 = 9.3e-4\n")
    assert len(read_miro_uncertainty(path)) == 0


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ("iyy = 2e-5", "unknown key 'iyy'"),
        ("iy_kg_m2 = { type = 'B' }", "iy_kg_m2: missing field 'u'"),
        ("iy_kg_m2 = { u = 2e-5, type = 'C' }", "iy_kg_m2.*type must be 'A' or 'B'"),
        ("iy_kg_m2 = { u = -1e-5 }", "iy_kg_m2.*u must be ≥ 0"),
        ("iy_kg_m2 = { u = 'big' }", "iy_kg_m2: u must be a number"),
        ("iy_kg_m2 = { u = 2e-5, value = 1e-3 }", "iy_kg_m2: give only u"),
        ("iy_kg_m2 = { u = 2e-5, sigma = 1 }", "iy_kg_m2: unknown field"),
        ("cn_alpha_per_rad = 0.5", "'cn_alpha_per_rad' needs a value"),
        ("mach = { u = 0.01, distribution = 'triangular' }", "mach.*distribution"),
    ],
)
def test_case_table_errors_name_the_key(tmp_path, table, match):
    with pytest.raises(ConfigError, match=match):
        read_miro_uncertainty(write_case(tmp_path, table))


@pytest.mark.parametrize(
    ("item", "match"),
    [
        (InputUncertainty("cg_offset_m", None, 5e-4), "'cg_offset_m' needs 'cn_alpha_per_rad'"),
        (InputUncertainty("p0_pa", None, 1e3), "'p0_pa'.*static basis"),
        (InputUncertainty("area_m2", None, 1e-6), "'area_m2'.*πd²/4"),
    ],
)
def test_inputs_that_do_not_fit_the_test_are_refused(item, match):
    with pytest.raises(ConfigError, match=match):
        quick_budget([item])


def test_undamped_test_still_has_a_cm_q_uncertainty():
    """A = 0 ± u(A): Cmq = 0 and u(Cmq) = 4 Iy u(A)/(ρ V S d²) (Eq 13), not NaN."""
    flow = FreeStream.from_static(M, P, T)
    bud = uncertainty_budget(
        a_per_s=0.0,
        b_rad_per_s=187.0,
        cov_ab=np.diag([0.04, 0.0]),
        flow=flow,
        ref=ModelReference(D, IY),
        inputs=UncertaintyInputs((InputUncertainty("iy_kg_m2", None, 2e-5),)),
    )
    rho = P / (R_GAS * T)
    v = M * math.sqrt(GAMMA * R_GAS * T)
    want = 4 * IY * 0.2 / (rho * math.pi * D**2 / 4 * v * D**2)
    assert bud["cm_q"].value == 0.0
    assert bud["cm_q"].u_statistical == pytest.approx(want, rel=1e-9)
