"""``aerodb identify`` through click's CliRunner: JSON, text, plot, exit codes."""

from __future__ import annotations

import hashlib
import json
import re

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.identify import identify, read_attitude_record
from tests.aerodb.identify.conftest import damped, paper_ab

PAPER = ["--mach", "2", "--p-inf", "51122", "--t-inf", "166.7", "--d", "0.04", "--iy", "9.3e-4"]


@pytest.fixture
def tables(tmp_path):
    """Tests #2 and #3 of Table 2, synthetic: 29.86 and 29.53 Hz, Cmq -37.1 and -37.3."""
    paths = []
    rng = np.random.default_rng(8)
    for k, (cma, cmq) in enumerate(((-4.55, -37.1), (-4.45, -37.3))):
        a, b = paper_ab(cma, cmq)
        t = np.arange(6000) / 20000
        df = pd.DataFrame(
            {
                "frame": np.arange(t.size),
                "t_s": t,
                "alpha_deg": damped(t, a, b) + 0.03 * rng.standard_normal(t.size),
                "beta_deg": 0.2 * damped(t, a, b) + 0.03 * rng.standard_normal(t.size),
            }
        )
        df.loc[100:104, "alpha_deg"] = np.nan
        path = tmp_path / f"test{k + 2}.csv"
        df.to_csv(path, index=False)
        paths.append(str(path))
    return paths


def test_json_per_test_and_pooled(tables, paper_flow, paper_ref):
    res = CliRunner().invoke(cli, ["identify", *tables, *PAPER, "--json", "--bootstrap", "50"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert [t["label"] for t in doc["tests"]] == ["test2", "test3"]
    for part in (*doc["tests"], doc["pooled"], doc["joint"]):
        for q in ("cm_alpha", "cm_q"):
            assert {"value", "sigma", "ci95"} <= set(part[q])
    for part in (*doc["tests"], doc["pooled"]):
        for q in ("frequency_hz", "A_per_s", "B_rad_per_s"):
            assert {"value", "sigma", "ci95"} <= set(part[q])
    t2, t3 = doc["tests"]
    assert t2["cm_alpha"]["value"] == pytest.approx(-4.55, abs=0.005)
    assert t3["cm_alpha"]["value"] == pytest.approx(-4.45, abs=0.005)
    assert t2["cm_q"]["value"] == pytest.approx(-37.1, abs=0.5)
    prov = t2["provenance"]
    with open(tables[0], "rb") as fh:
        assert prov["sha256"] == hashlib.sha256(fh.read()).hexdigest()
    assert prov["n_skipped"] == 5 and prov["n_gaps"] == 1
    assert prov["normalisation"] == "ballistic qd/V"
    assert prov["window"]["method"] == "auto"
    assert prov["flow"]["p_pa"] == 51122.0
    assert t2["planarity"]["is_planar"] is True
    # the CLI's JSON is the library's to_dict()
    lib = identify(read_attitude_record(tables[0]), paper_flow, paper_ref, n_bootstrap=50).to_dict()
    assert json.loads(json.dumps(lib)) == t2


def test_text_output_and_plot(tables, tmp_path):
    png = tmp_path / "fig.png"
    res = CliRunner().invoke(
        cli,
        ["identify", *tables, *PAPER, "--plot", str(png), "--bootstrap", "0", "--t-start", "0.01"],
    )
    assert res.exit_code == 0, res.output
    assert "pooled (mean)" in res.output and "joint fit" in res.output
    assert "given start, auto end" in res.output
    assert "skipped 5 NaN rows in 1 gap(s)" in res.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000


def test_case_file(tables, tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(
        "[model]\nd_m = 0.04\niy_kg_m2 = 9.3e-4\n[flow]\nmach = 2.0\np0_pa = 4.1e5\nt0_k = 298.0\n"
    )
    res = CliRunner().invoke(
        cli, ["identify", tables[0], "--case", str(case), "--json", "--bootstrap", "0"]
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    # the tunnel's stagnation conditions give a 2.4 % smaller |Cmα| than the CFD basis
    assert doc["tests"][0]["cm_alpha"]["value"] == pytest.approx(-4.55 * 0.976, abs=0.006)
    assert doc["joint"] is None


def test_usage_errors_exit_2(tables, tmp_path):
    runner = CliRunner()
    res = runner.invoke(cli, ["identify", tables[0], "--mach", "2"])
    assert res.exit_code == 2 and "missing --p-inf" in res.output
    case = tmp_path / "c.toml"
    case.write_text("")
    res = runner.invoke(cli, ["identify", tables[0], "--case", str(case), "--mach", "2"])
    assert res.exit_code == 2 and "not both" in res.output
    assert runner.invoke(cli, ["identify", *PAPER]).exit_code == 2


def test_bad_data_exit_1(tmp_path):
    runner = CliRunner()
    path = tmp_path / "flat.csv"
    t = np.arange(3000) / 10000
    pd.DataFrame(
        {"t_s": t, "alpha_deg": 0.001 * np.random.default_rng(0).standard_normal(t.size)}
    ).to_csv(path, index=False)
    res = runner.invoke(cli, ["identify", str(path), *PAPER])
    assert res.exit_code == 1 and "no oscillation" in res.output
    res = runner.invoke(cli, ["identify", str(tmp_path / "none.csv"), *PAPER])
    assert res.exit_code == 1 and "attitude table not found" in res.output
    case = tmp_path / "c.toml"
    case.write_text("[model]\nd_m = 0.04\n[flow]\nmach = 2\np_pa = 1e5\nt_k = 300\n")
    res = runner.invoke(cli, ["identify", str(path), "--case", str(case)])
    assert res.exit_code == 1 and "missing key 'iy_kg_m2'" in res.output


def test_help_has_an_example():
    res = CliRunner().invoke(cli, ["identify", "--help"])
    assert res.exit_code == 0 and "Example:" in res.output and "--model" in res.output


def test_epicyclic_model_and_exact_relation(tables):
    runner = CliRunner()
    base = ["identify", tables[0], *PAPER, "--json", "--bootstrap", "0"]
    epi = json.loads(runner.invoke(cli, [*base, "--model", "epicyclic"]).output)["tests"][0]
    assert epi["model"] == "epicyclic" and epi["cm_alpha"]["ci95_bootstrap"] is None
    assert epi["cm_alpha"]["value"] == pytest.approx(-4.55, abs=0.006)
    paper = json.loads(runner.invoke(cli, base).output)["tests"][0]
    exact = json.loads(runner.invoke(cli, [*base, "--exact"]).output)["tests"][0]
    a, b = paper["A_per_s"]["value"], paper["B_rad_per_s"]["value"]
    assert exact["cm_alpha"]["value"] / paper["cm_alpha"]["value"] == pytest.approx(
        1 + (a / b) ** 2, rel=1e-9
    )
    assert exact["provenance"]["method"]["exact_relation"] is True


def test_plot_svg_and_bad_suffix(tables, tmp_path):
    runner = CliRunner()
    svg = tmp_path / "fig.svg"
    res = runner.invoke(
        cli, ["identify", tables[0], *PAPER, "--bootstrap", "0", "--plot", str(svg)]
    )
    assert res.exit_code == 0, res.output
    text = svg.read_text()
    assert "<svg" in text and "angle of attack" in text and "time t [s]" in text
    res = runner.invoke(cli, ["identify", tables[0], *PAPER, "--plot", str(tmp_path / "f.jpg")])
    assert res.exit_code == 2 and ".png, .svg" in res.output


# --- the uncertainty budget (issue 17) ------------------------------------------------

U_OPTS = ["--u-iy", "2e-5", "--u-p-inf", "500", "--u-t-inf", "1", "--u-mach", "0.01",
          "--u-fps", "2", "--u-d", "2e-5", "--u-cg-offset", "5e-4", "--cn-alpha", "8",
          "--u-cn-alpha", "0.5", "--type-a", "iy"]


def _eq14_13(iy, b, a, p=51122.0, t=166.7, mach=2.0, d=0.04, s=None):
    """Cmα and Cmq of Eqs 14 and 13, written out here (S = πd²/4 unless given)."""
    rho = p / (287.05 * t)
    v = mach * (1.4 * 287.05 * t) ** 0.5
    s = 3.141592653589793 * d * d / 4 if s is None else s
    return -2 * iy * b * b / (rho * s * v * v * d), 4 * iy * a / (rho * s * v * d * d)


def _half_change(name, u, b, a, **kw):
    """(f(x + u) − f(x − u))/2 of Eqs 13-14 in one input: the contribution by definition."""
    x0 = {"p": 51122.0, "t": 166.7, "mach": 2.0, "d": 0.04} | kw
    up = _eq14_13(9.3e-4, b, a, **(x0 | {name: x0[name] + u}))
    down = _eq14_13(9.3e-4, b, a, **(x0 | {name: x0[name] - u}))
    return (up[0] - down[0]) / 2, (up[1] - down[1]) / 2


def _rows(doc, k=0):
    return {r["input"]: r for r in doc["tests"][k]["budget"]["table"]}


def test_json_budget_per_test_and_pooled(tables):
    res = CliRunner().invoke(
        cli, ["identify", *tables, *PAPER, "--json", "--bootstrap", "0", *U_OPTS]
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    for t in doc["tests"]:
        bud = t["budget"]
        rows = {r["input"]: r for r in bud["table"]}
        assert rows["iy_kg_m2"]["type"] == "A" and rows["p_pa"]["type"] == "B"
        assert rows["frame_rate_hz"]["value"] == pytest.approx(20000.0)
        b, a = t["B_rad_per_s"]["value"], t["A_per_s"]["value"]
        up, down = _eq14_13(9.3e-4 + 2e-5, b, a), _eq14_13(9.3e-4 - 2e-5, b, a)
        assert rows["iy_kg_m2"]["contribution_cm_alpha"] == pytest.approx((up[0] - down[0]) / 2)
        assert rows["iy_kg_m2"]["contribution_cm_q"] == pytest.approx((up[1] - down[1]) / 2)
        # Δx: the moment arm CNα·u(Δx)/d
        assert rows["cg_offset_m"]["contribution_cm_alpha"] == pytest.approx(-8 * 5e-4 / 0.04)
        for q in ("cm_alpha", "cm_q"):
            c = bud["coefficients"][q]
            assert c["expanded"] == pytest.approx(2 * c["u"])
            assert c["u_statistical"] == pytest.approx(t[q]["sigma"], rel=1e-9)
    pb = doc["pooled_budget"]
    for q in ("cm_alpha", "cm_q"):
        assert pb[q]["u"] >= pb[q]["u_systematic"] > 0
        assert pb[q]["dof"] == 1 and pb[q]["consistent"] in (True, False)
    # the identified values are those without a budget
    plain = json.loads(
        CliRunner().invoke(cli, ["identify", *tables, *PAPER, "--json", "--bootstrap", "0"]).output
    )
    assert "pooled_budget" not in plain and "budget" not in plain["tests"][0]
    for t, p in zip(doc["tests"], plain["tests"], strict=True):
        assert t["cm_alpha"] == p["cm_alpha"] and t["cm_q"] == p["cm_q"]


def test_text_budget_table_and_verdict(tables):
    res = CliRunner().invoke(cli, ["identify", *tables, *PAPER, "--bootstrap", "0", *U_OPTS])
    assert res.exit_code == 0, res.output
    assert "uncertainty budget, test2" in res.output
    assert "U (k = 2)" in res.output and "Birge ratio" in res.output
    assert "statistical parts by weight, systematic once" in res.output


def test_case_uncertainty_table_and_options_over_it(tables, tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(
        "[model]\nd_m = 0.04\niy_kg_m2 = 9.3e-4\n[flow]\nmach = 2.0\np_pa = 51122.0\n"
        't_k = 166.7\n[miro.uncertainty]\niy_kg_m2 = { u = 2e-5, type = "A", note = "pendulum" }\n'
        "mach = 0.01\n"
    )
    base = ["identify", tables[0], "--case", str(case), "--json", "--bootstrap", "0"]
    doc = json.loads(CliRunner().invoke(cli, base).output)
    rows = {r["input"]: r for r in doc["tests"][0]["budget"]["table"]}
    assert rows["iy_kg_m2"]["u"] == 2e-5 and rows["iy_kg_m2"]["note"] == "pendulum"
    assert rows["mach"]["u"] == 0.01 and rows["p_pa"]["u"] == 0.0
    doc = json.loads(CliRunner().invoke(cli, [*base, "--u-iy", "4e-5"]).output)
    rows = {r["input"]: r for r in doc["tests"][0]["budget"]["table"]}
    assert rows["iy_kg_m2"]["u"] == 4e-5 and rows["iy_kg_m2"]["type"] == "B"
    assert rows["mach"]["u"] == 0.01


def test_budget_options_move_the_budget_as_eqs_13_14_say(tables):
    """--u-d, --u-p-inf, --u-t-inf, --u-mach, --u-fps/--fps, --mc-draws against Eqs 13-14."""
    res = CliRunner().invoke(
        cli,
        ["identify", tables[0], *PAPER, "--json", "--bootstrap", "0", "--u-d", "2e-5",
         "--u-p-inf", "500", "--u-t-inf", "1", "--u-mach", "0.01", "--u-fps", "2",
         "--fps", "20000", "--mc-draws", "300"],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    t = doc["tests"][0]
    b, a = t["B_rad_per_s"]["value"], t["A_per_s"]["value"]
    rows = _rows(doc)
    for key, name, u in (("d_m", "d", 2e-5), ("p_pa", "p", 500.0), ("t_k", "t", 1.0),
                         ("mach", "mach", 0.01)):
        want = _half_change(name, u, b, a)
        # the secant over ±u and the tangent differ by O((u/x)²) ≲ 1e-4 here
        assert rows[key]["contribution_cm_alpha"] == pytest.approx(want[0], rel=5e-4, abs=1e-12)
        assert rows[key]["contribution_cm_q"] == pytest.approx(want[1], rel=5e-4, abs=1e-12)
        assert rows[key]["type"] == "B"
    # frame rate f ± u scales B and A by (f ± u)/f
    lam = 2.0 / 20000.0
    up = _eq14_13(9.3e-4, b * (1 + lam), a * (1 + lam))
    down = _eq14_13(9.3e-4, b * (1 - lam), a * (1 - lam))
    assert rows["frame_rate_hz"]["value"] == 20000.0
    assert rows["frame_rate_hz"]["contribution_cm_alpha"] == pytest.approx(
        (up[0] - down[0]) / 2, rel=1e-9)  # linear in the rate: exact
    assert rows["frame_rate_hz"]["contribution_cm_q"] == pytest.approx((up[1] - down[1]) / 2)
    assert t["budget"]["monte_carlo"]["n_draws"] == 300
    assert rows["iy_kg_m2"]["u"] == 0.0  # not stated: exact


def test_cg_offset_value_and_cn_alpha_uncertainty(tables):
    """--cg-offset moves Cmα to the CG by −CNα·Δx/d; --u-cn-alpha then counts as Δx·u/d."""
    res = CliRunner().invoke(
        cli,
        ["identify", tables[0], *PAPER, "--json", "--bootstrap", "0", "--u-cg-offset", "5e-4",
         "--cg-offset", "1e-3", "--cn-alpha", "8", "--u-cn-alpha", "0.5"],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    t = doc["tests"][0]
    cb = t["budget"]["coefficients"]
    assert cb["cm_alpha"]["value"] == pytest.approx(t["cm_alpha"]["value"] - 8 * 1e-3 / 0.04)
    assert cb["cm_q"]["value"] == pytest.approx(t["cm_q"]["value"])
    rows = _rows(doc)
    assert rows["cn_alpha_per_rad"]["contribution_cm_alpha"] == pytest.approx(-1e-3 * 0.5 / 0.04)
    assert rows["cg_offset_m"]["contribution_cm_alpha"] == pytest.approx(-8 * 5e-4 / 0.04)


def test_stagnation_basis_and_area_options(tables, tmp_path):
    """--u-p0, --u-t0 on a (p0, T0) case and --u-area with a given S, against Eqs 13-14."""
    case = tmp_path / "case.toml"
    case.write_text(
        "[model]\nd_m = 0.04\niy_kg_m2 = 9.3e-4\narea_m2 = 1.3e-3\n"
        "[flow]\nmach = 2.0\np0_pa = 400000.0\nt0_k = 300.0\n"
    )
    res = CliRunner().invoke(
        cli,
        ["identify", tables[0], "--case", str(case), "--json", "--bootstrap", "0",
         "--u-p0", "2000", "--u-t0", "1.5", "--u-area", "1e-6"],
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    t = doc["tests"][0]
    b, a = t["B_rad_per_s"]["value"], t["A_per_s"]["value"]
    rows = _rows(doc)

    def stag(p0, t0):
        r = 1 + 0.2 * 4.0
        return {"p": p0 * r ** -3.5, "t": t0 / r, "s": 1.3e-3}

    for key, i, du in (("p0_pa", 0, 2000.0), ("t0_k", 1, 1.5)):
        lo = [400000.0, 300.0]
        hi = [400000.0, 300.0]
        lo[i] -= du
        hi[i] += du
        up = _eq14_13(9.3e-4, b, a, **stag(*hi))
        down = _eq14_13(9.3e-4, b, a, **stag(*lo))
        for j, q in enumerate(("cm_alpha", "cm_q")):
            want = (up[j] - down[j]) / 2
            # secant over ±u vs tangent: O((u/x)²)
            assert rows[key][f"contribution_{q}"] == pytest.approx(want, rel=5e-4, abs=1e-12)
    base = stag(400000.0, 300.0)
    up = _eq14_13(9.3e-4, b, a, **(base | {"s": 1.3e-3 + 1e-6}))
    down = _eq14_13(9.3e-4, b, a, **(base | {"s": 1.3e-3 - 1e-6}))
    assert rows["area_m2"]["contribution_cm_q"] == pytest.approx((up[1] - down[1]) / 2, rel=1e-5)
    assert t["budget"]["basis"] == "stagnation"


@pytest.mark.parametrize(
    ("extra", "code", "match"),
    [
        (["--u-p0", "1000"], 2, "--u-p0: the free stream is given on the static"),
        (["--u-cg-offset", "5e-4"], 2, "needs --cn-alpha"),
        (["--u-iy", "-1"], 2, "--u-iy"),
        (["--u-area", "1e-6"], 2, "--u-area"),
        (["--type-a", "mach"], 1, "mach_? is marked type A|mach is marked type A"),
    ],
)
def test_budget_option_errors_name_the_option(tables, extra, code, match):
    res = CliRunner().invoke(cli, ["identify", tables[0], *PAPER, "--bootstrap", "0", *extra])
    assert res.exit_code == code, res.output
    assert re.search(match, res.output), res.output
