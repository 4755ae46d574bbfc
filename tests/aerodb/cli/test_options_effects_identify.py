"""The effect of the ``aerodb identify`` options no other test exercises (issue 22).

One synthetic oscillation of Table 2's test #2 (Eq 12 written out in
tests/aerodb/identify/conftest.py) at 20 kHz; each option is checked against
what it must do by its definition: a window end counts the samples in the
window, a reference area divides Eqs 13-14, a seed reproduces its resamples.
tests/test_cli_options.py names the test of each option.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from tests.aerodb.identify.conftest import damped, paper_ab

PAPER = ["--mach", "2", "--p-inf", "51122", "--t-inf", "166.7", "--ref-length", "0.04",
         "--iy", "9.3e-4"]
FS_HZ = 20000.0
S = math.pi * 0.04**2 / 4


def make_attitude(tmp_path_factory):
    """Table 2's test #2 (Eq 12 with the paper's A, B) at 20 kHz with 0.03° of white noise."""
    a, b = paper_ab(-4.55, -37.1)
    t = np.arange(6000) / FS_HZ
    rng = np.random.default_rng(11)
    path = tmp_path_factory.mktemp("identify") / "test2.csv"
    pd.DataFrame({"t_s": t, "alpha_deg": damped(t, a, b) + 0.03 * rng.standard_normal(t.size)}
                 ).to_csv(path, index=False)
    return str(path), t


@pytest.fixture(scope="module")
def attitude(tmp_path_factory):
    return make_attitude(tmp_path_factory)


def _identify(path, *opts):
    res = CliRunner().invoke(cli, ["identify", path, *PAPER, "--json", *opts])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)["tests"][0]


def test_t_end_ends_the_fit_window(attitude):
    """--t-end 0.2: the window ends there and the fit uses exactly the samples inside it."""
    path, t = attitude
    doc = _identify(path, "--bootstrap", "0", "--t-end", "0.2")
    win = doc["provenance"]["window"]
    assert win["t_end_s"] == pytest.approx(0.2, abs=0.5 / FS_HZ)
    assert win["method"] == "auto start, given end"
    inside = int(np.sum((t >= win["t_start_s"] - 1e-12) & (t <= 0.2 + 1e-12)))
    assert doc["fit"]["n_samples"] == inside
    auto = _identify(path, "--bootstrap", "0")
    assert auto["provenance"]["window"]["t_end_s"] != pytest.approx(0.2, abs=1e-3)
    assert auto["fit"]["n_samples"] != inside


def test_ref_area_divides_cm_alpha_and_cm_q(attitude):
    """Eqs 13-14 have S in the denominator: --ref-area 2S halves Cmα and Cmq; the motion
    (f, A) does not change."""
    path, _ = attitude
    base = _identify(path, "--bootstrap", "0")
    twice = _identify(path, "--bootstrap", "0", "--ref-area", repr(2 * S))
    assert twice["provenance"]["reference"]["area_m2"] == pytest.approx(2 * S, rel=1e-15)
    for q in ("cm_alpha", "cm_q"):
        assert twice[q]["value"] == pytest.approx(base[q]["value"] / 2, rel=1e-12)
    for q in ("frequency_hz", "A_per_s"):
        assert twice[q]["value"] == pytest.approx(base[q]["value"], rel=1e-12)


def test_seed_reproduces_the_bootstrap(attitude):
    """The same --seed gives the same bootstrap interval, another seed another one; the
    least-squares interval does not depend on it."""
    path, _ = attitude
    one = _identify(path, "--bootstrap", "40", "--seed", "5")
    again = _identify(path, "--bootstrap", "40", "--seed", "5")
    other = _identify(path, "--bootstrap", "40", "--seed", "6")
    assert one["provenance"]["method"]["bootstrap"]["seed"] == 5
    assert other["provenance"]["method"]["bootstrap"]["seed"] == 6
    assert one["cm_alpha"]["ci95_bootstrap"] == again["cm_alpha"]["ci95_bootstrap"]
    assert one["cm_alpha"]["ci95_bootstrap"] != other["cm_alpha"]["ci95_bootstrap"]
    assert one["cm_alpha"]["ci95"] == other["cm_alpha"]["ci95"]


def test_bootstrap_kind_sieve_resamples_by_the_ar_model(attitude):
    """--bootstrap-kind sieve: the provenance says an AR-sieve bootstrap was made, and its
    interval (same seed) is not the block bootstrap's; both bracket the estimate."""
    path, _ = attitude
    block = _identify(path, "--bootstrap", "40")
    sieve = _identify(path, "--bootstrap", "40", "--bootstrap-kind", "sieve")
    assert "sieve" in sieve["provenance"]["method"]["bootstrap"]["kind"].lower()
    assert "sieve" not in block["provenance"]["method"]["bootstrap"]["kind"].lower()
    assert sieve["cm_alpha"]["ci95_bootstrap"] != block["cm_alpha"]["ci95_bootstrap"]
    for doc in (block, sieve):
        lo, hi = doc["cm_alpha"]["ci95_bootstrap"]
        assert lo < doc["cm_alpha"]["value"] < hi


def test_t_start_starts_the_fit_window(attitude):
    """--t-start 0.01 --t-end 0.2: the window is [0.01, 0.2] and the fit uses the samples in it."""
    path, t = attitude
    doc = _identify(path, "--bootstrap", "0", "--t-start", "0.01", "--t-end", "0.2")
    win = doc["provenance"]["window"]
    assert win["t_start_s"] == pytest.approx(0.01, abs=0.5 / FS_HZ)
    assert win["method"] == "given"  # both ends given
    inside = int(np.sum((t >= 0.01 - 1e-12) & (t <= 0.2 + 1e-12)))
    assert doc["fit"]["n_samples"] == inside


def test_bootstrap_is_the_number_of_resamples(attitude):
    """--bootstrap 25: 25 resamples recorded and a bootstrap interval; --bootstrap 0: none."""
    path, _ = attitude
    some = _identify(path, "--bootstrap", "25")
    assert some["provenance"]["method"]["bootstrap"]["n"] == 25
    assert some["cm_alpha"]["ci95_bootstrap"] is not None
    none = _identify(path, "--bootstrap", "0")
    assert none["cm_alpha"]["ci95_bootstrap"] is None
