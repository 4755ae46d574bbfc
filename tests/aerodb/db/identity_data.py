"""Results as ``aerodb run`` stores them, built from closed-form truths (no solver, no tracking).

* :func:`sweep_document`: a ``cfd-postproc sweep --json`` result of a model
  whose loads are linear in α: CN = CNα·α, Cm about the CG = Cmα·α, so Cm about
  the base follows from the transfer Cm_base = Cm_cg + CN·x_cg/d (the base is
  x_cg behind the CG; moments positive nose up).  The profile method gives the
  same slopes times ``PROFILE_FACTOR``.
* :func:`identify_document`: an ``aerodb identify --json`` result with named
  tests (planar model), their pooled mean and joint fit.

The adapters turn these into records (:func:`aerodb.db.io.records_from_sweep`,
:func:`aerodb.db.io.records_from_identify`), exactly as ``aerodb run`` does.
"""

from __future__ import annotations

import math
from typing import Any

D = 0.04
X_CG = 0.105  # from the base
CN_ALPHA = {"reference": 12.0, "cavity": 11.5}
CM_ALPHA_CG = {"reference": -4.40, "cavity": -4.30}
PROFILE_FACTOR = 0.95
ALPHAS_DEG = (0.0, 1.0, 2.0)
SYNTHETIC_FACILITY = "MiRo rig (SYNTHETIC recordings)"


def cm_alpha_base(variant: str, factor: float = 1.0) -> float:
    """Cmα about the base: Cmα_cg + CNα·x_cg/d (the moment transfer)."""
    return factor * (CM_ALPHA_CG[variant] + CN_ALPHA[variant] * X_CG / D)


def _sweep(variant: str, factor: float, mach: float) -> tuple[dict[str, Any], dict[str, Any]]:
    # a Mach dependence, so that values at different Mach numbers differ
    k = factor * (1.0 + 0.1 * (mach - 2.0))
    alphas = [math.radians(a) for a in ALPHAS_DEG]
    cna, cma = k * CN_ALPHA[variant], k * CM_ALPHA_CG[variant]
    cg = {
        "alpha_rad": alphas,
        "CX": [0.3] * len(alphas),
        "CN": [cna * a for a in alphas],
        "Cm": [cma * a for a in alphas],
        "cx0": 0.3,
        "cx0_method": "mean",
        "cn_alpha": cna,
        "cn_alpha_stderr": 0.0,
        "cm_alpha": cma,
        "cm_alpha_stderr": 0.0,
    }
    base = {"cm_alpha": cma + cna * X_CG / D, "cm_alpha_stderr": 0.0}
    return cg, base


def sweep_document(mach: float = 2.0, *, profiles: bool = True) -> dict[str, Any]:
    """The sweep result of both variants at one Mach number (see the module docstring)."""
    configurations = {}
    for variant in CN_ALPHA:
        cg, base = _sweep(variant, 1.0, mach)
        conf: dict[str, Any] = {
            "variant": variant,
            "solver": "OpenFOAM 11 rhoCentralFoam",
            "p_ref_pa": 51122.0,
            "patches": ["body"],
            "runs": [
                {"alpha_deg": a, "inputs": {f"{variant}/M{mach:g}/a{a:g}.vtk": f"{i + 1:x}" * 64}}
                for i, a in enumerate(ALPHAS_DEG)
            ],
            "sweep_cg": cg,
            "sweep_base": base,
        }
        if profiles:
            pcg, pbase = _sweep(variant, PROFILE_FACTOR, mach)
            conf["profile_sweep_cg"], conf["profile_sweep_base"] = pcg, pbase
        configurations[variant] = conf
    return {
        "format": "cfd_postproc.sweep",
        "model": {"name": "DREV-ISL", "d_m": D, "x_cg_from_base_m": X_CG, "length_m": 0.4,
                  "notes": ""},
        "flow": {"mach": mach, "re_per_m": 1.0e7, "p_pa": 51122.0, "t_k": 166.7},
        "configurations": configurations,
    }


TESTS = {"#1": (-4.47, -35.0), "#2": (-4.55, -37.1), "#3": (-4.45, -37.3)}
"""Cmα and Cmq+Cmα̇ of each test."""


def _q(value: float, sigma: float) -> dict[str, Any]:
    return {"value": value, "sigma": sigma, "ci95": [value - 2 * sigma, value + 2 * sigma]}


def identify_document(names: tuple[str, ...] = ("#1", "#2", "#3")) -> dict[str, Any]:
    """``aerodb identify --json`` of the named tests: each, their mean and a joint fit."""
    tests = []
    for n in names:
        cma, cmq = TESTS[n]
        tests.append({
            "name": n,
            "cm_alpha": _q(cma, 0.01),
            "cm_q": _q(cmq, 0.5),
            "provenance": {
                "source": f"miro/{n.strip('#')}.parquet",
                "sha256": f"{int(n.strip('#')):x}" * 64,
                "flow": {"mach": 2.0, "p_pa": 51122.0, "t_k": 166.7, "re_per_m": 1.0e7},
                "reference": {"d_m": D},
                "method": {"model": "planar"},
            },
        })
    mean_a = sum(TESTS[n][0] for n in names) / len(names)
    mean_q = sum(TESTS[n][1] for n in names) / len(names)
    return {
        "tests": tests,
        "pooled": {"cm_alpha": _q(mean_a, 0.02), "cm_q": _q(mean_q, 0.4)},
        "joint": {"cm_alpha": _q(mean_a + 0.001, 0.01), "cm_q": _q(mean_q + 0.1, 0.3),
                  "labels": list(names)},
    }
