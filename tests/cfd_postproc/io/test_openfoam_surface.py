from __future__ import annotations

import gzip
import re
import shutil
import warnings

import numpy as np
import pytest

from cfd_postproc.errors import (
    FormatError,
    MissingConnectivityError,
    OpenSurfaceWarning,
    TruncatedFileError,
    UnknownPatchError,
)
from cfd_postproc.integrate import integrate_pressure
from cfd_postproc.io import read_forces, read_surface
from cfd_postproc.io.openfoam_surface import read_raw_table, read_surfaces

CofR = (0.45, 0.05, 0.0)  # system/controlDict of the tiny case


def _legacy_vtk(path):
    """POINTS, POLYGONS and CELL_DATA p of an ASCII legacy VTK file, parsed by hand."""
    tok = path.read_text().split()
    i = tok.index("POINTS")
    n = int(tok[i + 1])
    pts = np.array(tok[i + 3 : i + 3 + 3 * n], float).reshape(n, 3)
    j = tok.index("POLYGONS")
    nf = int(tok[j + 1])
    k, faces = j + 3, []
    for _ in range(nf):
        m = int(tok[k])
        faces.append([int(v) for v in tok[k + 1 : k + 1 + m]])
        k += 1 + m
    c = tok.index("CELL_DATA")
    f = tok.index("p", c)
    # "p 1 N float" (FIELD attributes) precede the values
    vals = np.array(tok[f + 4 : f + 4 + nf], float)
    return pts, faces, vals


def test_legacy_vtk_matches_hand_parse(tiny):
    d = tiny / "serial" / "postProcessing" / "surfacesVtkLegacy" / "0.003"
    s = read_surface(d / "ramp.vtk")
    assert s.source.format == "openfoam-surface" and s.source.time == pytest.approx(0.003)
    pts, faces, p = _legacy_vtk(d / "ramp.vtk")
    assert s.n_faces == len(faces) == 48
    # the file declares 'float': VTK keeps float32 of the 10-digit text
    np.testing.assert_allclose(s.pressure, p, rtol=1e-7)
    np.testing.assert_allclose(s.points, pts, rtol=1e-7, atol=1e-9)
    # OpenFOAM's face area from the hand-parsed quads (two triangles about the centre)
    q = pts[np.array(faces)]
    c = q.mean(axis=1)
    a = 0.5 * sum(np.cross(q[:, k] - c, q[:, (k + 1) % 4] - c) for k in range(4))
    np.testing.assert_allclose(s.face_areas, a, rtol=1e-6, atol=1e-9)


def test_directory_gives_one_patch_per_surface(tiny):
    fo = tiny / "serial" / "postProcessing" / "surfacesVtp"
    s = read_surface(fo)  # latest time directory
    assert s.source.time == pytest.approx(0.003)
    assert s.patch_names == ("floor", "plateau", "ramp")
    early = read_surface(fo, time=0.001, patches=["ramp"])
    assert early.patch_names == ("ramp",) and early.source.time == pytest.approx(0.001)
    with pytest.raises(UnknownPatchError, match=r"'wing'.*available: 'floor', 'plateau', 'ramp'"):
        read_surface(fo, patches=["wing"])


def test_vtp_equals_legacy_and_raw_face_centres(tiny):
    pp = tiny / "serial" / "postProcessing"
    vtp = read_surface(pp / "surfacesVtp" / "0.003")
    vtk = read_surface(pp / "surfacesVtkLegacy" / "0.003")
    np.testing.assert_allclose(vtp.pressure, vtk.pressure, rtol=1e-7)
    np.testing.assert_allclose(vtp.face_areas, vtk.face_areas, rtol=1e-6, atol=1e-12)
    raw = read_raw_table(pp / "surfacesRaw" / "0.003" / "p_ramp.raw")
    assert raw.field == "p" and raw.location == "FACE_DATA" and not raw.has_areas
    ramp = vtp.select_patches("ramp")
    np.testing.assert_allclose(raw.data[["x", "y", "z"]].to_numpy(), ramp.face_centres, atol=1e-6)
    np.testing.assert_allclose(raw.data["p"].to_numpy(), ramp.pressure, rtol=1e-6)


@pytest.mark.parametrize("fo", ["surfacesVtp", "surfacesVtkLegacy", "case"])
def test_integrated_forces_equal_openfoam_forces(tiny, fo):
    """Acceptance: our integration of the written surfaces (same patches, same CofR,
    pRef 0) equals the solver's own forces FO to 1e-4 relative, per patch and total."""
    case = tiny / "serial"
    if fo == "case":
        surface = read_surface(case)
    else:
        surface = read_surface(case / "postProcessing" / fo / "0.003")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OpenSurfaceWarning)  # walls of a channel: open
        res = integrate_pressure(surface, p_ref=0.0, ref_point=CofR)
    for patch in ("floor", "ramp", "plateau"):
        fo_out = read_forces(case / "postProcessing" / f"forces_{patch}").at(0.003)
        got = res.patches[patch]
        for ours, theirs in ((got.force, fo_out.force_pressure), (got.moment, fo_out.moment_pressure)):
            assert np.linalg.norm(ours - theirs) <= 1e-4 * np.linalg.norm(theirs)
    total = read_forces(case / "postProcessing" / "forces_total").at(0.003)
    assert np.linalg.norm(res.total.force - total.force) <= 1e-4 * np.linalg.norm(total.force)
    assert np.linalg.norm(res.total.moment - total.moment) <= 1e-4 * np.linalg.norm(total.moment)


def test_raw_sample_without_areas_is_refused(samples_dir):
    f = samples_dir / "openfoam-surface-raw" / "p_freeSurface.raw"
    lines = f.read_text().splitlines()
    tab = read_raw_table(f)
    assert tab.location == "POINT_DATA" and len(tab.data) == int(lines[0].split()[-1]) == 278
    np.testing.assert_array_equal(tab.data.iloc[0].to_numpy(), [float(v) for v in lines[2].split()])
    np.testing.assert_array_equal(tab.data.iloc[-1].to_numpy(), [float(v) for v in lines[-1].split()])
    with pytest.raises(MissingConnectivityError, match=r"connectivity or face area vectors.*normal yes"):
        read_surface(f)


def test_vtp_sample_v2412(samples_dir):
    import pyvista as pv

    f = samples_dir / "openfoam-surface-vtp" / "v2412_cuttingPlane_yNormal.vtp"
    s = read_surface(f)
    assert s.source.format == "openfoam-surface"
    assert s.source.time == 500.0  # FieldData TimeValue
    assert (s.n_faces, s.n_points) == (6851, 7083)  # notes §5: 7083 points, 6851 polys
    peer = pv.read(f)  # VTK's XML reader on the same file
    assert s.pressure_location == "point"
    np.testing.assert_array_equal(s.pressure, np.asarray(peer.point_data["p"], float))


@pytest.fixture
def raw_with_areas(tmp_path):
    """A raw file as ESI writes with normal yes: the 6 faces of a unit cube, p = 10 + x."""
    c = np.array([[1, .5, .5], [0, .5, .5], [.5, 1, .5], [.5, 0, .5], [.5, .5, 1], [.5, .5, 0]])
    n = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]], float)
    p = 10 + c[:, 0]
    rows = "\n".join(" ".join(f"{v:.9g}" for v in (*ci, *ni, pi)) for ci, ni, pi in zip(c, n, p, strict=True))
    f = tmp_path / "postProcessing" / "walls" / "1" / "p_box.raw"
    f.parent.mkdir(parents=True)
    f.write_text("# p  FACE_DATA 6\n# x  y  z  area_x  area_y  area_z  p\n" + rows + "\n")
    return f


def test_raw_with_area_columns(raw_with_areas):
    s = read_surface(raw_with_areas)
    assert s.source.format == "openfoam-raw" and not s.has_connectivity
    assert s.patch_names == ("box",) and s.area == pytest.approx(6.0)
    # inward normals (into the body = out of the fluid outside the cube): F = -V grad p
    # with p = 10 + x and the cube as the body: sum p S = (11 * -1) + (10 * 1) in x
    np.testing.assert_allclose((s.pressure[:, None] * s.face_areas).sum(0), [-1, 0, 0])
    gz = raw_with_areas.with_name("p_box.raw.gz")
    gz.write_bytes(gzip.compress(raw_with_areas.read_bytes()))
    raw_with_areas.unlink()
    np.testing.assert_array_equal(read_surface(gz.parent).pressure, s.pressure)


def test_raw_bad_inputs(raw_with_areas):
    text = raw_with_areas.read_text().splitlines()
    bad = raw_with_areas.with_name("p_cut.raw")
    bad.write_text("\n".join(text[:-2]) + "\n")
    with pytest.raises(TruncatedFileError, match=r"announces 6 rows, the file has 4"):
        read_surfaces(bad)
    bad.write_text("\n".join(text[:-1] + [text[-1].rsplit(" ", 2)[0]]) + "\n")
    with pytest.raises(TruncatedFileError, match=r"line 8.*last row has 5 of 7"):
        read_surfaces(bad)
    bad.write_text("\n".join(text[:3] + ["0.5 0.5 x 0 0 1 10"] + text[4:]) + "\n")
    with pytest.raises(FormatError, match=r"line 4: not a number: 'x'"):
        read_surfaces(bad)
    bad.write_text("\n".join(text[:3] + ["0.5 0.5 0.5 0 0 1 nan"] + text[4:]) + "\n")
    with pytest.raises(ValueError, match=r"line 4: NaN or inf"):
        read_surfaces(bad)
    bad.write_text("")
    with pytest.raises(FormatError, match="empty"):
        read_surfaces(bad)
    bad.write_text("garbage\n1 2 3\n")
    with pytest.raises(FormatError, match="two '#' header lines"):
        read_raw_table(bad)


def test_vtk_bad_inputs(tiny, tmp_path):
    src = tiny / "serial" / "postProcessing" / "surfacesVtkLegacy" / "0.003" / "ramp.vtk"
    d = tmp_path / "postProcessing" / "s" / "1"
    d.mkdir(parents=True)
    text = src.read_text()
    (d / "ramp.vtk").write_text(text[: len(text) // 2])
    with pytest.raises((FormatError, ValueError)):
        read_surface(d / "ramp.vtk")
    (d / "ramp.vtk").write_text(re.sub(r"\np 1 48 float", "\nq 1 48 float", text))
    from cfd_postproc.errors import MissingFieldError

    with pytest.raises(MissingFieldError, match=r"no 'p' on every patch; arrays present: .*'q'"):
        read_surfaces(d / "ramp.vtk")
    shutil.rmtree(d)
    d.mkdir()
    with pytest.raises(FormatError, match="no vtk/vtp surface files"):
        read_surfaces(d)


def test_wall_shear_stress_is_the_negative_of_openfoams_field(tmp_path):
    """OpenFOAM writes wallShearStress = (-Sf/|Sf|) & Reff, the wall's traction on the fluid;
    the Surface holds the stress on the wall, so the reader negates it (and the viscous force
    then equals the forces FO's Sf & devRhoReff)."""
    import pyvista as pv

    mesh = pv.Plane(i_resolution=3, j_resolution=2).triangulate()
    tau = np.tile([-4.0, 0.5, 0.0], (mesh.n_cells, 1))  # opposes a flow along +x
    mesh.cell_data["p"] = np.full(mesh.n_cells, 1.0e5)
    mesh.cell_data["wallShearStress"] = tau
    path = tmp_path / "walls.vtk"
    mesh.save(path, binary=False)
    s = read_surface(path, format="openfoam-surface")
    np.testing.assert_allclose(s.wall_shear, -tau, rtol=1e-6)
