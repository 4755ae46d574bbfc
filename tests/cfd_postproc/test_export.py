"""Exports for ParaView and Tecplot: what a user opens holds the loads `integrate` prints."""

from __future__ import annotations

import json
from pathlib import Path

import meshio
import numpy as np
import pytest
import pyvista as pv
from click.testing import CliRunner

from cfd_postproc.cli import cli
from cfd_postproc.errors import InvalidArgumentError
from cfd_postproc.export import surface_dataset, write_surface
from cfd_postproc.flow import FreeStream
from cfd_postproc.integrate import face_loads, integrate_pressure

from .bodies import cylinder_meridian, revolved_surface, sphere_meridian

REPO = Path(__file__).resolve().parents[2]
CASE = REPO / "cases" / "drev_isl_m2"
RUNS = [CASE / "cfd" / "cavity" / f"aoa{a}" / "postProcessing" / "surfaces" for a in (0, 1, 2)]
MODEL = "--case", str(CASE), "--variant", "cavity"
FLOW = ["--mach", "2", "--p-inf", "51122", "--t-inf", "166.7"]


def test_the_pvd_holds_the_forces_integrate_prints(tmp_path):
    """Acceptance (issue 19): open the .pvd with pyvista, sum each face's force and moment,
    and get what `cfd-postproc integrate` prints for each angle."""
    out = tmp_path / "cavity.pvd"
    res = CliRunner().invoke(cli, ["export", *map(str, RUNS), *MODEL, "--p-ref", "51122",
                                   "--ref-point", "0.105,0,0", *FLOW, "--steps", "0,1,2",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    reader = pv.get_reader(str(out))
    assert reader.time_values == [0.0, 1.0, 2.0]
    for k, run in enumerate(RUNS):
        reader.set_active_time_value(float(k))
        mesh = reader.read()[0]
        ref = CliRunner().invoke(cli, ["integrate", str(run), *MODEL, "--p-ref", "51122",
                                       "--ref-point", "0.105,0,0", "--json"])
        assert ref.exit_code == 0, ref.output
        doc = json.loads(ref.stdout)
        np.testing.assert_allclose(mesh.cell_data["force_N"].sum(axis=0), doc["force"],
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(mesh.cell_data["moment_Nm"].sum(axis=0), doc["moment"],
                                   rtol=1e-9, atol=1e-12)
        names = list(mesh.field_data["patch_names"])
        assert sorted(names) == sorted(["nose", "body", "fins", "base", "cavity"])
        q = FreeStream.from_static(2.0, 51122.0, 166.7).q
        cp = mesh.cell_data["Cp"]
        np.testing.assert_allclose(cp, (mesh.cell_data["p"] - 51122.0) / q, rtol=1e-12)


@pytest.mark.parametrize("location", ["cell", "point"])
def test_face_loads_sum_to_the_integration_and_to_the_closed_form(location):
    """A constant pressure on a closed surface: each face's load is p·S_f, and all sum to 0."""
    x, r = sphere_meridian(0.05, 16)
    surf = revolved_surface(x, r, 24, pressure=lambda c: np.full(len(c), 1.0e5),
                            location=location)
    f, m = face_loads(surf, p_ref=0.0, ref_point=(0.01, 0.0, 0.0))
    res = integrate_pressure(surf, p_ref=0.0, ref_point=(0.01, 0.0, 0.0))
    np.testing.assert_allclose(f.sum(axis=0), res.total.force, atol=1e-9)
    np.testing.assert_allclose(m.sum(axis=0), res.total.moment, atol=1e-11)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-9)  # closed: ∮ p n dA = 0
    np.testing.assert_allclose(f, 1.0e5 * surf.face_areas, rtol=1e-12, atol=1e-9)


def test_tecplot_export_reads_back_with_the_same_face_data(tmp_path):
    x, r = cylinder_meridian(0.01, 0.2, 8)
    surf = revolved_surface(x, r, 12, pressure=lambda c: 1e5 + 1e3 * c[:, 0])
    ds = surface_dataset(surf, p_ref=1e5, ref_point=(0.1, 0, 0))
    path = write_surface(ds, tmp_path / "s.dat")
    back = meshio.read(path)
    fx = np.concatenate(back.cell_data["force_N_0"])
    assert fx.size == surf.n_faces
    assert fx.sum() == pytest.approx(ds.cell_data["force_N"][:, 0].sum(), rel=1e-9, abs=1e-12)
    with pytest.raises(InvalidArgumentError, match="unknown export format '.stl'"):
        write_surface(ds, tmp_path / "s.stl")


def test_a_refused_surface_leaves_nothing_written(tmp_path):
    """The second surface needs a choice of patches: the command stops before writing any."""
    single = RUNS[0] / "0.001" / "nose.vtk"  # one patch's file: no choice needed
    out = tmp_path / "x.pvd"
    res = CliRunner().invoke(cli, ["export", str(single), str(RUNS[1]), "--out", str(out)])
    assert res.exit_code == 2 and "holds the patches" in res.output
    assert list(tmp_path.iterdir()) == []
