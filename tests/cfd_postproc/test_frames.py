"""to_frame(): the results as pandas DataFrames, the same numbers as to_dict()."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cfd_postproc.coefficients import BodyAxes, ReferenceValues, body_coefficients, fit_sweep
from cfd_postproc.integrate import integrate_pressure

from .bodies import cylinder_meridian, revolved_surface


def test_integration_frame_has_a_row_per_patch_and_the_total():
    x, r = cylinder_meridian(0.02, 0.2, 6)
    seg = [0] * 1 + [1] * 6 + [2] * 1  # base disc, side, other disc
    surf = revolved_surface(x, r, 16, pressure=lambda c: 1e5 + 2e3 * c[:, 2],
                            patch_of_segment=seg, patch_names=("front", "side", "back"))
    res = integrate_pressure(surf, p_ref=1e5, ref_point=(0.1, 0, 0))
    df = res.to_frame()
    assert list(df["patch"]) == ["front", "side", "back", "TOTAL"]
    tot = df[df["patch"] == "TOTAL"].iloc[0]
    np.testing.assert_allclose([tot.Fx_N, tot.Fy_N, tot.Fz_N], res.total.force)
    # a linear pressure on a closed body: F = −V ∇p (∇p = 2e3 ẑ), V of the polyhedron
    volume = -np.einsum("ij,ij->", surf.face_centres, surf.face_areas) / 3.0
    assert tot.Fz_N == pytest.approx(-2e3 * volume, rel=1e-9)
    parts = df[df["patch"] != "TOTAL"]
    assert parts["Fz_N"].sum() == pytest.approx(tot.Fz_N, rel=1e-12)
    assert (df["kind"] == "pressure").all() and tot.n_faces == surf.n_faces


def test_sweep_frame_lists_the_solutions_and_the_fit():
    axes, ref = BodyAxes(), ReferenceValues(0.04, None, np.zeros(3))
    alphas = np.radians([0.0, 1.0, 2.0])
    q = 1.0e5
    s = ref.area_m2
    coefs = []
    for a in alphas:  # CN = 7 α, Cm = −4 α, CX = 0.5 + 2 α² by construction
        from cfd_postproc.integrate import Loads

        cn, cm, cx = 7.0 * a, -4.0 * a, 0.5 + 2.0 * a * a
        f = np.array([cx * q * s, 0.0, cn * q * s])  # nose −x, up +z
        m = np.array([0.0, cm * q * s * 0.04, 0.0])  # pitch axis nose × up = +y
        coefs.append(body_coefficients(Loads(f, m, np.zeros(3), 1.0, 1), q_pa=q, reference=ref,
                                       axes=axes, alpha_rad=a))
    sweep = fit_sweep(alphas, coefs, reference=ref, axes=axes)
    df = sweep.to_frame()
    assert list(df.columns) == ["alpha_deg", "alpha_rad", "CX", "CN", "Cm", "CN_fit", "Cm_fit"]
    np.testing.assert_allclose(df["alpha_deg"], [0.0, 1.0, 2.0])
    np.testing.assert_allclose(df["CN"], 7.0 * alphas, atol=1e-12)
    np.testing.assert_allclose(df["CN_fit"], 7.0 * alphas, atol=1e-9)
    np.testing.assert_allclose(df["Cm"], -4.0 * alphas, atol=1e-12)
    assert sweep.cn_alpha == pytest.approx(7.0) and math.isclose(df["CX"][0], 0.5)
