"""Monte-Carlo coverage of the 95 % intervals of the damped-sine fit.

Not a timing: the calibration table of the README.  For each noise case,
``--trials`` paper-like signals (Cmα −4.55, Cmq −37.1: A = −11.09 1/s,
f = 29.86 Hz, 2 deg amplitude) are fitted and the share of intervals that
contain the true A and B is printed for the white-residual covariance
s²(JᵀJ)⁻¹, the coloured-residual covariance with R(k) from an AR model
(the default, the reported ``ci95``) and from a Parzen-tapered sample
autocorrelation; with ``--bootstrap`` also the block and AR-sieve bootstrap
percentile intervals (slow).  A calibrated interval covers 95 %; with 200
trials the binomial scatter is ±1.5 %.

Run from the repository root (with the project installed, or ``PYTHONPATH=.``):
``python bench/coverage_identify.py [--trials 200] [--bootstrap]``
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.signal import lfilter

from aerodb.identify.planar import damped_sine_jacobian, fit_planar
from aerodb.identify.uncertainty import coloured_covariance

A_TRUE, B_TRUE = -11.09, 2 * np.pi * 29.86

CASES = [
    # label, sampling rate [Hz], noise RMS [deg], kind, parameter
    ("white", 5000, 0.1, "ar1", 0.0),
    ("AR(1) 0.8", 5000, 0.1, "ar1", 0.8),
    ("AR(1) 0.95", 5000, 0.1, "ar1", 0.95),
    ("AR(1) 0.9, 2 kHz", 2000, 0.1, "ar1", 0.9),
    ("AR(1) 0.98, 20 kHz", 20000, 0.05, "ar1", 0.98),
    ("moving average 10", 5000, 0.1, "ma", 10),
    ("resonance 90 Hz r0.99", 5000, 0.1, "ar2", 0.99),
    ("resonance 90 Hz r0.97, 2 kHz", 2000, 0.1, "ar2", 0.97),
]


def noise(rng, n, fs, kind, par):
    e = rng.standard_normal(n)
    if kind == "ar1" and par:
        return lfilter([1], [1, -par], e) * np.sqrt(1 - par**2)
    if kind == "ma":
        k = int(par)
        return np.convolve(rng.standard_normal(n + k - 1), np.ones(k) / np.sqrt(k), "valid")
    if kind == "ar2":  # a lightly damped line at 90 Hz (rig vibration)
        w = 2 * np.pi * 90 / fs
        x = lfilter([1], [1, -2 * par * np.cos(w), par * par], e)
        return x / x.std()
    return e


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--bootstrap", action="store_true", help="also the bootstrap (slow)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cases", type=str, default="", help="comma-separated case numbers (0-7)")
    args = ap.parse_args()
    truth = np.array([A_TRUE, B_TRUE])
    cols = ["white", "ar", "parzen"] + (["block", "sieve"] if args.bootstrap else [])
    print(f"{'case':<30}" + "".join(f"{c + ' A/B':>14}" for c in cols))
    chosen = [int(c) for c in args.cases.split(",")] if args.cases else range(len(CASES))
    for label, fs, sig, kind, par in (CASES[i] for i in chosen):
        rng = np.random.default_rng(args.seed)
        hits = {c: np.zeros(2) for c in cols}
        for k in range(args.trials):
            t = np.arange(int(0.3 * fs)) / fs
            y = np.deg2rad(2.0) * np.exp(A_TRUE * t) * np.sin(B_TRUE * t + 0.3)
            y = y + np.deg2rad(0.1) + np.deg2rad(sig) * noise(rng, t.size, fs, kind, par)
            fit = fit_planar(t, y, t_start_s=0.0, t_end_s=t[-1])
            est = fit.theta[:2]
            jac = damped_sine_jacobian(fit.t - fit.t_ref_s, fit.theta)
            cov_p, _ = coloured_covariance(jac, fit.residual, method="parzen")
            for c, cov in (("white", fit.cov_white), ("ar", fit.cov), ("parzen", cov_p)):
                hits[c] += np.abs(est - truth) <= 1.96 * np.sqrt(np.diag(cov)[:2])
            if args.bootstrap:
                for c in ("block", "sieve"):
                    bf = fit_planar(
                        t, y, t_start_s=0.0, t_end_s=t[-1], n_bootstrap=200, rng=k, bootstrap_kind=c
                    )
                    lo, hi = np.percentile(bf.bootstrap[:, :2], [2.5, 97.5], axis=0)
                    hits[c] += (lo <= truth) & (truth <= hi)
        row = "".join(f"{h[0] / args.trials:>8.3f}/{h[1] / args.trials:.3f}" for h in hits.values())
        print(f"{label:<30}{row}", flush=True)


if __name__ == "__main__":
    main()
