"""Study results as database records (:class:`aerodb.db.records.CoefficientRecord`).

Decisions, stated once:

* Configuration: the case's ``[model].name`` and the CFD variant; the centre of
  gravity is stored as its distance from the base.
* CFD values (:func:`cfd_records`): as :mod:`aerodb.db.io.sweep_json` states
  them (the adapter of ``cfd-postproc sweep --json``, so ``aerodb ingest`` of
  that JSON and ``aerodb run`` store the same values).
* MiRo values (:func:`miro_records`, through :mod:`aerodb.db.io.identify_json`):
  Cmα and Cmq+Cmα̇ (ballistic q·d/V) about the rotation point (``cg``) per
  test (method ``planar_fit``/``epicyclic_fit``), pooled (``pooled_mean``,
  test number ``pooled{#1,#2,#3}``) and jointly fitted (``joint_fit``,
  ``joint{...}``), with σ and the 95 % interval; source kind ``wind_tunnel``
  and facility ``"MiRo rig"`` or, for rendered recordings, source kind
  ``synthetic``, facility ``"MiRo rig (SYNTHETIC recordings)"`` and a note.
* Provenance: input files with SHA-256, the software version, the parameters.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from aerodb import __version__
from aerodb.db.io.identify_json import records_from_identify
from aerodb.db.io.sweep_json import geometry_text, input_files, records_from_sweep
from aerodb.db.records import (
    CoefficientRecord,
    Condition,
    Configuration,
)
from aerodb.errors import IngestError
from cfd_postproc.study import CaseAnalysis

__all__ = [
    "FACILITY",
    "SYNTHETIC_FACILITY",
    "SYNTHETIC_NOTE",
    "case_configuration",
    "cfd_records",
    "miro_records",
    "miro_test_labels",
]

FACILITY = "MiRo rig"
"""Facility of the MiRo values."""
SYNTHETIC_FACILITY = "MiRo rig (SYNTHETIC recordings)"
"""Facility of MiRo values from rendered recordings: never mistaken for measurements."""
SYNTHETIC_NOTE = (
    "rendered by aerodb.stereo.synthetic from the recipe in case.toml, then tracked and identified"
)
"""Note on every value from rendered recordings."""


def case_configuration(case, variant: str) -> Configuration:
    """The database configuration of a case's model in one variant."""
    m = case.model
    return Configuration(
        model=m.name,
        variant=variant,
        cg_x_m=m.x_from_base_m(m.cg_m),
        cg_datum="base",
        geometry=geometry_text(m.d_m, m.length_m, m.notes),
    )


def cfd_records(analysis: CaseAnalysis) -> list[CoefficientRecord]:
    """Records of every configuration of a CFD study.

    The same as ingesting ``cfd-postproc sweep --json`` of the case: one
    implementation, :func:`aerodb.db.io.sweep_json.records_from_sweep`.
    """
    return records_from_sweep(analysis.to_dict(), root=analysis.case.path.parent.resolve())


def miro_records(
    case,
    variant: str,
    tests: Sequence[Mapping[str, Any]],
    *,
    synthetic: bool,
) -> list[CoefficientRecord]:
    """Records of identified MiRo tests (through :func:`aerodb.db.io.records_from_identify`).

    Parameters
    ----------
    case : CfdCase
        The case (model, reference values).
    variant : str
        Configuration the rig tested (the MiRo model: ``"cavity"``).
    tests : sequence of mapping
        Per test, and ``"pooled"`` / ``"joint"`` for the estimates over all the
        tests given: ``name``, ``flow`` (FreeStream), ``cm_alpha``/``cm_q`` as
        ``{"value", "sigma", "ci95": [lo, hi]}``, ``inputs`` {path: sha256},
        ``parameters`` (a test's ``model``, planar or epicyclic, gives its
        method; its ``synthetic`` flag overrides ``synthetic``).
    synthetic : bool
        Whether the recordings were rendered (source kind ``synthetic``,
        labelled in facility and note).
    """
    m = case.model
    root = case.path.parent.resolve()
    singles: list[dict[str, Any]] = []
    combined: dict[str, dict[str, Any]] = {}
    labels: dict[str, dict[str, str]] = {}
    flows = []
    for t in tests:
        name = str(t["name"])
        params = dict(t.get("parameters", {}))
        entry: dict[str, Any] = {"name": name, "parameters": params,
                                 "inputs": list(input_files(t.get("inputs", {}), root))}
        entry.update({k: t[k] for k in ("cm_alpha", "cm_q") if t.get(k) is not None})
        if "cm_alpha" not in entry and "cm_q" not in entry:
            continue
        flows.append(t["flow"])
        if name in ("pooled", "joint"):
            combined[name] = entry
            continue
        rendered = bool(params.get("synthetic", synthetic))
        labels[name] = {"name": name, "facility": SYNTHETIC_FACILITY if rendered else FACILITY,
                        "note": SYNTHETIC_NOTE if rendered else "",
                        "kind": "synthetic" if rendered else "wind_tunnel"}
        singles.append(entry)
    if not flows:
        return []
    fs = flows[0]
    if any(f != fs for f in flows):
        raise IngestError(
            "MiRo tests: the tests and their pooled values must share one flow (case [miro] "
            "flow); store tests at other flows from their own identification results"
        )
    return records_from_identify(
        {"tests": singles, **combined}, configuration=case_configuration(case, variant),
        condition=Condition(mach=fs.mach, reynolds=fs.reynolds_per_m * m.d_m, p_pa=fs.p,
                            t_k=fs.t),
        ref_length_m=m.d_m, ref_area_m2=m.reference.area_m2, moment_ref="cg",
        moment_ref_x_m=m.x_from_base_m(m.cg_m), moment_ref_datum="base",
        facility=SYNTHETIC_FACILITY if synthetic else FACILITY,
        note=SYNTHETIC_NOTE if synthetic else "", program_version=__version__, tests=labels)


def miro_test_labels(case) -> dict[str, dict[str, str]]:
    """Per identification label, the case's test it belongs to (for ``aerodb ingest --case``).

    ``aerodb run`` writes test ``#2``'s attitude table as ``2.parquet``, so
    ``aerodb identify`` labels it ``2``; a label matches a test by its name
    with or without the ``#``.  Synthetic tests carry the synthetic facility
    and note and the source kind ``synthetic``, as in :func:`miro_records`.
    """
    out: dict[str, dict[str, str]] = {}
    for t in case.miro_tests:
        entry = {"name": t.name}
        if t.is_synthetic:
            entry.update(facility=SYNTHETIC_FACILITY, note=SYNTHETIC_NOTE, kind="synthetic")
        for label in {t.name, t.name.strip("#") or "test"}:
            out[label] = entry
    return out
