"""Mesh, run and bundle the OpenFOAM runs of a finned-body case (the engine behind ``Allrun``).

Subcommands (``python cases/tools/run_case.py <cmd> --help``):

``mesh``    gmsh mesh of one variant -> ``<work>/<variant>/mesh.msh`` (+ statistics).
``run``     one run at one angle of attack: a case directory in
            ``<work>/<variant>/aoa<deg>``; α = 0 starts from the uniform free
            stream on a fresh ``gmshToFoam`` mesh, other angles restart from the
            final fields of ``--restart-from`` (default: the variant's aoa0) with
            every velocity vector rotated by α about -y (U∞ → V (cos α, 0, sin α)).
            Serial, or parallel with ``--np N`` (decomposePar + mpirun ... -parallel
            + reconstructPar).  The solver stops one checkpoint after the force
            coefficients have settled (:func:`settled`, :func:`checkpoint_decision`)
            or at the end-time cap; then ``rhoCentralFoam -postProcess
            -latestTime`` writes the forces, surfaces and sets of the final fields
            together, and ``log_summary.json`` records how the run went.
``watch``   attach the stop watcher to a solver already running in a run
            directory (``--pid``), then post-process and summarise as ``run`` does.
``bundle``  copy what the study needs from a run into
            ``<case>/cfd/<variant>/aoa<deg>/``: the final surfaces (legacy VTK, raw),
            sets, the forces/forceCoeffs files, ``log_summary.json``, ``checkMesh.txt``
            (text files gzip-compressed, reproducibly, except the legacy VTK).

OpenFOAM v1912 from Debian needs ``WM_PROJECT_DIR=/usr/share/openfoam`` in the
environment to find its ``etc/`` files; this script sets it when it is missing.
Solver processes run under ``nice -n 10`` (``--nice`` to change).
"""

from __future__ import annotations

import argparse
import gzip
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

TOOLS = Path(__file__).resolve().parent
sys.path.insert(0, str(TOOLS))
sys.path.insert(0, str(TOOLS.parents[1]))

from finned_body import FinnedBody, build_and_mesh, wall_patches  # noqa: E402
from foam_case import RunControl, write_case, write_setfields  # noqa: E402

from cfd_postproc.flow import FreeStream  # noqa: E402

__all__ = ["main"]

FOAM_ENV = {
    "WM_PROJECT_DIR": "/usr/share/openfoam",
    # Open MPI refuses to start as root without these (containers run as root)
    "OMPI_ALLOW_RUN_AS_ROOT": "1",
    "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    for k, v in FOAM_ENV.items():
        env.setdefault(k, v)
    return env


def _load_geometry(case_dir: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location("case_geometry", case_dir / "geometry.py")
    if spec is None or spec.loader is None:
        msg = f"{case_dir / 'geometry.py'}: cannot load the case's geometry module"
        raise SystemExit(msg)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sh(cmd: list[str], cwd: Path, log: Path, nice: int) -> None:
    """Run an OpenFOAM command, output to ``log``; raise on a non-zero exit."""
    if nice:
        cmd = ["nice", "-n", str(nice), *cmd]
    with log.open("w") as fh:
        proc = subprocess.run(cmd, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, env=_env(),
                              check=False)
    if proc.returncode != 0:
        tail = "".join(log.read_text(errors="replace").splitlines(True)[-25:])
        msg = f"{' '.join(cmd)} failed in {cwd} (exit {proc.returncode}); end of {log}:\n{tail}"
        raise SystemExit(msg)


def _time_dirs(case: Path) -> list[tuple[float, Path]]:
    out = []
    for p in case.iterdir():
        if p.is_dir():
            try:
                out.append((float(p.name), p))
            except ValueError:
                pass
    return sorted(out)


def _alpha_name(alpha_deg: float) -> str:
    return f"aoa{alpha_deg:g}"


# ----------------------------------------------------------------------------- mesh
def cmd_mesh(args: argparse.Namespace) -> None:
    """Write the gmsh mesh of one variant."""
    geo = _load_geometry(args.case)
    body: FinnedBody = geo.body(args.variant)
    out = args.work / args.variant / "mesh.msh"
    t0 = time.perf_counter()
    stats = build_and_mesh(body, geo.DOMAIN, geo.MESH, out, threads=args.threads)
    stats["seconds"] = round(time.perf_counter() - t0, 1)
    stats["body"] = body.to_dict()
    (out.parent / "mesh_stats.json").write_text(json.dumps(stats, indent=2))
    print(json.dumps({k: stats[k] for k in ("n_tets", "n_nodes", "patches", "seconds")}))


_WALL_RE = r"(\n\s*{name}\s*\{{\s*type\s+)patch;(\s*physicalType\s+patch;)?"


def _foam_mesh(case: Path, msh: Path, walls: list[str], nice: int) -> None:
    """gmshToFoam, wall patch types, renumberMesh, checkMesh."""
    _sh(["gmshToFoam", str(msh)], case, case / "log.gmshToFoam", nice)
    bnd = case / "constant" / "polyMesh" / "boundary"
    text = bnd.read_text()
    for w in walls:
        text, n = re.subn(_WALL_RE.format(name=w), r"\1wall;", text)
        if n != 1:
            msg = f"{bnd}: patch {w!r} not found once (found {n}); check the mesh's physical groups"
            raise SystemExit(msg)
    bnd.write_text(text)
    # Bandwidth renumbering: gmsh's cell order costs cache misses in the solver.
    _sh(["renumberMesh", "-overwrite"], case, case / "log.renumberMesh", nice)
    _sh(["checkMesh"], case, case / "log.checkMesh", nice)
    if "Mesh OK." not in (case / "log.checkMesh").read_text():
        msg = f"checkMesh failed for {case}; see {case / 'log.checkMesh'}"
        raise SystemExit(msg)


_VEC = re.compile(r"\(\s*([-+0-9.eE]+)\s+([-+0-9.eE]+)\s+([-+0-9.eE]+)\s*\)")


def rotate_u_file(path: Path, alpha_deg: float) -> int:
    """Rotate every vector of an ASCII ``U`` file by α about -y; return how many.

    (1, 0, 0) becomes (cos α, 0, sin α): the free stream tilts upwards, so the
    body sees a positive angle of attack.
    """
    c, s = math.cos(math.radians(alpha_deg)), math.sin(math.radians(alpha_deg))
    count = 0

    def rot(m: re.Match[str]) -> str:
        nonlocal count
        count += 1
        x, y, z = (float(g) for g in m.groups())
        return f"({c * x - s * z:.10g} {y:.10g} {s * x + c * z:.10g})"

    text = path.read_text()
    head, sep, rest = text.partition("internalField")
    if not sep:
        msg = f"{path}: no internalField entry; is this an OpenFOAM ASCII field file?"
        raise SystemExit(msg)
    path.write_text(head + sep + _VEC.sub(rot, rest))
    return count


def _run_control(geo: ModuleType, restart: bool, start: float, variant: str) -> RunControl:
    rc = dict(geo.RESTART_CONTROL if restart else geo.RUN_CONTROL)
    rc.update(getattr(geo, "CONTROL_BY_VARIANT", {}).get(variant, {}).get(
        "restart" if restart else "run", {}))
    return RunControl(
        start_time=start,
        end_time=start + rc["max_time"],
        min_time=start + rc["min_time"],
        window=rc["window"],
        tolerance=rc["tolerance"],
        check_interval=rc.get("check_interval", 5.0e-5),
        max_co=rc.get("max_co", 0.5),
    )


def cmd_run(args: argparse.Namespace) -> None:
    """Prepare and run one case."""
    geo = _load_geometry(args.case)
    body: FinnedBody = geo.body(args.variant)
    fs = FreeStream.from_static(**geo.FLOW)
    vdir = args.work / args.variant
    case = vdir / _alpha_name(args.alpha)
    walls = wall_patches(body)
    restart_from = args.restart_from
    if restart_from is None and args.alpha != 0.0 and not args.from_scratch:
        restart_from = vdir / "aoa0"
    if case.exists():
        if not args.force:
            msg = f"{case} exists; use --force to replace it"
            raise SystemExit(msg)
        shutil.rmtree(case)
    case.mkdir(parents=True)
    if restart_from is None:
        msh = vdir / "mesh.msh"
        if not msh.is_file():
            msg = f"{msh} missing: run the 'mesh' step first"
            raise SystemExit(msg)
        rc = _run_control(geo, False, 0.0, args.variant)
        write_case(case, body, fs, args.alpha, geo.CG_X, rc, n_procs=args.np)
        _foam_mesh(case, msh, walls, args.nice)
        if getattr(geo, "WAKE_AT_REST", False):
            write_setfields(case, body, geo.DOMAIN.x_out)
            _sh(["setFields"], case, case / "log.setFields", args.nice)
    else:
        times = _time_dirs(restart_from)
        if not times or times[-1][0] <= 0.0:
            msg = f"{restart_from}: no final time directory to restart from"
            raise SystemExit(msg)
        t_start, src = times[-1]
        rc = _run_control(geo, True, t_start, args.variant)
        write_case(case, body, fs, args.alpha, geo.CG_X, rc, n_procs=args.np)
        shutil.copytree(restart_from / "constant" / "polyMesh", case / "constant" / "polyMesh")
        shutil.copy(restart_from / "log.checkMesh", case / "log.checkMesh")
        dst = case / src.name
        shutil.copytree(src, dst)
        # the stop criterion's running means must start afresh
        shutil.rmtree(dst / "uniform" / "functionObjects", ignore_errors=True)
        n = rotate_u_file(dst / "U", args.alpha - args.restart_alpha)
        (case / "restart.json").write_text(json.dumps({
            "from": str(restart_from), "time": t_start,
            "rotated_by_deg": args.alpha - args.restart_alpha, "vectors": n}))
    t0 = time.time()
    if args.np > 1:
        _sh(["decomposePar", "-force"], case, case / "log.decomposePar", args.nice)
        stop = _solve(["mpirun", "-np", str(args.np), "rhoCentralFoam", "-parallel"], case,
                      rc, args.nice)
        _sh(["reconstructPar", "-latestTime"], case, case / "log.reconstructPar", args.nice)
    else:
        stop = _solve(["rhoCentralFoam"], case, rc, args.nice)
    wall = time.time() - t0
    (case / "stop.json").write_text(json.dumps(stop, indent=2))
    _sh(["rhoCentralFoam", "-postProcess", "-latestTime"], case, case / "log.postProcess",
        args.nice)
    summary = summarise(case, wall, args.np, rc)
    (case / "log_summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


# --------------------------------------------------------------- stop criterion
COEFFS = ("Cd", "Cl", "CmPitch")


def _time_mean(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Time average of the columns of ``v`` over the samples ``t`` (trapezoidal rule)."""
    dt = np.diff(t)[:, None]
    return (0.5 * (v[1:] + v[:-1]) * dt).sum(axis=0) / (t[-1] - t[0])


def settled(t: np.ndarray, values: np.ndarray, *, window: float, tolerance: float,
            min_time: float) -> bool:
    """Whether force coefficients have settled.

    True when the latest time is at least ``min_time`` and, for every column of
    ``values``, the time average over the last ``window`` of flow time differs
    from the average over the window before it by at most ``tolerance``
    (absolute), each window holding at least 20 samples.  A steady drift
    passes when it is slower than ``tolerance`` per ``window``; a periodic
    oscillation (the cavity's) passes once its mean no longer moves.

    Parameters
    ----------
    t : (n,) array
        Flow times [s], increasing.
    values : (n, k) array
        Coefficients (Cd, Cl, CmPitch) at those times.
    window : float
        Length of each of the two windows [s].
    tolerance : float
        Largest allowed change of each coefficient's window mean.
    min_time : float
        Earliest flow time [s] at which the run may stop.
    """
    t = np.asarray(t, float)
    values = np.asarray(values, float).reshape(len(t), -1)
    if len(t) == 0 or t[-1] < min_time or t[-1] - t[0] < 2.0 * window:
        return False
    last = t >= t[-1] - window
    prev = (t >= t[-1] - 2.0 * window) & (t <= t[-1] - window)
    if last.sum() < 20 or prev.sum() < 20:
        return False
    shift = _time_mean(t[last], values[last]) - _time_mean(t[prev], values[prev])
    return bool(np.all(np.abs(shift) <= tolerance))


def _read_coefficients(path: Path) -> tuple[list[str], np.ndarray]:
    """Columns and complete rows of a (possibly growing) ``coefficient.dat``."""
    lines = path.read_text().splitlines()
    header = [ln for ln in lines if ln.startswith("# Time")]
    if not header:
        return [], np.empty((0, 0))
    names = header[0][1:].split()
    rows = [ln.split() for ln in lines if ln and not ln.startswith("#")]
    rows = [r for r in rows if len(r) == len(names)]
    if not rows:
        return names, np.empty((0, len(names)))
    return names, np.array(rows, dtype=float)


def _set_end_time(control_dict: Path, end_time: float) -> None:
    text = control_dict.read_text()
    text, n = re.subn(r"^endTime\s+\S+;", f"endTime         {end_time:.10g};", text, flags=re.M)
    if n != 1:
        msg = f"{control_dict}: no endTime entry to change"
        raise SystemExit(msg)
    control_dict.write_text(text)


def checkpoint_decision(t: np.ndarray, values: np.ndarray, rc: RunControl,
                        first_unchecked: int) -> tuple[int, float | None]:
    """Evaluate the stop criterion at the checkpoints the history has passed.

    Checkpoint k is at ``rc.start_time + k * rc.check_interval``; only the rows up
    to it are used, so the decision does not depend on when it is made.

    Returns
    -------
    (int, float or None)
        The next checkpoint index to evaluate and, once the criterion holds at a
        checkpoint k, the time of checkpoint k + 1 (the new end time).
    """
    k = first_unchecked
    while True:
        tk = rc.start_time + k * rc.check_interval
        if len(t) == 0 or t[-1] < tk * (1 - 1e-9) or tk > rc.end_time * (1 + 1e-12):
            return k, None
        upto = t <= tk * (1 + 1e-9)
        if tk >= rc.min_time * (1 - 1e-9) and settled(
            t[upto], values[upto], window=rc.window, tolerance=rc.tolerance, min_time=rc.min_time
        ):
            return k + 1, rc.start_time + (k + 1) * rc.check_interval
        k += 1


def _watch(alive, case: Path, rc: RunControl, poll_s: float = 10.0) -> dict[str, object]:
    """Watch coefficient.dat while ``alive()``; end the run one checkpoint after it settles."""
    coeff = case / "postProcessing" / "forceCoeffs" / f"{rc.start_time:g}" / "coefficient.dat"
    result: dict[str, object] = {"stopped_by": "end time cap", "settled_at_s": None}
    k_next, decided = 1, False
    while alive():
        time.sleep(poll_s)
        if decided or not coeff.is_file():
            continue
        names, rows = _read_coefficients(coeff)
        if len(rows) == 0:
            continue
        cols = [names.index(c) for c in COEFFS]
        k_next, stop_at = checkpoint_decision(rows[:, 0], rows[:, cols], rc, k_next)
        if stop_at is None:
            continue
        decided = True
        late = rows[-1, 0] >= stop_at * (1 - 1e-9)
        if late:  # the solver outran the watcher: stop at the next checkpoint instead
            stop_at = rc.start_time + (
                math.floor((rows[-1, 0] - rc.start_time) / rc.check_interval + 1e-6) + 1
            ) * rc.check_interval
        _set_end_time(case / "system" / "controlDict", stop_at)
        result = {
            "stopped_by": "coefficients settled (endTime moved to the next checkpoint)",
            "settled_at_s": stop_at - rc.check_interval,
            "end_time_s": stop_at,
            "deterministic": not late,
        }
    return result


def _solve(cmd: list[str], case: Path, rc: RunControl, nice: int) -> dict[str, object]:
    """Run the solver under the watcher."""
    if nice:
        cmd = ["nice", "-n", str(nice), *cmd]
    log = case / "log.rhoCentralFoam"
    with log.open("w") as fh:
        proc = subprocess.Popen(cmd, cwd=case, stdout=fh, stderr=subprocess.STDOUT, env=_env())
        result = _watch(lambda: proc.poll() is None, case, rc)
    if proc.returncode != 0:
        tail = "".join(log.read_text(errors="replace").splitlines(True)[-25:])
        msg = f"{' '.join(cmd)} failed in {case} (exit {proc.returncode}):\n{tail}"
        raise SystemExit(msg)
    return result


def cmd_watch(args: argparse.Namespace) -> None:
    """Attach the watcher to a solver already running in a run directory (by pid).

    For a run whose own watcher had to be replaced: the stop decision is the
    same function of the coefficient history, so the run ends as if watched
    from the start (``deterministic`` is false if a checkpoint had already
    been passed).  Then post-processes and summarises like ``run``.
    """
    geo = _load_geometry(args.case)
    case = args.work / args.variant / _alpha_name(args.alpha)
    restart = (case / "restart.json").is_file()
    start = json.loads((case / "restart.json").read_text())["time"] if restart else 0.0
    rc = _run_control(geo, restart, start, args.variant)

    def alive() -> bool:
        return Path(f"/proc/{args.pid}").exists()

    stop = _watch(alive, case, rc)
    (case / "stop.json").write_text(json.dumps(stop, indent=2))
    if args.np > 1:
        _sh(["reconstructPar", "-latestTime"], case, case / "log.reconstructPar", args.nice)
    _sh(["rhoCentralFoam", "-postProcess", "-latestTime"], case, case / "log.postProcess",
        args.nice)
    clock = re.findall(r"ClockTime = (\S+) s", (case / "log.rhoCentralFoam").read_text())
    summary = summarise(case, float(clock[-1]) if clock else float("nan"), args.np, rc)
    (case / "log_summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


# ------------------------------------------------------------------------- summary
def summarise(case: Path, wall_s: float, n_procs: int, rc: RunControl) -> dict[str, object]:
    """Iterations, wall time, stop reason and final coefficient drift of a run."""
    log = (case / "log.rhoCentralFoam").read_text(errors="replace")
    steps = re.findall(r"^Time = (\S+)", log, re.M)
    dts = re.findall(r"^deltaT = (\S+)", log, re.M)
    clock = re.findall(r"ClockTime = (\S+) s", log)
    cells = re.search(r"cells:\s+(\d+)", (case / "log.checkMesh").read_text())
    stop = json.loads((case / "stop.json").read_text())
    coeff = _coefficients(case, rc.start_time)
    names, rows = coeff
    t = rows[:, 0]
    last = rows[-1]
    win = t >= t[-1] - rc.window
    prev = (t >= t[-1] - 2 * rc.window) & (t <= t[-1] - rc.window)
    cols = [names.index(c) for c in COEFFS]
    drift = {c: float(np.ptp(rows[win, k])) for c, k in zip(COEFFS, cols, strict=True)}
    mean_last = _time_mean(t[win], rows[win][:, cols])
    mean_prev = _time_mean(t[prev], rows[prev][:, cols]) if prev.sum() > 1 else mean_last * np.nan
    return {
        "solver": "rhoCentralFoam (OpenFOAM v1912, Debian)",
        "n_procs": n_procs,
        "cells": int(cells.group(1)) if cells else None,
        "start_time_s": rc.start_time,
        "end_time_s": float(steps[-1]) if steps else None,
        "flow_time_s": (float(steps[-1]) - rc.start_time) if steps else None,
        "time_steps": len(steps),
        "last_delta_t_s": float(dts[-1]) if dts else None,
        "wall_time_s": round(wall_s, 1),
        "solver_clock_time_s": float(clock[-1]) if clock else None,
        "stopped_by": stop["stopped_by"],
        "settled_at_s": stop["settled_at_s"],
        "stop_time_deterministic": stop.get("deterministic", False),
        "stop_criterion": {
            "rule": "|mean over the last window - mean over the window before| <= tolerance "
                    "for each coefficient, checked at every checkpoint; stop one checkpoint "
                    "later",
            "check_interval_s": rc.check_interval,
            "fields": list(COEFFS),
            "tolerance_abs": rc.tolerance,
            "window_s": rc.window,
            "not_before_s": rc.min_time,
            "end_time_cap_s": rc.end_time,
        },
        "final": {n: float(last[i]) for i, n in enumerate(names) if n in ("Cd", "Cl", "CmPitch")},
        "range_over_last_window": drift,
        "mean_over_last_window": dict(zip(COEFFS, map(float, mean_last), strict=True)),
        "mean_shift_last_two_windows": dict(
            zip(COEFFS, map(float, mean_last - mean_prev), strict=True)),
    }


def _coefficients(case: Path, start: float) -> tuple[list[str], np.ndarray]:
    d = case / "postProcessing" / "forceCoeffs" / f"{start:g}"
    files = sorted(d.glob("coefficient*.dat"))
    if not files:
        msg = f"{d}: no coefficient.dat"
        raise SystemExit(msg)
    header = [ln for ln in files[0].read_text().splitlines() if ln.startswith("# Time")][0]
    names = header[1:].split()
    rows = np.loadtxt(files[0], comments="#")
    return names, rows


# -------------------------------------------------------------------------- bundle
def _gz(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    # no name and mtime 0 in the gzip header: the same file always gives the same bytes
    with src.open("rb") as fi, dst.with_name(dst.name + ".gz").open("wb") as raw, \
            gzip.GzipFile(filename="", mode="wb", compresslevel=9, fileobj=raw, mtime=0) as fo:
        shutil.copyfileobj(fi, fo)


def _checkmesh_summary(log: Path) -> str:
    """The mesh statistics and quality lines of a checkMesh log."""
    keep = []
    on = False
    for ln in log.read_text(errors="replace").splitlines():
        if ln.startswith("Mesh stats") or ln.startswith("Checking patch topology") \
                or ln.startswith("Checking geometry"):
            on = True
        if ln.startswith("Checking topology") or ln.startswith("Checking faceZone") \
                or ln.startswith("Checking basic cellZone"):
            on = False
        if on or "Mesh OK" in ln or ln.startswith("Build"):
            keep.append(ln)
    return "\n".join(keep) + "\n"


def cmd_bundle(args: argparse.Namespace) -> None:
    """Copy what the study needs from a finished run into the repository.

    The layout of ``postProcessing/`` is kept (``<function>/<time>/<file>``) so
    that the readers see what the solver wrote; only the final time of the
    surfaces and sets is kept, text files are gzip-compressed (level 9) except
    the legacy VTK surfaces.
    """
    case = args.work / args.variant / _alpha_name(args.alpha)
    dest = args.case / "cfd" / args.variant / _alpha_name(args.alpha)
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    pp = case / "postProcessing"
    tname = _time_dirs(case)[-1][1].name
    out = dest / "postProcessing"
    # forces / forceCoeffs: every start-time folder (the run and the -postProcess pass)
    for fo in sorted(pp.iterdir()):
        if fo.name.startswith("forces") or fo.name == "forceCoeffs":
            for f in sorted(fo.glob("*/*.dat")):
                _gz(f, out / fo.name / f.parent.name / f.name)
    for f in sorted((pp / "surfaces" / tname).glob("*.vtk")):
        (out / "surfaces" / tname).mkdir(parents=True, exist_ok=True)
        shutil.copy(f, out / "surfaces" / tname / f.name)
    for fo in ("surfacesRaw", "sets"):
        for f in sorted((pp / fo / tname).iterdir()):
            _gz(f, out / fo / tname / f.name)
    summary = json.loads((case / "log_summary.json").read_text())
    if (case / "stop.json").is_file():
        stop = json.loads((case / "stop.json").read_text())
        summary["stop_time_deterministic"] = stop.get("deterministic", False)
    (dest / "log_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (dest / "checkMesh.txt").write_text(_checkmesh_summary(case / "log.checkMesh"))
    if (case / "restart.json").is_file():
        shutil.copy(case / "restart.json", dest / "restart.json")
    size = sum(f.stat().st_size for f in dest.rglob("*") if f.is_file())
    print(f"{dest}: {size / 1e6:.2f} MB")


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("mesh", "run", "bundle", "watch"):
        p = sub.add_parser(name)
        p.add_argument("--case", type=Path, required=True,
                       help="the case folder (has geometry.py)")
        p.add_argument("--variant", required=True)
        p.add_argument("--work", type=Path, required=True,
                       help="scratch folder for meshes and runs")
        if name == "mesh":
            p.add_argument("--threads", type=int, default=1)
        if name in ("run", "bundle", "watch"):
            p.add_argument("--alpha", type=float, required=True, help="angle of attack [deg]")
        if name == "watch":
            p.add_argument("--pid", type=int, required=True, help="the running solver's pid")
            p.add_argument("--np", type=int, default=1)
            p.add_argument("--nice", type=int, default=10)
        if name == "run":
            p.add_argument("--np", type=int, default=1, help="MPI processes (1 = serial)")
            p.add_argument("--restart-from", type=Path, default=None)
            p.add_argument("--restart-alpha", type=float, default=0.0,
                           help="angle of attack of the run restarted from [deg]")
            p.add_argument("--from-scratch", action="store_true",
                           help="start from the uniform free stream even at alpha != 0")
            p.add_argument("--nice", type=int, default=10)
            p.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    args.case = args.case.resolve()
    args.work = args.work.resolve()
    {"mesh": cmd_mesh, "run": cmd_run, "bundle": cmd_bundle, "watch": cmd_watch}[args.cmd](args)


if __name__ == "__main__":
    main()
