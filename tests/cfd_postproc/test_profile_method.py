"""The profile method against a closed-form surface integral, and its known bias."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cfd_postproc.coefficients import BodyAxes, ReferenceValues, body_coefficients
from cfd_postproc.errors import ProfileError
from cfd_postproc.integrate import integrate_pressure
from cfd_postproc.profile_method import (
    ASSUMPTIONS,
    Disc,
    Strip,
    profile_coefficients,
    strip_from_profiles,
)
from cfd_postproc.profiles import inclination_plane_profiles
from cfd_postproc.surface import Profile

from .bodies import cone_cylinder_meridian, revolved_surface

D = 0.04
R = D / 2
LC, L = 0.057, 0.24  # 10° cone... ~2.85 d long, body 6 d
P_INF, Q = 51122.0, 143141.6
X_REF = 0.135  # reference point aft of the nose [m]
AXES = BodyAxes(nose=[-1, 0, 0], up=[0, 0, 1])
REF = ReferenceValues(D, point_m=[X_REF, 0, 0])


# the field: p = p∞ + q (f(x) + g(x) z [+ h(x) cos 2φ] [+ k(x) sin 2φ]) on the wall
def f(x):
    return 0.35 - 1.2 * x / L + 0.8 * (x / L) ** 2


def g(x):
    return 6.0 - 9.0 * x / L  # 1/m: g z is a cos φ term of amplitude g r


def h(x):
    return 0.05 + 0.1 * x / L


def radius(x):
    return np.where(x < LC, R * x / LC, R)


def field(points, *, harm2=None):
    x, y, z = points.T
    p = P_INF + Q * (f(x) + g(x) * z)
    rho2 = y * y + z * z
    with np.errstate(invalid="ignore", divide="ignore"):
        if harm2 == "cos":
            p = p + Q * np.where(x < L - 1e-12, h(x) * (z * z - y * y) / rho2, 0.0)
        elif harm2 == "sin":
            p = p + Q * np.where(x < L - 1e-12, h(x) * 2 * y * z / rho2, 0.0)
    return p


def exact_coefficients(harm2=None):
    """∮ (p − p∞) S dA on the smooth body by 2-D Gauss/trapezoid quadrature (independent)."""
    n_phi = 64
    phi = 2 * np.pi * (np.arange(n_phi) + 0.5) / n_phi
    gx, gw = np.polynomial.legendre.leggauss(40)
    F = np.zeros(3)
    M = np.zeros(3)
    ref = np.array([X_REF, 0, 0])
    for a, b in ((0.0, LC), (LC, L)):
        x = 0.5 * (a + b) + 0.5 * (b - a) * gx
        w = 0.5 * (b - a) * gw
        r = radius(x)
        drdx = np.where(x < LC, R / LC, 0.0)
        X, PH = np.meshgrid(x, phi, indexing="ij")
        rr = np.repeat(r[:, None], n_phi, 1)
        pts = np.stack([X, rr * np.sin(PH), rr * np.cos(PH)], -1)  # φ from +z (upper)
        # into-the-body area vector per (dx dφ): -(outward normal) * r * sqrt(1 + r'^2) ds...
        # outward n dA = (-r', sin φ, cos φ) r dx dφ
        n_out = np.stack([-np.repeat(drdx[:, None], n_phi, 1), np.sin(PH), np.cos(PH)], -1)
        dA = rr * (w[:, None] * (2 * np.pi / n_phi))
        dp = field(pts.reshape(-1, 3), harm2=harm2).reshape(X.shape) - P_INF
        f_el = -(dp * dA)[..., None] * n_out
        F += f_el.sum((0, 1))
        M += np.cross(pts - ref, f_el).sum((0, 1))
    # base disc at x = L, outward normal +x
    rho = 0.5 * R + 0.5 * R * gx
    wr = 0.5 * R * gw
    RH, PH = np.meshgrid(rho, phi, indexing="ij")
    pts = np.stack([np.full_like(RH, L), RH * np.sin(PH), RH * np.cos(PH)], -1)
    dA = RH * wr[:, None] * (2 * np.pi / n_phi)
    dp = field(pts.reshape(-1, 3), harm2=harm2).reshape(RH.shape) - P_INF
    f_el = -(dp * dA)[..., None] * np.array([1.0, 0, 0])
    F += f_el.sum((0, 1))
    M += np.cross(pts - ref, f_el).sum((0, 1))
    s = math.pi * D * D / 4
    return F[0] / (Q * s), F[2] / (Q * s), M[1] / (Q * s * D)


def analytic_profiles(n, harm2=None):
    """Upper/lower profiles sampled at n stations per segment, with the exact radius."""
    x = np.union1d(np.linspace(1e-9, LC, n + 1), np.linspace(LC, L, 3 * n + 1))
    r = radius(x)
    up = np.column_stack([x, 0 * x, r])
    lo = np.column_stack([x, 0 * x, -r])
    # φ = 0 and π are not representative of the sin 2φ term: it vanishes there
    pu, pl = field(up, harm2=harm2), field(lo, harm2=harm2)
    return (Profile(x, pu, "upper", "wall", "axial", radius=r),
            Profile(x, pl, "lower", "wall", "axial", radius=r))


def base_disc(n, harm2=None):
    eta = np.linspace(-R, R, 2 * n + 1)
    pts = np.column_stack([np.full_like(eta, L), 0 * eta, eta])
    prof = Profile(eta, field(pts, harm2=harm2), "base", "base", "radial")
    return Disc(0.0, R, profile=prof, x_m=L)


def profile_estimate(n, harm2=None):
    up, lo = analytic_profiles(n, harm2)
    res = profile_coefficients([Strip(up, lo, label="wall")], [base_disc(n, harm2)], q_pa=Q,
                               reference=REF, axes=AXES, p_ref=P_INF)
    return res.cx, res.cn, res.cm


def surface_estimate(n, harm2=None):
    x, r = cone_cylinder_meridian(R, LC, L, n, 3 * n, max(1, n // 2))
    s = revolved_surface(x, r, 4 * n, pressure=lambda p: field(p, harm2=harm2))
    res = integrate_pressure(s, p_ref=P_INF, ref_point=REF.point_m)
    c = body_coefficients(res.total, q_pa=Q, reference=REF, axes=AXES)
    return c.cx, c.cn, c.cm


def _order(estimate, exact, ns):
    errs = np.array([np.abs(np.array(estimate(n)) - exact) for n in ns])
    h = 1.0 / np.asarray(ns, float)
    return [np.polyfit(np.log(h), np.log(errs[:, k]), 1)[0] for k in range(3)], errs


def test_exact_field_has_the_expected_signs():
    cx, cn, cm = exact_coefficients()
    assert cn < 0  # g > 0 on the front: higher pressure on the upper side pushes down
    assert np.isfinite(cx) and np.isfinite(cm)


@pytest.mark.parametrize("method", ["profile", "surface"])
def test_both_methods_converge_to_the_closed_form_at_second_order(method):
    exact = np.array(exact_coefficients())
    est = profile_estimate if method == "profile" else surface_estimate
    ns = (4, 8, 16, 32)
    orders, errs = _order(est, exact, ns)
    for k, name in enumerate(("CX", "CN", "Cm")):
        assert errs[-1, k] < 2e-3 * max(1.0, abs(exact[k])), (name, errs[:, k])
        if errs[0, k] > 1e-12:
            assert 1.7 < orders[k] < 2.6, (method, name, orders[k], errs[:, k])


def test_cos2phi_term_gives_exactly_the_predicted_profile_bias():
    n = 16
    base_cx, base_cn, base_cm = profile_estimate(n)
    cx, cn, cm = profile_estimate(n, harm2="cos")
    # closed form: the profiles see p̄ + q h(x): ΔCX = ∫ 2π r h r' dx / S on the cone
    # (h linear, r linear there: Gauss-Legendre on the same stations is exact, so the
    # prediction must hold to round-off)
    gx, gw = np.polynomial.legendre.leggauss(10)
    xx = 0.5 * LC * (gx + 1)
    bias = (2 * np.pi * radius(xx) * h(xx) * (R / LC) * 0.5 * LC * gw).sum() / (np.pi * D * D / 4)
    assert cx - base_cx == pytest.approx(bias, rel=1e-9)
    assert cn == pytest.approx(base_cn, abs=1e-12) and cm == pytest.approx(base_cm, abs=1e-12)
    # the true surface integral of a cos 2φ term is zero: the surface integration stays exact
    e0, e2 = np.array(exact_coefficients()), np.array(exact_coefficients("cos"))
    np.testing.assert_allclose(e2, e0, atol=1e-12)
    s0, s2 = np.array(surface_estimate(16)), np.array(surface_estimate(16, "cos"))
    np.testing.assert_allclose(s2, s0, atol=1e-9)


def test_sin2phi_term_is_invisible_to_both_methods():
    np.testing.assert_allclose(profile_estimate(8, "sin"), profile_estimate(8), atol=1e-12)
    np.testing.assert_allclose(surface_estimate(8, "sin"), surface_estimate(8), atol=1e-9)


def test_profiles_cut_from_the_surface_feed_the_profile_method():
    n = 24
    x, r = cone_cylinder_meridian(R, LC, L, n, 3 * n, n // 2)
    nseg = len(x) - 1
    patch = [0] * (nseg - n // 2) + [1] * (n // 2)
    s = revolved_surface(x, r, 4 * n + 1, pressure=field, location="point",
                         patch_of_segment=patch, patch_names=("wall", "base"))
    profs = inclination_plane_profiles(s, axes=AXES)
    strip = strip_from_profiles(profs, "wall")
    base = [p for p in profs if p.label == "base" and p.side == "base"][0]
    res = profile_coefficients([strip], [Disc(0.0, R, profile=base)], q_pa=Q, reference=REF,
                               axes=AXES, p_ref=P_INF)
    exact = exact_coefficients()
    assert res.cn == pytest.approx(exact[1], rel=5e-3)
    assert res.cm == pytest.approx(exact[2], rel=5e-3)
    assert res.cx == pytest.approx(exact[0], rel=5e-3)
    assert res.assumptions == ASSUMPTIONS and "cos(phi)" in res.assumptions[0]
    assert set(res.parts) == {"wall", "base"}


def test_uniform_base_pressure_and_inner_strip_signs():
    # a cylinder stretch alone: no axial force; an inner wall reverses the normal force
    x = np.linspace(0.1, 0.2, 5)
    up = Profile(x, np.full(5, 2e4), "upper", "c", "axial", radius=np.full(5, R))
    lo = Profile(x, np.full(5, 3e4), "lower", "c", "axial", radius=np.full(5, R))
    outer = profile_coefficients([Strip(up, lo)], q_pa=Q, reference=REF, axes=AXES)
    inner = profile_coefficients([Strip(up, lo, inner=True)], q_pa=Q, reference=REF, axes=AXES)
    s = math.pi * D * D / 4
    assert outer.cn == pytest.approx(0.5 * math.pi * R * 1e4 * 0.1 / (Q * s))
    assert inner.cn == pytest.approx(-outer.cn) and outer.cx == 0.0
    disc = profile_coefficients([], [Disc(0.005, R, pressure_pa=P_INF - 1e4)], q_pa=Q,
                                reference=REF, axes=AXES, p_ref=P_INF)
    assert disc.cx == pytest.approx(math.pi * (R**2 - 0.005**2) * 1e4 / (Q * s))


def test_bad_profiles_raise():
    x = np.linspace(0, 0.1, 5)
    up = Profile(x, np.ones(5), "upper", "a", "axial", radius=np.full(5, R))
    far = Profile(x + 1.0, np.ones(5), "lower", "a", "axial", radius=np.full(5, R))
    with pytest.raises(ProfileError, match="do not overlap"):
        profile_coefficients([Strip(up, far)], q_pa=Q, reference=REF)
    bumpy = Profile(np.array([0, 0.05, 0.04, 0.1]), np.ones(4), "lower", "a", "axial",
                    radius=np.full(4, R))
    with pytest.raises(ProfileError, match="not strictly increasing"):
        profile_coefficients([Strip(up, bumpy)], q_pa=Q, reference=REF)
    with pytest.raises(ProfileError, match="no lower"):
        strip_from_profiles([up], "a")
    bare = Profile(x, np.ones(5), "lower", "a", "axial")
    with pytest.raises(ProfileError, match="no radius"):
        profile_coefficients([Strip(Profile(x, np.ones(5), "upper"), bare)], q_pa=Q,
                             reference=REF)
    with pytest.raises(ProfileError, match="either a radial profile"):
        profile_coefficients([], [Disc(0, R)], q_pa=Q, reference=REF)


def test_estimate_and_comparison_per_patch_with_a_fin_left_out():
    from cfd_postproc.profile_method import NOT_CAPTURED, compare_methods, estimate_from_profiles

    n = 16
    x, r = cone_cylinder_meridian(R, LC, L, n, 3 * n, n // 2)
    nseg = len(x) - 1
    patch = [0] * n + [1] * (3 * n) + [2] * (n // 2)
    s = revolved_surface(x, r, 4 * n + 1, pressure=field, location="point",
                         patch_of_segment=patch, patch_names=("nose", "body", "base"))
    assert nseg == len(patch)
    profs = inclination_plane_profiles(s, axes=AXES)
    est = estimate_from_profiles(profs, q_pa=Q, reference=REF, axes=AXES, p_ref=P_INF,
                                 excluded_patches=["body"])  # pretend the body were a fin
    assert set(est.parts) == {"nose", "base (disc)"}
    res = integrate_pressure(s, p_ref=P_INF, ref_point=REF.point_m)
    per = {k: body_coefficients(v, q_pa=Q, reference=REF, axes=AXES)
           for k, v in res.patches.items()}
    table = compare_methods(per, est)
    assert table.loc["body", "note"] == NOT_CAPTURED
    assert table.loc["body", "CN_diff"] == pytest.approx(-per["body"].cn)
    assert table.loc["nose", "CN_profile"] == pytest.approx(per["nose"].cn, rel=2e-2)
    assert table.loc["total", "CN_surface"] == pytest.approx(
        body_coefficients(res.total, q_pa=Q, reference=REF, axes=AXES).cn)


def test_disc_is_capped_at_the_wall_radius():
    from cfd_postproc.profile_method import estimate_from_profiles

    # a cylinder stretch ending 1 d before the base, and a base line that runs out along a
    # fin to twice the body radius: the disc of revolution is the body's, radius R
    x = np.linspace(0.1, 0.2, 6)
    up = Profile(x, np.full(6, P_INF), "upper", "body", "axial", radius=np.full(6, R),
                 points=np.column_stack([x, 0 * x, np.full(6, R)]))
    lo = Profile(x, np.full(6, P_INF), "lower", "body", "axial", radius=np.full(6, R),
                 points=np.column_stack([x, 0 * x, np.full(6, -R)]))
    eta = np.linspace(-2 * R, 2 * R, 41)
    base = Profile(eta, np.full(41, P_INF - 1e4), "base", "base", "radial",
                   points=np.column_stack([np.full(41, L), 0 * eta, eta]))
    est = estimate_from_profiles([up, lo, base], q_pa=Q, reference=REF, axes=AXES, p_ref=P_INF)
    s = math.pi * D * D / 4
    assert est.parts["base (disc)"][0] == pytest.approx(math.pi * R**2 * 1e4 / (Q * s), rel=1e-9)


def test_disc_radii_equal_to_sampling_tolerance_are_a_disc_of_no_area():
    """Radii from sampled single-precision geometry that agree to 1e-5 are one radius (issue
    19: 0.014000032 and 0.0139999979 gave a user error); a real inversion is still refused."""
    from cfd_postproc.errors import ReferenceValueError

    s = math.pi * D * D / 4
    ring = Disc(0.014000032332794178, 0.013999997865494107, pressure_pa=P_INF - 1e4)
    res = profile_coefficients([], [ring], q_pa=Q, reference=REF, axes=AXES, p_ref=P_INF)
    assert res.cx == 0.0
    thin = Disc(0.014, 0.0141, pressure_pa=P_INF - 1e4)  # 0.7 %: a real annulus
    res = profile_coefficients([], [thin], q_pa=Q, reference=REF, axes=AXES, p_ref=P_INF)
    assert res.cx == pytest.approx(math.pi * (0.0141**2 - 0.014**2) * 1e4 / (Q * s))
    with pytest.raises(ReferenceValueError, match="inner < outer"):
        profile_coefficients([], [Disc(0.015, 0.014, pressure_pa=P_INF)], q_pa=Q,
                             reference=REF, axes=AXES, p_ref=P_INF)
