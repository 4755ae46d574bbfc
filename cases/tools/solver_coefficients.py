"""CX0, CNα, Cmα of a case from the solver's own forceCoeffs/forces files (numpy only).

This is deliberately independent of :mod:`cfd_postproc`: the values it writes
(``cfd/solver_coefficients.toml``, and the tables of the case README) are what
the tests compare ``cfd-postproc sweep`` against, so they must not come from
the code under test.  It reads the bundled runs ``cfd/<variant>/aoa<deg>/``:

* ``postProcessing/forceCoeffs/<t>/coefficient.dat[.gz]``: the row at the final
  time (the ``-postProcess -latestTime`` pass writes a folder named after it);
  Cd is CX (body axis x, positive rearward), Cl is CN (+z), CmPitch is Cm about
  the CofR (the CG) about +y, positive nose up (see ``foam_case``);
* ``postProcessing/forces/<t>/force.dat[.gz]`` and ``moment.dat[.gz]``: the same
  from the dimensional total (pressure part), divided by q S and q S d with
  q = γ p M²/2 from ``case.toml [flow]``, as a cross-check (they must agree to
  1e-6 since forceCoeffs uses ρ∞ and |U∞| consistent with that q).

Derived values (per radian): CX0 = CX at α = 0; CNα and Cmα are the slopes of
least-squares straight lines through all angles of the variant (CN = CN0 + CNα α);
Cm about the base: Cm_base = Cm_cg + CN (x_base - x_cg)/d with x measured
rearward from the nose (Cm_B = Cm_A - CN (x_B - x_A)/d, x forward); the centre
of pressure X_cp = Cmα,base / CNα calibres ahead of the base (Table 1's measure).

Usage: ``python cases/tools/solver_coefficients.py cases/drev_isl_m2 [--markdown]``
"""

from __future__ import annotations

import argparse
import gzip
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

__all__ = ["main", "read_final_row", "run_coefficients", "sweep"]


def _open_text(path: Path) -> str:
    if path.suffix == ".gz":
        with gzip.open(path, "rt") as fh:
            return fh.read()
    return path.read_text()


def _dat_files(fo_dir: Path, stem: str) -> list[Path]:
    files = sorted(fo_dir.glob(f"*/{stem}.dat")) + sorted(fo_dir.glob(f"*/{stem}.dat.gz"))
    if not files:
        msg = f"{fo_dir}: no {stem}.dat[.gz] in any start-time folder"
        raise SystemExit(msg)
    return files


def read_final_row(fo_dir: Path, stem: str) -> tuple[list[str], np.ndarray]:
    """Column names and the row with the largest time over all start-time folders.

    Vector columns ``(x y z)`` of force/moment files are split into three numbers;
    names of those files are ``total_x ... viscous_z``.
    """
    best: tuple[float, list[str], np.ndarray] | None = None
    for f in _dat_files(fo_dir, stem):
        text = _open_text(f)
        header = [ln for ln in text.splitlines() if ln.startswith("# Time")]
        if not header:
            msg = f"{f}: no '# Time' header line"
            raise SystemExit(msg)
        # force/moment files group vectors in parentheses; coefficient names hold "(f)"
        strip = (lambda x: re.sub(r"[()]", " ", x)) if stem != "coefficient" else (lambda x: x)
        names = strip(header[-1][1:]).split()
        rows = [strip(ln).split() for ln in text.splitlines()
                if ln.strip() and not ln.startswith("#")]
        rows = [r for r in rows if len(r) == len(names)]
        if not rows:
            msg = f"{f}: no complete data row"
            raise SystemExit(msg)
        last = np.array(rows[-1], dtype=float)
        if best is None or last[0] >= best[0]:
            best = (float(last[0]), names, last)
    assert best is not None
    return best[1], best[2]


def history_stats(fo_dir: Path, span_s: float = 5e-4, skip_s: float = 2.5e-4
                  ) -> dict[str, float]:
    """Time mean and range of Cd, Cl, CmPitch late in the run.

    Over the last ``span_s`` of the run, or over all but its first ``skip_s``
    (the transient) when the run is shorter than ``span_s + skip_s``.  Uses the
    history of the run itself (the start-time folder with the most rows),
    trapezoidal time average.
    """
    files = _dat_files(fo_dir, "coefficient")
    best = None
    for f in files:
        text = _open_text(f)
        names = [ln for ln in text.splitlines() if ln.startswith("# Time")][-1][1:].split()
        rows = np.array([ln.split() for ln in text.splitlines()
                         if ln.strip() and not ln.startswith("#")
                         and len(ln.split()) == len(names)], dtype=float)
        if best is None or len(rows) > len(best[1]):
            best = (names, rows)
    assert best is not None
    names, rows = best
    t = rows[:, 0]
    keep = t >= max(t[-1] - span_s, t[0] + skip_s)
    t, rows = t[keep], rows[keep]
    out = {"span_s": float(t[-1] - t[0])}
    for col, key in (("Cd", "cx"), ("Cl", "cn"), ("CmPitch", "cm_cg")):
        v = rows[:, names.index(col)]
        out[f"{key}_mean"] = float(np.trapezoid(v, t) / (t[-1] - t[0]))
        out[f"{key}_range"] = float(np.ptp(v))
    return out


def run_coefficients(run: Path, q: float, s_ref: float, d: float) -> dict[str, float]:
    """Final CX, CS, CN, Cm (CG) of one bundled run, and the forces cross-check."""
    pp = run / "postProcessing"
    names, row = read_final_row(pp / "forceCoeffs", "coefficient")
    c = dict(zip(names, row, strict=True))
    fn, frow = read_final_row(pp / "forces", "force")
    mn, mrow = read_final_row(pp / "forces", "moment")
    f = dict(zip(fn, frow, strict=True))
    m = dict(zip(mn, mrow, strict=True))
    if not math.isclose(f["Time"], c["Time"], rel_tol=1e-9):
        msg = f"{run}: forces ({f['Time']}) and forceCoeffs ({c['Time']}) final times differ"
        raise SystemExit(msg)
    return {
        "time_s": float(c["Time"]),
        "cx": float(c["Cd"]),
        "cs": float(c["Cs"]),
        "cn": float(c["Cl"]),
        "cm_cg": float(c["CmPitch"]),
        "cx_from_forces": float(f["pressure_x"]) / (q * s_ref),
        "cn_from_forces": float(f["pressure_z"]) / (q * s_ref),
        "cm_cg_from_forces": float(m["pressure_y"]) / (q * s_ref * d),
    }


def vtk_area_vector(path: Path) -> tuple[np.ndarray, float]:
    """Sum of the face area vectors of a legacy ASCII VTK polydata surface [m²], and its area.

    Each polygon's area vector is computed as a fan of triangles about its first
    vertex (exact for the plane triangles of these meshes), oriented by the
    vertex order as written (OpenFOAM: out of the fluid, into the body).
    """
    tokens = _open_text(path).split()
    i = tokens.index("POINTS")
    n = int(tokens[i + 1])
    pts = np.array(tokens[i + 3 : i + 3 + 3 * n], dtype=float).reshape(n, 3)
    j = tokens.index("POLYGONS")
    m, size = int(tokens[j + 1]), int(tokens[j + 2])
    conn = np.array(tokens[j + 3 : j + 3 + size], dtype=np.int64)
    if size == 4 * m and np.all(conn[::4] == 3):  # triangles (the tetrahedral meshes)
        tri = pts[conn.reshape(m, 4)[:, 1:]]
        s_f = 0.5 * np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return s_f.sum(axis=0), float(np.linalg.norm(s_f, axis=1).sum())
    total = np.zeros(3)
    area = 0.0
    k = 0
    for _ in range(m):  # general polygons: fan about the first vertex
        nv = conn[k]
        ids = conn[k + 1 : k + 1 + nv]
        p = pts[ids]
        s_f = 0.5 * np.cross(p[1:-1] - p[0], p[2:] - p[0]).sum(axis=0)
        total += s_f
        area += float(np.linalg.norm(s_f))
        k += nv + 1
    return total, area


def patch_breakdown(run: Path, patches: list[str], p_inf: float, q: float,
                    s_ref: float) -> dict[str, dict[str, float]]:
    """Gauge-pressure CX and CN of each patch from its ``forces_<patch>`` file.

    The files hold ∑ p S_f with absolute p (pRef 0); the gauge part is
    ∑ (p - p∞) S_f = F - p∞ ∑ S_f, with ∑ S_f summed over the patch's stored
    surface (same faces).  Also the mean pressure ratio p/p∞ over the patch's
    projection on x (F_x / ∑ S_x / p∞: the base, the cavity bottom), where that
    projection is not nearly zero.
    """
    pp = run / "postProcessing"
    out: dict[str, dict[str, float]] = {}
    surf_dir = sorted((pp / "surfaces").iterdir())[-1]
    for p in patches:
        names, row = read_final_row(pp / f"forces_{p}", "force")
        f = dict(zip(names, row, strict=True))
        fp = np.array([f["pressure_x"], f["pressure_y"], f["pressure_z"]])
        area, wetted = vtk_area_vector(surf_dir / f"{p}.vtk")
        gauge = fp - p_inf * area
        out[p] = {"cx": float(gauge[0] / (q * s_ref)), "cn": float(gauge[2] / (q * s_ref)),
                  "area_x_m2": float(area[0]), "area_m2": wetted}
        if abs(area[0]) > 1e-3 * wetted:  # meaningless where the x-projections cancel
            out[p]["p_mean_x_over_p_inf"] = float(fp[0] / area[0] / p_inf)
    return out


def _slope(alpha_rad: np.ndarray, y: np.ndarray) -> float:
    a = np.vstack([np.ones_like(alpha_rad), alpha_rad]).T
    return float(np.linalg.lstsq(a, y, rcond=None)[0][1])


def sweep(case_dir: Path) -> dict[str, dict[str, object]]:
    """Per-variant runs and derivatives of a case (reads ``case.toml``)."""
    meta = tomllib.loads((case_dir / "case.toml").read_text())
    model, flow = meta["model"], meta["flow"]
    d = float(model["d_m"])
    s_ref = float(model.get("area_m2", math.pi * d * d / 4.0))
    gamma = float(flow.get("gamma", 1.4))
    q = 0.5 * gamma * float(flow["p_pa"]) * float(flow["mach"]) ** 2
    x_cg = float(model["cg_m"][0])
    x_base = float(model["base_m"][0])
    lever = (x_base - x_cg) / d  # CG ahead of the base [cal]
    out: dict[str, dict[str, object]] = {}
    for cfd in meta["cfd"]:
        variant = cfd["variant"]
        runs = []
        for r in cfd["runs"]:
            run_dir = case_dir / Path(r["force_coeffs"]).parents[1]
            rc = run_coefficients(run_dir, q, s_ref, d)
            rc["alpha_deg"] = float(r["alpha_deg"])
            rc["cm_base"] = rc["cm_cg"] + rc["cn"] * lever
            rc["history"] = history_stats(run_dir / "postProcessing" / "forceCoeffs")
            rc["patches"] = patch_breakdown(run_dir, list(cfd["patches"]), float(flow["p_pa"]),
                                            q, s_ref)
            runs.append(rc)
        runs.sort(key=lambda x: x["alpha_deg"])
        al = np.radians([r["alpha_deg"] for r in runs])
        cn = np.array([r["cn"] for r in runs])
        cm = np.array([r["cm_cg"] for r in runs])
        zero = [r for r in runs if r["alpha_deg"] == 0.0]
        cn_a = _slope(al, cn)
        cm_a = _slope(al, cm)
        out[variant] = {
            "cx0": zero[0]["cx"] if zero else float("nan"),
            "cn_alpha_per_rad": cn_a,
            "cm_alpha_cg_per_rad": cm_a,
            "cm_alpha_base_per_rad": cm_a + cn_a * lever,
            "x_cp_from_base_cal": (cm_a + cn_a * lever) / cn_a,
            "runs": runs,
        }
    return out


def _toml(case_dir: Path, res: dict[str, dict[str, object]]) -> str:
    lines = [
        "# CX0, CNalpha, Cmalpha from the solver's own forceCoeffs output (final time of each",
        "# run), written by cases/tools/solver_coefficients.py (numpy only, not cfd_postproc).",
        "# CX positive rearward, CN positive +z, Cm positive nose up; per radian;",
        "# slopes: least-squares lines through all angles of a variant;",
        "# cm_base = cm_cg + cn * (x_base - x_cg) / d; x_cp = cm_alpha_base / cn_alpha (calibres",
        "# ahead of the base).  *_from_forces: the same from forces/force.dat and moment.dat",
        "# (pressure part) / (q S [d]), q = gamma p M^2 / 2 of case.toml [flow].",
        f'case = "{case_dir.name}"',
        "",
    ]
    for variant, v in res.items():
        lines.append(f"[{variant}]")
        for k in ("cx0", "cn_alpha_per_rad", "cm_alpha_cg_per_rad", "cm_alpha_base_per_rad",
                  "x_cp_from_base_cal"):
            lines.append(f"{k} = {v[k]:.8g}")
        lines.append("")
        for r in v["runs"]:  # type: ignore[union-attr]
            lines.append(f"[[{variant}.runs]]")
            for k in ("alpha_deg", "time_s", "cx", "cs", "cn", "cm_cg", "cm_base",
                      "cx_from_forces", "cn_from_forces", "cm_cg_from_forces"):
                lines.append(f"{k} = {r[k]:.10g}")
            lines.append("")
            lines.append(f"[{variant}.runs.history]   # over the last span_s of the run")
            for k, val in r["history"].items():
                lines.append(f"{k} = {val:.8g}")
            lines.append("")
            for p, b in r["patches"].items():
                lines.append(f"[{variant}.runs.patches.{p}]   # gauge pressure (p - p_inf)")
                lines.append(f"cx = {b['cx']:.8g}")
                lines.append(f"cn = {b['cn']:.8g}")
                if "p_mean_x_over_p_inf" in b:
                    lines.append(f"p_mean_x_over_p_inf = {b['p_mean_x_over_p_inf']:.8g}")
                lines.append("")
    return "\n".join(lines)


def _markdown(res: dict[str, dict[str, object]]) -> str:
    rows = ["| variant | α (deg) | CX | CN | Cm (CG) | Cm (base) | CS | late CX mean (range) "
            "| late CN mean (range) | late Cm mean (range) | over (ms) |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for variant, v in res.items():
        for r in v["runs"]:  # type: ignore[union-attr]
            h = r["history"]
            rows.append(f"| {variant} | {r['alpha_deg']:g} | {r['cx']:.4f} | {r['cn']:.4f} | "
                        f"{r['cm_cg']:.4f} | {r['cm_base']:.4f} | {r['cs']:.1e} | "
                        f"{h['cx_mean']:.4f} ({h['cx_range']:.4f}) | "
                        f"{h['cn_mean']:.4f} ({h['cn_range']:.4f}) | "
                        f"{h['cm_cg_mean']:.4f} ({h['cm_cg_range']:.4f}) | "
                        f"{1e3 * h['span_s']:.2f} |")
    rows += ["", "| variant | α (deg) | " + " | ".join(f"CX {p}" for p in
                                                       ("nose", "body", "fins", "base", "cavity"))
             + " |", "|---|---|---|---|---|---|---|"]
    for variant, v in res.items():
        for r in v["runs"]:  # type: ignore[union-attr]
            cells = [f"{r['patches'][p]['cx']:.4f}" if p in r["patches"] else "–"
                     for p in ("nose", "body", "fins", "base", "cavity")]
            rows.append(f"| {variant} | {r['alpha_deg']:g} | " + " | ".join(cells) + " |")
    rows += ["", "| variant | CX0 | CNα (/rad) | Cmα CG (/rad) | Cmα base (/rad) | X_cp (cal) |",
             "|---|---|---|---|---|---|"]
    for variant, v in res.items():
        rows.append(f"| {variant} | {v['cx0']:.4f} | {v['cn_alpha_per_rad']:.3f} | "
                    f"{v['cm_alpha_cg_per_rad']:.3f} | {v['cm_alpha_base_per_rad']:.3f} | "
                    f"{v['x_cp_from_base_cal']:.3f} |")
    return "\n".join(rows)


def runs_table(case_dir: Path) -> str:
    """Markdown table of the bundled runs' ``log_summary.json`` (how each run went)."""
    import json

    rows = ["| run | cells | start (ms) | flow time (ms) | steps | wall (min) | processes "
            "| stopped by | range of Cd / Cl / CmPitch over the last window |",
            "|---|---|---|---|---|---|---|---|---|"]
    for f in sorted((case_dir / "cfd").glob("*/aoa*/log_summary.json")):
        s = json.loads(f.read_text())
        rng = s["range_over_last_window"]
        stop = "settled" if "settled" in s["stopped_by"] else s["stopped_by"]
        rows.append(
            f"| {f.parent.parent.name}/{f.parent.name} | {s['cells']} | "
            f"{1e3 * s['start_time_s']:.3f} | {1e3 * s['flow_time_s']:.3f} | {s['time_steps']} | "
            f"{s['wall_time_s'] / 60:.1f} | {s['n_procs']} | {stop} | "
            f"{rng['Cd']:.1e} / {rng['Cl']:.1e} / {rng['CmPitch']:.1e} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", type=Path, help="case folder with case.toml and cfd/")
    ap.add_argument("--markdown", action="store_true", help="also print Markdown tables")
    args = ap.parse_args(argv)
    args.case = args.case.resolve()
    res = sweep(args.case)
    dest = args.case / "cfd" / "solver_coefficients.toml"
    dest.write_text(_toml(args.case, res))
    print(f"wrote {dest}", file=sys.stderr)
    if args.markdown:
        print(_markdown(res))
        print()
        print(runs_table(args.case))


if __name__ == "__main__":
    main()
