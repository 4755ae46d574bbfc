"""Convergence statistics of solver histories against closed forms and a direct computation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from cfd_postproc.cli import cli
from cfd_postproc.errors import InsufficientDataError, InvalidArgumentError
from cfd_postproc.history import history_frame, window_stats
from cfd_postproc.io import read_force_coefficients, read_forces

RUN = Path(__file__).resolve().parents[2] / "cases/drev_isl_m2/cfd/cavity/aoa0/postProcessing"


def test_a_line_drifts_by_its_slope_times_the_window_and_an_even_wave_not_at_all():
    t = np.linspace(0.0, 2.0, 401)
    a, b, amp, w = 0.5, 0.03, 0.01, 2 * np.pi * 5
    frame = pd.DataFrame({"time": t, "line": a + b * t, "wave": a + amp * np.cos(w * (t - 1.0))})
    s = window_stats(frame, last=1.0)
    assert s.loc["line", "drift"] == pytest.approx(b * 2.0, rel=1e-12)
    assert s.loc["line", "mean"] == pytest.approx(a + b * 1.0, rel=1e-12)
    assert s.loc["line", "range"] == pytest.approx(b * 2.0, rel=1e-12)
    assert s.loc["wave", "drift"] == pytest.approx(0.0, abs=1e-15)  # even about the centre
    assert s.loc["wave", "range"] == pytest.approx(2 * amp, rel=1e-12)
    half = window_stats(frame, start=1.0)  # t >= 1: 201 samples
    assert half.loc["line", "n"] == 201 and half.loc["line", "t_start"] == 1.0
    with pytest.raises(InvalidArgumentError, match="no column"):
        window_stats(frame, columns=["Cd"])
    with pytest.raises(InsufficientDataError):
        window_stats(frame, start=1.999)


def test_force_history_columns_by_part():
    df = history_frame(read_forces(RUN / "forces"))
    for c in ("Fx_N", "Fx_p_N", "Fx_v_N", "My_Nm"):
        assert c in df.columns
    np.testing.assert_allclose(df["Fx_N"], df["Fx_p_N"] + df["Fx_v_N"], rtol=1e-9, atol=1e-12)


def test_the_command_gives_the_window_mean_of_the_solver_s_own_values(tmp_path):
    hist = read_force_coefficients(RUN / "forceCoeffs")
    t, cd = np.asarray(hist.time), np.asarray(hist.coefficients["Cd"])
    t0 = float(t[len(t) // 2])
    res = CliRunner().invoke(cli, ["history", str(RUN / "forceCoeffs"), "--from", str(t0),
                                   "--columns", "Cd", "--plot", str(tmp_path / "cd.png"),
                                   "--json"])
    assert res.exit_code == 0, res.output
    row = json.loads(res.stdout)["stats"][0]
    assert row["quantity"] == "Cd"
    assert row["mean"] == pytest.approx(cd[t >= t0].mean(), rel=1e-12)
    assert row["range"] == pytest.approx(np.ptp(cd[t >= t0]), rel=1e-12)
    assert (tmp_path / "cd.png").stat().st_size > 1000
