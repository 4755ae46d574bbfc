"""Fixtures of the identification tests: the paper's conditions and synthetic oscillations."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.signal import lfilter

from aerodb.identify.coefficients import ModelReference
from cfd_postproc.flow import FreeStream

# The paper's model and CFD free stream (§2.1, §3.1): Iy = 9.3e-4 kg m², d = 40 mm,
# M = 2, p = 51 122 Pa, T = 166.7 K.
IY = 9.3e-4
D = 0.040
GAMMA, R_GAS = 1.4, 287.05


def paper_ab(
    cm_alpha: float, cm_q: float, p: float = 51122.0, t: float = 166.7, mach: float = 2.0
) -> tuple[float, float]:
    """A [1/s] and B [rad/s] of Eqs 13-14 (paper form), written out here on purpose."""
    rho = p / (R_GAS * t)
    v = mach * math.sqrt(GAMMA * R_GAS * t)
    s = math.pi * D**2 / 4
    a = rho * s * v * D**2 * cm_q / (4 * IY)
    b = math.sqrt(-rho * s * v**2 * D * cm_alpha / (2 * IY))
    return a, b


@pytest.fixture(scope="session")
def paper_flow() -> FreeStream:
    return FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)


@pytest.fixture(scope="session")
def paper_ref() -> ModelReference:
    return ModelReference(d_m=D, iy_kg_m2=IY)


def coloured(rng: np.random.Generator, n: int, phi: float) -> np.ndarray:
    """Unit-variance AR(1) noise with lag-one correlation ``phi`` (white for 0)."""
    e = rng.standard_normal(n)
    if phi:
        e = lfilter([1.0], [1.0, -phi], e) * math.sqrt(1 - phi**2)
    return e


def damped(
    t: np.ndarray,
    a: float,
    b: float,
    amp_deg: float = 2.0,
    phase: float = 0.3,
    offset_deg: float = 0.1,
) -> np.ndarray:
    """α(t) [deg] of Eq 12 plus offset, written out here on purpose."""
    return amp_deg * np.exp(a * t) * np.sin(b * t + phase) + offset_deg


@pytest.fixture
def signal() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """Factory: paper-like damped oscillation [deg] sampled at ``fs`` with AR(1) noise."""

    def make(
        rng: np.random.Generator,
        *,
        a: float,
        b: float,
        fs: float = 5000.0,
        duration: float = 0.3,
        sigma_deg: float = 0.1,
        phi: float = 0.0,
        **kw: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        t = np.arange(int(round(fs * duration))) / fs
        return t, damped(t, a, b, **kw) + sigma_deg * coloured(rng, t.size, phi)

    return make
