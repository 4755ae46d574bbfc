"""The effect of the ``aerodb identify`` uncertainty-budget options (issue 22).

Each input's row of the budget must carry the given u and the sensitivity of
Eqs 13-14 to that input, derived here by hand from

    Cmα = −2 Iy B² / (ρ S V² d) = −2 Iy B² / (γ p M² S d)    (ρV² = γ p M²)
    Cmq = 4 Iy A / (ρ S V d²)   ∝ Iy A √T / (p M S d²)        (ρV = p M √(γ/(R T)))

with S = πd²/4 and A, B proportional to the frame rate, so (partial derivatives)
∂Cmα/∂p = −Cmα/p, ∂Cmα/∂T = 0, ∂Cmα/∂M = −2Cmα/M, ∂Cmα/∂d = −3Cmα/d,
∂Cmα/∂S = −Cmα/S (S given), ∂Cmα/∂fps = 2Cmα/fps, and ∂Cmq/∂p = −Cmq/p,
∂Cmq/∂T = Cmq/(2T), ∂Cmq/∂M = −Cmq/M, ∂Cmq/∂d = −4Cmq/d, ∂Cmq/∂S = −Cmq/S,
∂Cmq/∂fps = Cmq/fps; on the stagnation basis p ∝ p0 and T ∝ T0 at fixed M.
The moment transfer to the centre of gravity Δx ahead of the pivot is
Cmα_cg = Cmα_pivot − CNα·Δx/d.  tests/test_cli_options.py names the test of each option.
"""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from aerodb.cli import cli

from .test_options_effects_identify import PAPER, S, make_attitude

P, T, M, D, FPS = 51122.0, 166.7, 2.0, 0.04, 20000.0


@pytest.fixture(scope="module")
def attitude(tmp_path_factory):
    return make_attitude(tmp_path_factory)


def _budget(path, *opts, base=PAPER):
    res = CliRunner().invoke(cli, ["identify", path, *base, "--json", "--bootstrap", "0", *opts])
    assert res.exit_code == 0, res.output
    test = json.loads(res.output)["tests"][0]
    rows = {r["input"]: r for r in test["budget"]["table"]}
    return test, rows, test["budget"]


# option, u, the budget row, ∂Cmα/∂x and ∂Cmq/∂x as functions of (Cmα, Cmq)
STATIC = [
    ("--u-p-inf", 500.0, "p_pa", lambda a, q: -a / P, lambda a, q: -q / P),
    ("--u-t-inf", 1.5, "t_k", lambda a, q: 0.0, lambda a, q: q / (2 * T)),
    ("--u-mach", 0.01, "mach", lambda a, q: -2 * a / M, lambda a, q: -q / M),
    ("--u-d", 2e-5, "d_m", lambda a, q: -3 * a / D, lambda a, q: -4 * q / D),
    ("--u-fps", 2.0, "frame_rate_hz", lambda a, q: 2 * a / FPS, lambda a, q: q / FPS),
]


@pytest.mark.parametrize(("option", "u", "row", "da", "dq"), STATIC,
                         ids=[s[0] for s in STATIC])
def test_static_inputs_enter_with_the_sensitivities_of_eqs_13_14(attitude, option, u, row,
                                                                  da, dq):
    path, _ = attitude
    test, rows, _ = _budget(path, option, repr(u))
    a, q = test["cm_alpha"]["value"], test["cm_q"]["value"]
    r = rows[row]
    assert r["u"] == u and r["type"] == "B" and r["part"] == "systematic"
    assert r["sensitivity_cm_alpha"] == pytest.approx(da(a, q), rel=1e-6, abs=1e-12)
    assert r["sensitivity_cm_q"] == pytest.approx(dq(a, q), rel=1e-6, abs=1e-12)
    assert r["contribution_cm_alpha"] == pytest.approx(da(a, q) * u, rel=1e-6, abs=1e-15)
    assert r["contribution_cm_q"] == pytest.approx(dq(a, q) * u, rel=1e-6, abs=1e-15)
    # every other input is taken as exact
    others = [k for k, v in rows.items() if k != row and v.get("part") == "systematic"]
    assert all(rows[k]["u"] == 0.0 for k in others)


def test_fps_is_the_nominal_frame_rate_of_the_sensitivity(attitude):
    """--fps 10000 with --u-fps 2: the row holds 10000 Hz and ∂Cmα/∂fps = 2 Cmα/fps doubles
    against the tables' own 20 kHz."""
    path, _ = attitude
    test, rows, _ = _budget(path, "--u-fps", "2", "--fps", "10000")
    a, q = test["cm_alpha"]["value"], test["cm_q"]["value"]
    r = rows["frame_rate_hz"]
    assert r["value"] == 10000.0
    assert r["sensitivity_cm_alpha"] == pytest.approx(2 * a / 10000.0, rel=1e-6)
    assert r["sensitivity_cm_q"] == pytest.approx(q / 10000.0, rel=1e-6)
    _, own, _ = _budget(path, "--u-fps", "2")
    assert own["frame_rate_hz"]["value"] == pytest.approx(FPS, rel=1e-9)


def test_u_area_with_a_given_reference_area(attitude):
    path, _ = attitude
    u = 1e-5
    test, rows, _ = _budget(path, "--ref-area", repr(S), "--u-area", repr(u))
    a, q = test["cm_alpha"]["value"], test["cm_q"]["value"]
    r = next(v for k, v in rows.items() if k.startswith("area"))
    assert r["u"] == u
    assert r["sensitivity_cm_alpha"] == pytest.approx(-a / S, rel=1e-6)
    assert r["sensitivity_cm_q"] == pytest.approx(-q / S, rel=1e-6)


def test_cg_offset_moves_cm_alpha_to_the_centre_of_gravity(attitude):
    """--cg-offset Δx --cn-alpha CNα: the budget's Cmα is about the CG, Cmα − CNα·Δx/d; the
    offset's u enters with ∂/∂Δx = −CNα/d, CNα's u with ∂/∂CNα = −Δx/d; Cmq is not moved."""
    path, _ = attitude
    dx, cna = 0.002, 8.0
    test, rows, budget = _budget(path, "--cg-offset", repr(dx), "--u-cg-offset", "5e-4",
                                 "--cn-alpha", repr(cna), "--u-cn-alpha", "0.5")
    a, q = test["cm_alpha"]["value"], test["cm_q"]["value"]
    assert budget["coefficients"]["cm_alpha"]["value"] == pytest.approx(a - cna * dx / D,
                                                                        rel=1e-9)
    assert budget["coefficients"]["cm_q"]["value"] == pytest.approx(q, rel=1e-12)
    off, slope = rows["cg_offset_m"], rows["cn_alpha_per_rad"]
    assert (off["value"], off["u"]) == (dx, 5e-4)
    assert off["contribution_cm_alpha"] == pytest.approx(-cna / D * 5e-4, rel=1e-9)
    assert (slope["value"], slope["u"]) == (cna, 0.5)
    assert slope["contribution_cm_alpha"] == pytest.approx(-dx / D * 0.5, rel=1e-9)
    # without the offset CNα's uncertainty moves nothing
    _, rows0, _ = _budget(path, "--u-cg-offset", "5e-4", "--cn-alpha", repr(cna),
                          "--u-cn-alpha", "0.5")
    assert rows0["cn_alpha_per_rad"]["contribution_cm_alpha"] == pytest.approx(0.0, abs=1e-15)


def test_mc_draws_is_the_monte_carlo_sample(attitude):
    """--mc-draws N: the budget's Monte Carlo check used N draws; its u agrees with the linear
    one to about its own sampling error (√(1/(2N)) relative)."""
    path, _ = attitude
    for n in (200, 800):
        _, _, budget = _budget(path, "--u-p-inf", "500", "--mc-draws", str(n))
        assert budget["monte_carlo"]["n_draws"] == n
        c = budget["coefficients"]["cm_alpha"]
        assert c["u_mc"] == pytest.approx(c["u_linear"], rel=5 / math.sqrt(2 * n))


def test_stagnation_inputs_p0_and_t0(attitude, tmp_path):
    """A case giving the flow by M, p0, T0: --u-p0, --u-t0 enter with ∂Cmα/∂p0 = −Cmα/p0,
    ∂Cmα/∂T0 = 0, ∂Cmq/∂p0 = −Cmq/p0, ∂Cmq/∂T0 = Cmq/(2 T0) (p ∝ p0, T ∝ T0 at fixed M)."""
    path, _ = attitude
    p0, t0 = 4.1e5, 298.0
    case = tmp_path / "case.toml"
    case.write_text(f"[model]\nd_m = {D}\niy_kg_m2 = 9.3e-4\n"
                    f"[flow]\nmach = 2.0\np0_pa = {p0}\nt0_k = {t0}\n")
    test, rows, budget = _budget(path, "--u-p0", "2000", "--u-t0", "1.0",
                                 base=["--case", str(case)])
    a, q = test["cm_alpha"]["value"], test["cm_q"]["value"]
    assert budget["basis"].startswith("stagnation")
    r0, rt = rows["p0_pa"], rows["t0_k"]
    assert (r0["value"], r0["u"], rt["value"], rt["u"]) == (p0, 2000.0, t0, 1.0)
    assert r0["sensitivity_cm_alpha"] == pytest.approx(-a / p0, rel=1e-6)
    assert r0["sensitivity_cm_q"] == pytest.approx(-q / p0, rel=1e-6)
    assert rt["sensitivity_cm_alpha"] == pytest.approx(0.0, abs=1e-12)
    assert rt["sensitivity_cm_q"] == pytest.approx(q / (2 * t0), rel=1e-6)
