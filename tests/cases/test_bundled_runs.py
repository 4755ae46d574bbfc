"""The bundled OpenFOAM runs: stored surfaces integrate to the solver's own forces.

For every run listed in ``cases/*/case.toml`` the legacy-VTK wall surfaces
(face pressures written by the ``surfaces`` function object at the final time)
are integrated by :func:`cfd_postproc.integrate.integrate_pressure` with the
same patches, ``p_ref = 0`` and the same CofR as the run's ``forces`` function
objects, and compared with the pressure part those wrote at the same time:
agreement to 1e-4 relative (of |F|, and of max(|M|, |F| d) for moments, since
the moment at α = 0 is near zero).  The expected numbers are the solver's.

The derivatives ``cfd-postproc sweep`` computes from the surfaces are checked
against ``cfd/solver_coefficients.toml``, written from the solver's forceCoeffs
by ``cases/tools/solver_coefficients.py`` (numpy only), whose values the case
README quotes.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from cfd_postproc.case import load_case
from cfd_postproc.integrate import integrate_pressure
from cfd_postproc.io import read_force_coefficients, read_forces, read_surface

REPO = Path(__file__).resolve().parents[2]
CASE_FILES = [REPO / "cases" / name / "case.toml" for name in ("drev_isl_m2", "basic_finner")]


def _runs():
    for path in CASE_FILES:
        case = load_case(path, check_paths=False)
        for cfg in case.configurations:
            for run in cfg.runs:
                yield pytest.param(case, cfg, run,
                                   id=f"{case.name}-{cfg.variant}-aoa{run.alpha_deg:g}")


RUNS = list(_runs())


def _close(a, b, scale, rel=1e-4):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.linalg.norm(a - b) <= rel * scale, (a, b, np.linalg.norm(a - b) / scale)


def test_every_case_lists_its_runs():
    names = [p.id for p in RUNS]
    for v in ("reference", "cavity"):
        assert [n for n in names if n.startswith(f"drev_isl_m2-{v}-")] == [
            f"drev_isl_m2-{v}-aoa{a}" for a in (0, 1, 2)]
    assert [n for n in names if n.startswith("basic_finner-")] == [
        "basic_finner-reference-aoa0", "basic_finner-reference-aoa2"]


@pytest.mark.parametrize(("case", "cfg", "run"), RUNS)
def test_integrated_surface_equals_the_solver_forces(case, cfg, run):
    surface = read_surface(run.surface, patches=list(cfg.patches))
    cg = case.model.cg_m
    res = integrate_pressure(surface, p_ref=0.0, ref_point=cg)
    assert res.orientation is not None and res.orientation.closed  # model walls: closed
    d = case.model.d_m
    total = read_forces(run.forces)
    assert np.allclose(total.cofr, cg)
    final = total.at(surface.source.time) if surface.source.time is not None else total.last()
    assert final.time == pytest.approx(total.last().time, rel=1e-6)
    f_scale = np.linalg.norm(final.force_pressure)
    _close(res.total.force, final.force_pressure, f_scale)
    _close(res.total.moment, final.moment_pressure, max(np.linalg.norm(final.moment_pressure),
                                                        f_scale * d))
    # per patch, against forces_<patch> (pRef 0, absolute pressure) at the same time
    for p in cfg.patches:
        fp = read_forces(Path(run.forces).parent / f"forces_{p}").last()
        assert fp.time == pytest.approx(final.time, rel=1e-9)
        scale = np.linalg.norm(fp.force_pressure)
        _close(res.patches[p].force, fp.force_pressure, scale)
        _close(res.patches[p].moment, fp.moment_pressure,
               max(np.linalg.norm(fp.moment_pressure), scale * d))


@pytest.mark.parametrize(("case", "cfg", "run"), RUNS)
def test_forcecoeffs_match_the_forces_and_the_free_stream(case, cfg, run):
    """forceCoeffs divides the same totals by q S (and d): checks q, S, d of case.toml."""
    fc = read_force_coefficients(run.force_coeffs)
    fo = read_forces(run.forces).last()
    q, s, d = case.flow.q, case.model.reference.area_m2, case.model.d_m
    k = int(np.argmin(np.abs(fc.time - fo.time)))
    assert fc.time[k] == pytest.approx(fo.time, rel=1e-9)
    cd, cl, cm = (fc[c][k] for c in ("Cd", "Cl", "CmPitch"))
    assert cd == pytest.approx(fo.force[0] / (q * s), rel=1e-6)
    assert cl == pytest.approx(fo.force[2] / (q * s), rel=1e-6, abs=1e-9)
    assert cm == pytest.approx(fo.moment[1] / (q * s * d), rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("path", CASE_FILES, ids=[p.parent.name for p in CASE_FILES])
def test_sweep_gives_the_solver_coefficients_quoted_in_the_readme(path):
    """cfd-postproc sweep (surface integration) vs the solver's forceCoeffs (numpy script)."""
    from cfd_postproc.study import analyse_case

    expected = tomllib.loads((path.parent / "cfd" / "solver_coefficients.toml").read_text())
    analysis = analyse_case(load_case(path))
    readme = (path.parent / "README.md").read_text()
    for variant, cfga in analysis.configurations.items():
        got, exp = cfga.summary(), expected[variant]
        assert got["cx0"] == pytest.approx(exp["cx0"], rel=1e-4)
        assert got["cn_alpha"] == pytest.approx(exp["cn_alpha_per_rad"], rel=1e-4)
        assert got["cm_alpha_cg"] == pytest.approx(exp["cm_alpha_cg_per_rad"], rel=1e-4)
        assert got["cm_alpha_base"] == pytest.approx(exp["cm_alpha_base_per_rad"], rel=1e-4)
        # the README quotes the same numbers (rounded as printed there)
        assert f"| {variant} | {exp['cx0']:.4f} | {exp['cn_alpha_per_rad']:.3f} | " in readme
    if "cavity" in analysis.configurations:
        table = analysis.comparison
        assert {"reference", "cavity"} <= set(map(str, table.columns))


@pytest.mark.parametrize(("case", "cfg", "run"), [r for r in RUNS if "cavity" in r.id])
def test_the_sting_is_stored_and_integrates_to_its_forces(case, cfg, run):
    """The sting is the tunnel's (not in the model's patches) but is bundled too."""
    from cfd_postproc.errors import OpenSurfaceWarning

    surface = read_surface(run.surface, patches=["sting"])
    with pytest.warns(OpenSurfaceWarning, match="open"):
        res = integrate_pressure(surface, p_ref=0.0, ref_point=case.model.cg_m)
    fp = read_forces(Path(run.forces).parent / "forces_sting").last()
    scale = np.linalg.norm(fp.force_pressure)
    _close(res.total.force, fp.force_pressure, scale)
    _close(res.total.moment, fp.moment_pressure,
           max(np.linalg.norm(fp.moment_pressure), scale * case.model.d_m))
