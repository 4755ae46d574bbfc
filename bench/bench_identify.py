"""Benchmark of the free-oscillation fit against scipy.optimize.curve_fit.

Two jobs on one paper-like signal (Cmα −4.55, Cmq −37.1 → A = −11.09 1/s,
f = 29.86 Hz; 2 deg amplitude, 0.1 deg white noise; 20 000 samples at 20 kHz):

1. one fit: :func:`aerodb.identify.fit_planar` (FFT and log-decrement start
   values, Levenberg–Marquardt with the analytic Jacobian, white and coloured
   covariances) against ``curve_fit`` of the same model (finite-difference
   Jacobian, its own covariance), started from the same start values;
2. a 1 000-resample residual block bootstrap: ours refits all resamples at
   once (vectorised); the peer is ``curve_fit`` on each resample in a loop,
   started from the estimate, on the same resamples.

Prints the median of several runs of each (ours and the peer's alternate, so
that both see the same load of the shared machine), and the ratio peer/ours.

Goals (issue #20): one fit < 30 ms; the 1 000-resample bootstrap < 3 s.

Run from the repository root (with the project installed, or ``PYTHONPATH=.``):
``python bench/bench_identify.py [--repeats N]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.optimize import curve_fit

from aerodb.identify.planar import damped_sine, fit_planar
from aerodb.identify.spectral import fft_frequency, log_decrement
from aerodb.identify.uncertainty import block_indices, block_length

N, FS = 20_000, 20_000.0
A_TRUE, B_TRUE = -11.09, 2 * np.pi * 29.86


def signal(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(N) / FS
    rng = np.random.default_rng(seed)
    y = np.deg2rad(2.0) * np.exp(A_TRUE * t) * np.sin(B_TRUE * t + 0.3)
    return t, y + np.deg2rad(0.1) * rng.standard_normal(N)


def model(t, a, b, c, s, off):
    """Same parameterisation as ours: off + e^{At}(c sin Bt + s cos Bt)."""
    return off + np.exp(a * t) * (c * np.sin(b * t) + s * np.cos(b * t))


def median_times(fn_a, fn_b, repeats: int) -> tuple[float, float]:
    """Medians of alternating runs of two jobs (so both see the same machine load)."""
    ta, tb = [], []
    for _ in range(repeats):
        for fn, out in ((fn_a, ta), (fn_b, tb)):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
    return statistics.median(ta), statistics.median(tb)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="runs of the single fit")
    ap.add_argument("--boot-repeats", type=int, default=5, help="runs of the bootstrap")
    ap.add_argument("--n-boot", type=int, default=1000)
    args = ap.parse_args()
    t, y = signal()

    # start values for the peer: the same FFT and log-decrement estimates we start from
    f0 = fft_frequency(t, y).frequency_hz
    a0 = log_decrement(t, y, f0).a_per_s
    b0 = 2 * np.pi * f0
    env = np.exp(a0 * t)
    basis = np.column_stack((env * np.sin(b0 * t), env * np.cos(b0 * t), np.ones_like(t)))
    p0 = [a0, b0, *np.linalg.lstsq(basis, y, rcond=None)[0]]

    ours = fit_planar(t, y, t_start_s=0.0, t_end_s=t[-1])
    peer, _ = curve_fit(model, t, y, p0=p0)
    assert np.allclose(ours.theta[:2], peer[:2], rtol=1e-6), (ours.theta, peer)

    t_ours, t_peer = median_times(
        lambda: fit_planar(t, y, t_start_s=0.0, t_end_s=t[-1]),
        lambda: curve_fit(model, t, y, p0=p0),
        args.repeats,
    )
    print(f"one fit, {N} samples (median of {args.repeats}):")
    print(f"  aerodb fit_planar           {1e3 * t_ours:9.1f} ms")
    print(f"  scipy curve_fit             {1e3 * t_peer:9.1f} ms")
    print(f"  ratio curve_fit / aerodb    {t_peer / t_ours:9.2f}   (goal: aerodb < 30 ms)")

    # bootstrap: identical resamples for both
    tau = ours.t - ours.t_ref_s
    fitted = damped_sine(tau, ours.theta)
    centred = ours.residual - ours.residual.mean()
    block = block_length(ours.residual)
    idx = block_indices(tau.size, args.n_boot, block, np.random.default_rng(1))
    ys = fitted + centred[idx]

    def ours_boot() -> None:
        fit_planar(t, y, t_start_s=0.0, t_end_s=t[-1], n_bootstrap=args.n_boot, rng=1)

    def peer_boot() -> None:
        for row in ys:  # the peer has no batch mode: one curve_fit per resample
            curve_fit(model, tau, row, p0=ours.theta)

    tb_ours, tb_peer = median_times(ours_boot, peer_boot, args.boot_repeats)
    tb_ours -= t_ours  # the bootstrap alone
    print(f"bootstrap, {args.n_boot} refits of {N} samples (median of {args.boot_repeats}):")
    print(f"  aerodb (vectorised refits)  {tb_ours:9.2f} s")
    print(f"  scipy curve_fit loop        {tb_peer:9.2f} s")
    print(f"  ratio curve_fit / aerodb    {tb_peer / tb_ours:9.2f}   (goal: aerodb < 3 s)")


if __name__ == "__main__":
    main()
