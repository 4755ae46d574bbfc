"""Adapter: free-oscillation identification results (``aerodb identify --json``) to records.

The identification output holds, per test and pooled, the quantities
``frequency_hz``, ``A_per_s``, ``B_rad_per_s``, ``cm_alpha`` and ``cm_q``, each
either a number or an object ``{"value": ..., "sigma": ..., "ci95": [low, high]}``
(flat ``cm_alpha_sigma`` / ``cm_alpha_ci95`` keys are accepted too)::

    {"tests": [{"name": "test2", "frequency_hz": {...}, "cm_alpha": {...}, "cm_q": {...},
                "inputs": [{"path": "...", "sha256": "..."}], "window_s": [0.02, 0.4]}, ...],
     "pooled": {"cm_alpha": {...}, "cm_q": {...}}}

``tests`` may also be an object ``{name: entry}``.  The result carries no
configuration, flow condition or reference values, so the caller supplies them
(the case file has them).  Each test gives up to two records:

* ``Cmα`` (per radian, about the rotation point, i.e. ``moment_ref``);
* ``Cmq+Cmα̇`` from ``cm_q``: in a fixed-pivot rig α̇ = q, so what Eq. 13 of
  the paper measures is the sum; ballistic normalisation q·d/V.

with ``sigma`` as the uncertainty (kind ``sigma``) and the 95 % interval as
``ci95_low``/``ci95_high``, grade ``computed``, source kind ``wind_tunnel``,
``test_number`` = the test's name (``"pooled"`` for the pooled estimate).  The
frequency, A and B (with their uncertainties) and any other scalar fields of a
test go to the provenance parameters, its input files to the provenance inputs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ... import __version__
from ...errors import IngestError, RecordFileError
from ..records import CoefficientRecord, Condition, Configuration, InputFile, Provenance, Source
from ._text import load_json

__all__ = ["QUANTITIES", "read_identify_json", "records_from_identify"]

QUANTITIES = ("frequency_hz", "A_per_s", "B_rad_per_s", "cm_alpha", "cm_q")


def read_identify_json(path: str | Path) -> dict[str, Any]:
    """Parse an identification JSON file (errors name the file and line)."""
    path = Path(path)
    doc = load_json(path)
    if not isinstance(doc, dict) or ("tests" not in doc and "pooled" not in doc):
        raise RecordFileError(path, 'not an identification result: no "tests" or "pooled"')
    return doc


def _quantity(
    entry: Mapping[str, Any], name: str, where: str
) -> tuple[float, float | None, list[float] | None] | None:
    raw = entry.get(name)
    if raw is None:
        return None
    if isinstance(raw, Mapping):
        value, sigma, ci = raw.get("value"), raw.get("sigma"), raw.get("ci95")
    else:
        value, sigma, ci = raw, entry.get(f"{name}_sigma"), entry.get(f"{name}_ci95")
    if value is None:
        return None
    try:
        value = float(value)
        sigma = None if sigma is None else float(sigma)
        ci = None if ci is None else [float(ci[0]), float(ci[1])]
    except (TypeError, ValueError, IndexError, KeyError):
        raise IngestError(
            f"{where}: {name} must be a number or {{value, sigma, ci95: [low, high]}}"
        ) from None
    for x in (value, sigma, *(ci or [])):
        if x is not None and not math.isfinite(x):
            raise IngestError(
                f"{where}: {name} holds a non-finite number; the fit did not give a result"
            )
    return value, sigma, ci


def _tests(result: Mapping[str, Any]) -> list[tuple[str, Mapping[str, Any]]]:
    tests = result.get("tests", [])
    if isinstance(tests, Mapping):
        return [(str(k), v) for k, v in tests.items()]
    out = []
    for i, t in enumerate(tests):
        if not isinstance(t, Mapping):
            raise IngestError(f"tests[{i}] is not an object")
        name = t.get("name", t.get("test", t.get("label")))
        if name is None:
            raise IngestError(f'tests[{i}]: no name (expected "name")')
        out.append((str(name), t))
    return out


def records_from_identify(
    result: Mapping[str, Any] | str | Path,
    *,
    configuration: Configuration,
    condition: Condition,
    ref_length_m: float,
    ref_area_m2: float | None = None,
    moment_ref: str = "cg",
    moment_ref_x_m: float | None = None,
    moment_ref_datum: str | None = None,
    facility: str = "",
    citation: str = "",
    program: str = "aerodb.identify",
    program_version: str = __version__,
    include_pooled: bool = True,
    inputs: Sequence[InputFile] = (),
    parameters: Mapping[str, Any] | None = None,
) -> list[CoefficientRecord]:
    """Turn an identification result into records (see the module docstring).

    Parameters
    ----------
    result : mapping or path
        The parsed JSON or its file.
    configuration, condition : Configuration, Condition
        What was tested at which flow (the case's values).
    ref_length_m : float
        Reference length d [m].
    ref_area_m2 : float, optional
        Reference area [m²]; default πd²/4.
    moment_ref, moment_ref_x_m, moment_ref_datum
        The rotation point, about which the rig measures the moment.
    facility, citation, program, program_version : str
        Source fields.
    include_pooled : bool
        Also return the pooled estimate (``test_number = "pooled"``).
    inputs : sequence of InputFile
        Files common to every test (added to each test's own inputs).
    parameters : mapping, optional
        Parameters common to every test (e.g. Iy, the flow basis).
    """
    origin = ""
    if not isinstance(result, Mapping):
        origin = str(result)
        result = read_identify_json(result)
    area = ref_area_m2 if ref_area_m2 is not None else math.pi * ref_length_m**2 / 4.0
    entries = _tests(result)
    if include_pooled and isinstance(result.get("pooled"), Mapping):
        entries.append(("pooled", result["pooled"]))
    records = []
    for name, entry in entries:
        where = f"{origin + ': ' if origin else ''}test {name}"
        params: dict[str, Any] = dict(parameters or {})
        for q in ("frequency_hz", "A_per_s", "B_rad_per_s"):
            got = _quantity(entry, q, where)
            if got is not None:
                params[q] = {"value": got[0], "sigma": got[1], "ci95": got[2]}
        for k, v in entry.items():
            if k not in (*QUANTITIES, "name", "test", "label", "inputs") and not k.startswith(
                QUANTITIES
            ):
                if (
                    isinstance(v, str | int | float | bool)
                    or v is None
                    or (isinstance(v, list) and all(isinstance(x, int | float | str) for x in v))
                ):
                    params[k] = v
        files = list(inputs) + [
            f if isinstance(f, InputFile) else InputFile(f.get("path"), f.get("sha256"))
            for f in entry.get("inputs", [])
        ]
        prov = Provenance(f"{program} {program_version}".strip(), params, tuple(files))
        source = Source("wind_tunnel", program, program_version, facility, name, citation)
        for q, coef, norm in (("cm_alpha", "Cmα", None), ("cm_q", "Cmq+Cmα̇", "qd/V")):
            got = _quantity(entry, q, where)
            if got is None:
                continue
            value, sigma, ci = got
            try:
                records.append(
                    CoefficientRecord(
                        configuration=configuration,
                        condition=condition,
                        source=source,
                        coefficient=coef,
                        value=value,
                        unit="1/rad",
                        ref_area_m2=area,
                        grade="computed",
                        ref_length_m=ref_length_m,
                        moment_ref=moment_ref,
                        moment_ref_x_m=moment_ref_x_m,
                        moment_ref_datum=moment_ref_datum,
                        normalisation=norm,
                        uncertainty=sigma,
                        uncertainty_kind=None if sigma is None else "sigma",
                        ci95_low=None if ci is None else ci[0],
                        ci95_high=None if ci is None else ci[1],
                        note="fixed-pivot rig: the measured damping is Cmq + Cmα̇" if norm else "",
                        provenance=prov,
                        origin=where,
                    )
                )
            except IngestError as exc:
                raise IngestError(f"{where}, {q}: {exc}") from None
    if not records:
        raise IngestError(f"{origin or 'identification result'}: no cm_alpha or cm_q in any test")
    return records
