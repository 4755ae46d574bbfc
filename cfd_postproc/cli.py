"""The ``cfd-postproc`` command line (a contract other tools call: keep it stable).

::

    cfd-postproc integrate PATH [--format ...] [--time latest|T] [--patches a,b,c] [--p-ref PA]
        [--ref-point X,Y,Z] [--mach M --p-inf PA --t-inf K | --q-inf PA] [--ref-area M2]
        [--ref-length M] [--alpha-deg A] [--json]
    cfd-postproc profiles PATH ... [--roll-deg R] [--out CSV]
    cfd-postproc sweep CASE.toml [--json]

Errors go to stderr; exit code 1 for bad data, 2 for bad usage.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any

import click
import numpy as np

from .errors import CfdPostprocError

__all__ = ["cli", "main"]

FORMATS = ["auto", "openfoam", "openfoam-surface", "openfoam-raw", "fluent-cff", "fluent-ascii",
           "cgns", "ensight", "tecplot", "vtk"]


def _handle_errors(func: Callable[..., Any]) -> Callable[..., Any]:
    """Turn library errors into a message on stderr and exit code 1."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return func(*args, **kwargs)
            except CfdPostprocError as exc:
                click.echo(f"error: {exc}", err=True)
                sys.exit(1)
            finally:
                for w in caught:
                    click.echo(f"warning: {w.message}", err=True)

    return wrapper


def _vector(text: str | None, name: str) -> np.ndarray | None:
    if text is None:
        return None
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 3 or not all(math.isfinite(v) for v in parts):
        msg = f"{name} needs three comma-separated numbers, e.g. 0.1,0,0; got {text!r}"
        raise click.BadParameter(msg)
    return np.asarray(parts)


class FiniteFloat(click.ParamType):
    """A finite number in [lo, hi] (open where said), with its unit in the messages.

    ``nan``, ``inf`` and values out of range are usage errors (exit 2), never a
    number that travels on into a result (issue 21: ``--alpha-deg nan`` printed
    "α = nan°").
    """

    name = "number"

    def __init__(self, unit: str, lo: float = -math.inf, hi: float = math.inf,
                 *, lo_open: bool = False) -> None:
        self.unit, self.lo, self.hi, self.lo_open = unit, lo, hi, lo_open

    def convert(self, value: Any, param: Any, ctx: Any) -> float:
        if isinstance(value, float) and math.isfinite(value):
            v = value
        else:
            try:
                v = float(value)
            except (TypeError, ValueError):
                self.fail(f"{value!r} is not a number [{self.unit}]", param, ctx)
        if not math.isfinite(v):
            self.fail(f"{value!r}: a finite number [{self.unit}] is needed", param, ctx)
        low_ok = v > self.lo if self.lo_open else v >= self.lo
        if not (low_ok and v <= self.hi):
            lb = "(" if self.lo_open else "["
            self.fail(f"{v:g} {self.unit} is outside {lb}{self.lo:g}, {self.hi:g}]", param, ctx)
        return v


PRESSURE = FiniteFloat("Pa", 0.0, 1e9, lo_open=True)
GAUGE_OR_ABS = FiniteFloat("Pa", -1e9, 1e9)
TEMPERATURE = FiniteFloat("K", 0.0, 1e5, lo_open=True)
MACH = FiniteFloat("1", 0.0, 50.0, lo_open=True)
DENSITY = FiniteFloat("kg/m³", 0.0, 1e5, lo_open=True)
LENGTH = FiniteFloat("m", 0.0, 1e4, lo_open=True)
AREA = FiniteFloat("m²", 0.0, 1e8, lo_open=True)
ALPHA_DEG = FiniteFloat("deg", -90.0, 90.0)
ROLL_DEG = FiniteFloat("deg", -360.0, 360.0)
TIME = FiniteFloat("s or iteration")


def _time(text: str) -> str | float:
    if text == "latest":
        return text
    try:
        t = float(text)
    except ValueError:
        msg = f"--time must be 'latest' or a number, got {text!r}"
        raise click.BadParameter(msg) from None
    if not math.isfinite(t) or t < 0:
        raise click.BadParameter(f"--time must be 'latest' or a finite time >= 0, got {text!r}")
    return t


def _q_inf(mach, p_inf, t_inf, q_inf) -> float | None:
    from .flow import FreeStream

    given = [v is not None for v in (mach, p_inf, t_inf)]
    if q_inf is not None and any(given):
        raise click.UsageError("give either --q-inf or --mach/--p-inf/--t-inf, not both")
    if any(given) and not all(given):
        raise click.UsageError("--mach, --p-inf and --t-inf go together")
    if all(given):
        return FreeStream.from_static(mach, p_inf, t_inf).q
    return q_inf


def _axes_options(func: Callable[..., Any]) -> Callable[..., Any]:
    func = click.option("--up-axis", default="0,0,1", show_default=True,
                        help="Normal-force direction at positive α.")(func)
    func = click.option("--nose-axis", default="-1,0,0", show_default=True,
                        help="Unit vector from the base to the nose.")(func)
    return func


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="aerodb", message="%(prog)s %(version)s")
def cli() -> None:
    """cfd-postproc: wall-pressure exports of Fluent and OpenFOAM to force and moment coefficients.

    Conventions: SI units; face area vectors out of the fluid into the body;
    CX positive rearward, CN positive towards positive α, Cm positive nose up
    about the reference point; slopes per radian (see the README).
    """


@cli.command()
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="auto", show_default=True,
              help="Reader; auto detects it from the name and content.")
@click.option("--time", "time_", default="latest", show_default=True,
              help="Solution time of an OpenFOAM case: latest or a number.")
@click.option("--patches", default=None, help="Comma-separated patches (zones) to integrate.")
@click.option("--case", "case_path", type=click.Path(exists=True, path_type=Path), default=None,
              help="Integrate the model's patches of this case (case.toml or its folder), "
                   "of the configuration --variant.")
@click.option("--variant", default=None, help="The configuration of --case (e.g. cavity).")
@click.option("--all-patches", is_flag=True,
              help="Integrate every patch of a surfaces folder (sting and other non-model "
                   "parts included).")
@click.option("--p-ref", type=GAUGE_OR_ABS, default=0.0, show_default=True,
              help="Reference pressure subtracted [Pa, absolute]; matters on open surfaces.")
@click.option("--ref-point", default="0,0,0", show_default=True,
              help="Moment reference point X,Y,Z [m].")
@click.option("--mach", type=MACH, help="Free-stream Mach number (with --p-inf, --t-inf).")
@click.option("--p-inf", type=PRESSURE, help="Free-stream static pressure [Pa].")
@click.option("--t-inf", type=TEMPERATURE, help="Free-stream static temperature [K].")
@click.option("--q-inf", type=PRESSURE, help="Free-stream dynamic pressure [Pa], instead.")
@click.option("--rho-inf", type=DENSITY, help="Free-stream density [kg/m³] for kinematic pressure.")
@click.option("--ref-area", type=AREA, help="Reference area [m²] (default π d²/4).")
@click.option("--ref-length", type=LENGTH, help="Reference length d [m].")
@click.option("--alpha-deg", type=ALPHA_DEG, help="Angle of attack [deg] of the solution.")
@_axes_options
@click.option("--fix-orientation", is_flag=True, help="Reverse faces found flipped.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_handle_errors
def integrate(path, fmt, time_, patches, case_path, variant, all_patches, p_ref, ref_point, mach,
              p_inf, t_inf, q_inf, rho_inf, ref_area, ref_length, alpha_deg, nose_axis, up_axis,
              fix_orientation, as_json):
    """Integrate pressure forces and moments, per patch and in total.

    Prints force [N] and moment [N m] in the file's axes about --ref-point,
    per patch and in total, the wetted area [m²], and body-axis coefficients
    CX, CN, Cm when the free stream, the reference length and --alpha-deg are
    given.

    \b
    Example:
      cfd-postproc integrate postProcessing/walls/0.001/walls.vtk --p-ref 51122 \\
          --ref-point 0.135,0,0 --mach 2 --p-inf 51122 --t-inf 166.7 \\
          --ref-length 0.04 --alpha-deg 2 --json
    """
    from .coefficients import BodyAxes, ReferenceValues, body_coefficients
    from .integrate import integrate_pressure

    ref = _vector(ref_point, "--ref-point")
    q = _q_inf(mach, p_inf, t_inf, q_inf)
    patch_list = _integration_patches(patches, case_path, variant, all_patches)
    surface = _model_surface(path, fmt, time_, patch_list, all_patches, rho_inf)
    res = integrate_pressure(surface, p_ref=p_ref, ref_point=ref, fix=fix_orientation)
    out = res.to_dict()
    out["source"] = {"path": str(path), "format": surface.source.format,
                     "time": surface.source.time, "program": surface.source.program}
    if q is not None and ref_length is not None and alpha_deg is not None:
        axes = BodyAxes(_vector(nose_axis, "--nose-axis"), _vector(up_axis, "--up-axis"))
        reference = ReferenceValues(ref_length, ref_area, ref)
        coef = body_coefficients(res.total, q_pa=q, reference=reference, axes=axes,
                                 alpha_rad=math.radians(alpha_deg))
        out["coefficients"] = coef.to_dict()
        out["coefficients"]["patches"] = {
            k: body_coefficients(v, q_pa=q, reference=reference, axes=axes,
                                 alpha_rad=math.radians(alpha_deg)).to_dict()
            for k, v in res.patches.items()
        }
    elif any(v is not None for v in (q, ref_length, alpha_deg)):
        click.echo("note: coefficients need the free stream (or --q-inf), --ref-length and "
                   "--alpha-deg", err=True)
    if as_json:
        click.echo(json.dumps(out, indent=2))
        return
    click.echo(f"{path}: {surface.n_faces} faces, area {res.total.area:.6g} m², "
               f"p_ref {p_ref:g} Pa, moments about {ref.tolist()} m")
    click.echo(f"{'patch':<20} {'Fx [N]':>13} {'Fy [N]':>13} {'Fz [N]':>13} "
               f"{'Mx [N m]':>13} {'My [N m]':>13} {'Mz [N m]':>13}")
    for name, ld in list(res.patches.items()) + [("TOTAL", res.total)]:
        click.echo(f"{name:<20} " + " ".join(f"{v:13.6g}" for v in (*ld.force, *ld.moment)))
    if "coefficients" in out:
        c = out["coefficients"]
        click.echo(f"CX = {c['CX']:.6g}   CN = {c['CN']:.6g}   Cm = {c['Cm']:.6g}   "
                   f"(α = {alpha_deg:g}°, q = {q:.6g} Pa)")


def _model_surface(path: Path, fmt: str, time_: str, patch_list: list[str] | None,
                   all_patches: bool, rho_inf: float | None):
    """Read a surface; a folder of several patches needs the model's patches named."""
    from . import io

    surface = io.read_surface(path, format=fmt, time=_time(time_), patches=patch_list,
                              rho_inf=rho_inf)
    if (patch_list is None and not all_patches and Path(path).is_dir()
            and len(surface.patch_names) > 1):
        # a folder of surfaces holds whatever the solver sampled (a sting, the tunnel's
        # walls): which patches are the model is the user's choice, not a silent default
        raise click.UsageError(
            f"{path} holds the patches {', '.join(surface.patch_names)}: say which are the "
            "model's with --patches, or --case CASE --variant V (its [[cfd]] patches), or "
            "take them all with --all-patches")
    return surface


def _integration_patches(patches: str | None, case_path: Path | None, variant: str | None,
                         all_patches: bool) -> list[str] | None:
    """The patches to integrate: --patches, the case's, or None (all); usage errors named."""
    given = [n for n, v in (("--patches", patches), ("--case", case_path),
                            ("--all-patches", all_patches or None)) if v is not None]
    if len(given) > 1:
        raise click.UsageError(f"give one of --patches, --case, --all-patches, not "
                               f"{' and '.join(given)}")
    if variant is not None and case_path is None:
        raise click.UsageError("--variant goes with --case")
    if patches:
        return [p.strip() for p in patches.split(",")]
    if case_path is None:
        return None
    from .case import load_case

    case = load_case(case_path / "case.toml" if case_path.is_dir() else case_path,
                     check_paths=False)
    variants = [c.variant for c in case.configurations]
    if variant is None:
        if len(variants) != 1:
            raise click.UsageError(f"--case has the configurations {', '.join(variants)}: "
                                   "choose one with --variant")
        variant = variants[0]
    conf = case.configuration(variant)
    return list(conf.patches) if conf.patches else None


@cli.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option("--format", "fmt", default="auto", show_default=True,
              help="Reader for the surfaces (profile files are detected).")
@click.option("--patches", default=None, help="Comma-separated patches to cut.")
@click.option("--roll-deg", type=ROLL_DEG, default=0.0, show_default=True,
              help="Roll of the inclination plane about the axis [deg].")
@click.option("--nose", default="0,0,0", show_default=True, help="Nose tip X,Y,Z [m].")
@_axes_options
@click.option("--ref-length", "--d", "d_m", type=LENGTH,
              help="Reference length, calibre d [m], for x/d (--d: the former name).")
@click.option("--mach", type=MACH, help="Free stream, for p/p∞ and Cp (with --p-inf, --t-inf).")
@click.option("--p-inf", type=PRESSURE, help="Free-stream static pressure [Pa].")
@click.option("--t-inf", type=TEMPERATURE, help="Free-stream static temperature [K].")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the profiles to this CSV (default: print it, unless --coefficients).")
@click.option("--coefficients", is_flag=True,
              help="Also estimate CX, CN, Cm from the profiles (the profile method) and, for a "
                   "surface, compare with its integration per patch. Needs --ref-length and the "
                   "flow.")
@click.option("--ref-point", default="0,0,0", show_default=True,
              help="Moment reference point X,Y,Z [m] for --coefficients.")
@click.option("--p-ref", type=GAUGE_OR_ABS, help="Reference pressure [Pa] (default p∞).")
@click.option("--cavity-patches", default="", help="Patches of cavity walls (inner walls).")
@click.option("--fin-patches", default="",
              help="Patches that are not bodies of revolution (left out of the profile method).")
@click.option("--json", "as_json", is_flag=True, help="With --coefficients: print JSON.")
@_handle_errors
def profiles(paths, fmt, patches, roll_deg, nose, nose_axis, up_axis, d_m, mach, p_inf, t_inf,
             out, coefficients, ref_point, p_ref, cavity_patches, fin_patches, as_json):
    """Upper, lower and base wall-pressure profiles in the inclination plane.

    Surfaces are cut by the plane through the axis at --roll-deg; exported
    line samples (OpenFOAM sets, Fluent XY plots) are read and located on the
    body (upper/lower along the wall, or across a disc).  The CSV has one row
    per sample: label, side, coordinate, x_m, p_pa, the point, its radius and,
    given --ref-length and the free stream, x_over_d, p_over_pinf and cp.

    With --coefficients the profile method estimates CX, CN and Cm from the
    profiles (assumptions printed with the result: cos φ pressure law, wall of
    revolution, discs for base and cavity bottom, no viscous force); for a
    surface the integration of the same surface is printed beside it, per
    patch, with the differences (fins: not captured by the profile method).

    \b
    Example:
      cfd-postproc profiles walls.vtk --ref-length 0.04 --mach 2 --p-inf 51122 --t-inf 166.7 \\
          --out profiles.csv
      cfd-postproc profiles walls.vtk --ref-length 0.04 --mach 2 --p-inf 51122 --t-inf 166.7 \\
          --coefficients --ref-point 0.135,0,0 --fin-patches fins
    """
    import pandas as pd

    from . import io
    from .coefficients import BodyAxes
    from .flow import FreeStream
    from .profiles import classify_exported, inclination_plane_profiles

    axes = BodyAxes(_vector(nose_axis, "--nose-axis"), _vector(up_axis, "--up-axis"))
    nose_m = _vector(nose, "--nose")
    roll = math.radians(roll_deg)
    fs = None
    if any(v is not None for v in (mach, p_inf, t_inf)):
        if not all(v is not None for v in (mach, p_inf, t_inf)):
            raise click.UsageError("--mach, --p-inf and --t-inf go together")
        fs = FreeStream.from_static(mach, p_inf, t_inf)
    patch_list = [p.strip() for p in patches.split(",")] if patches else None
    if coefficients and (d_m is None or fs is None):
        raise click.UsageError("--coefficients needs --ref-length and --mach/--p-inf/--t-inf")
    found = []
    surfaces = []
    for path in paths:
        if io.format_info(io.detect_format(path)).kind == "profiles":
            for prof in io.read_profiles(path):
                found.extend(classify_exported(prof, axes=axes, nose_m=nose_m, roll_rad=roll))
        else:
            surface = io.read_surface(path, format=fmt, patches=patch_list)
            surfaces.append(surface)
            found.extend(inclination_plane_profiles(surface, axes=axes, nose_m=nose_m,
                                                    roll_rad=roll))
    frames = []
    for prof in found:
        df = pd.DataFrame({"label": prof.label, "side": prof.side, "coordinate": prof.coordinate,
                           "x_m": prof.x, "p_pa": prof.absolute_pressure()})
        if prof.points is not None:
            df["px_m"], df["py_m"], df["pz_m"] = prof.points.T
        if prof.radius is not None:
            df["radius_m"] = prof.radius
        if d_m is not None:
            df["x_over_d"] = prof.x / d_m
        if fs is not None:
            df["p_over_pinf"] = df["p_pa"] / fs.p
            df["cp"] = (df["p_pa"] - fs.p) / fs.q
        frames.append(df)
    table = pd.concat(frames, ignore_index=True)
    if out is not None:
        table.to_csv(out, index=False)
        click.echo(f"{len(found)} profiles, {len(table)} samples -> {out}", err=True)
    elif not coefficients:
        click.echo(table.to_csv(index=False), nl=False)
    if coefficients:
        _profile_coefficients(found, surfaces, fs=fs, d_m=d_m, axes=axes, nose_m=nose_m,
                              ref_point=_vector(ref_point, "--ref-point"),
                              p_ref=fs.p if p_ref is None else p_ref,
                              cavity=[c for c in cavity_patches.split(",") if c],
                              fins=[f for f in fin_patches.split(",") if f], as_json=as_json)


def _profile_coefficients(found, surfaces, *, fs, d_m, axes, nose_m, ref_point, p_ref, cavity,
                          fins, as_json):
    """Print the profile method's estimate and, for one surface, the per-patch comparison."""
    from .coefficients import ReferenceValues, body_coefficients
    from .integrate import integrate_pressure
    from .profile_method import compare_methods, estimate_from_profiles

    reference = ReferenceValues(d_m, None, ref_point)
    est = estimate_from_profiles(found, q_pa=fs.q, reference=reference, axes=axes, nose_m=nose_m,
                                 p_ref=p_ref, cavity_patches=cavity, excluded_patches=fins)
    doc = {"profile_method": est.to_dict(), "reference": reference.to_dict(),
           "q_pa": fs.q, "p_ref_pa": p_ref}
    table = None
    if len(surfaces) == 1:
        res = integrate_pressure(surfaces[0], p_ref=p_ref, ref_point=ref_point)
        per = {k: body_coefficients(v, q_pa=fs.q, reference=reference, axes=axes)
               for k, v in res.patches.items()}
        table = compare_methods(per, est)
        doc["comparison"] = [{"patch": i, **{k: (None if isinstance(v, float) and v != v else v)
                                             for k, v in row.items()}}
                             for i, row in table.iterrows()]
    if as_json:
        click.echo(json.dumps(doc, indent=2))
        return
    click.echo("Profile method (about " + ",".join(f"{v:g}" for v in ref_point) + " m):")
    click.echo(f"  CX = {est.cx:.6g}   CN = {est.cn:.6g}   Cm = {est.cm:.6g}")
    for name, (cx, cn, cm) in est.parts.items():
        click.echo(f"    {name:<20} CX {cx:10.5f}  CN {cn:10.5f}  Cm {cm:10.5f}")
    click.echo("  assumptions:")
    for a in est.assumptions:
        click.echo(f"    - {a}")
    if table is not None:
        click.echo("Surface integration vs profile method, per patch:")
        click.echo(table.to_string(float_format=lambda v: f"{v:.5f}"))


@cli.command()
@click.argument("case_file", type=click.Path(exists=True, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_handle_errors
def sweep(case_file, as_json):
    """CX0, CNα, Cmα of every configuration of a case, and the cavity comparison.

    Reads CASE.toml (or a folder holding case.toml), integrates every run of
    every [[cfd]] configuration about the centre of gravity and the base, fits
    the α sweeps (slopes per radian) and prints the Table 1 comparison.

    \b
    Example:
      cfd-postproc sweep cases/drev_isl_m2/case.toml --json
    """
    from .case import load_case
    from .study import analyse_case

    case = load_case(case_file)
    label = "  ".join(f"{c.variant}: {len(c.runs)} runs" for c in case.configurations)
    click.echo(f"{case.name}: {label}", err=True)
    with click.progressbar(length=sum(len(c.runs) for c in case.configurations),
                           label="integrating", file=sys.stderr) as bar:
        result = analyse_case(case, progress=lambda _label: bar.update(1))
    if as_json:
        click.echo(json.dumps(result.to_dict(), indent=2, default=float))
        return
    for name, ca in result.configurations.items():
        sw = ca.sweep
        click.echo(f"\n[{name}] {ca.configuration.solver}")
        click.echo(f"{'alpha [deg]':>12} {'CX':>10} {'CN':>10} {'Cm (CG)':>10} {'Cm (base)':>10}")
        for ra in ca.runs:
            click.echo(f"{ra.run.alpha_deg:12.3g} {ra.coefficients.cx:10.5f} "
                       f"{ra.coefficients.cn:10.5f} {ra.coefficients.cm:10.5f} "
                       f"{ra.coefficients_base.cm:10.5f}")
        click.echo(f"CX0 = {sw.cx0:.4f} ({sw.cx0_method})   CNα = {sw.cn_alpha:.4f} /rad   "
                   f"Cmα(CG) = {sw.cm_alpha:.4f} /rad   "
                   f"Cmα(base) = {ca.sweep_base.cm_alpha:.4f} /rad")
    click.echo("\nComparison (Table 1 shape):")
    click.echo(result.comparison.to_string(float_format=lambda v: f"{v:.4g}"))


@cli.command("history")
@click.argument("path", type=click.Path(exists=True, path_type=Path))
@click.option("--last", type=click.FloatRange(0, 1, min_open=True), default=0.2,
              show_default=True, help="The window: this fraction of the samples at the end.")
@click.option("--from", "start", type=TIME, default=None,
              help="The window: every sample from this time [s] or iteration on (not --last).")
@click.option("--columns", default=None, help="Comma-separated quantities (default all).")
@click.option("--plot", "plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write a figure of the histories with the window shaded (.png or .svg).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_handle_errors
def history_cmd(path, last, start, columns, plot, as_json):
    """Has it converged? Mean, drift and range of solver force or coefficient histories.

    Reads an OpenFOAM forces or forceCoeffs output (file or postProcessing/<name>,
    restarts merged) or a Fluent report .out / monitor .csv, and prints per
    quantity, over the window: mean, std, min, max, range, and the drift (the
    change of the least-squares line over the window) also relative to the mean.

    \b
    Example:
      cfd-postproc history cases/drev_isl_m2/cfd/cavity/aoa0/postProcessing/forceCoeffs \\
          --last 0.3 --columns Cd,Cl --plot cd.png
    """
    from . import io
    from .history import history_frame, window_stats

    fmt = io.detect_format(path)
    readers = {"openfoam-coeffs": io.read_force_coefficients, "openfoam-forces": io.read_forces,
               "fluent-report": io.read_report}
    if fmt not in readers:
        raise click.UsageError(f"{path}: a {fmt} export, not a force or coefficient history "
                               f"({', '.join(readers)})")
    frame = history_frame(readers[fmt](path))
    cols = [c.strip() for c in columns.split(",")] if columns else None
    stats = window_stats(frame, last=last, start=start, columns=cols)
    if plot is not None:
        _plot_history(frame, stats, plot)
    if as_json:
        click.echo(json.dumps({"path": str(path), "format": fmt,
                               "stats": stats.reset_index().to_dict(orient="records")},
                              indent=2))
        return
    w = stats.iloc[0]
    click.echo(f"{path} ({fmt}): window {w['t_start']:g} … {w['t_end']:g}, {int(w['n'])} samples")
    click.echo(stats.drop(columns=["n", "t_start", "t_end"]).to_string(
        float_format=lambda v: f"{v:.6g}"))


def _plot_history(frame, stats, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(stats.index)
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 1.9 * len(names) + 0.6),
                             sharex=True, squeeze=False, layout="constrained")
    for ax, name in zip(axes[:, 0], names, strict=True):
        ax.plot(frame["time"], frame[name], lw=0.8)
        s = stats.loc[name]
        ax.axvspan(s["t_start"], s["t_end"], color="C2", alpha=0.12)
        ax.axhline(s["mean"], color="C3", lw=0.8, ls="--")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s] or iteration")
    fig.suptitle("History; shaded: the window of the statistics, dashed: its mean")
    fig.savefig(path)
    plt.close(fig)


@cli.command("export")
@click.argument("paths", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="File to write: .vtp/.vtk (VTK), .dat (Tecplot), .vtu, .xdmf, or .pvd "
                   "(a ParaView collection over --steps, one .vtp per PATH beside it).")
@click.option("--steps", default=None,
              help="Comma-separated step of each PATH in a .pvd, e.g. the angles of attack "
                   "[deg] 0,1,2 (default 0, 1, 2, ...).")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="auto", show_default=True,
              help="Reader; auto detects it from the name and content.")
@click.option("--time", "time_", default="latest", show_default=True,
              help="Solution time of an OpenFOAM case: latest or a number.")
@click.option("--patches", default=None, help="Comma-separated patches (zones) to export.")
@click.option("--case", "case_path", type=click.Path(exists=True, path_type=Path), default=None,
              help="Export the model's patches of this case (with --variant).")
@click.option("--variant", default=None, help="The configuration of --case.")
@click.option("--all-patches", is_flag=True, help="Every patch of a surfaces folder.")
@click.option("--p-ref", type=GAUGE_OR_ABS, default=0.0, show_default=True,
              help="Reference pressure subtracted in the face loads [Pa, absolute].")
@click.option("--ref-point", default="0,0,0", show_default=True,
              help="Moment reference point X,Y,Z [m] of the face moments.")
@click.option("--mach", type=MACH, help="Free stream for Cp (with --p-inf, --t-inf).")
@click.option("--p-inf", type=PRESSURE, help="Free-stream static pressure [Pa].")
@click.option("--t-inf", type=TEMPERATURE, help="Free-stream static temperature [K].")
@click.option("--rho-inf", type=DENSITY, help="Free-stream density [kg/m³] for kinematic pressure.")
@_handle_errors
def export_cmd(paths, out, steps, fmt, time_, patches, case_path, variant, all_patches, p_ref,
               ref_point, mach, p_inf, t_inf, rho_inf):
    """Write integrated surfaces for ParaView or Tecplot: p, Cp, patch ids, face loads.

    Each face carries p [Pa], Cp (with the free stream), patch_id (names in
    the field patch_names) and its pressure force force_N [N] and moment
    moment_Nm [N m] about --ref-point: their sums are what `integrate` prints.

    \b
    Example (the cavity model over α, for ParaView):
      cfd-postproc export cases/drev_isl_m2/cfd/cavity/aoa{0,1,2}/postProcessing/surfaces \\
        --case cases/drev_isl_m2 --variant cavity --p-ref 51122 --ref-point 0.105,0,0 \\
        --mach 2 --p-inf 51122 --t-inf 166.7 --steps 0,1,2 --out cavity.pvd
    """
    from .export import surface_dataset, write_collection, write_surface
    from .flow import FreeStream

    ref = _vector(ref_point, "--ref-point")
    given = [v is not None for v in (mach, p_inf, t_inf)]
    if any(given) and not all(given):
        raise click.UsageError("--mach, --p-inf and --t-inf go together")
    fs = FreeStream.from_static(mach, p_inf, t_inf) if all(given) else None
    patch_list = _integration_patches(patches, case_path, variant, all_patches)
    pvd = out.suffix.lower() == ".pvd"
    if len(paths) > 1 and not pvd:
        raise click.UsageError(f"{len(paths)} surfaces need a .pvd --out (one file each)")
    if steps is None:
        values = [float(k) for k in range(len(paths))]
    else:
        try:
            values = [float(v) for v in steps.split(",")]
        except ValueError:
            raise click.BadParameter(f"{steps!r}: expected numbers, e.g. 0,1,2",
                                     param_hint="--steps") from None
        if len(values) != len(paths) or not all(math.isfinite(v) for v in values):
            raise click.BadParameter(f"{len(values)} finite steps for {len(paths)} surfaces",
                                     param_hint="--steps")
    # every surface read and checked before anything is written: no half-written export
    datasets = [surface_dataset(_model_surface(path, fmt, time_, patch_list, all_patches,
                                               rho_inf),
                                p_ref=p_ref, ref_point=ref, q_pa=None if fs is None else fs.q,
                                p_inf_pa=None if fs is None else fs.p) for path in paths]
    written = []
    for k, (ds, step) in enumerate(zip(datasets, values, strict=True)):
        target = out.with_name(f"{out.stem}_{k}.vtp") if pvd else out
        written.append((step, write_surface(ds, target)))
    if pvd:
        write_collection(written, out)
    click.echo(f"wrote {out}" + (f" ({len(written)} surfaces)" if pvd else ""))


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    cli.main(args=argv, prog_name="cfd-postproc")


if __name__ == "__main__":  # pragma: no cover
    main()
