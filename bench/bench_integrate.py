"""Benchmark: pressure integration of a 2,000,000-triangle surface with point pressure.

Ours (:func:`cfd_postproc.integrate.integrate_pressure`, exact for linear p over
triangles, per patch, with the orientation check on or off) against VTK's
``vtkIntegrateAttributes`` through pyvista's ``integrate_data`` on the same
mesh.  VTK does not form p·n, so its route to the force is: point data to cell
data (the exact triangle mean), cell normals, p·n as a cell vector, integrate.
Both the whole VTK route and ``integrate_data`` alone are timed.

The orientation check (:func:`cfd_postproc.orientation.check_orientation`,
which ``integrate_pressure`` and the CLI run by default) is also timed alone,
per million triangles.

Goals: ours <= 0.5x the time of integrate_data (issue #2); the orientation
check <= 0.1 s per million triangles, and the default path (check included)
<= 0.5x VTK's whole route (issue #20).

Run: ``python bench/bench_integrate.py [--triangles N] [--repeat K]``.
Prints medians over K runs (default 5) and the ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np
import pyvista as pv

from cfd_postproc.integrate import integrate_pressure
from cfd_postproc.orientation import check_orientation
from cfd_postproc.surface import Surface


def _sphere(n_target: int) -> pv.PolyData:
    # a UV sphere with about n_target triangles
    res = int(np.sqrt(n_target / 2))
    mesh = pv.Sphere(radius=0.5, theta_resolution=res, phi_resolution=res + 1).triangulate()
    mesh.points = mesh.points.astype(np.float64)
    return mesh


def _median_time(func, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=2_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    mesh = _sphere(args.triangles)
    faces = mesh.faces.reshape(-1, 4)[:, 1:]
    p = 1e5 + mesh.points @ np.array([300.0, -200.0, 500.0])
    # pyvista spheres have outward normals; our convention is into the body
    faces = faces[:, ::-1]
    offsets = np.arange(0, 3 * len(faces) + 1, 3)
    surface = Surface.from_polygons(
        mesh.points, (offsets, faces.reshape(-1)), p, pressure_location="point"
    )
    vtk_mesh = surface.to_pyvista()
    print(f"surface: {surface.n_faces:,} triangles, {surface.n_points:,} points, point pressure")

    # a fresh Surface each time (dataclasses.replace drops its cached face-area magnitudes),
    # so every timing includes all the work a first integration does
    t_ours, res = _median_time(lambda: integrate_pressure(replace(surface), check=False),
                               args.repeat)
    t_ours_chk, _ = _median_time(lambda: integrate_pressure(replace(surface), check=True),
                                 args.repeat)
    t_check, rep = _median_time(lambda: check_orientation(replace(surface)), args.repeat)
    assert rep.ok and rep.closed

    def vtk_prepare():
        cell = vtk_mesh.point_data_to_cell_data(pass_point_data=False)
        n = cell.compute_normals(
            cell_normals=True,
            point_normals=False,
            split_vertices=False,
            consistent_normals=False,
            auto_orient_normals=False,
        )
        n.cell_data["pn"] = n.cell_data["p"][:, None] * n.cell_data["Normals"]
        return n

    t_prep, prepared = _median_time(vtk_prepare, args.repeat)
    t_int, integ = _median_time(lambda: prepared.integrate_data(), args.repeat)
    f_vtk = np.asarray(integ.cell_data["pn"][0])
    f_ours = res.total.force
    rel = np.abs(f_ours - f_vtk).max() / np.abs(f_vtk).max()

    print(f"ours, integrate_pressure (no orientation check)   {t_ours:8.3f} s")
    print(f"ours, integrate_pressure (with orientation check) {t_ours_chk:8.3f} s")
    per_m = t_check / (surface.n_faces / 1e6)
    print(f"ours, check_orientation alone                     {t_check:8.3f} s"
          f"  = {per_m:.3f} s per million triangles (goal <= 0.1)")
    print(f"VTK integrate_data alone                          {t_int:8.3f} s")
    print(f"VTK whole route (cell data, normals, p·n, integrate) {t_prep + t_int:8.3f} s")
    print(f"ratio ours / VTK integrate_data            {t_ours / t_int:6.2f}   (goal <= 0.5)")
    print(f"ratio ours+check / VTK integrate_data      {t_ours_chk / t_int:6.2f}")
    print(f"ratio ours / VTK whole route               {t_ours / (t_prep + t_int):6.2f}")
    print(f"ratio ours+check / VTK whole route         {t_ours_chk / (t_prep + t_int):6.2f}"
          "   (goal <= 0.5)")
    print(f"force agreement (VTK float32 normals): max relative difference {rel:.1e}")


if __name__ == "__main__":
    main()
