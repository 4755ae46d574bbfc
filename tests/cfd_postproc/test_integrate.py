"""Pressure integration against closed forms and against VTK."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv
import vtk

from cfd_postproc.errors import (
    MissingFieldError,
    OpenSurfaceWarning,
    OrientationError,
    ReferenceValueError,
    UnknownPatchError,
)
from cfd_postproc.integrate import Loads, integrate_pressure, triangulate
from cfd_postproc.surface import Surface

from .bodies import (
    cone_cylinder_meridian,
    cylinder_meridian,
    polyhedron_volume_centroid,
    revolved_surface,
    sphere_meridian,
)

GRAD = np.array([310.0, -220.0, 540.0])  # Pa/m
P0 = 101325.0
REF = np.array([0.05, 0.012, -0.007])

BODIES = {
    "sphere": lambda n: sphere_meridian(0.03, n),
    "cylinder": lambda n: cylinder_meridian(0.02, 0.12, n),
    "cone-cylinder": lambda n: cone_cylinder_meridian(0.02, 0.057, 0.2, n, 2 * n, max(1, n // 2)),
}


def _linear(points):
    return P0 + points @ GRAD


def _exact(x, r, n_theta, ref=REF):
    vol, xc = polyhedron_volume_centroid(x, r, n_theta)
    force = -vol * GRAD
    moment = -vol * np.cross(np.array([xc, 0.0, 0.0]) - ref, GRAD)
    return vol, force, moment


@pytest.mark.parametrize("body", sorted(BODIES))
@pytest.mark.parametrize("location", ["cell", "point"])
@pytest.mark.parametrize("quads", [False, True])
def test_constant_pressure_gives_no_load(body, location, quads):
    x, r = BODIES[body](12)
    s = revolved_surface(x, r, 20, pressure=lambda p: np.full(len(p), P0), location=location,
                         quads=quads)
    res = integrate_pressure(s, ref_point=REF)
    scale = P0 * s.area
    assert np.abs(res.total.force).max() < 1e-12 * scale
    assert np.abs(res.total.moment).max() < 1e-12 * scale * 0.2


@pytest.mark.parametrize("body", sorted(BODIES))
@pytest.mark.parametrize("location", ["cell", "point"])
@pytest.mark.parametrize("quads", [False, True])
def test_linear_pressure_force_is_minus_volume_gradient(body, location, quads):
    x, r = BODIES[body](10)
    s = revolved_surface(x, r, 18, pressure=_linear, location=location, quads=quads)
    _, force, moment = _exact(x, r, 18)
    res = integrate_pressure(s, ref_point=REF)
    np.testing.assert_allclose(res.total.force, force, rtol=1e-9, atol=0)
    if location == "point":  # exact for linear p over planar faces
        np.testing.assert_allclose(res.total.moment, moment, rtol=1e-9,
                                   atol=1e-9 * np.abs(moment).max())


@pytest.mark.parametrize("body", sorted(BODIES))
def test_cell_moment_converges_at_second_order(body):
    errors, sizes = [], []
    for n in (8, 16, 32, 64):
        x, r = BODIES[body](n)
        s = revolved_surface(x, r, 2 * n, pressure=_linear, location="cell")
        _, _, moment = _exact(x, r, 2 * n)
        res = integrate_pressure(s, ref_point=REF)
        errors.append(np.linalg.norm(res.total.moment - moment) / np.linalg.norm(moment))
        sizes.append(1.0 / n)
    order = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert 1.8 < order < 2.3, (order, errors)


def _vtk_force(surface: Surface) -> np.ndarray:
    """Σ p n dA by VTK: point data -> cell data (exact mean over triangles), × normal, integrate.

    The unit normals come from VTK's double-precision ``vtkPolygon::ComputeNormal``
    (``vtkPolyDataNormals`` writes float32 normals, too coarse for a 1e-9 check).
    """
    mesh = surface.to_pyvista()
    if surface.pressure_location == "point":
        mesh = mesh.point_data_to_cell_data(pass_point_data=False)
    normals = np.empty((mesh.n_cells, 3))
    for i in range(mesh.n_cells):
        n = [0.0, 0.0, 0.0]
        vtk.vtkPolygon.ComputeNormal(mesh.GetCell(i).GetPoints(), n)
        normals[i] = n
    mesh.cell_data["pn"] = mesh.cell_data["p"][:, None] * normals
    return np.asarray(mesh.integrate_data().cell_data["pn"][0])


@pytest.mark.parametrize("location", ["cell", "point"])
@pytest.mark.parametrize("body", sorted(BODIES))
def test_force_agrees_with_vtk_integrate_data(body, location):
    x, r = BODIES[body](9)
    rng = np.random.default_rng(7)
    s = revolved_surface(x, r, 16, location=location)
    n = s.n_faces if location == "cell" else s.n_points
    p = P0 + 5000.0 * rng.standard_normal(n)  # arbitrary field: a peer check, not a closed form
    s = Surface.from_polygons(s.points, (s.offsets, s.connectivity), p, pressure_location=location)
    ours = integrate_pressure(s, p_ref=0.0).total.force
    theirs = _vtk_force(s)
    np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9 * np.abs(theirs).max())


def test_per_patch_loads_sum_to_total_and_transfer_moment():
    x, r = cone_cylinder_meridian(0.02, 0.057, 0.2, 6, 12, 3)
    nseg = len(x) - 1
    patch = [0] * 6 + [1] * 12 + [2] * (nseg - 18)
    s = revolved_surface(x, r, 16, pressure=_linear, patch_of_segment=patch,
                         patch_names=("nose", "body", "base"))
    res = integrate_pressure(s, ref_point=REF)
    summed = res.patches["nose"] + res.patches["body"] + res.patches["base"]
    np.testing.assert_allclose(summed.force, res.total.force, rtol=1e-12)
    np.testing.assert_allclose(summed.moment, res.total.moment, rtol=1e-10, atol=1e-12)
    # moment about another point: M_B = M_A + (x_A - x_B) x F, against a direct integration
    other = np.array([0.1, -0.02, 0.03])
    direct = integrate_pressure(s, ref_point=other).total.moment
    np.testing.assert_allclose(res.total.about(other).moment, direct, rtol=1e-10)
    assert res.patches["base"].n_faces == 16 * (2 * 2 + 1)
    # the base patch alone is open: warning that p_ref matters
    with pytest.warns(OpenSurfaceWarning, match="p_ref"):
        integrate_pressure(s, patches=["base"])


def test_flipped_patch_is_detected_and_fixed():
    x, r = cylinder_meridian(0.02, 0.1, 6)
    patch = [0] + [1] * 6 + [2]
    s = revolved_surface(x, r, 12, pressure=_linear, patch_of_segment=patch,
                         patch_names=("front", "side", "back"))
    good = integrate_pressure(s, ref_point=REF)
    bad = s.flipped(s.patch_mask("side"))
    with pytest.raises(OrientationError, match="flipped patch.*side"):
        integrate_pressure(bad, ref_point=REF)
    fixed = integrate_pressure(bad, ref_point=REF, fix=True)
    assert fixed.orientation.flipped_patches == ("side",)
    assert fixed.orientation.n_inconsistent_edges == 2 * 12
    np.testing.assert_allclose(fixed.total.force, good.total.force, rtol=1e-12)


def test_all_normals_outward_is_detected():
    x, r = sphere_meridian(0.03, 8)
    s = revolved_surface(x, r, 12, pressure=_linear)
    out = s.flipped()
    with pytest.raises(OrientationError, match="outward normals"):
        integrate_pressure(out)
    fixed = integrate_pressure(out, fix=True)
    np.testing.assert_allclose(fixed.total.force, integrate_pressure(s).total.force, rtol=1e-12)


def test_face_vector_surface_matches_connectivity_surface():
    x, r = cone_cylinder_meridian(0.02, 0.057, 0.2, 6, 12, 3)
    s = revolved_surface(x, r, 16, pressure=_linear)
    fv = Surface.from_face_vectors(s.face_centres, s.face_areas, s.pressure)
    a = integrate_pressure(s, ref_point=REF).total
    b = integrate_pressure(fv, ref_point=REF)
    assert b.orientation.closed and not b.orientation.has_connectivity
    np.testing.assert_allclose(b.total.force, a.force, rtol=1e-12)
    np.testing.assert_allclose(b.total.moment, a.moment, rtol=1e-12)
    with pytest.raises(OrientationError):
        integrate_pressure(Surface.from_face_vectors(s.face_centres, -s.face_areas, s.pressure))


def test_polygon_centres_match_openfoam_formula_for_a_planar_pentagon():
    # regular pentagon in the plane z = 0.3: centroid at its centre, area (5/2) R^2 sin(72 deg)
    th = 2 * np.pi * np.arange(5) / 5
    pts = np.column_stack([0.1 + np.cos(th), -0.2 + np.sin(th), np.full(5, 0.3)])
    s = Surface.from_polygons(pts, [[0, 1, 2, 3, 4]], [1.0])
    np.testing.assert_allclose(s.face_centres[0], [0.1, -0.2, 0.3], atol=1e-15)
    np.testing.assert_allclose(s.face_areas[0], [0, 0, 2.5 * np.sin(np.radians(72))], atol=1e-15)


def test_triangulate_preserves_area_vectors():
    x, r = cylinder_meridian(0.02, 0.1, 4)
    s = revolved_surface(x, r, 10, quads=True)
    tris, face_of = triangulate(s.offsets, s.connectivity)
    p = s.points[tris]
    a = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    per_face = np.stack([np.bincount(face_of, a[:, k]) for k in range(3)], 1)
    np.testing.assert_allclose(per_face, s.face_areas, atol=1e-16)


def test_wall_shear_is_integrated_and_required_when_asked():
    x, r = cylinder_meridian(0.02, 0.1, 4)
    s = revolved_surface(x, r, 8)
    tau = np.tile([12.0, 0.0, 0.0], (s.n_faces, 1))  # uniform shear along +x [Pa]
    sw = Surface.from_polygons(s.points, (s.offsets, s.connectivity), s.pressure, wall_shear=tau)
    res = integrate_pressure(sw, viscous=True)
    np.testing.assert_allclose(res.viscous_total.force, [12.0 * s.area, 0, 0], rtol=1e-12)
    with pytest.raises(MissingFieldError, match="wall shear"):
        integrate_pressure(s, viscous=True)


def test_bad_arguments_raise():
    x, r = cylinder_meridian(0.02, 0.1, 4)
    s = revolved_surface(x, r, 8, patch_names=("wall",))
    with pytest.raises(UnknownPatchError, match="unknown patch 'fins'.*'wall'"):
        integrate_pressure(s, patches=["fins"])
    with pytest.raises(ReferenceValueError, match="ref_point"):
        integrate_pressure(s, ref_point=[0, np.nan, 0])
    with pytest.raises(ReferenceValueError, match="p_ref"):
        integrate_pressure(s, p_ref=float("inf"))


def test_loads_json_form():
    ld = Loads(np.array([1.0, 2, 3]), np.array([0.0, 1, 0]), np.zeros(3), 2.5, 4)
    d = ld.to_dict()
    assert d["force"] == [1.0, 2.0, 3.0] and d["area"] == 2.5 and d["n_faces"] == 4


def test_pyvista_round_trip_keeps_geometry():
    x, r = sphere_meridian(0.03, 6)
    s = revolved_surface(x, r, 10, pressure=_linear)
    mesh = s.to_pyvista()
    assert isinstance(mesh, pv.PolyData) and mesh.n_cells == s.n_faces
    np.testing.assert_allclose(mesh.area, s.area, rtol=1e-12)


def _explode_patches(s: Surface) -> Surface:
    """The same surface with every patch carrying its own copy of its points (as Fluent zones)."""
    pts, faces, pids = [], [], []
    base = 0
    sizes = np.diff(s.offsets)
    for pid in range(len(s.patch_names)):
        sel = np.flatnonzero(s.patch_ids == pid)
        used = np.unique(np.concatenate([s.connectivity[s.offsets[f]:s.offsets[f] + sizes[f]]
                                         for f in sel]))
        remap = {int(v): base + i for i, v in enumerate(used)}
        pts.append(s.points[used])
        for f in sel:
            faces.append([remap[int(v)] for v in s.connectivity[s.offsets[f]:s.offsets[f + 1]]])
            pids.append(pid)
        base += len(used)
    # faces were appended patch by patch, so their cell pressures go in the same order
    p = np.concatenate([s.pressure[s.patch_ids == k] for k in range(len(s.patch_names))])
    return Surface.from_polygons(np.vstack(pts), faces, p, patch_ids=pids,
                                 patch_names=s.patch_names)


def test_patches_with_their_own_points_are_merged_for_the_checks():
    x, r = cylinder_meridian(0.02, 0.1, 6)
    s = revolved_surface(x, r, 12, pressure=_linear, patch_of_segment=[0] + [1] * 6 + [2],
                         patch_names=("front", "side", "back"))
    e = _explode_patches(s)
    assert e.n_points > s.n_points
    rep = integrate_pressure(e, ref_point=REF)
    assert rep.orientation.closed and rep.orientation.n_boundary_edges == 0
    np.testing.assert_allclose(rep.total.force, integrate_pressure(s).total.force, rtol=1e-12)
    with pytest.raises(OrientationError, match="side"):
        integrate_pressure(e.flipped(e.patch_mask("side")))
