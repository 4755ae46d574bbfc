"""cases/tools/solver_coefficients.py: the numpy script the case READMEs quote."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

# The project's own script (cases/tools, on sys.path by tests/cases/conftest.py):
# imported, never importorskip-ed, so a moved or broken script fails here.
import solver_coefficients as sc

REPO = Path(__file__).resolve().parents[2]
DREV = REPO / "cases" / "drev_isl_m2"
RUN = DREV / "cfd" / "cavity" / "aoa2"


def _surface_dir(run: Path) -> Path:
    return sorted((run / "postProcessing" / "surfaces").iterdir())[-1]


def test_area_vectors_match_vtk_and_close_the_model():
    import pyvista as pv

    sdir = _surface_dir(RUN)
    total = np.zeros(3)
    for patch in ("nose", "body", "fins", "base", "cavity"):
        vec, area = sc.vtk_area_vector(sdir / f"{patch}.vtk")
        mesh = pv.read(sdir / f"{patch}.vtk")
        sizes = mesh.compute_cell_sizes(length=False, volume=False)["Area"]
        normals = mesh.compute_normals(cell_normals=True, point_normals=False,
                                       auto_orient_normals=False, consistent_normals=False,
                                       split_vertices=False)["Normals"]
        assert area == pytest.approx(sizes.sum(), rel=1e-6)
        assert np.allclose(vec, (normals * sizes[:, None]).sum(axis=0), rtol=0, atol=1e-9)
        total += vec
    # the model's walls (the sting apart) enclose the solid: the area vectors cancel
    assert np.linalg.norm(total) < 1e-8
    assert np.linalg.norm(sc.vtk_area_vector(sdir / "sting.vtk")[0]) > 1e-4  # open


def test_final_rows_are_those_of_the_post_process_pass():
    names, row = sc.read_final_row(RUN / "postProcessing" / "forceCoeffs", "coefficient")
    assert names[:4] == ["Time", "Cd", "Cs", "Cl"] and "Cd(f)" in names
    assert f"{row[0]:g}" == _surface_dir(RUN).name
    fnames, frow = sc.read_final_row(RUN / "postProcessing" / "forces", "force")
    assert fnames[:4] == ["Time", "total_x", "total_y", "total_z"] and len(fnames) == 10
    assert frow[0] == row[0]
    with pytest.raises(SystemExit, match="no coefficient.dat"):
        sc.read_final_row(RUN / "postProcessing" / "forces", "coefficient")


def test_patch_breakdown_adds_up_to_the_total_and_the_toml_is_current():
    table = tomllib.loads((DREV / "cfd" / "solver_coefficients.toml").read_text())
    fresh = sc.sweep(DREV)
    for variant, v in fresh.items():
        assert table[variant]["cn_alpha_per_rad"] == pytest.approx(v["cn_alpha_per_rad"],
                                                                   rel=1e-7)
        for run in v["runs"]:
            # forceCoeffs and forces/q S agree: same totals, same q, S, d
            assert run["cx"] == pytest.approx(run["cx_from_forces"], rel=1e-6)
            assert run["cn"] == pytest.approx(run["cn_from_forces"], rel=1e-6, abs=1e-9)
            assert run["cm_cg"] == pytest.approx(run["cm_cg_from_forces"], rel=1e-6, abs=1e-9)
            # gauge per-patch CX add up to the total (the p_inf terms cancel on a closed body)
            assert sum(p["cx"] for p in run["patches"].values()) == pytest.approx(run["cx"],
                                                                                  abs=1e-6)
    # Cm about the base is the transfer of Cm about the CG by 2.625 calibres
    ref = fresh["reference"]
    assert ref["cm_alpha_base_per_rad"] == pytest.approx(
        ref["cm_alpha_cg_per_rad"] + 2.625 * ref["cn_alpha_per_rad"], rel=1e-12)
