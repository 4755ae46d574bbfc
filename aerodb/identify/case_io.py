"""Read the identification's inputs from a case file (``case.toml``).

Only the ``[model]`` keys ``d_m``, ``iy_kg_m2`` and optional ``area_m2``, and
the free stream (through :meth:`cfd_postproc.flow.FreeStream.from_mapping`)
are read: ``[miro] flow`` when the case has it (the free stream the MiRo
tests are reduced with, which may differ from the CFD's; see
:mod:`aerodb.workflow.studycase`), else ``[flow]``.  The rest of the case file
belongs to the workflow and is not validated here.
"""

from __future__ import annotations

import tomllib
from os import PathLike
from pathlib import Path

from aerodb.errors import ConfigError
from aerodb.identify.coefficients import ModelReference
from cfd_postproc.errors import CaseFileError
from cfd_postproc.flow import FreeStream

__all__ = ["read_case"]


def read_case(path: str | PathLike[str]) -> tuple[FreeStream, ModelReference]:
    """Free stream and model reference values of a case file.

    Raises
    ------
    ConfigError
        Missing file, TOML syntax error, missing ``[model]``/``[flow]`` table or
        key, or a value of the wrong type; the message names the file and key.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError as exc:
        msg = f"{path}: no such case file"
        raise ConfigError(msg) from exc
    except tomllib.TOMLDecodeError as exc:
        msg = f"{path}: not valid TOML: {exc}"
        raise ConfigError(msg) from exc
    miro = doc.get("miro")
    miro_flow = miro.get("flow") if isinstance(miro, dict) else None
    flow_table, where = (
        (miro_flow, f"{path} [miro] flow")
        if miro_flow is not None
        else (doc.get("flow"), f"{path} [flow]")
    )
    if not isinstance(doc.get("model"), dict):
        msg = f"{path}: missing table [model]"
        raise ConfigError(msg)
    if not isinstance(flow_table, dict):
        msg = f"{path}: missing table [flow]" if miro_flow is None else f"{where} must be a table"
        raise ConfigError(msg)
    model = doc["model"]
    values = {}
    for key in ("d_m", "iy_kg_m2", "area_m2"):
        if key not in model:
            if key == "area_m2":
                continue
            msg = f"{path} [model]: missing key {key!r}"
            raise ConfigError(msg)
        value = model[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            msg = f"{path} [model]: key {key!r} must be a number, got {value!r}"
            raise ConfigError(msg)
        values[key] = float(value)
    try:
        ref = ModelReference(values["d_m"], values["iy_kg_m2"], values.get("area_m2"))
    except ConfigError as exc:
        msg = f"{path} [model]: {exc}"
        raise ConfigError(msg) from exc
    try:
        flow = FreeStream.from_mapping(flow_table, where=where)
    except CaseFileError as exc:
        raise ConfigError(str(exc)) from exc
    return flow, ref
