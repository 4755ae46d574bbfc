"""Result types of the identification, with their JSON form.

Every number carries ``value``, ``sigma`` and ``ci95``; every test result
carries its provenance (input file and SHA-256, window, method, flow and
model reference values, normalisation) so the coefficient database can
ingest it as it is.  ``to_dict()`` is exactly what ``aerodb identify --json``
prints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "QUANTITIES",
    "Estimate",
    "IdentificationResult",
    "JointResult",
    "Pooled",
    "PooledBudget",
    "Provenance",
]

QUANTITIES = ("frequency_hz", "A_per_s", "B_rad_per_s", "cm_alpha", "cm_q")
"""The reported quantities, in the order of the JSON and the tables."""


def _clean(x: Any) -> Any:
    """Floats that JSON can hold (NaN/inf become None), recursively."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    return x


@dataclass(frozen=True)
class Estimate:
    """A value with its uncertainty.

    Attributes
    ----------
    value : float
    sigma : float
        Standard error, corrected for coloured residuals.
    ci95 : (float, float)
        95 % interval from ``sigma`` (value ± 1.96 σ, first-order propagation).
    sigma_white : float
        Standard error assuming white residuals, s²(JᵀJ)⁻¹ (for comparison).
    ci95_bootstrap : (float, float) or None
        2.5 and 97.5 percentiles of the residual block bootstrap.
    """

    value: float
    sigma: float
    ci95: tuple[float, float]
    sigma_white: float = float("nan")
    ci95_bootstrap: tuple[float, float] | None = None

    @classmethod
    def normal(
        cls,
        value: float,
        sigma: float,
        *,
        sigma_white: float = float("nan"),
        ci95_bootstrap: tuple[float, float] | None = None,
    ) -> Estimate:
        """Value ± 1.96 σ."""
        half = 1.959963984540054 * sigma
        return cls(
            float(value),
            float(sigma),
            (float(value - half), float(value + half)),
            float(sigma_white),
            ci95_bootstrap,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        out: dict[str, Any] = {
            "value": self.value,
            "sigma": self.sigma,
            "ci95": list(self.ci95),
            "sigma_white": self.sigma_white,
        }
        out["ci95_bootstrap"] = None if self.ci95_bootstrap is None else list(self.ci95_bootstrap)
        return _clean(out)


@dataclass(frozen=True)
class Pooled:
    """Pooled estimate over several tests.

    Attributes
    ----------
    value : float
        Mean of the per-test values.
    sigma : float
        Standard error of the mean from the between-test scatter, s/√n
        (with one test: that test's own σ).
    ci95 : (float, float)
        mean ± t_{0.975, n−1}·s/√n.
    scatter : float
        Between-test standard deviation s (NaN for one test).
    sigma_within : float
        Root mean square of the per-test σ: the scatter expected from the fits
        alone.  ``scatter`` ≫ ``sigma_within`` means an effect the fits do not
        model (set-up, flow, inertia).
    n : int
        Number of tests.
    """

    value: float
    sigma: float
    ci95: tuple[float, float]
    scatter: float
    sigma_within: float
    n: int

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return _clean(
            {
                "value": self.value,
                "sigma": self.sigma,
                "ci95": list(self.ci95),
                "scatter": self.scatter,
                "sigma_within": self.sigma_within,
                "n": self.n,
            }
        )


@dataclass(frozen=True)
class Provenance:
    """Where a result comes from.

    Attributes
    ----------
    source : str or None
        Input file.
    sha256 : str or None
        Its SHA-256.
    n_rows, n_skipped, n_gaps : int
        Rows of the table, rows skipped (NaN), separate gaps.
    window : dict
        ``t_start_s``, ``t_end_s``, ``method`` (given/auto).
    method : dict
        Model, estimator, covariance correction, bootstrap, exact relation, …
    flow : dict
        :meth:`cfd_postproc.flow.FreeStream.as_dict`.
    reference : dict
        :meth:`~.coefficients.ModelReference.as_dict`.
    normalisation : str
    cm_q_meaning : str
    software : str
        ``aerodb <version>``.
    source_metadata : dict
        What the input file said about itself (the tracking step's metadata).
    """

    source: str | None
    sha256: str | None
    n_rows: int
    n_skipped: int
    n_gaps: int
    window: dict[str, Any]
    method: dict[str, Any]
    flow: dict[str, Any]
    reference: dict[str, Any]
    normalisation: str
    cm_q_meaning: str
    software: str
    source_metadata: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return _clean(
            {
                "source": self.source,
                "sha256": self.sha256,
                "n_rows": self.n_rows,
                "n_skipped": self.n_skipped,
                "n_gaps": self.n_gaps,
                "window": dict(self.window),
                "method": dict(self.method),
                "flow": dict(self.flow),
                "reference": dict(self.reference),
                "normalisation": self.normalisation,
                "cm_q_meaning": self.cm_q_meaning,
                "software": self.software,
                "source_metadata": dict(self.source_metadata),
            }
        )


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """Cmα and Cmq (+Cmα̇) of one test.

    Attributes
    ----------
    label : str
        Name of the test (the file's stem).
    model : str
        ``"planar"`` (Eq 12 on α) or ``"epicyclic"`` (two arms on ξ = β + iα).
    estimates : dict of str to Estimate
        :data:`QUANTITIES`.
    fft_frequency_hz : float
        The paper's estimate of the frequency (FFT peak), on its own.
    cm_alpha_fft : float
        Cmα from that frequency by Eq 14: the paper's way.
    logdec_a_per_s : float
        A from the logarithmic decrement, on its own.
    cm_q_logdec : float
        Cmq from that A by Eq 13.
    fit : dict
        Fit details: amplitude, phase, offset, residual RMS, N, correlation of
        A and B, amplitude range, …
    planarity : dict or None
        With β: nonplanarity, is_planar, planar_fit_adequate, the two arms.
    provenance : Provenance
    fits : dict
        The fit objects (``"planar"``: :class:`~.planar.PlanarFit`, and
        ``"epicyclic"``: :class:`~.epicyclic.EpicyclicFit` with β), for plots
        and the joint fit; not serialised.
    flow : FreeStream
    reference : ModelReference
        The conditions the coefficients were computed with (also in the provenance).
    budget : Budget or None
        The full uncertainty budget of Cmα and Cmq (:mod:`.budget`) when
        uncertainties of the physical inputs were given; serialised as
        ``budget`` (the key is absent without one).
    """

    label: str
    model: str
    estimates: dict[str, Estimate]
    fft_frequency_hz: float
    cm_alpha_fft: float
    logdec_a_per_s: float
    cm_q_logdec: float
    fit: dict[str, Any]
    planarity: dict[str, Any] | None
    provenance: Provenance
    fits: dict[str, Any] = field(default_factory=dict, repr=False)
    flow: Any = field(default=None, repr=False)
    reference: Any = field(default=None, repr=False)
    budget: Any = field(default=None, repr=False)

    def __getitem__(self, name: str) -> Estimate:
        return self.estimates[name]

    def to_frame(self):
        """The estimates as a :class:`pandas.DataFrame`, one row per quantity.

        Columns: ``test``, ``model``, ``quantity`` (:data:`QUANTITIES`), ``unit``,
        ``value``, ``sigma`` (coloured-residual corrected), ``sigma_white``,
        ``ci95_low``, ``ci95_high``.
        """
        import pandas as pd

        units = {"frequency_hz": "Hz", "A_per_s": "1/s", "B_rad_per_s": "rad/s",
                 "cm_alpha": "1/rad", "cm_q": "1/rad"}
        rows = []
        for q in QUANTITIES:
            e = self.estimates[q]
            rows.append({"test": self.label, "model": self.model, "quantity": q,
                         "unit": units.get(q, ""), "value": e.value, "sigma": e.sigma,
                         "sigma_white": e.sigma_white, "ci95_low": e.ci95[0],
                         "ci95_high": e.ci95[1]})
        return pd.DataFrame(rows)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (what ``aerodb identify --json`` prints per test)."""
        out: dict[str, Any] = {"label": self.label, "model": self.model}
        out.update({q: self.estimates[q].to_dict() for q in QUANTITIES})
        out["paper_estimates"] = {
            "fft_frequency_hz": self.fft_frequency_hz,
            "cm_alpha_fft": self.cm_alpha_fft,
            "logdec_A_per_s": self.logdec_a_per_s,
            "cm_q_logdec": self.cm_q_logdec,
        }
        out["fit"] = dict(self.fit)
        out["planarity"] = None if self.planarity is None else dict(self.planarity)
        out["provenance"] = self.provenance.to_dict()
        if self.budget is not None:
            out["budget"] = self.budget.as_dict()
        return _clean(out)


@dataclass(frozen=True, eq=False)
class JointResult:
    """Joint fit of several tests with shared Cmα and Cmq.

    Attributes
    ----------
    estimates : dict of str to Estimate
        ``cm_alpha``, ``cm_q``; and ``frequency_hz``, ``A_per_s``,
        ``B_rad_per_s`` when all tests share the flow and model reference.
    labels : list of str
        The tests.
    method : dict
        How it was fitted.
    notes : list of str
        Warnings (e.g. a test whose planar fit is inadequate).
    """

    estimates: dict[str, Estimate]
    labels: list[str]
    method: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, name: str) -> Estimate:
        return self.estimates[name]

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        out: dict[str, Any] = {
            q: self.estimates[q].to_dict() if q in self.estimates else None for q in QUANTITIES
        }
        out.update(
            {"labels": list(self.labels), "method": dict(self.method), "notes": list(self.notes)}
        )
        return _clean(out)


@dataclass(frozen=True)
class PooledBudget:
    """Pooled value of one coefficient over several tests, with its budget.

    The statistical parts (the fits) are independent between the tests and
    are pooled by inverse-variance weights; the systematic parts (Iy, d, the
    flow, the frame rate, the reference point) are common to the tests and
    enter once: per input, the weighted sum of the tests' contributions
    (fully correlated), never divided by √n.

    Attributes
    ----------
    quantity : str
        ``cm_alpha`` or ``cm_q``.
    value : float
        Weighted mean Σwᵢxᵢ/Σwᵢ, wᵢ = 1/u_stat,ᵢ².
    u_statistical : float
        (Σwᵢ)^(−1/2).
    u_systematic : float
        √Σⱼ(Σᵢ w̃ᵢ cᵢⱼ uⱼ)², w̃ = w/Σw.
    u : float
        √(u_statistical² + u_systematic²).
    expanded : float
        k·u, k = 2.
    k : float
    chi2, dof, p_value : float, int, float
        χ² = Σwᵢ(xᵢ − x̄)² on n − 1 degrees of freedom and its upper-tail
        probability: the consistency of the tests within their statistical
        uncertainties (the systematic parts cancel in the differences).
    birge_ratio : float
        √(χ²/(n − 1)); ≈ 1 when the fits explain the scatter.
    consistent : bool or None
        p ≥ 0.05 (None for one test).
    u_birge : float
        u with the statistical part scaled by max(1, Birge ratio): the
        uncertainty if the excess scatter is taken as statistical.
    labels : list of str
    weights : list of float
        Normalised weights w̃ᵢ.
    contributions : dict of str to float
        Pooled systematic contribution per input (signed).
    notes : list of str
    """

    quantity: str
    value: float
    u_statistical: float
    u_systematic: float
    u: float
    expanded: float
    k: float
    chi2: float
    dof: int
    p_value: float
    birge_ratio: float
    consistent: bool | None
    u_birge: float
    labels: list[str]
    weights: list[float]
    contributions: dict[str, float]
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return _clean(
            {
                "value": self.value,
                "u_statistical": self.u_statistical,
                "u_systematic": self.u_systematic,
                "u": self.u,
                "expanded": self.expanded,
                "k": self.k,
                "chi2": self.chi2,
                "dof": self.dof,
                "p_value": self.p_value,
                "birge_ratio": self.birge_ratio,
                "consistent": self.consistent,
                "u_birge": self.u_birge,
                "labels": list(self.labels),
                "weights": list(self.weights),
                "contributions": dict(self.contributions),
                "notes": list(self.notes),
            }
        )
