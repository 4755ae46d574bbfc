"""Free-stream conditions of a perfect gas.

This is the one implementation of the free stream in the project: the CFD
post-processing (dynamic pressure for the coefficients) and the free-oscillation
identification of :mod:`aerodb.identify` (ρ and V in Eqs 13–14 of the paper)
both use it.

All quantities are SI: Pa, K, kg/m³, m/s, Pa·s.  The gas is calorically perfect
with ratio of specific heats ``gamma`` (default 1.4) and specific gas constant
``gas_constant`` (default 287.05 J/(kg K), dry air).  Viscosity, needed only
for the Reynolds number, follows Sutherland's law for air
(μ_ref = 1.716e-5 Pa s at T_ref = 273.15 K, S = 110.4 K).

Examples
--------
The paper's CFD free stream (§3.1: M = 2, p = 51 122 Pa, T = 166.7 K):

>>> fs = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
>>> round(fs.rho, 4), round(fs.velocity, 2), round(fs.q, 0)
(1.0684, 517.66, 143142.0)

The tunnel's stagnation conditions (§4.1: p0 = 4.1 bar, T0 = 298 K):

>>> fs = FreeStream.from_stagnation(mach=2.0, p0_pa=4.1e5, t0_k=298.0)
>>> round(fs.p, 0), round(fs.t, 2)
(52400.0, 165.56)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import CaseFileError, ReferenceValueError

__all__ = ["DEFAULT_GAMMA", "DEFAULT_GAS_CONSTANT", "FreeStream", "sutherland_viscosity"]

DEFAULT_GAMMA = 1.4
"""Ratio of specific heats of air [-]."""
DEFAULT_GAS_CONSTANT = 287.05
"""Specific gas constant of dry air [J/(kg K)]."""

_MU_REF = 1.716e-5  # Pa s
_T_REF = 273.15  # K
_S_SUTHERLAND = 110.4  # K


def sutherland_viscosity(t_k: float) -> float:
    """Dynamic viscosity of air by Sutherland's law.

    Parameters
    ----------
    t_k : float
        Static temperature [K].

    Returns
    -------
    float
        Dynamic viscosity [Pa s].
    """
    return _MU_REF * (t_k / _T_REF) ** 1.5 * (_T_REF + _S_SUTHERLAND) / (t_k + _S_SUTHERLAND)


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        msg = f"free stream: {name} must be a positive finite number, got {value!r}"
        raise ReferenceValueError(msg)
    return value


@dataclass(frozen=True)
class FreeStream:
    """Static free-stream state of a perfect gas.

    Build it with :meth:`from_static` (M, p, T) or :meth:`from_stagnation`
    (M, p0, T0, isentropic); derived quantities are properties.

    Attributes
    ----------
    mach : float
        Mach number [-].
    p : float
        Static pressure [Pa].
    t : float
        Static temperature [K].
    gamma : float
        Ratio of specific heats [-].
    gas_constant : float
        Specific gas constant [J/(kg K)].
    basis : str
        How the state was given, e.g. ``"static"`` or ``"stagnation"``; kept for
        provenance (the paper's Cmα values depend on it, see §4.1 vs §3.1).
    """

    mach: float
    p: float
    t: float
    gamma: float = DEFAULT_GAMMA
    gas_constant: float = DEFAULT_GAS_CONSTANT
    basis: str = field(default="static", compare=False)

    def __post_init__(self) -> None:
        for name in ("mach", "p", "t", "gamma", "gas_constant"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        if self.gamma <= 1.0:
            msg = f"free stream: gamma must be > 1, got {self.gamma!r}"
            raise ReferenceValueError(msg)

    @classmethod
    def from_static(
        cls,
        mach: float,
        p_pa: float,
        t_k: float,
        *,
        gamma: float = DEFAULT_GAMMA,
        gas_constant: float = DEFAULT_GAS_CONSTANT,
    ) -> FreeStream:
        """Free stream from Mach number, static pressure [Pa] and temperature [K]."""
        return cls(mach, p_pa, t_k, gamma, gas_constant, basis="static")

    @classmethod
    def from_stagnation(
        cls,
        mach: float,
        p0_pa: float,
        t0_k: float,
        *,
        gamma: float = DEFAULT_GAMMA,
        gas_constant: float = DEFAULT_GAS_CONSTANT,
    ) -> FreeStream:
        """Free stream from Mach number and stagnation pressure [Pa] and temperature [K].

        Isentropic expansion: T = T0 / (1 + (γ−1)/2 M²), p = p0 (T/T0)^(γ/(γ−1)).
        """
        mach = _positive("mach", mach)
        p0 = _positive("p0", p0_pa)
        t0 = _positive("t0", t0_k)
        ratio = 1.0 + 0.5 * (gamma - 1.0) * mach * mach
        t = t0 / ratio
        p = p0 * ratio ** (-gamma / (gamma - 1.0))
        return cls(mach, p, t, gamma, gas_constant, basis="stagnation")

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any], *, where: str = "[flow]") -> FreeStream:
        """Free stream from a case file's ``[flow]`` table.

        Accepted keys: ``mach`` and either ``p_pa`` + ``t_k`` (static) or
        ``p0_pa`` + ``t0_k`` (stagnation); optional ``gamma`` and
        ``gas_constant``.  Anything else, a missing key or a non-number raises
        :class:`~cfd_postproc.errors.CaseFileError` naming the key.

        Parameters
        ----------
        table : mapping
            The parsed TOML table.
        where : str
            Where the table comes from, for messages (e.g. ``"case.toml [flow]"``).
        """
        allowed = {"mach", "p_pa", "t_k", "p0_pa", "t0_k", "gamma", "gas_constant"}
        unknown = sorted(set(table) - allowed)
        if unknown:
            msg = (
                f"{where}: unknown key(s) {', '.join(unknown)}; "
                f"allowed: {', '.join(sorted(allowed))}"
            )
            raise CaseFileError(msg)

        def number(key: str) -> float:
            if key not in table:
                msg = f"{where}: missing key {key!r}"
                raise CaseFileError(msg)
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, int | float):
                msg = f"{where}: key {key!r} must be a number, got {value!r}"
                raise CaseFileError(msg)
            return float(value)

        gas = {
            "gamma": number("gamma") if "gamma" in table else DEFAULT_GAMMA,
            "gas_constant": number("gas_constant")
            if "gas_constant" in table
            else DEFAULT_GAS_CONSTANT,
        }
        static = "p_pa" in table or "t_k" in table
        stagnation = "p0_pa" in table or "t0_k" in table
        if static == stagnation:
            msg = (
                f"{where}: give either p_pa and t_k (static) or p0_pa and t0_k "
                "(stagnation), not both or neither"
            )
            raise CaseFileError(msg)
        try:
            if static:
                return cls.from_static(number("mach"), number("p_pa"), number("t_k"), **gas)
            return cls.from_stagnation(number("mach"), number("p0_pa"), number("t0_k"), **gas)
        except ReferenceValueError as exc:
            msg = f"{where}: {exc}"
            raise CaseFileError(msg) from exc

    @property
    def rho(self) -> float:
        """Density [kg/m³], ρ = p / (R T)."""
        return self.p / (self.gas_constant * self.t)

    @property
    def speed_of_sound(self) -> float:
        """Speed of sound [m/s], a = √(γ R T)."""
        return math.sqrt(self.gamma * self.gas_constant * self.t)

    @property
    def velocity(self) -> float:
        """Flow speed [m/s], V = M a."""
        return self.mach * self.speed_of_sound

    @property
    def q(self) -> float:
        """Dynamic pressure [Pa], q = ½ ρ V² = ½ γ p M²."""
        return 0.5 * self.rho * self.velocity**2

    @property
    def p0(self) -> float:
        """Stagnation pressure [Pa] (isentropic)."""
        ratio = 1.0 + 0.5 * (self.gamma - 1.0) * self.mach**2
        return self.p * ratio ** (self.gamma / (self.gamma - 1.0))

    @property
    def t0(self) -> float:
        """Stagnation temperature [K]."""
        return self.t * (1.0 + 0.5 * (self.gamma - 1.0) * self.mach**2)

    @property
    def mu(self) -> float:
        """Dynamic viscosity [Pa s] (Sutherland's law for air)."""
        return sutherland_viscosity(self.t)

    @property
    def reynolds_per_m(self) -> float:
        """Unit Reynolds number ρ V / μ [1/m]."""
        return self.rho * self.velocity / self.mu

    def as_dict(self) -> dict[str, float | str]:
        """All given and derived quantities, SI, for reports and provenance."""
        return {
            "basis": self.basis,
            "mach": self.mach,
            "p_pa": self.p,
            "t_k": self.t,
            "gamma": self.gamma,
            "gas_constant": self.gas_constant,
            "rho_kg_m3": self.rho,
            "a_m_s": self.speed_of_sound,
            "v_m_s": self.velocity,
            "q_pa": self.q,
            "p0_pa": self.p0,
            "t0_k": self.t0,
            "re_per_m": self.reynolds_per_m,
        }
