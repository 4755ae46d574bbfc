"""Model reference values and the paper's Eqs 13–14: (A, B) ⇄ (Cmq, Cmα).

The free oscillation of a model pivoting freely about its centre of gravity
(fixed pivot, no gravity, no spin, constant flow: paper §2.3) obeys

    Iy·θ'' = q∞·S·d·[Cmα·θ + (d/V)·(Cmq + Cmα̇)·θ']

whose solution is the damped sine of Eq 12, θ = θmax·e^{At}·sin(Bt + φ0), with

* Eq 13: A = ρ S V d² (Cmq + Cmα̇) / (4 Iy)                  [1/s]
* Eq 14: B² = −ρ S V² d Cmα / (2 Iy)                        [rad²/s²]

Eq 14 is the paper's small-damping form.  The exact solution of the equation
above has B² = ω0² − A² with ω0² = −ρ S V² d Cmα / (2 Iy); ``exact=True``
uses it (|Cmα| larger by A²/B², 0.36 % for the paper's test #2).

**Normalisation**: ballistic (McCoy), the pitch rate made dimensionless as
q·d/V, derivatives per radian, S = πd²/4 unless given, moments about the
rotation point (the centre of gravity of the MiRo rig).  Under the aircraft
normalisation q·d/(2V) the same decay gives twice the Cmq.

**What is measured**: with the pivot fixed, α̇ = q, so the decay measures the
sum Cmq + Cmα̇.  It is named ``cm_q`` throughout the package, as in the
paper's Table 2, and always labelled :data:`CM_Q_MEANING`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aerodb.errors import ConfigError, IdentificationError
from cfd_postproc.flow import FreeStream

__all__ = [
    "CM_Q_MEANING",
    "NORMALISATION",
    "ModelReference",
    "a_from_cm_q",
    "b_from_cm_alpha",
    "cm_alpha_from_b",
    "cm_alpha_scale",
    "cm_q_from_a",
    "cm_q_scale",
]

NORMALISATION = "ballistic qd/V"
"""How Cmq is made dimensionless (pitch rate q·d/V), stored with every result."""

CM_Q_MEANING = "Cmq+Cmα̇ (fixed pivot: α̇ = q), per rad, ballistic qd/V, about the pivot"
"""What the ``cm_q`` of this package is."""


@dataclass(frozen=True)
class ModelReference:
    """Reference values of the model.

    Attributes
    ----------
    d_m : float
        Reference length, the calibre d [m].
    iy_kg_m2 : float
        Transverse moment of inertia about the rotation point Iy [kg m²].
    area_m2 : float or None
        Reference area S [m²]; ``None`` means πd²/4.
    """

    d_m: float
    iy_kg_m2: float
    area_m2: float | None = None

    def __post_init__(self) -> None:
        for name in ("d_m", "iy_kg_m2", "area_m2"):
            value = getattr(self, name)
            if value is None and name == "area_m2":
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                msg = f"model reference: {name} must be a number, got {value!r}"
                raise ConfigError(msg)
            if not math.isfinite(value) or value <= 0.0:
                msg = f"model reference: {name} must be a positive finite number, got {value!r}"
                raise ConfigError(msg)
            object.__setattr__(self, name, float(value))

    @property
    def area(self) -> float:
        """Reference area S [m²] (πd²/4 unless given)."""
        return self.area_m2 if self.area_m2 is not None else math.pi * self.d_m**2 / 4.0

    def as_dict(self) -> dict[str, float]:
        """Return the reference values, SI, for provenance."""
        return {"d_m": self.d_m, "iy_kg_m2": self.iy_kg_m2, "area_m2": self.area}


def cm_q_scale(flow: FreeStream, ref: ModelReference) -> float:
    """Factor k with Cmq = k·A (Eq 13 solved for Cmq): k = 4 Iy / (ρ S V d²) [s]."""
    return 4.0 * ref.iy_kg_m2 / (flow.rho * ref.area * flow.velocity * ref.d_m**2)


def cm_alpha_scale(flow: FreeStream, ref: ModelReference) -> float:
    """Factor k with Cmα = −k·ω0² (Eq 14 solved for Cmα): k = 2 Iy / (ρ S V² d) [s²]."""
    return 2.0 * ref.iy_kg_m2 / (flow.rho * ref.area * flow.velocity**2 * ref.d_m)


def cm_q_from_a(a_per_s: float, flow: FreeStream, ref: ModelReference) -> float:
    """Cmq + Cmα̇ from the damping exponent A [1/s] (Eq 13), ballistic qd/V."""
    return cm_q_scale(flow, ref) * a_per_s


def a_from_cm_q(cm_q: float, flow: FreeStream, ref: ModelReference) -> float:
    """Damping exponent A [1/s] from Cmq + Cmα̇ (Eq 13)."""
    return cm_q / cm_q_scale(flow, ref)


def cm_alpha_from_b(
    b_rad_per_s: float,
    flow: FreeStream,
    ref: ModelReference,
    *,
    a_per_s: float = 0.0,
    exact: bool = False,
) -> float:
    """Cmα [1/rad] from the damped angular frequency B [rad/s] (Eq 14).

    Parameters
    ----------
    b_rad_per_s : float
        B = 2πf [rad/s].
    flow, ref
        Free stream and model reference values.
    a_per_s : float
        Damping exponent A [1/s]; used only when ``exact``.
    exact : bool
        Use ω0² = B² + A² instead of the paper's ω0² ≈ B².
    """
    omega0_sq = b_rad_per_s**2 + (a_per_s**2 if exact else 0.0)
    return -cm_alpha_scale(flow, ref) * omega0_sq


def b_from_cm_alpha(
    cm_alpha: float,
    flow: FreeStream,
    ref: ModelReference,
    *,
    a_per_s: float = 0.0,
    exact: bool = False,
) -> float:
    """Damped angular frequency B [rad/s] from Cmα (Eq 14; ``exact``: B² = ω0² − A²)."""
    omega0_sq = -cm_alpha / cm_alpha_scale(flow, ref)
    b_sq = omega0_sq - (a_per_s**2 if exact else 0.0)
    if b_sq <= 0.0:
        msg = f"Cmα = {cm_alpha!r} gives no oscillation (B² = {b_sq:.4g} rad²/s²)"
        raise IdentificationError(msg)
    return math.sqrt(b_sq)
