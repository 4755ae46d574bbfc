"""cfd_postproc.flow against published tables and closed forms, never against itself.

The Reynolds number is stored with every database value, so the viscosity and
the unit Reynolds number are checked against numbers from outside the code:

* **US Standard Atmosphere 1976** (NOAA/NASA/USAF, 1976): its viscosity is
  Sutherland's law in the form μ = β T^1.5 / (T + S) with the published
  constants β = 1.458e-6 kg/(m s K^0.5) and S = 110.4 K, and its table prints
  μ = 1.7894e-5 Pa s at sea level (288.15 K) and 1.4216e-5 Pa s at 11 km
  (216.65 K).  The code uses the other published form, μ_ref = 1.716e-5 Pa s at
  273.15 K with the same S; the two differ by a constant factor 1 − 4.6e-5
  (1.716e-5·383.55/273.15^1.5 = 1.45793e-6 against 1.458e-6), so they are
  compared to rel = 1e-4: the table's rounding (≤ 2.8e-5) plus that factor.
  The mutation of issue 22 (S = 150 K, μ_ref = 2e-5) moves μ by 17 %.
* **reference-aero-data.md §1.3** (shared/notes): ρ, V, q and Re_d of the
  paper's two free streams, computed there by a separate script.  Each is
  compared to half a unit of its last printed digit.
* **NACA Report 1135** (Ames Research Staff, 1953), isentropic flow table for
  γ = 1.4: p/p0 and T/T0 at M = 1, 2, 3, to half a unit of the printed digit.
"""

from __future__ import annotations

import math

import pytest

from cfd_postproc.errors import CaseFileError, ReferenceValueError
from cfd_postproc.flow import DEFAULT_GAMMA, DEFAULT_GAS_CONSTANT, FreeStream, sutherland_viscosity

D = 0.040  # the paper's calibre [m] (reference-aero-data.md §1.1)

# US Standard Atmosphere 1976: Sutherland's law with its published constants
BETA_1976 = 1.458e-6  # kg/(m s K^0.5)
S_1976 = 110.4  # K


def _mu_1976(t_k: float) -> float:
    """Viscosity in the Standard Atmosphere's own form (not the code's μ_ref form)."""
    return BETA_1976 * t_k**1.5 / (t_k + S_1976)


# --------------------------------------------------------------------- viscosity


@pytest.mark.parametrize(
    ("t_k", "mu_table"),
    [
        (288.15, 1.7894e-5),  # sea level, US Standard Atmosphere 1976 table
        (216.65, 1.4216e-5),  # 11 km (tropopause), same table
    ],
)
def test_sutherland_against_the_1976_standard_atmosphere_table(t_k, mu_table):
    assert sutherland_viscosity(t_k) == pytest.approx(mu_table, rel=1e-4)


@pytest.mark.parametrize("t_k", [100.0, 166.7, 165.56, 250.0, 300.0, 400.0, 1000.0])
def test_sutherland_against_the_1976_constants_over_the_range(t_k):
    # the range of wind-tunnel static temperatures and beyond: a wrong exponent or
    # constant S shows as a temperature-dependent ratio, a wrong μ_ref as a constant one
    assert sutherland_viscosity(t_k) == pytest.approx(_mu_1976(t_k), rel=1e-4)


def test_sutherland_published_reference_point():
    # Sutherland's law in the μ_ref form: 1.716e-5 Pa s at 273.15 K (e.g. White,
    # Viscous Fluid Flow, Table 1-2, with S = 110.4 K as in the 1976 atmosphere)
    assert sutherland_viscosity(273.15) == pytest.approx(1.716e-5, rel=1e-12)


def test_issue_22_sutherland_mutation_is_far_outside_the_tolerance():
    # S = 150 K, μ_ref = 2e-5 would give, at the paper's 166.7 K:
    t = 166.7
    mutated = 2e-5 * (t / 273.15) ** 1.5 * (273.15 + 150) / (t + 150)
    assert abs(mutated / _mu_1976(t) - 1) > 0.1  # so the tests above would fail


def test_free_stream_mu_is_sutherland_at_the_static_temperature():
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    assert fs.mu == pytest.approx(_mu_1976(166.7), rel=1e-4)
    # stagnation basis: μ at the static temperature T = T0/1.8, not at T0
    st = FreeStream.from_stagnation(mach=2.0, p0_pa=4.1e5, t0_k=298.0)
    assert st.mu == pytest.approx(_mu_1976(298.0 / 1.8), rel=1e-4)


# ------------------------------------------------------- the paper's free streams


def test_cfd_free_stream_against_the_reference_notes():
    """§3.1 of the paper: M = 2, p = 51 122 Pa, T = 166.7 K (notes §1.3, second row)."""
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    assert fs.rho == pytest.approx(1.0684, abs=0.00005)
    assert fs.velocity == pytest.approx(517.66, abs=0.005)
    assert fs.q == pytest.approx(143142.0, abs=0.5)
    assert fs.reynolds_per_m * D == pytest.approx(1.95e6, abs=0.005e6)
    # notes §1.1: "works out to p0 = 4.000 bar, T0 = 300.1 K"
    assert fs.p0 == pytest.approx(4.000e5, abs=50.0)
    assert fs.t0 == pytest.approx(300.1, abs=0.05)


def test_tunnel_stagnation_free_stream_against_the_reference_notes():
    """§4.1 of the paper: p0 = 4.1 bar, T0 = 298 K, M = 2 (notes §1.3, first row)."""
    fs = FreeStream.from_stagnation(mach=2.0, p0_pa=4.1e5, t0_k=298.0)
    assert fs.t == pytest.approx(165.56, abs=0.005)
    assert fs.p == pytest.approx(52400.0, abs=0.5)
    assert fs.rho == pytest.approx(1.1026, abs=0.00005)
    assert fs.velocity == pytest.approx(515.88, abs=0.005)
    assert fs.q == pytest.approx(146720.0, abs=0.5)
    assert fs.reynolds_per_m * D == pytest.approx(2.02e6, abs=0.005e6)
    assert fs.basis == "stagnation"


def test_reynolds_number_by_hand_from_the_1976_viscosity():
    # Re/m = ρ V / μ with ρ = p/(RT), V = M √(γRT) written out, μ from the 1976 form
    p, t, m = 51122.0, 166.7, 2.0
    rho = p / (287.05 * t)
    v = m * math.sqrt(1.4 * 287.05 * t)
    fs = FreeStream.from_static(mach=m, p_pa=p, t_k=t)
    assert fs.reynolds_per_m == pytest.approx(rho * v / _mu_1976(t), rel=1e-4)


# ------------------------------------------------------------ isentropic relations


@pytest.mark.parametrize(
    ("mach", "p_over_p0", "t_over_t0"),
    [(1.0, 0.5283, 0.8333), (2.0, 0.1278, 0.5556), (3.0, 0.02722, 0.3571)],
)
def test_isentropic_ratios_against_naca_1135(mach, p_over_p0, t_over_t0):
    fs = FreeStream.from_static(mach=mach, p_pa=1.0e5, t_k=300.0)
    half_unit = 0.5 * 10 ** (math.floor(math.log10(p_over_p0)) - 3)  # 4 printed digits
    assert fs.p / fs.p0 == pytest.approx(p_over_p0, abs=half_unit)
    assert fs.t / fs.t0 == pytest.approx(t_over_t0, abs=0.00005)
    # from the stagnation side, the same table read the other way
    st = FreeStream.from_stagnation(mach=mach, p0_pa=1.0e5, t0_k=300.0)
    assert st.p / 1.0e5 == pytest.approx(p_over_p0, abs=half_unit)
    assert st.t / 300.0 == pytest.approx(t_over_t0, abs=0.00005)


@pytest.mark.parametrize("gamma", [1.4, 1.3, 5.0 / 3.0])
def test_isentropic_closed_forms_for_any_gamma(gamma):
    # T0/T = 1 + (γ-1)/2 M², p0/p = (T0/T)^(γ/(γ-1)), at M = 2.5: for γ = 5/3 the
    # exponent is 5/2 and T0/T = 1 + 2.5²/3 exactly
    m = 2.5
    fs = FreeStream.from_static(mach=m, p_pa=2.0e4, t_k=150.0, gamma=gamma)
    ratio = 1 + (gamma - 1) / 2 * m * m
    assert fs.t0 == pytest.approx(150.0 * ratio, rel=1e-12)
    assert fs.p0 == pytest.approx(2.0e4 * ratio ** (gamma / (gamma - 1)), rel=1e-12)
    if gamma == 5.0 / 3.0:
        assert fs.p0 == pytest.approx(2.0e4 * (1 + 6.25 / 3) ** 2.5, rel=1e-12)
    st = FreeStream.from_stagnation(mach=m, p0_pa=fs.p0, t0_k=fs.t0, gamma=gamma)
    assert (st.p, st.t) == pytest.approx((2.0e4, 150.0), rel=1e-12)


@pytest.mark.parametrize(("gamma", "r_gas"), [(1.4, 287.05), (1.3, 287.05), (1.4, 296.8)])
def test_dynamic_pressure_is_half_gamma_p_m_squared(gamma, r_gas):
    # q = ½ρV² = ½γpM²: the second form needs neither R nor T, so it checks ρ, a and V
    fs = FreeStream.from_static(mach=3.0, p_pa=1.2e4, t_k=120.0, gamma=gamma, gas_constant=r_gas)
    assert fs.q == pytest.approx(0.5 * gamma * 1.2e4 * 9.0, rel=1e-12)
    assert fs.rho == pytest.approx(1.2e4 / (r_gas * 120.0), rel=1e-12)
    assert fs.speed_of_sound == pytest.approx(math.sqrt(gamma * r_gas * 120.0), rel=1e-12)
    assert fs.velocity == pytest.approx(3.0 * math.sqrt(gamma * r_gas * 120.0), rel=1e-12)


def test_speed_of_sound_of_air_at_sea_level():
    # 340.29 m/s at 288.15 K (US Standard Atmosphere 1976 table, R = 287.053, γ = 1.4)
    fs = FreeStream.from_static(mach=1.0, p_pa=101325.0, t_k=288.15)
    assert fs.speed_of_sound == pytest.approx(340.29, abs=0.01)


def test_defaults_are_dry_air():
    assert (DEFAULT_GAMMA, DEFAULT_GAS_CONSTANT) == (1.4, 287.05)
    fs = FreeStream.from_static(2.0, 5e4, 170.0)
    assert (fs.gamma, fs.gas_constant, fs.basis) == (1.4, 287.05, "static")


def test_as_dict_carries_every_quantity_under_its_name():
    fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
    d = fs.as_dict()
    assert list(d) == ["basis", "mach", "p_pa", "t_k", "gamma", "gas_constant", "rho_kg_m3",
                       "a_m_s", "v_m_s", "q_pa", "p0_pa", "t0_k", "re_per_m"]  # fmt: skip
    assert d["basis"] == "static" and d["mach"] == 2.0 and d["p_pa"] == 51122.0
    assert d["t_k"] == 166.7 and d["gamma"] == 1.4 and d["gas_constant"] == 287.05
    # the same numbers as the reference notes (see above)
    assert d["rho_kg_m3"] == pytest.approx(1.0684, abs=0.00005)
    assert d["a_m_s"] == pytest.approx(517.66 / 2, abs=0.005)
    assert d["v_m_s"] == pytest.approx(517.66, abs=0.005)
    assert d["q_pa"] == pytest.approx(143142.0, abs=0.5)
    assert d["p0_pa"] == pytest.approx(4.000e5, abs=50.0)
    assert d["t0_k"] == pytest.approx(300.1, abs=0.05)
    assert d["re_per_m"] * D == pytest.approx(1.95e6, abs=0.005e6)


# -------------------------------------------------------------------- validation


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
@pytest.mark.parametrize("name", ["mach", "p", "t", "gamma", "gas_constant"])
def test_every_state_value_must_be_positive_and_finite(name, bad):
    kw = {"mach": 2.0, "p": 5e4, "t": 170.0, "gamma": 1.4, "gas_constant": 287.05, name: bad}
    with pytest.raises(ReferenceValueError, match=f"free stream: {name} must be a positive"):
        FreeStream(**kw)


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_gamma_must_exceed_one(gamma):
    with pytest.raises(ReferenceValueError, match="gamma must be > 1"):
        FreeStream.from_static(2.0, 5e4, 170.0, gamma=gamma)


@pytest.mark.parametrize(("name", "kw"), [("mach", {"mach": 0.0}), ("p0", {"p0_pa": -1.0}),
                                          ("t0", {"t0_k": math.nan})])  # fmt: skip
def test_stagnation_inputs_are_checked_before_use(name, kw):
    args = {"mach": 2.0, "p0_pa": 4e5, "t0_k": 300.0, **kw}
    with pytest.raises(ReferenceValueError, match=f"free stream: {name} must be a positive"):
        FreeStream.from_stagnation(**args)


def test_from_mapping_static_and_stagnation():
    fs = FreeStream.from_mapping({"mach": 2, "p_pa": 51122, "t_k": 166.7})
    assert (fs.mach, fs.p, fs.t, fs.basis) == (2.0, 51122.0, 166.7, "static")
    assert fs.q == pytest.approx(143142.0, abs=0.5)
    st = FreeStream.from_mapping({"mach": 2.0, "p0_pa": 4.1e5, "t0_k": 298.0})
    assert st.basis == "stagnation" and st.p == pytest.approx(52400.0, abs=0.5)
    gas = FreeStream.from_mapping(
        {"mach": 2.0, "p_pa": 1e4, "t_k": 200.0, "gamma": 1.3, "gas_constant": 296.8}
    )
    assert (gas.gamma, gas.gas_constant) == (1.3, 296.8)
    assert gas.q == pytest.approx(0.5 * 1.3 * 1e4 * 4.0, rel=1e-12)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"mach": 2, "p_pa": 1, "t_k": 1, "colour": 1}, r"^case \[flow\]: unknown key\(s\) colour; "
         r"allowed: gamma, gas_constant, mach, p0_pa, p_pa, t0_k, t_k$"),
        ({"mach": 2, "p_pa": 1}, r"^case \[flow\]: missing key 't_k'$"),
        ({"p_pa": 1, "t_k": 1}, r"^case \[flow\]: missing key 'mach'$"),
        ({"mach": True, "p_pa": 1, "t_k": 1}, r"key 'mach' must be a number, got True"),
        ({"mach": "2", "p_pa": 1, "t_k": 1}, r"key 'mach' must be a number, got '2'"),
        ({"mach": 2, "p_pa": 1, "t_k": 1, "gamma": "x"}, r"key 'gamma' must be a number"),
        ({"mach": 2, "p_pa": 1, "t_k": 1, "p0_pa": 1, "t0_k": 1}, r"either p_pa and t_k .*not both"),
        ({"mach": 2}, r"either p_pa and t_k \(static\) or p0_pa and t0_k \(stagnation\)"),
        ({"mach": 2, "p_pa": -1, "t_k": 1}, r"^case \[flow\]: free stream: p must be a positive"),
        ({"mach": 2, "p0_pa": 1, "t0_k": 0}, r"^case \[flow\]: free stream: t0 must be a positive"),
    ],
)  # fmt: skip
def test_from_mapping_errors_name_the_key(table, match):
    with pytest.raises(CaseFileError, match=match):
        FreeStream.from_mapping(table, where="case [flow]")


def test_from_mapping_default_where():
    with pytest.raises(CaseFileError, match=r"^\[flow\]: missing key 'mach'$"):
        FreeStream.from_mapping({"p_pa": 1.0, "t_k": 1.0})


def test_basis_is_provenance_not_identity():
    a = FreeStream.from_static(2.0, 52400.0, 165.0)
    b = FreeStream(2.0, 52400.0, 165.0, basis="stagnation")
    assert a == b and a.basis != b.basis
