"""Inclination-plane profiles from surfaces and from exported lines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cfd_postproc.coefficients import BodyAxes
from cfd_postproc.errors import MissingConnectivityError, ProfileError
from cfd_postproc.flow import FreeStream
from cfd_postproc.profiles import (
    inclination_plane_profiles,
    normalised,
    split_upper_lower,
    to_axial,
)
from cfd_postproc.surface import Profile, Surface

from .bodies import cone_cylinder_meridian, revolved_surface

R, LC, L = 0.02, 0.057, 0.2
GRAD = np.array([-1500.0, 800.0, 2500.0])
P0 = 51122.0


def _body(location="point", n_theta=24, **kw):
    x, r = cone_cylinder_meridian(R, LC, L, 8, 20, 4)
    nseg = len(x) - 1
    patch = [0] * 8 + [1] * 20 + [2] * (nseg - 28)
    return revolved_surface(x, r, n_theta, pressure=lambda p: P0 + p @ GRAD, location=location,
                            patch_of_segment=patch, patch_names=("nose", "body", "base"), **kw)


def _axes():
    # the revolved bodies have the nose at x = 0 and the base at x = L: nose axis -x
    return BodyAxes(nose=[-1, 0, 0], up=[0, 0, 1])


@pytest.mark.parametrize("roll_deg", [0.0, 90.0, 37.0])
def test_point_pressure_profiles_are_exact_for_linear_pressure(roll_deg):
    s = _body("point", n_theta=23)  # odd count: the plane cuts faces, not only edges
    profs = inclination_plane_profiles(s, axes=_axes(), roll_rad=math.radians(roll_deg))
    up = _axes().rolled(math.radians(roll_deg)).up
    sides = {(p.label, p.side) for p in profs}
    assert {("nose", "upper"), ("nose", "lower"), ("body", "upper"), ("body", "lower"),
            ("base", "base")} <= sides
    normal = np.cross(_axes().rolled(math.radians(roll_deg)).nose, up)
    for p in profs:
        np.testing.assert_allclose(p.pressure, P0 + p.points @ GRAD, rtol=1e-12)
        np.testing.assert_allclose(p.points @ normal, 0.0, atol=1e-12)  # in the plane
        if p.side == "upper":  # the nose apex, on the axis, ends both generators
            assert (p.points @ up > -1e-15).all() and (p.points @ up > 0).sum() >= p.n - 1
        elif p.side == "lower":
            assert (p.points @ up < 1e-15).all() and (p.points @ up < 0).sum() >= p.n - 1
        if p.coordinate == "axial":
            np.testing.assert_allclose(p.x, p.points[:, 0])  # aft of the nose at x = 0
            assert np.all(np.diff(p.x) >= 0)
            if p.label == "body":  # the profile spans the patch from end to end
                assert p.x[0] == pytest.approx(LC) and p.x[-1] == pytest.approx(L)
        else:
            np.testing.assert_allclose(p.x, p.points @ up, atol=1e-15)
            np.testing.assert_allclose(p.points[:, 0], L, atol=1e-12)  # across the base


def test_cylinder_profile_radius_is_the_body_radius():
    s = _body("cell", n_theta=40)
    prof = [p for p in inclination_plane_profiles(s, axes=_axes())
            if p.label == "body" and p.side == "upper"][0]
    # chords of a 40-gon: the cut lies between R cos(pi/40) and R
    assert (prof.radius <= R + 1e-15).all() and (prof.radius >= R * math.cos(math.pi / 40)).all()
    assert prof.x.min() >= LC - 1e-12 and prof.x.max() <= L + 1e-12


def test_cell_profile_takes_the_cut_face_values():
    s = _body("cell", n_theta=23)
    profs = inclination_plane_profiles(s, axes=_axes(), patches=["body"])
    assert {p.side for p in profs} == {"upper", "lower"}
    vals = set(np.round(s.select_patches("body").pressure, 6))
    for p in profs:
        assert set(np.round(p.pressure, 6)) <= vals


def test_profiles_need_connectivity_and_a_cut():
    s = _body("cell")
    fv = Surface.from_face_vectors(s.face_centres, s.face_areas, s.pressure)
    with pytest.raises(MissingConnectivityError, match="sets"):
        inclination_plane_profiles(fv)
    far = BodyAxes(nose=[-1, 0, 0], up=[0, 0, 1])
    with pytest.raises(ProfileError, match="does not cut"):
        inclination_plane_profiles(s, axes=far, nose_m=[0, 1.0, 0])


def test_split_exported_line_into_upper_and_lower():
    x = np.linspace(0.06, 0.2, 15)
    pts = np.concatenate([np.column_stack([x, 0 * x, np.full(15, R)]),
                          np.column_stack([x[::-1], 0 * x, np.full(15, -R)])])
    p = np.concatenate([np.full(15, 5e4), np.full(15, 6e4)])
    mixed = Profile(np.arange(30.0), p, label="wallLine", coordinate="distance", points=pts)
    upper, lower = split_upper_lower(mixed, axes=_axes())
    assert upper.side == "upper" and lower.side == "lower"
    np.testing.assert_allclose(upper.x, x)
    np.testing.assert_allclose(lower.x, x)
    assert (upper.pressure == 5e4).all() and (lower.pressure == 6e4).all()
    np.testing.assert_allclose(lower.radius, R)
    one_sided = Profile(x, np.ones(15), points=pts[:15])
    with pytest.raises(ProfileError, match="lower side"):
        split_upper_lower(one_sided, axes=_axes())
    with pytest.raises(ProfileError, match="no point coordinates"):
        to_axial(Profile(x, np.ones(15)))


def test_normalised_profile_columns():
    fs = FreeStream.from_static(2.0, P0, 166.7)
    prof = Profile(np.array([0.0, 0.04]), np.array([P0, P0 + fs.q]), side="upper")
    df = normalised(prof, fs, 0.04)
    np.testing.assert_allclose(df["x_over_d"], [0, 1])
    np.testing.assert_allclose(df["p_over_pinf"], [1, 1 + fs.q / P0])
    np.testing.assert_allclose(df["cp"], [0, 1])


def test_exported_lines_are_located_on_the_body():
    from cfd_postproc.profiles import classify_exported

    z = np.linspace(-R, R, 21)
    base_line = Profile(np.arange(21.0), 4e4 + 1e5 * z, label="base", coordinate="distance",
                        points=np.column_stack([np.full(21, L), 0 * z, z]))
    (b,) = classify_exported(base_line, axes=_axes())
    assert b.side == "base" and b.coordinate == "radial"
    np.testing.assert_allclose(b.x, z)
    x = np.linspace(0.06, 0.2, 8)
    upper_only = Profile(np.arange(8.0), np.ones(8), label="upper", coordinate="distance",
                         points=np.column_stack([x, 0 * x, np.full(8, R)]))
    (u,) = classify_exported(upper_only, axes=_axes())
    assert u.side == "upper" and u.coordinate == "axial"
    np.testing.assert_allclose(u.x, x)
    bare = Profile(x, np.ones(8))
    assert classify_exported(bare) == [bare]
