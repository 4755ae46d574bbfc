"""Study results as database records (:class:`aerodb.db.records.CoefficientRecord`).

Decisions, stated once:

* Configuration: the case's ``[model].name`` and the CFD variant; the centre of
  gravity is stored as its distance from the base.
* CFD values: the α-sweep derivatives CX0, CNα (1/rad), Cmα about the CG and
  about the base (1/rad), with the least-squares standard error as σ where the
  fit has residual degrees of freedom; and per angle CX, CN, Cm about the CG.
  Source kind ``cfd``, program = the configuration's ``solver`` text; the
  profile-method estimates are a separate source (``program`` suffixed
  ``" + profile method"``) so both methods sit side by side.
* MiRo values (:func:`miro_records`): Cmα and Cmq+Cmα̇ (ballistic q·d/V) about
  the rotation point (``cg``) per test and pooled, with σ and the 95 % interval;
  source kind ``wind_tunnel``, facility ``"MiRo rig"`` or, for rendered
  recordings, ``"MiRo rig (SYNTHETIC recordings)"`` with a note.
* Provenance: input files with SHA-256, the software version, the parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cfd_postproc.study import CaseAnalysis

from .. import __version__
from ..db.records import (
    CoefficientRecord,
    Condition,
    Configuration,
    InputFile,
    Provenance,
    Source,
)

__all__ = ["cfd_records", "miro_records"]


def _config(analysis_case, variant: str) -> Configuration:
    m = analysis_case.model
    return Configuration(
        model=m.name,
        variant=variant,
        cg_x_m=m.x_from_base_m(m.cg_m),
        cg_datum="base",
        geometry="; ".join(part for part in (
            f"d = {m.d_m:g} m" + (f", length {m.length_m:g} m" if m.length_m else ""),
            m.notes) if part),
    )


def _inputs(files: Mapping[str, str], root) -> tuple[InputFile, ...]:
    out = []
    for path, sha in sorted(files.items()):
        try:
            name = str(Path(path).resolve().relative_to(root))
        except ValueError:
            name = path
        out.append(InputFile(name, sha))
    return tuple(out)


def _stderr(value: float | None) -> dict[str, Any]:
    if value is None or not math.isfinite(value):
        return {}
    return {"uncertainty": float(value), "uncertainty_kind": "sigma"}


def cfd_records(analysis: CaseAnalysis) -> list[CoefficientRecord]:
    """Records of every configuration of a CFD study (module docstring)."""
    case = analysis.case
    m, fs = case.model, case.flow
    root = case.path.parent.resolve()
    x_cg = m.x_from_base_m(m.cg_m)
    common = {"ref_area_m2": m.reference.area_m2, "grade": "computed"}
    out: list[CoefficientRecord] = []
    for variant, ca in analysis.configurations.items():
        conf = _config(case, variant)
        alphas = ca.sweep.alpha_rad
        cond_range = Condition(mach=fs.mach, reynolds=fs.reynolds_per_m * m.d_m, p_pa=fs.p,
                               t_k=fs.t, alpha_min_rad=float(alphas.min()),
                               alpha_max_rad=float(alphas.max()))
        files: dict[str, str] = {}
        for ra in ca.runs:
            files.update(ra.inputs)
        prov = Provenance(
            software=f"aerodb {__version__} (cfd_postproc)",
            parameters={"p_ref_pa": ca.runs[0].integration.p_ref,
                        "cx0_method": ca.sweep.cx0_method,
                        "alpha_deg": [r.run.alpha_deg for r in ca.runs],
                        "patches": list(ca.runs[0].integration.patches)},
            inputs=_inputs(files, root),
        )
        solver = ca.configuration.solver or "CFD"
        methods = [("surface", solver, ca.sweep, ca.sweep_base,
                    [r.coefficients for r in ca.runs])]
        if ca.profile_sweep is not None:
            methods.append(("profiles", f"{solver} + profile method", ca.profile_sweep,
                            ca.profile_sweep_base,
                            [r.profile_estimate.as_body_coefficients(r.run.alpha_rad)
                             for r in ca.runs]))
        for method, program, sw, swb, per_alpha in methods:
            src = Source(kind="cfd", program=program)
            note = "" if method == "surface" else "profile method (inclination-plane profiles)"
            out.append(CoefficientRecord(conf, cond_range, src, "CX0", sw.cx0, "1",
                                         note=note or sw.cx0_method, provenance=prov, **common))
            out.append(CoefficientRecord(conf, cond_range, src, "CNα", sw.cn_alpha, "1/rad",
                                         note=note, provenance=prov,
                                         **_stderr(sw.cn_fit.slope_stderr), **common))
            out.append(CoefficientRecord(
                conf, cond_range, src, "Cmα", sw.cm_alpha, "1/rad", note=note, provenance=prov,
                ref_length_m=m.d_m, moment_ref="cg", moment_ref_x_m=x_cg,
                moment_ref_datum="base", **_stderr(sw.cm_fit.slope_stderr), **common))
            out.append(CoefficientRecord(
                conf, cond_range, src, "Cmα", swb.cm_alpha, "1/rad", note=note, provenance=prov,
                ref_length_m=m.d_m, moment_ref="base", moment_ref_x_m=0.0,
                moment_ref_datum="base", **_stderr(swb.cm_fit.slope_stderr), **common))
            for ra, c in zip(ca.runs, per_alpha, strict=True):
                cond = Condition(mach=fs.mach, reynolds=fs.reynolds_per_m * m.d_m, p_pa=fs.p,
                                 t_k=fs.t, alpha_rad=ra.run.alpha_rad)
                for name, value in (("CX", c.cx), ("CN", c.cn)):
                    out.append(CoefficientRecord(conf, cond, src, name, value, "1", note=note,
                                                 provenance=prov, **common))
                out.append(CoefficientRecord(
                    conf, cond, src, "Cm", c.cm, "1", note=note, provenance=prov,
                    ref_length_m=m.d_m, moment_ref="cg", moment_ref_x_m=x_cg,
                    moment_ref_datum="base", **common))
    return out


def miro_records(
    case,
    variant: str,
    tests: Sequence[Mapping[str, Any]],
    *,
    synthetic: bool,
) -> list[CoefficientRecord]:
    """Records of identified MiRo tests.

    Parameters
    ----------
    case : CfdCase
        The case (model, reference values).
    variant : str
        Configuration the rig tested (the MiRo model: ``"cavity"``).
    tests : sequence of mapping
        Per test (and ``"pooled"``): ``name``, ``flow`` (FreeStream),
        ``cm_alpha``/``cm_q`` as ``{"value", "sigma", "ci95": [lo, hi]}``,
        ``inputs`` {path: sha256}, ``parameters``.
    synthetic : bool
        Whether the recordings were rendered (labelled in facility and note).
    """
    m = case.model
    root = case.path.parent.resolve()
    x_cg = m.x_from_base_m(m.cg_m)
    conf = _config(case, variant)
    facility = "MiRo rig (SYNTHETIC recordings)" if synthetic else "MiRo rig"
    out: list[CoefficientRecord] = []
    for t in tests:
        fs = t["flow"]
        cond = Condition(mach=fs.mach, reynolds=fs.reynolds_per_m * m.d_m, p_pa=fs.p, t_k=fs.t)
        src = Source(kind="wind_tunnel", program="aerodb.identify", program_version=__version__,
                     facility=facility, test_number=str(t["name"]))
        prov = Provenance(software=f"aerodb {__version__}", parameters=t.get("parameters", {}),
                          inputs=_inputs(t.get("inputs", {}), root))
        note = ("rendered by aerodb.stereo.synth from the recipe in case.toml, then tracked and "
                "identified" if synthetic else "")
        for name, key, extra in (("Cmα", "cm_alpha", {}),
                                 ("Cmq+Cmα̇", "cm_q", {"normalisation": "qd/V"})):
            v = t.get(key)
            if v is None:
                continue
            lo, hi = v.get("ci95", (None, None))
            out.append(CoefficientRecord(
                conf, cond, src, name, float(v["value"]), "1/rad",
                ref_area_m2=m.reference.area_m2, grade="computed", ref_length_m=m.d_m,
                moment_ref="cg", moment_ref_x_m=x_cg, moment_ref_datum="base",
                uncertainty=v.get("sigma"), uncertainty_kind="sigma" if v.get("sigma") else None,
                ci95_low=lo, ci95_high=hi, note=note, provenance=prov, **extra))
    return out
