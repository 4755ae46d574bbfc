"""Tests that kill mutants which survived the first mutation run (reports/mutation/).

Every expected number is worked out by hand in the comments, from textbook
closed forms (least squares: slope = Sxy/Sxx, se² = s²/Sxx, s² = SSE/dof), on
data small enough to check with pencil and paper; none calls the code under test
to make its expectation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cfd_postproc.coefficients import (
    BodyAxes,
    BodyCoefficients,
    ReferenceValues,
    axial_station,
    fit_sweep,
)
from cfd_postproc.errors import CaseFileError, InsufficientDataError
from cfd_postproc.flow import FreeStream


def _coefficients(cx, cn, cm, point=(0.0, 0.0, 0.0)):
    return [
        BodyCoefficients(x, 0.0, n, 0.0, m, 0.0, None, 1.0, point)
        for x, n, m in zip(cx, cn, cm, strict=True)
    ]


REF = ReferenceValues(length_m=1.0, point_m=(0.0, 0.0, 0.0))

# α = 0, 1, 2 (rad; the fit does not care), CN = 0, 2, 1, Cm = 1, 0, 0.
# CN: x̄ = 1, ȳ = 1, Sxx = 2, Sxy = (-1)(-1) + 0 + (1)(0) = 1 -> slope 0.5, intercept 0.5,
#     residuals -0.5, 1, -0.5; SSE = 1.5, dof 1, s² = 1.5; se(slope) = √(1.5/2) = √0.75,
#     se(intercept) = √(s² (1/n + x̄²/Sxx)) = √(1.5 · 5/6) = √1.25.
# Cm: ȳ = 1/3, Sxy = (-1)(2/3) + 0 + (1)(-1/3) = -1 -> slope -0.5.
ALPHA = [0.0, 1.0, 2.0]
CN = [0.0, 2.0, 1.0]
CM = [1.0, 0.0, 0.0]


def test_straight_line_fit_with_intercept_by_hand():
    sweep = fit_sweep(ALPHA, _coefficients([0.3, 0.4, 0.5], CN, CM), reference=REF)
    fit = sweep.cn_fit
    assert (fit.slope, fit.intercept) == pytest.approx((0.5, 0.5), abs=1e-12)
    assert fit.slope_stderr == pytest.approx(math.sqrt(0.75), rel=1e-12)
    assert fit.intercept_stderr == pytest.approx(math.sqrt(1.25), rel=1e-12)
    np.testing.assert_allclose(fit.residuals, [-0.5, 1.0, -0.5], atol=1e-12)
    assert (fit.n, fit.dof, fit.through_origin) == (3, 1, False)
    assert sweep.cm_alpha == pytest.approx(-0.5, abs=1e-12)
    # the α = 0 solution gives CX0 directly
    assert (sweep.cx0, sweep.cx0_method) == (0.3, "alpha=0 solution")


def test_straight_line_fit_through_the_origin_by_hand():
    # CN through 0: slope = Σxy/Σx² = (0 + 2 + 2)/5 = 0.8, residuals 0, 1.2, -0.6,
    # SSE = 1.8, dof = 2, s² = 0.9, se = √(0.9/5) = √0.18
    sweep = fit_sweep(ALPHA, _coefficients([0.3] * 3, CN, CM), reference=REF, through_origin=True)
    fit = sweep.cn_fit
    assert fit.slope == pytest.approx(0.8, abs=1e-12)
    assert fit.intercept == 0.0 and fit.intercept_stderr is None
    assert fit.slope_stderr == pytest.approx(math.sqrt(0.18), rel=1e-12)
    np.testing.assert_allclose(fit.residuals, [0.0, 1.2, -0.6], atol=1e-12)
    assert (fit.n, fit.dof, fit.through_origin) == (3, 2, True)


def test_two_angles_fit_exactly_with_no_standard_error():
    # two points and an intercept: dof 0, the line passes through both, no error estimate
    sweep = fit_sweep([0.0, 0.5], _coefficients([0.3, 0.3], [0.0, 1.0], [0.0, -2.0]), reference=REF)
    assert sweep.cn_alpha == pytest.approx(2.0) and sweep.cm_alpha == pytest.approx(-4.0)
    assert sweep.cn_fit.slope_stderr is None and sweep.cn_fit.intercept_stderr is None
    assert sweep.cn_fit.dof == 0 and sweep.cn_fit.n == 2
    # through the origin the same two points leave one degree of freedom:
    # slope = (0 + 0.5)/0.25 = 2, residuals 0 and 0 -> se 0
    st = fit_sweep([0.0, 0.5], _coefficients([0.3, 0.3], [0.0, 1.0], [0.0, -2.0]),
                   reference=REF, through_origin=True)  # fmt: skip
    assert st.cn_fit.dof == 1 and st.cn_fit.slope_stderr == pytest.approx(0.0, abs=1e-12)


def test_repeated_angle_is_not_enough_for_a_line():
    with pytest.raises(
        InsufficientDataError, match=r"at least 2 distinct angle\(s\) of attack, got 1"
    ):
        fit_sweep([0.1, 0.1], _coefficients([0.3, 0.3], [1.0, 1.1], [0.0, 0.0]), reference=REF)


def test_cx0_from_the_quadratic_fit_without_an_alpha_zero_solution():
    # CX = 0.5 + 0.1 α² exactly at α = 1, 2, 3: the intercept of CX against α² is 0.5
    a = np.array([1.0, 2.0, 3.0])
    sweep = fit_sweep(a, _coefficients(0.5 + 0.1 * a**2, a, -a), reference=REF)
    assert sweep.cx0 == pytest.approx(0.5, abs=1e-12)
    assert sweep.cx0_method == "fit CX = CX0 + k·α²"


def test_cm_alpha_and_its_stderr_about_another_point_by_hand():
    # nose = -x (default), so the point (-1, 0, 0) is 1 m forward: x_B - x_A = 1, d = 1,
    # Cm_B = Cm - CN = 1, -2, -1: x̄ = 1, ȳ = -2/3, Sxy = (-1)(5/3) + 0 + (1)(-1/3) = -2,
    # slope -1 (= -0.5 - 0.5, the slope transfer), intercept 1/3, fitted 1/3, -2/3, -5/3,
    # residuals 2/3, -4/3, 2/3; SSE = 24/9, dof 1, se = √((8/3)/2) = √(4/3).
    # The wrong sign (x_A - x_B) would give Cm_B = 1, 2, 1, slope 0 and se √(1/3).
    sweep = fit_sweep(ALPHA, _coefficients([0.3] * 3, CN, CM), reference=REF)
    assert sweep.cm_alpha_about((-1.0, 0.0, 0.0)) == pytest.approx(-1.0, abs=1e-12)
    assert sweep.cm_alpha_stderr_about((-1.0, 0.0, 0.0)) == pytest.approx(
        math.sqrt(4.0 / 3.0), rel=1e-12
    )
    # and through the origin the refit keeps the constraint: Cm_B = 1, -2, -1 through 0:
    # slope = (0 - 2 - 2)/5 = -0.8, residuals 1, -1.2, 0.6, SSE = 2.8, s² = 1.4, se = √0.28
    st = fit_sweep(ALPHA, _coefficients([0.3] * 3, CN, CM), reference=REF, through_origin=True)
    assert st.cm_alpha_stderr_about((-1.0, 0.0, 0.0)) == pytest.approx(math.sqrt(0.28), rel=1e-12)


def test_axial_station_is_measured_from_the_origin_along_the_nose():
    axes = BodyAxes(nose=(1.0, 0.0, 0.0), up=(0.0, 0.0, 1.0))
    # point 0.3 m, origin 0.1 m along +x: 0.2 m forward (a '+' would give 0.4)
    assert axial_station((0.3, 5.0, 0.0), axes, (0.1, 0.0, 0.0)) == pytest.approx(0.2)
    assert axial_station((0.3, 0.0, 0.0), BodyAxes(), (0.1, 0.0, 0.0)) == pytest.approx(-0.2)


# ------------------------------------------------------------------ flow.py survivors


def test_stagnation_free_stream_uses_its_gas_constant():
    # T = T0/(1 + 0.2·4) = 300/1.8, p = p0·1.8^-3.5; ρ = p/(R T) with R = 296.8 (nitrogen)
    fs = FreeStream.from_stagnation(mach=2.0, p0_pa=4e5, t0_k=300.0, gas_constant=296.8)
    t, p = 300.0 / 1.8, 4e5 * 1.8**-3.5
    assert fs.gas_constant == 296.8
    assert fs.rho == pytest.approx(p / (296.8 * t), rel=1e-12)


def test_from_mapping_stagnation_passes_the_gas_on():
    fs = FreeStream.from_mapping(
        {"mach": 2.0, "p0_pa": 4e5, "t0_k": 300.0, "gamma": 1.3, "gas_constant": 296.8}
    )
    # T0/T = 1 + 0.15·4 = 1.6 for γ = 1.3
    assert (fs.gamma, fs.gas_constant) == (1.3, 296.8)
    assert fs.t == pytest.approx(300.0 / 1.6, rel=1e-12)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        # each key alone decides the basis: t_k alone is a static table missing p_pa
        ({"mach": 2, "t_k": 170.0}, r"^\[flow\]: missing key 'p_pa'$"),
        ({"mach": 2, "p_pa": 5e4}, r"^\[flow\]: missing key 't_k'$"),
        ({"mach": 2, "p0_pa": 4e5}, r"^\[flow\]: missing key 't0_k'$"),
        ({"mach": 2, "t0_k": 300.0}, r"^\[flow\]: missing key 'p0_pa'$"),
        # several unknown keys are listed with ", "
        ({"mach": 2, "p_pa": 1, "t_k": 1, "a": 1, "b": 2}, r"unknown key\(s\) a, b; allowed"),
    ],
)
def test_from_mapping_decides_the_basis_from_any_of_its_keys(table, match):
    with pytest.raises(CaseFileError, match=match):
        FreeStream.from_mapping(table)
