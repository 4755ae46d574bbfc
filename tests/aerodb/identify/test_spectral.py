"""Start values and window selection."""

from __future__ import annotations

import numpy as np
import pytest

from aerodb.errors import IdentificationError
from aerodb.identify.spectral import (
    fft_frequency,
    log_decrement,
    noise_sigma,
    select_window,
    uniform_resample,
)

from .conftest import damped


def test_fft_interpolates_between_bins():
    # 0.3 s record: bins are 3.3 Hz wide; the interpolated peak must do far better
    t = np.arange(1500) / 5000
    for f in (29.53, 29.60, 29.86):
        est = fft_frequency(t, np.sin(2 * np.pi * f * t + 0.4))
        assert est.frequency_hz == pytest.approx(f, abs=0.02)
        assert est.resolution_hz == pytest.approx(1 / 0.3, rel=1e-3)
        assert est.peak_to_floor > 100


def test_fft_of_complex_signal_gives_signed_frequency():
    t = np.arange(2000) / 5000
    xi = 1.0 * np.exp(2j * np.pi * 31 * t) + 0.5 * np.exp(-2j * np.pi * 28 * t)
    assert fft_frequency(t, xi).frequency_hz == pytest.approx(31, abs=0.05)
    assert fft_frequency(t, np.conj(xi)).frequency_hz == pytest.approx(-31, abs=0.05)
    other = fft_frequency(t, np.conj(xi), positive_only=True)
    assert other.frequency_hz == pytest.approx(28, abs=0.05)


def test_log_decrement_recovers_a():
    t = np.arange(3000) / 10000
    y = damped(t, -11.09, 187.6, offset_deg=0.2)
    est = log_decrement(t, y, 29.86)
    assert est.a_per_s == pytest.approx(-11.09, rel=0.02)
    assert est.offset == pytest.approx(0.2, abs=0.01)
    assert est.n_peaks >= 10


def test_log_decrement_needs_half_periods():
    t = np.arange(200) / 10000
    with pytest.raises(IdentificationError, match="half periods"):
        log_decrement(t, np.sin(2 * np.pi * 30 * t), 30.0)


def test_noise_sigma_of_white_noise_on_a_slow_signal():
    rng = np.random.default_rng(3)
    t = np.arange(20000) / 20000
    y = np.sin(2 * np.pi * 30 * t) + 0.05 * rng.standard_normal(t.size)
    assert noise_sigma(y) == pytest.approx(0.05, rel=0.05)


def test_auto_window_skips_the_perturbation_and_the_noise_tail():
    # perturbation device: a ramp to 2 deg over 15 ms, release at t0, free decay after
    fs, t0 = 20000, 0.015
    t = np.arange(int(0.6 * fs)) / fs
    b, a = 2 * np.pi * 29.86, -11.09
    y = np.where(t < t0, 2.0 * t / t0, 2.0 * np.exp(a * (t - t0)) * np.cos(b * (t - t0)))
    y = y + 0.02 * np.random.default_rng(0).standard_normal(t.size)
    win = select_window(t, y)
    assert win.method == "auto"
    assert win.t_start_s == pytest.approx(t0, abs=0.002)
    # 5 % of the start amplitude is reached after ln(20)/11.09 = 0.27 s
    assert 0.25 < win.t_end_s - t0 < 0.32
    given = select_window(t, y, t_start_s=0.02)
    assert given.t_start_s == 0.02 and given.method == "given start, auto end"


@pytest.mark.parametrize("phase", [0.3 * np.pi, 0.5 * np.pi, 1.2 * np.pi])
def test_auto_window_skips_a_release_transient_over_the_first_swings(phase):
    # the synthetic rig's release: a transient 1 deg (1 - t/tp)^3 added to the pitch for
    # t < tp = 20 ms over a free decay from t = 0, so the first swing is the largest
    # (0.5 pi is the bundled recipes' phase)
    from aerodb.identify.planar import fit_planar

    fs, tp = 20000, 0.02
    t = np.arange(int(0.3 * fs)) / fs
    b, a = 2 * np.pi * 29.7, -11.0
    clean = 2.0 * np.exp(a * t) * np.sin(b * t + phase) + 0.1
    y = clean + np.where(t < tp, 1.0 * (1 - t / tp) ** 3, 0.0)
    y += 0.005 * np.random.default_rng(1).standard_normal(t.size)
    win = select_window(t, y)
    # what is left of the transient at the start is below the noise ...
    assert (1 - min(win.t_start_s / tp, 1.0)) ** 3 < 0.01
    # ... so the damping comes out right (from the largest swing it is 2-18 % off)
    assert fit_planar(t, y).a_per_s == pytest.approx(a, rel=5e-3)
    # and with no transient the start stays at the largest swing
    assert select_window(t, clean).t_start_s < 0.5 / 29.7


def test_auto_window_never_starts_on_the_first_sample():
    # a record that begins on its largest value (here inside the release transient) was
    # cut there: that is no swing to start from
    from aerodb.identify.planar import fit_planar

    fs, tp = 20000, 0.02
    t = np.arange(int(0.3 * fs)) / fs
    b, a = 2 * np.pi * 29.7, -11.0
    y = 2.0 * np.exp(a * t) * np.sin(b * t + 0.75 * np.pi) + 0.1
    y += np.where(t < tp, 1.0 * (1 - t / tp) ** 3, 0.0)
    win = select_window(t, y)
    assert win.t_start_s > 0.005
    assert fit_planar(t, y).a_per_s == pytest.approx(a, rel=1e-2)


def test_empty_window_is_an_error():
    t = np.arange(100) / 100.0
    with pytest.raises(IdentificationError, match="empty window"):
        select_window(t, np.sin(t), t_start_s=0.5, t_end_s=0.4)


def test_uniform_resample_bridges_gaps():
    t = np.array([0.0, 0.1, 0.2, 0.5, 0.6])
    tu, yu = uniform_resample(t, 2 * t)
    assert np.allclose(np.diff(tu), 0.1)
    assert np.allclose(yu, 2 * tu)
