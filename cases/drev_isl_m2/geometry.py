"""DREV-ISL-like finned model at 40 mm calibre: the one place its dimensions live.

The DREV-ISL's real dimensions are not public (gap G1 of
``shared/notes/reference-aero-data.md``).  Every number below that is not the
calibre is an assumption, chosen from what the paper does say (40 mm calibre,
a body about 6 calibres long whose base cavity spans x/d ≈ 5-6 in Figs 10-12,
the centre of gravity 2.6 calibres from the base) and so that the centre of
pressure lands near Table 1's X_cp = Cmα,base/CNα ≈ 2.02 calibres ahead of the
base.  The case README lists them with their reasons.

Axes: the virtual sharp nose tip is the origin, the body lies along +x, the free
stream is U = V (cos α, 0, sin α); vertical fins in the plane y = 0.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from finned_body import Cavity, Domain, FinnedBody, Fins, MeshSizes  # noqa: E402

__all__ = ["CG_X", "D", "DOMAIN", "FLOW", "MESH", "VARIANTS", "body"]

D = 0.040
"""Calibre [m] (paper §2.1)."""
L = 6.0 * D
"""Length, virtual tip to base [m] (assumed: Figs 10-12 end at x/d = 6)."""
CG_X = L - 2.625 * D
"""Centre of gravity / centre of rotation, 2.625 calibres ahead of the base [m]
(the paper says "2.6 calibres"; 2.625 reproduces the free-flight Cmα = -4.29 from
Table 1's CFD values, notes §1.4; "180.7 mm from the base" does not)."""

FLOW = {"mach": 2.0, "p_pa": 51122.0, "t_k": 166.7}
"""Free stream of the paper's CFD (§3.1)."""

FINS = Fins(chord=1.0 * D, span=0.5 * D, thickness=0.002, le_wedge=0.004)

_BODY = {
    "diameter": D,
    "length": L,
    "nose_length": 3.0 * D,
    "nose_shape": "tangent_ogive",
    "tip_radius": 0.001,
    "fins": FINS,
}

CAVITY = Cavity(
    diameter=0.7 * D,  # 28 mm bore: 6 mm wall at the base
    x_bottom=3.1 * D,  # bottom just ahead of the CG, where the Cardan joint sits
    sting_diameter=0.35 * D,  # 14 mm sting
    x_sting_tip=CG_X,  # the sting ends at the centre of rotation, 11 mm off the bottom
)

VARIANTS = {
    "reference": FinnedBody(name="drev_isl_reference", cavity=None, **_BODY),
    "cavity": FinnedBody(name="drev_isl_cavity", cavity=CAVITY, **_BODY),
}

DOMAIN = Domain(x_in=-0.04, x_out=L + 0.12, radius=0.30)

MESH = MeshSizes(
    body=0.0035,
    fins=0.0016,
    tip=0.0012,
    base=0.0035,
    cavity=0.0035,
    wake=0.006,
    far=0.04,
    grow_distance=0.2,
    tip_zone=0.003,
    wake_length=0.08,
    wake_radius=0.03,
)


def body(variant: str) -> FinnedBody:
    """The model of a variant (``reference`` or ``cavity``)."""
    try:
        return VARIANTS[variant]
    except KeyError:
        msg = f"unknown variant {variant!r}: expected one of {sorted(VARIANTS)}"
        raise KeyError(msg) from None

RUN_CONTROL = {
    # from the uniform free stream: at least 1.3 flow passes over the body before the
    # stop criterion is checked, at most 3.5 (0.46 ms per pass at 518 m/s)
    "min_time": 6.0e-4,
    "max_time": 1.6e-3,
    "window": 1.0e-4,
    "tolerance": 1.0e-3,
    "check_interval": 5.0e-5,
}
"""Run length and stop criterion of a run from scratch (flow times in s; see foam_case)."""

RESTART_CONTROL = {"min_time": 2.5e-4, "max_time": 8.0e-4, "window": 1.0e-4, "tolerance": 1.0e-3,
                   "check_interval": 5.0e-5}
"""The same for a restart at another angle of attack (times counted from the restart)."""

CONTROL_BY_VARIANT = {
    # The cavity's pressure oscillates (a period of about 0.5 ms, Cd +-0.004 at 0 deg) and
    # its window means never meet the criterion in an affordable time on this machine:
    # shorter caps, the runs then end at the cap (their log_summary says so).
    "cavity": {"run": {"max_time": 1.0e-3}, "restart": {"max_time": 5.0e-4}},
}
"""Per-variant changes to RUN_CONTROL / RESTART_CONTROL."""
