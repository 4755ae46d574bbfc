"""Army-Navy Basic Finner (ANF) at 30 mm calibre: the one place its dimensions live.

Geometry after Dupuis & Hathaway, DREV-TM-9703 (1997), §3.1/Table I, as
transcribed in ``shared/notes/reference-aero-data.md`` §2: a 10° half-angle cone
of 2.836 calibres (0.5/tan 10°) on a cylinder, 10 calibres long in all, four
rectangular fins of 1 × 1 calibre (chord × exposed span) at the base, 0.08 calibre
thick, CG 5.5 calibres from the nose.  Departures from the published shape (for
meshing; stated in the case README): the cone tip is cut flat at 1 mm radius
(0.033 cal), and the fins' leading and trailing edges are symmetric 14° wedges
(the report's 0.004-calibre leading-edge radius is not resolved; a blunt trailing
edge let the impulsive start pull the pressure behind it negative at M 2.375).

Axes: the virtual sharp cone tip is the origin, the body lies along +x, the free
stream is U = V (cos α, 0, sin α); vertical fins in the plane y = 0.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

from finned_body import Domain, FinnedBody, Fins, MeshSizes  # noqa: E402

__all__ = ["CG_X", "D", "DOMAIN", "FLOW", "MESH", "VARIANTS", "body"]

D = 0.030
"""Calibre [m]."""
L = 10.0 * D
"""Length, virtual cone tip to base [m]."""
CG_X = 5.5 * D
"""Centre of gravity, 5.5 calibres from the nose [m] (the moment reference of Table IX)."""

FLOW = {"mach": 2.375, "p_pa": 101325.0, "t_k": 293.15}
"""Table IX's Mach group 2.375; aeroballistic-range air (20 °C, standard pressure).
The runs are inviscid, so p and T only scale the forces (the coefficients depend on M)."""

THICKNESS = 0.08 * D
FINS = Fins(chord=1.0 * D, span=1.0 * D, thickness=THICKNESS, le_wedge=2.0 * THICKNESS,
            te_wedge=2.0 * THICKNESS)

VARIANTS = {
    "reference": FinnedBody(
        name="basic_finner",
        diameter=D,
        length=L,
        nose_length=0.5 * D / math.tan(math.radians(10.0)),
        nose_shape="cone",
        tip_radius=0.001,
        fins=FINS,
    ),
}

WAKE_AT_REST = True
"""Start with the gas behind the base at rest (foam_case.write_setfields): the impulsive
start from a uniform U∞ drove the pressure behind the base to zero at this Mach number."""

DOMAIN = Domain(x_in=-0.04, x_out=L + 0.12, radius=0.28)

MESH = MeshSizes(
    body=0.004,
    fins=0.002,
    tip=0.0015,
    base=0.004,
    cavity=0.004,
    wake=0.006,
    far=0.04,
    grow_distance=0.2,
    tip_zone=0.003,
    wake_length=0.06,
    wake_radius=0.025,
)

RUN_CONTROL = {
    # 0.37 ms per pass over the 0.3 m body at 815 m/s
    "min_time": 5.0e-4,
    "max_time": 1.2e-3,
    "window": 8.0e-5,
    "tolerance": 1.0e-3,
    "check_interval": 4.0e-5,
}
"""Run length and stop criterion of a run from scratch (flow times in s; see foam_case)."""

RESTART_CONTROL = {"min_time": 2.0e-4, "max_time": 6.0e-4, "window": 8.0e-5, "tolerance": 1.0e-3,
                   "check_interval": 4.0e-5}
"""The same for a restart at another angle of attack (times counted from the restart)."""


def body(variant: str = "reference") -> FinnedBody:
    """The model (one variant, ``reference``)."""
    try:
        return VARIANTS[variant]
    except KeyError:
        msg = f"unknown variant {variant!r}: expected one of {sorted(VARIANTS)}"
        raise KeyError(msg) from None
