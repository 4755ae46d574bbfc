"""A synthetic CFD case with closed-form answers (linear pressure on an exact polyhedron).

Used by the sweep/CLI tests and by the workflow tests.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from cfd_postproc.flow import FreeStream

from .bodies import cone_cylinder_meridian, polyhedron_volume_centroid, revolved_surface

D, R, LC, L = 0.04, 0.02, 0.057, 0.24
NT = 24
FS = FreeStream.from_static(2.0, 51122.0, 166.7)
S = math.pi * D * D / 4
X_CG = 0.135  # aft of the nose at x = 0
GX = -2.0e5  # Pa/m along x: the axial force of the field
GZ = 4.0e6  # Pa/m per radian of alpha along z


def _grad(alpha_rad):
    return np.array([GX, 0.0, GZ * alpha_rad])


def _meridian():
    return cone_cylinder_meridian(R, LC, L, 10, 30, 4)


def _exact(alpha_rad, x_ref):
    """F = -V grad p, M = -V (x_c - x_ref) x grad p on the exact polyhedron."""
    x, r = _meridian()
    vol, xc = polyhedron_volume_centroid(x, r, NT)
    g = _grad(alpha_rad)
    force = -vol * g
    moment = -vol * np.cross(np.array([xc - x_ref, 0.0, 0.0]), g)
    return force[0] / (FS.q * S), force[2] / (FS.q * S), moment[1] / (FS.q * S * D)


def write_synthetic_case(tmp_path: Path, extra: str = "") -> Path:
    x, r = _meridian()
    nseg = len(x) - 1
    patch = [0] * 10 + [1] * 30 + [2] * (nseg - 40)
    runs = []
    for a_deg in (0.0, 1.0, 2.0):
        g = _grad(math.radians(a_deg))
        s = revolved_surface(x, r, NT, pressure=lambda p, g=g: FS.p + p @ g, location="point",
                             patch_of_segment=patch, patch_names=("nose", "body", "base"))
        mesh = s.to_pyvista()
        path = tmp_path / f"aoa{a_deg:g}.vtk"
        mesh.save(path, binary=False)
        runs.append(f'[[cfd.runs]]\nalpha_deg = {a_deg}\nsurface = "{path.name}"\n')
    text = textwrap.dedent(f"""
        name = "synthetic"
        [model]
        name = "cone-cylinder"
        d_m = {D}
        cg_m = [{X_CG}, 0.0, 0.0]
        base_m = [{L}, 0.0, 0.0]
        [flow]
        mach = 2.0
        p_pa = 51122.0
        t_k = 166.7
        [[cfd]]
        variant = "reference"
        format = "vtk"
        """) + "\n".join(runs) + extra
    (tmp_path / "case.toml").write_text(text)
    return tmp_path


