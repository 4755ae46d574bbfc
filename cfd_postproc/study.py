"""The CFD study of a case: every configuration and angle to CX0, CNα, Cmα and Table 1.

This module drives the others: it reads each run's exports (through
:mod:`cfd_postproc.io`), integrates them (:mod:`cfd_postproc.integrate`),
forms the coefficients about the centre of gravity and about the base
(:mod:`cfd_postproc.coefficients`), fits the α sweep, cuts the inclination-plane
profiles (:mod:`cfd_postproc.profiles`) and compares the configurations
(:mod:`cfd_postproc.cavity`).  It is what ``cfd-postproc sweep CASE.toml``
prints and what ``aerodb run`` stores.

Decisions
---------
* ``p_ref`` defaults to the free-stream static pressure: per-patch loads are
  then those of the gauge pressure (the total over a closed body does not
  depend on it).
* Coefficients are about the case's ``cg_m`` (the centre of rotation of the
  rig); Cmα about the base is transferred exactly by refitting Cm about it.
* The cavity metric (paper §3.2) is computed at every non-zero angle where the
  configuration names ``cavity_patches``: outer profiles from
  ``outer_patches`` (default: every patch that is not a cavity patch).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ._frozen import FrozenDict
from .case import CfdCase, CfdConfiguration, CfdRun
from .cavity import CavityMetric, cavity_metric, compare_configurations
from .coefficients import BodyCoefficients, SweepResult, body_coefficients, fit_sweep
from .digest import sha256_file
from .errors import CaseFileError, InsufficientDataError, ProfileError
from .integrate import IntegrationResult, integrate_pressure
from .profile_method import ProfileCoefficients, compare_methods, estimate_from_profiles
from .profiles import classify_exported, inclination_plane_profiles
from .surface import Profile

__all__ = [
    "CaseAnalysis",
    "ConfigurationAnalysis",
    "RunAnalysis",
    "analyse_case",
    "analyse_configuration",
    "file_sha256",
]


file_sha256 = sha256_file
"""SHA-256 of a file or a folder's files (:func:`cfd_postproc.digest.sha256_file`)."""


@dataclass(frozen=True, eq=False)
class RunAnalysis:
    """One angle of one configuration.

    Attributes
    ----------
    run : CfdRun
        The run definition.
    integration : IntegrationResult
        Pressure loads about the centre of gravity (p_ref as documented).
    coefficients : BodyCoefficients
        Total coefficients about the centre of gravity.
    coefficients_base : BodyCoefficients
        Total coefficients about the base centre.
    patch_coefficients : Mapping[str, BodyCoefficients]
        Per-patch coefficients about the centre of gravity.
    profiles : tuple of Profile
        Inclination-plane profiles cut from the surface, labelled by patch.
    exported_profiles : tuple of Profile
        The run's exported line samples, located on the body
        (:func:`~cfd_postproc.profiles.classify_exported`), labelled by set.
    inputs : Mapping[str, str]
        Input file → SHA-256.
    profile_estimate : ProfileCoefficients or None
        The profile method's coefficients about the centre of gravity
        (:mod:`cfd_postproc.profile_method`), None when the profiles do not
        allow it (``profile_note`` says why).
    profile_estimate_base : ProfileCoefficients or None
        The same about the base.
    profile_note : str
        Why there is no profile estimate, if there is none.
    """

    run: CfdRun
    integration: IntegrationResult
    coefficients: BodyCoefficients
    coefficients_base: BodyCoefficients
    patch_coefficients: Mapping[str, BodyCoefficients]
    profiles: tuple[Profile, ...]
    inputs: Mapping[str, str]
    exported_profiles: tuple[Profile, ...] = ()
    profile_estimate: ProfileCoefficients | None = None
    profile_estimate_base: ProfileCoefficients | None = None
    profile_note: str = ""

    def method_comparison(self) -> pd.DataFrame | None:
        """Per-patch CX, CN, Cm from the surface and from the profiles, and their differences."""
        if self.profile_estimate is None:
            return None
        return compare_methods(dict(self.patch_coefficients), self.profile_estimate)

    def profile(self, label: str, side: str) -> Profile | None:
        """The profile of a patch (label) and side, if there is one."""
        for p in self.profiles:
            if p.label == label and p.side == side:
                return p
        return None


@dataclass(frozen=True, eq=False)
class ConfigurationAnalysis:
    """All angles of one configuration and its sweep fit.

    Attributes
    ----------
    configuration : CfdConfiguration
        The definition.
    runs : tuple of RunAnalysis
        Sorted by α.
    sweep : SweepResult
        CX0, CNα, Cmα about the centre of gravity.
    sweep_base : SweepResult
        The same about the base (Table 1's Cmα).
    patch_sweeps : Mapping[str, SweepResult]
        Per-patch sweeps about the centre of gravity (the fins' and cavity's share).
    cavity : Mapping[float, CavityMetric]
        α [deg] → cavity metric, where defined.
    profile_sweep, profile_sweep_base : SweepResult or None
        The same sweeps from the profile method (None if any run lacks it).
    """

    configuration: CfdConfiguration
    runs: tuple[RunAnalysis, ...]
    sweep: SweepResult
    sweep_base: SweepResult
    patch_sweeps: Mapping[str, SweepResult]
    cavity: Mapping[float, CavityMetric] = field(default_factory=lambda: FrozenDict({}))
    profile_sweep: SweepResult | None = None
    profile_sweep_base: SweepResult | None = None

    def summary(self) -> dict[str, float]:
        """The Table 1 numbers of this configuration (surface integration)."""
        return {
            "cx0": self.sweep.cx0,
            "cn_alpha": self.sweep.cn_alpha,
            "cm_alpha_base": self.sweep_base.cm_alpha,
            "cm_alpha_cg": self.sweep.cm_alpha,
        }

    def profile_summary(self) -> dict[str, float] | None:
        """The Table 1 numbers from the profile method, if available."""
        if self.profile_sweep is None or self.profile_sweep_base is None:
            return None
        return {
            "cx0": self.profile_sweep.cx0,
            "cn_alpha": self.profile_sweep.cn_alpha,
            "cm_alpha_base": self.profile_sweep_base.cm_alpha,
            "cm_alpha_cg": self.profile_sweep.cm_alpha,
        }


@dataclass(frozen=True, eq=False)
class CaseAnalysis:
    """The CFD study of a case."""

    case: CfdCase
    configurations: Mapping[str, ConfigurationAnalysis]
    comparison: pd.DataFrame
    baseline: str

    def to_dict(self) -> dict:
        """JSON-ready form (``cfd-postproc sweep --json``)."""
        model = self.case.model
        out = {
            "format": "cfd_postproc.sweep",
            "case": self.case.name,
            "title": self.case.title,
            "case_dir": str(self.case.path.parent.resolve()),
            "model": {
                "name": model.name,
                "d_m": model.d_m,
                "length_m": model.length_m,
                "notes": model.notes,
                "area_m2": model.reference.area_m2,
                "cg_m": model.cg_m.tolist(),
                "base_m": model.base_m.tolist(),
                "x_cg_from_base_m": model.x_from_base_m(model.cg_m),
                "axes": model.axes.to_dict(),
            },
            "flow": self.case.flow.as_dict(),
            "baseline": self.baseline,
            "configurations": {},
            "comparison": _table_to_records(self.comparison),
        }
        for name, ca in self.configurations.items():
            runs = []
            for ra in ca.runs:
                runs.append({
                    "alpha_deg": ra.run.alpha_deg,
                    "coefficients_cg": ra.coefficients.to_dict(),
                    "coefficients_base": ra.coefficients_base.to_dict(),
                    "patches": {k: v.to_dict() for k, v in ra.patch_coefficients.items()},
                    "loads": ra.integration.to_dict(),
                    "inputs": dict(ra.inputs),
                })
            out["configurations"][name] = {
                "variant": name,
                "solver": ca.configuration.solver,
                "patches": list(ca.runs[0].integration.patches),
                "p_ref_pa": ca.runs[0].integration.p_ref,
                "summary": ca.summary(),
                "profile_summary": ca.profile_summary(),
                "sweep_cg": ca.sweep.to_dict(),
                "sweep_base": ca.sweep_base.to_dict(),
                "profile_sweep_cg": None if ca.profile_sweep is None
                else ca.profile_sweep.to_dict(),
                "profile_sweep_base": None if ca.profile_sweep_base is None
                else ca.profile_sweep_base.to_dict(),
                "patch_sweeps": {
                    k: {"cx0": v.cx0, "cn_alpha": v.cn_alpha, "cm_alpha": v.cm_alpha}
                    for k, v in ca.patch_sweeps.items()
                },
                "cavity_metric": {f"{a:g}": m.to_dict() for a, m in ca.cavity.items()},
                "runs": runs,
            }
        return out


def _table_to_records(df: pd.DataFrame) -> list[dict]:
    rows = []
    for idx, row in df.iterrows():
        rec = {"coefficient": idx}
        for k, v in row.items():
            rec[k] = None if isinstance(v, float) and not np.isfinite(v) else v
        rows.append(rec)
    return rows


def _analyse_run(case: CfdCase, cfg: CfdConfiguration, run: CfdRun) -> RunAnalysis:
    from . import io

    model = case.model
    inputs: dict[str, str] = {}
    profiles: list[Profile] = []
    if run.surface is None:
        msg = (
            f"{case.path}: variant {cfg.variant!r} α = {run.alpha_deg:g}°: "
            "no 'surface' to integrate"
        )
        raise CaseFileError(msg)
    surface = io.read_surface(
        run.surface, format=cfg.format, time=cfg.time, patches=cfg.patches,
        rho_inf=cfg.rho_inf_kg_m3,
    )
    inputs[str(run.surface)] = file_sha256(run.surface)
    p_ref = case.flow.p if cfg.p_ref_pa is None else cfg.p_ref_pa
    res = integrate_pressure(surface, p_ref=p_ref, ref_point=model.cg_m)
    coef = body_coefficients(res.total, q_pa=case.flow.q, reference=model.reference,
                             axes=model.axes, alpha_rad=run.alpha_rad)
    base_ref = model.reference.with_point(model.base_m)
    coef_base = body_coefficients(res.total, q_pa=case.flow.q, reference=base_ref,
                                  axes=model.axes, alpha_rad=run.alpha_rad)
    per_patch = {
        name: body_coefficients(ld, q_pa=case.flow.q, reference=model.reference,
                                axes=model.axes, alpha_rad=run.alpha_rad)
        for name, ld in res.patches.items()
    }
    roll = np.radians(cfg.roll_deg)
    if surface.has_connectivity:
        profiles.extend(inclination_plane_profiles(
            surface, axes=model.axes, nose_m=model.nose_m, roll_rad=roll,
        ))
    exported: list[Profile] = []
    for path in run.profiles:
        inputs[str(path)] = file_sha256(path)
        for prof in io.read_profiles(path):
            exported.extend(classify_exported(prof, axes=model.axes, nose_m=model.nose_m,
                                              roll_rad=roll))
    # the profile method uses the surface's own cut (labelled by patch) when there is one;
    # exported lines (labelled by set) only otherwise, so nothing is counted twice
    estimate = estimate_base = None
    note = ""
    try:
        kw = dict(q_pa=case.flow.q, axes=model.axes, nose_m=model.nose_m, p_ref=p_ref,
                  cavity_patches=cfg.cavity_patches, excluded_patches=cfg.fin_patches)
        source = profiles or exported
        estimate = estimate_from_profiles(source, reference=model.reference, **kw)
        estimate_base = estimate_from_profiles(source, reference=base_ref, **kw)
    except (ProfileError, InsufficientDataError) as exc:
        note = str(exc)
    return RunAnalysis(run, res, coef, coef_base, FrozenDict(per_patch), tuple(profiles),
                       FrozenDict(inputs), tuple(exported), estimate, estimate_base, note)


def _cavity_metric(case: CfdCase, cfg: CfdConfiguration, ra: RunAnalysis) -> CavityMetric | None:
    if not cfg.cavity_patches or abs(ra.run.alpha_deg) < 1e-12:
        return None
    outer = cfg.outer_patches or tuple(
        p for p in ra.integration.patches if p not in cfg.cavity_patches
    )

    def joined(labels, side):
        parts = [ra.profile(lab, side) for lab in labels]
        parts = [p for p in parts if p is not None]
        if not parts:
            return None
        x = np.concatenate([p.x for p in parts])
        pr = np.concatenate([p.absolute_pressure() for p in parts])
        return Profile(x, pr, side=side, label="+".join(labels), coordinate="axial").sorted()

    ou, ol = joined(outer, "upper"), joined(outer, "lower")
    cu, cl = joined(cfg.cavity_patches, "upper"), joined(cfg.cavity_patches, "lower")
    if None in (ou, ol, cu, cl):
        return None
    return cavity_metric(ou, ol, cu, cl, p_inf=case.flow.p, d_m=case.model.d_m)


def analyse_configuration(
    case: CfdCase,
    cfg: CfdConfiguration,
    *,
    progress: Callable[[str], None] | None = None,
) -> ConfigurationAnalysis:
    """Integrate every run of a configuration and fit its sweep."""
    runs = []
    for run in cfg.runs:
        if progress:
            progress(f"{cfg.variant} α = {run.alpha_deg:g}°")
        runs.append(_analyse_run(case, cfg, run))
    model = case.model
    alphas = [r.run.alpha_rad for r in runs]
    sweep = fit_sweep(alphas, [r.coefficients for r in runs], reference=model.reference,
                      axes=model.axes)
    sweep_base = fit_sweep(alphas, [r.coefficients_base for r in runs],
                           reference=model.reference.with_point(model.base_m), axes=model.axes)
    patch_sweeps = {
        name: fit_sweep(alphas, [r.patch_coefficients[name] for r in runs],
                        reference=model.reference, axes=model.axes)
        for name in runs[0].patch_coefficients
    }
    cav = {}
    for r in runs:
        m = _cavity_metric(case, cfg, r)
        if m is not None:
            cav[r.run.alpha_deg] = m
    p_sweep = p_sweep_base = None
    if all(r.profile_estimate is not None for r in runs):
        p_sweep = fit_sweep(alphas, [r.profile_estimate.as_body_coefficients(r.run.alpha_rad)
                                     for r in runs], reference=model.reference, axes=model.axes)
        p_sweep_base = fit_sweep(
            alphas, [r.profile_estimate_base.as_body_coefficients(r.run.alpha_rad) for r in runs],
            reference=model.reference.with_point(model.base_m), axes=model.axes,
        )
    return ConfigurationAnalysis(cfg, tuple(runs), sweep, sweep_base,
                                 FrozenDict(patch_sweeps), FrozenDict(cav),
                                 p_sweep, p_sweep_base)


def analyse_case(
    case: CfdCase,
    *,
    references: Mapping[str, Mapping[str, float]] | None = None,
    baseline: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> CaseAnalysis:
    """The whole CFD study of a case: every configuration, its sweep and Table 1.

    Parameters
    ----------
    case : CfdCase
        The loaded case.
    references : mapping, optional
        Reference columns for the comparison (see :func:`compare_configurations`).
    baseline : str, optional
        Variant the differences are relative to (default ``"reference"`` if
        present, else the first).
    progress : callable, optional
        Called with a short label before each run.
    """
    if not case.configurations:
        msg = f"{case.path}: the case has no [[cfd]] configurations"
        raise CaseFileError(msg)
    analyses = {c.variant: analyse_configuration(case, c, progress=progress)
                for c in case.configurations}
    base = baseline or ("reference" if "reference" in analyses else next(iter(analyses)))
    values = {k: v.summary() for k, v in analyses.items()}
    pairs = [(k, base) for k in analyses if k != base]
    for k, v in analyses.items():  # a column for each method (issue: profiles vs surface)
        ps = v.profile_summary()
        if ps is not None:
            values[f"{k} [profiles]"] = ps
            pairs.append((f"{k} [profiles]", k))
    table = compare_configurations(values, baseline=base, references=references, pairs=pairs)
    return CaseAnalysis(case, FrozenDict(analyses), table, base)
