"""Attitude figures: what they draw, their labels, the files they write."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from aerodb.stereo.attitude.layout import revolution_layout
from aerodb.stereo.attitude.plots import (
    attitude_figures,
    plot_angular_polar,
    plot_centre_position,
    plot_euler_angles,
    plot_pitch,
    save_figure,
)
from aerodb.stereo.attitude.pose import fit_pose
from aerodb.stereo.attitude.table import pose_fit_table


@pytest.fixture
def table() -> pd.DataFrame:
    """A planar damped oscillation at 30° from the pitch plane, with roll drift."""
    t = np.arange(400) / 2000.0
    amp = 2.0 * np.exp(-11.0 * t) * np.sin(2 * np.pi * 29.7 * t)
    alpha, beta = amp * np.cos(np.radians(30)), amp * np.sin(np.radians(30))
    rot = Rotation.from_euler("ZYX", np.stack([-beta, alpha, 20 * t], axis=1), degrees=True)
    layout = revolution_layout([0.08, 0.0, -0.1], 0.02, [0, 120, 240])
    centre = np.stack([1e-4 * np.sin(50 * t), np.zeros_like(t), -2e-4 * t], axis=1)
    pts = np.einsum("fij,nj->fni", rot.as_matrix(), layout.xyz_m) + centre[:, None, :]
    pts[100:110] = np.nan  # lost frames: gaps in the curves
    return pose_fit_table(fit_pose(layout, pts), t_s=t)


def _labels(fig) -> tuple[str, str]:
    ax = fig.axes[0]
    return ax.get_xlabel(), ax.get_ylabel()


def test_centre_position_in_mm(table: pd.DataFrame) -> None:
    fig = plot_centre_position(table)
    assert _labels(fig) == ("time t [s]", "position [mm]")
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines] == ["x", "y", "z"]
    np.testing.assert_allclose(lines[2].get_ydata(), table["z_m"] * 1e3)
    assert np.isnan(lines[0].get_ydata()[105])
    rel = plot_centre_position(table, relative=True)
    assert rel.axes[0].get_ylabel() == "displacement [mm]"
    assert np.nanmean(rel.axes[0].get_lines()[2].get_ydata()) == pytest.approx(0.0, abs=1e-12)


def test_euler_angles_and_pitch(table: pd.DataFrame) -> None:
    fig = plot_euler_angles(table)
    assert _labels(fig) == ("time t [s]", "angle [deg]")
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert labels == ["roll φ", "pitch θ", "yaw ψ"]
    np.testing.assert_allclose(fig.axes[0].get_lines()[1].get_ydata(), table["pitch_deg"])
    assert len(plot_euler_angles(table, roll=False).axes[0].get_lines()) == 2
    t = table["t_s"].to_numpy()
    fig = plot_pitch(table, model=(t, 2.0 * np.exp(-11.0 * t)))
    assert _labels(fig) == ("time t [s]", "pitch θ [deg]")
    assert len(fig.axes[0].get_lines()) == 2


def test_angular_polar_draws_alpha_against_beta(table: pd.DataFrame) -> None:
    fig = plot_angular_polar(table)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("sideslip β [deg]", "angle of attack α [deg]")
    motion, axis = ax.get_lines()[:2]
    np.testing.assert_allclose(motion.get_xdata(), table["beta_deg"])
    np.testing.assert_allclose(motion.get_ydata(), table["alpha_deg"])
    # the principal axis is the 30° plane of the oscillation
    x, y = axis.get_xdata(), axis.get_ydata()
    assert np.degrees(np.arctan2(x[1] - x[0], y[1] - y[0])) % 180 == pytest.approx(30.0, abs=0.1)
    assert "30.0° from α" in axis.get_label()
    assert ax.get_aspect() == 1.0


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_figures_written(tmp_path: Path, table: pd.DataFrame, fmt: str) -> None:
    paths = attitude_figures(table, tmp_path / "figs", fmt=fmt, prefix="run12_")
    assert set(paths) == {"centre", "euler", "pitch", "polar"}
    for p in paths.values():
        assert p.name.startswith("run12_") and p.suffix == f".{fmt}"
        head = p.read_bytes()[:200]
        assert head.startswith(b"\x89PNG") if fmt == "png" else b"<svg" in p.read_bytes()[:2000]
        assert len(head) > 0


def test_bad_format(tmp_path: Path, table: pd.DataFrame) -> None:
    with pytest.raises(ValueError, match=r"format '\.jpg' is not supported; use \.png or \.svg"):
        save_figure(plot_pitch(table), tmp_path / "p.jpg")
