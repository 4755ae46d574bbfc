"""The CFD part of a case file, ``cases/<name>/case.toml``.

Only the tables :mod:`cfd_postproc` needs are read and validated here:
``name``, ``title``, ``[model]``, ``[flow]`` and ``[[cfd]]`` with their
``[[cfd.runs]]``; other top-level tables (``[[miro]]``, ``[references]``, …)
belong to other tools (``aerodb run``) and are left alone.  Keys carry their
unit (``d_m``, ``alpha_deg``); paths are relative to the case folder.

Schema::

    name = "drev_isl_m2"               # required
    title = "..."                      # optional

    [model]
    name = "DREV-ISL"                  # required
    d_m = 0.04                         # calibre, reference length [m]
    area_m2 = 1.2566e-3                # optional, default π d²/4
    length_m = 0.24                    # optional
    nose_m = [0.0, 0.0, 0.0]           # nose tip (origin of x/d)
    axis = [-1.0, 0.0, 0.0]            # base -> nose unit vector (BodyAxes.nose)
    up = [0.0, 0.0, 1.0]               # normal-force direction at +alpha
    cg_m = [0.135, 0.0, 0.0]           # centre of gravity / rotation (moment reference)
    base_m = [0.24, 0.0, 0.0]          # base centre (Cm about the base, Table 1)
    iy_kg_m2 = 9.3e-4                  # optional (identification)
    notes = "..."                      # optional

    [flow]                             # see FreeStream.from_mapping
    mach = 2.0
    p_pa = 51122.0
    t_k = 166.7

    [[cfd]]
    variant = "reference"              # required, unique
    solver = "OpenFOAM v1912 ..."      # optional, free text
    format = "openfoam-surface"        # reader name (default auto)
    patches = ["body", "fins", "base"] # patches belonging to the body (default all)
    p_ref_pa = 51122.0                 # optional: default the free-stream p
    roll_deg = 0.0                     # inclination plane roll for profiles
    outer_patches = ["body"]           # optional: outer-body patches for profiles
    cavity_patches = ["cavity"]        # optional: cavity walls for the cavity metric
    fin_patches = ["fins"]             # optional: not bodies of revolution (profile method)
    time = "latest"                    # optional: "latest" or a number
    rho_inf_kg_m3 = 1.0684             # optional: for kinematic pressure
      [[cfd.runs]]
      alpha_deg = 0.0                  # required
      surface = "cfd/reference/aoa0/walls.vtk"
      profiles = ["..."]               # optional exported profiles
      forces = "cfd/.../forces"        # optional: the solver's own forces (comparison)
      force_coeffs = "cfd/.../forceCoeffs"   # optional
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .coefficients import BodyAxes, ReferenceValues
from .errors import CaseFileError
from .flow import FreeStream

__all__ = ["CfdCase", "CfdConfiguration", "CfdRun", "ModelDefinition", "load_case", "parse_case"]

_MODEL_KEYS = {"name", "d_m", "area_m2", "length_m", "nose_m", "axis", "up", "cg_m", "base_m",
               "iy_kg_m2", "mass_kg", "notes"}
_CFD_KEYS = {"variant", "solver", "format", "patches", "p_ref_pa", "roll_deg", "outer_patches",
             "cavity_patches", "fin_patches", "time", "rho_inf_kg_m3", "runs", "notes"}
_RUN_KEYS = {"alpha_deg", "surface", "profiles", "forces", "force_coeffs", "notes"}


@dataclass(frozen=True, eq=False)
class ModelDefinition:
    """Reference geometry of the model (SI).

    Attributes
    ----------
    name : str
        Model name.
    reference : ReferenceValues
        d, S and the moment reference point (= ``cg_m``).
    axes : BodyAxes
        Body axes.
    nose_m, cg_m, base_m : (3,) ndarray
        Nose tip, centre of gravity (rotation), base centre [m].
    length_m, iy_kg_m2, mass_kg : float or None
        Optional data.
    notes : str
        Free text (e.g. what of the geometry is assumed).
    """

    name: str
    reference: ReferenceValues
    axes: BodyAxes
    nose_m: np.ndarray
    cg_m: np.ndarray
    base_m: np.ndarray
    length_m: float | None = None
    iy_kg_m2: float | None = None
    mass_kg: float | None = None
    notes: str = ""

    @property
    def d_m(self) -> float:
        """Calibre [m]."""
        return self.reference.length_m

    def x_from_base_m(self, point: np.ndarray) -> float:
        """Distance of a point ahead of the base along the axis [m]."""
        return float((np.asarray(point, float) - self.base_m) @ self.axes.nose)


@dataclass(frozen=True)
class CfdRun:
    """One CFD solution: an angle of attack and its export paths (absolute)."""

    alpha_deg: float
    surface: Path | None
    profiles: tuple[Path, ...] = ()
    forces: Path | None = None
    force_coeffs: Path | None = None

    @property
    def alpha_rad(self) -> float:
        """Angle of attack [rad]."""
        return math.radians(self.alpha_deg)


@dataclass(frozen=True)
class CfdConfiguration:
    """One configuration (variant) with its runs."""

    variant: str
    runs: tuple[CfdRun, ...]
    solver: str = ""
    format: str = "auto"
    patches: tuple[str, ...] | None = None
    p_ref_pa: float | None = None
    roll_deg: float = 0.0
    outer_patches: tuple[str, ...] | None = None
    cavity_patches: tuple[str, ...] = ()
    fin_patches: tuple[str, ...] = ()
    time: str | float = "latest"
    rho_inf_kg_m3: float | None = None


@dataclass(frozen=True, eq=False)
class CfdCase:
    """The CFD part of a case."""

    path: Path
    name: str
    title: str
    model: ModelDefinition
    flow: FreeStream
    configurations: tuple[CfdConfiguration, ...]
    raw: Mapping[str, Any]

    def configuration(self, variant: str) -> CfdConfiguration:
        """The configuration of a variant; unknown names raise CaseFileError."""
        for c in self.configurations:
            if c.variant == variant:
                return c
        have = [c.variant for c in self.configurations]
        msg = f"{self.path}: no [[cfd]] variant {variant!r}; have {have}"
        raise CaseFileError(msg)


class _Table:
    """Typed access to one TOML table with key-naming errors."""

    def __init__(self, data: Any, where: str, allowed: set[str]) -> None:
        if not isinstance(data, Mapping):
            msg = f"{where}: expected a table, got {type(data).__name__}"
            raise CaseFileError(msg)
        unknown = sorted(set(data) - allowed)
        if unknown:
            msg = (
                f"{where}: unknown key(s) {', '.join(unknown)}; "
                f"allowed: {', '.join(sorted(allowed))}"
            )
            raise CaseFileError(msg)
        self.data, self.where = data, where

    def has(self, key: str) -> bool:
        return key in self.data

    def _missing(self, key: str) -> CaseFileError:
        return CaseFileError(f"{self.where}: missing key {key!r}")

    def string(self, key: str, default: str | None = None) -> str:
        if key not in self.data:
            if default is None:
                raise self._missing(key)
            return default
        v = self.data[key]
        if not isinstance(v, str) or not v.strip():
            msg = f"{self.where}: key {key!r} must be a non-empty string, got {v!r}"
            raise CaseFileError(msg)
        return v

    def number(self, key: str, default: float | None = None, *, positive: bool = False) -> float:
        if key not in self.data:
            if default is None:
                raise self._missing(key)
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            msg = f"{self.where}: key {key!r} must be a finite number, got {v!r}"
            raise CaseFileError(msg)
        if positive and v <= 0:
            msg = f"{self.where}: key {key!r} must be positive, got {v!r}"
            raise CaseFileError(msg)
        return float(v)

    def optional_number(self, key: str, *, positive: bool = False) -> float | None:
        return self.number(key, positive=positive) if key in self.data else None

    def vector(self, key: str, default: list[float] | None = None) -> np.ndarray:
        if key not in self.data:
            if default is None:
                raise self._missing(key)
            return np.asarray(default, float)
        v = self.data[key]
        ok = isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in v
        )
        if not ok:
            msg = f"{self.where}: key {key!r} must be a list of 3 numbers, got {v!r}"
            raise CaseFileError(msg)
        return np.asarray(v, float)

    def strings(self, key: str) -> tuple[str, ...] | None:
        if key not in self.data:
            return None
        v = self.data[key]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v) or not v:
            msg = f"{self.where}: key {key!r} must be a non-empty list of strings, got {v!r}"
            raise CaseFileError(msg)
        return tuple(v)


def _path(base: Path, value: Any, where: str, key: str, *, must_exist: bool) -> Path:
    if not isinstance(value, str) or not value:
        msg = f"{where}: key {key!r} must be a path string, got {value!r}"
        raise CaseFileError(msg)
    p = (base / value).resolve()
    if must_exist and not p.exists():
        msg = f"{where}: {key} = {value!r}: no such file or folder ({p})"
        raise CaseFileError(msg)
    return p


def _model(data: Any, where: str) -> ModelDefinition:
    t = _Table(data, where, _MODEL_KEYS)
    d = t.number("d_m", positive=True)
    area = t.optional_number("area_m2", positive=True)
    try:
        axes = BodyAxes(t.vector("axis", [-1.0, 0.0, 0.0]), t.vector("up", [0.0, 0.0, 1.0]))
    except ValueError as exc:
        msg = f"{where}: axis/up: {exc}"
        raise CaseFileError(msg) from exc
    cg = t.vector("cg_m")
    return ModelDefinition(
        name=t.string("name"),
        reference=ReferenceValues(d, area, cg),
        axes=axes,
        nose_m=t.vector("nose_m", [0.0, 0.0, 0.0]),
        cg_m=cg,
        base_m=t.vector("base_m"),
        length_m=t.optional_number("length_m", positive=True),
        iy_kg_m2=t.optional_number("iy_kg_m2", positive=True),
        mass_kg=t.optional_number("mass_kg", positive=True),
        notes=t.string("notes", "") if t.has("notes") else "",
    )


def _configuration(data: Any, where: str, base: Path, check_paths: bool) -> CfdConfiguration:
    t = _Table(data, where, _CFD_KEYS)
    runs_data = t.data.get("runs")
    if not isinstance(runs_data, list) or not runs_data:
        msg = f"{where}: needs at least one [[cfd.runs]] table"
        raise CaseFileError(msg)
    runs = []
    for i, rd in enumerate(runs_data):
        rw = f"{where} runs[{i}]"
        r = _Table(rd, rw, _RUN_KEYS)
        profiles = r.strings("profiles") or ()
        runs.append(CfdRun(
            alpha_deg=r.number("alpha_deg"),
            surface=_path(base, r.data["surface"], rw, "surface", must_exist=check_paths)
            if r.has("surface") else None,
            profiles=tuple(_path(base, p, rw, "profiles", must_exist=check_paths)
                           for p in profiles),
            forces=_path(base, r.data["forces"], rw, "forces", must_exist=check_paths)
            if r.has("forces") else None,
            force_coeffs=_path(base, r.data["force_coeffs"], rw, "force_coeffs",
                               must_exist=check_paths) if r.has("force_coeffs") else None,
        ))
        if runs[-1].surface is None and not runs[-1].profiles:
            msg = f"{rw}: give a 'surface' or 'profiles' to integrate"
            raise CaseFileError(msg)
    alphas = [r.alpha_deg for r in runs]
    if len(set(alphas)) != len(alphas):
        msg = f"{where}: duplicate alpha_deg in runs: {alphas}"
        raise CaseFileError(msg)
    time: str | float = "latest"
    if t.has("time"):
        tv = t.data["time"]
        if tv != "latest" and (isinstance(tv, bool) or not isinstance(tv, int | float)):
            msg = f"{where}: key 'time' must be \"latest\" or a number, got {tv!r}"
            raise CaseFileError(msg)
        time = tv if tv == "latest" else float(tv)
    return CfdConfiguration(
        variant=t.string("variant"),
        runs=tuple(sorted(runs, key=lambda r: r.alpha_deg)),
        solver=t.string("solver", ""),
        format=t.string("format", "auto"),
        patches=t.strings("patches"),
        p_ref_pa=t.optional_number("p_ref_pa"),
        roll_deg=t.number("roll_deg", 0.0),
        outer_patches=t.strings("outer_patches"),
        cavity_patches=t.strings("cavity_patches") or (),
        fin_patches=t.strings("fin_patches") or (),
        time=time,
        rho_inf_kg_m3=t.optional_number("rho_inf_kg_m3", positive=True),
    )


def parse_case(data: Mapping[str, Any], *, path: Path, check_paths: bool = True) -> CfdCase:
    """Validate the CFD tables of a parsed case file.

    Parameters
    ----------
    data : mapping
        The parsed TOML document.
    path : Path
        The case file (for messages and to resolve relative paths).
    check_paths : bool
        Require every referenced file to exist.
    """
    where = str(path)
    for key in ("name", "model", "flow"):
        if key not in data:
            msg = f"{where}: missing key {key!r}"
            raise CaseFileError(msg)
    name = data["name"]
    if not isinstance(name, str) or not name:
        msg = f"{where}: key 'name' must be a non-empty string"
        raise CaseFileError(msg)
    title = data.get("title", name)
    model = _model(data["model"], f"{where} [model]")
    if not isinstance(data["flow"], Mapping):
        msg = f"{where} [flow]: expected a table"
        raise CaseFileError(msg)
    flow = FreeStream.from_mapping(data["flow"], where=f"{where} [flow]")
    cfd = data.get("cfd", [])
    if not isinstance(cfd, list):
        msg = f"{where}: 'cfd' must be an array of tables ([[cfd]])"
        raise CaseFileError(msg)
    base = path.parent
    configs = tuple(
        _configuration(c, f"{where} [[cfd]][{i}]", base, check_paths) for i, c in enumerate(cfd)
    )
    variants = [c.variant for c in configs]
    if len(set(variants)) != len(variants):
        msg = f"{where}: duplicate [[cfd]] variants {variants}"
        raise CaseFileError(msg)
    return CfdCase(path=path, name=name, title=str(title), model=model, flow=flow,
                   configurations=configs, raw=data)


def load_case(path: str | Path, *, check_paths: bool = True) -> CfdCase:
    """Read and validate a case file (``case.toml`` or the folder holding it)."""
    p = Path(path)
    if p.is_dir():
        p = p / "case.toml"
    if not p.is_file():
        msg = f"{p}: no such case file"
        raise CaseFileError(msg)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        msg = f"{p}: not valid TOML: {exc}"
        raise CaseFileError(msg) from exc
    return parse_case(data, path=p.resolve(), check_paths=check_paths)
