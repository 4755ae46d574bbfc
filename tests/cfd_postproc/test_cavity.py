"""Area-between-profiles metric and the configuration table."""

from __future__ import annotations

import numpy as np
import pytest

from cfd_postproc.cavity import area_between, cavity_metric, compare_configurations
from cfd_postproc.errors import ProfileError
from cfd_postproc.surface import Profile

P_INF, D = 51122.0, 0.04


def _prof(x, p, side):
    return Profile(np.asarray(x, float), np.asarray(p, float), side=side, coordinate="axial")


def test_area_between_linear_profiles_is_exact():
    # p_u = p∞(1 + a x), p_l = p∞(1 + b x) on [0, L]: A = (b - a) L² / (2 d)
    a, b, L = 0.5, 2.0, 0.2
    xu = np.linspace(0, L, 7)
    xl = np.linspace(0, L, 11)  # different stations: interpolation on the union
    res = area_between(_prof(xu, P_INF * (1 + a * xu), "upper"),
                       _prof(xl, P_INF * (1 + b * xl), "lower"), p_inf=P_INF, d_m=D)
    assert res.signed == pytest.approx((b - a) * L**2 / (2 * D), rel=1e-12)
    assert res.absolute == pytest.approx(res.signed, rel=1e-12)
    assert (res.x_min_m, res.x_max_m) == (0.0, L)


def test_area_between_uses_the_overlap_and_alternating_sign():
    x = np.linspace(0.0, 0.1, 101)
    upper = _prof(x, P_INF * (1 + 0.1 * np.sin(2 * np.pi * x / 0.1)), "upper")
    lower = _prof(x[20:], np.full(81, P_INF), "lower")
    res = area_between(upper, lower, p_inf=P_INF, d_m=D)
    assert res.x_min_m == pytest.approx(0.02)
    # ∫_{0.02}^{0.1} -0.1 sin(2πx/0.1) dx / d, closed form
    k = 2 * np.pi / 0.1
    exact = -0.1 * (np.cos(k * 0.02) - np.cos(k * 0.1)) / k / D
    assert res.signed == pytest.approx(exact, rel=2e-3)
    assert res.absolute > abs(res.signed)


def test_cavity_ratio():
    x = np.linspace(0, 0.2, 21)
    xc = np.linspace(0.2, 0.24, 9)
    m = cavity_metric(_prof(x, P_INF * (1 - x), "upper"), _prof(x, P_INF * (1 + x), "lower"),
                      _prof(xc, P_INF * (1 - 0.01 * (xc - 0.2)), "upper"),
                      _prof(xc, P_INF * (1 + 0.01 * (xc - 0.2)), "lower"), p_inf=P_INF, d_m=D)
    outer = 2 * 0.2**2 / 2 / D
    cav = 0.02 * 0.04**2 / 2 / D
    assert m.ratio == pytest.approx(cav / outer, rel=1e-10)
    assert m.to_dict()["cavity_x_m"] == pytest.approx([0.2, 0.24])


def test_profiles_that_cannot_be_combined():
    with pytest.raises(ProfileError, match="do not overlap"):
        area_between(_prof([0, 1], [1, 1], "upper"), _prof([2, 3], [1, 1], "lower"),
                     p_inf=1.0, d_m=1.0)
    radial = Profile(np.array([0.0, 1.0]), np.ones(2), coordinate="radial")
    with pytest.raises(ProfileError, match="different coordinates"):
        area_between(_prof([0, 1], [1, 1], "upper"), radial, p_inf=1.0, d_m=1.0)
    x = np.linspace(0, 1, 3)
    with pytest.raises(ProfileError, match="coincide"):
        cavity_metric(_prof(x, np.ones(3), "upper"), _prof(x, np.ones(3), "lower"),
                      _prof(x, np.ones(3), "upper"), _prof(x, 2 * np.ones(3), "lower"),
                      p_inf=1.0, d_m=1.0)


def test_table1_shape_with_the_papers_numbers():
    # the paper's Table 1: with cavity 0.445 / 6.95 / 14.12, without 0.511 / 7.06 / 14.24
    table = compare_configurations(
        {"reference": {"cx0": 0.511, "cn_alpha": 7.06, "cm_alpha_base": 14.24},
         "cavity": {"cx0": 0.445, "cn_alpha": 6.95, "cm_alpha_base": 14.12}},
        baseline="reference",
        references={"wind tunnel [9]": {"cx0": 0.53, "cn_alpha": 7.05, "cm_alpha_base": 14.61}},
    )
    delta = table["Δ cavity vs reference [%]"]
    assert delta["CX0"] == pytest.approx(100 * (0.445 - 0.511) / 0.511)  # the paper's "10 %"
    assert delta["CX0"] == pytest.approx(-12.9, abs=0.05)
    assert table.loc["CNα", "wind tunnel [9]"] == 7.05
    assert np.isnan(table.loc["Cmα (CG)", "reference"])
    assert list(table.columns[:3]) == ["unit", "reference", "cavity"]
    with pytest.raises(KeyError, match="baseline"):
        compare_configurations({"a": {}}, baseline="b")
