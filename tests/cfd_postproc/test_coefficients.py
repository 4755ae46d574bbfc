"""Body-axis coefficients, sweep fits and moment transfer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cfd_postproc.coefficients import (
    BodyAxes,
    ReferenceValues,
    body_coefficients,
    fit_sweep,
    transfer_cm,
)
from cfd_postproc.errors import InsufficientDataError, ReferenceValueError
from cfd_postproc.flow import FreeStream
from cfd_postproc.integrate import Loads

D = 0.04
S = math.pi * D**2 / 4


def _loads(force, moment, point=(0, 0, 0)):
    return Loads(np.asarray(force, float), np.asarray(moment, float), np.asarray(point, float),
                 1.0, 1)


def test_signs_for_the_default_axes():
    # nose towards -x, up +z: a drag-like force +x, an upward force +z, a nose-up moment +y
    q = 1000.0
    ref = ReferenceValues(D)
    c = body_coefficients(_loads([2.0, 0.5, 3.0], [0.1, 0.2, 0.3]), q_pa=q, reference=ref)
    assert c.cx == pytest.approx(2.0 / (q * S))
    assert c.cn == pytest.approx(3.0 / (q * S))
    assert c.cy == pytest.approx(0.5 / (q * S))  # nose x up = (-x) x z = +y
    assert c.cm == pytest.approx(0.2 / (q * S * D))
    assert c.cl == pytest.approx(-0.1 / (q * S * D))
    assert c.cn_yaw == pytest.approx(-0.3 / (q * S * D))


def test_nose_up_moment_from_a_normal_force_ahead_of_the_reference():
    # normal force +z applied 0.1 m ahead (towards the nose, -x) of the reference point
    axes = BodyAxes()
    f = np.array([0.0, 0.0, 10.0])
    arm = np.array([-0.1, 0.0, 0.0])
    c = body_coefficients(_loads(f, np.cross(arm, f)), q_pa=500.0, reference=ReferenceValues(D),
                          axes=axes)
    assert c.cm > 0  # force ahead of the point pitches the nose up


def test_moment_is_transferred_to_the_reference_point():
    f = np.array([1.0, 0.0, 4.0])
    ld = _loads(f, [0.0, 0.0, 0.0], point=[0.0, 0.0, 0.0])
    ref = ReferenceValues(D, point_m=[0.105, 0.0, 0.0])
    c = body_coefficients(ld, q_pa=100.0, reference=ref)
    # M about (0.105,0,0) = (0 - 0.105 e_x) x F -> y-component 0.105 * F_z
    assert c.cm == pytest.approx(0.105 * 4.0 / (100.0 * S * D))


def test_wind_axes_from_body_axes():
    c = body_coefficients(_loads([1.0, 0, 2.0], [0, 0, 0]), q_pa=1.0 / S,
                          reference=ReferenceValues(D), alpha_rad=math.radians(10))
    a = math.radians(10)
    assert c.cd == pytest.approx(1.0 * math.cos(a) + 2.0 * math.sin(a))
    assert c.cl_lift == pytest.approx(2.0 * math.cos(a) - 1.0 * math.sin(a))
    with pytest.raises(ReferenceValueError, match="alpha"):
        _ = body_coefficients(_loads([1.0, 0, 2.0], [0, 0, 0]), q_pa=1.0,
                              reference=ReferenceValues(D)).cd


def test_rolled_axes_and_validation():
    axes = BodyAxes().rolled(math.pi / 2)
    np.testing.assert_allclose(axes.up, [0, 1, 0], atol=1e-15)  # +z about -x by +90°
    with pytest.raises(ReferenceValueError, match="perpendicular"):
        BodyAxes(nose=[1, 0, 0], up=[1, 1, 0])
    with pytest.raises(ReferenceValueError, match="non-zero"):
        BodyAxes(nose=[0, 0, 0])
    with pytest.raises(ReferenceValueError, match="reference area"):
        ReferenceValues(D, area_m2=0.0)
    with pytest.raises(ReferenceValueError, match="reference length"):
        ReferenceValues(-1.0)
    with pytest.raises(ReferenceValueError, match="dynamic pressure"):
        body_coefficients(_loads([1, 0, 0], [0, 0, 0]), q_pa=0.0, reference=ReferenceValues(D))


def test_sweep_recovers_known_slopes_and_transfer():
    # synthetic truth: CX = 0.5 + 2 a^2, CN = 7.06 a, Cm(base) = 14.24 a (Table 1, no cavity)
    q = FreeStream.from_static(2.0, 51122.0, 166.7).q
    base = np.array([0.24, 0.0, 0.0])  # base 6 calibres behind the nose at the origin
    ref = ReferenceValues(D, point_m=base)
    coefs, alphas = [], np.radians([0.0, 1.0, 2.0])
    for a in alphas:
        cx, cn, cm = 0.5 + 2 * a**2, 7.06 * a, 14.24 * a
        f = np.array([cx, 0.0, cn]) * q * S
        coefs.append(body_coefficients(_loads(f, [0, cm * q * S * D, 0], base), q_pa=q,
                                       reference=ref, alpha_rad=a))
    sw = fit_sweep(alphas, coefs, reference=ref)
    assert sw.cx0 == pytest.approx(0.5) and sw.cx0_method == "alpha=0 solution"
    assert sw.cn_alpha == pytest.approx(7.06) and sw.cm_alpha == pytest.approx(14.24)
    assert sw.cn_fit.slope_stderr == pytest.approx(0.0, abs=1e-9)
    # the paper's CG 2.625 calibres ahead of the base: Cm_cg = 14.24 - 7.06 * 2.625 = -4.2925
    cg = base + np.array([-2.625 * D, 0, 0])
    assert sw.cm_alpha_about(cg) == pytest.approx(14.24 - 7.06 * 2.625)
    assert transfer_cm(14.24, 7.06, 0.0, 2.625 * D, D) == pytest.approx(-4.2925)


def test_sweep_fit_statistics_against_numpy_polyfit():
    rng = np.random.default_rng(3)
    alphas = np.radians([-2.0, -1.0, 0.0, 1.0, 2.0])
    cn = 7.0 * alphas + 1e-3 * rng.standard_normal(5)
    ref = ReferenceValues(D)
    coefs = [body_coefficients(_loads([0.5 * 100 * S, 0, c * 100 * S], [0, 0, 0]), q_pa=100.0,
                               reference=ref) for c in cn]
    sw = fit_sweep(alphas, coefs, reference=ref)
    (slope, icpt), cov = np.polyfit(alphas, cn, 1, cov="unscaled")
    resid = cn - (slope * alphas + icpt)
    s2 = resid @ resid / 3
    assert sw.cn_alpha == pytest.approx(slope, rel=1e-12)
    assert sw.cn_fit.slope_stderr == pytest.approx(math.sqrt(s2 * cov[0, 0]), rel=1e-10)


def test_sweep_without_zero_angle_fits_cx0():
    ref = ReferenceValues(D)
    alphas = np.radians([1.0, 2.0, 3.0])
    coefs = [body_coefficients(_loads([(0.4 + 3 * a * a) * S, 0, 6 * a * S], [0, 0, 0]),
                               q_pa=1.0, reference=ref) for a in alphas]
    sw = fit_sweep(alphas, coefs, reference=ref)
    assert sw.cx0 == pytest.approx(0.4) and "fit" in sw.cx0_method


def test_sweep_needs_two_angles_and_one_reference_point():
    ref = ReferenceValues(D)
    c = body_coefficients(_loads([1, 0, 0], [0, 0, 0]), q_pa=1.0, reference=ref)
    with pytest.raises(InsufficientDataError, match="at least 2"):
        fit_sweep([0.0], [c], reference=ref)
    with pytest.raises(InsufficientDataError, match="distinct"):
        fit_sweep([0.0, 0.0], [c, c], reference=ref)
    other = ReferenceValues(D, point_m=[1, 0, 0])
    with pytest.raises(ReferenceValueError, match="same point"):
        fit_sweep([0.0, 0.1], [c, c], reference=other)
