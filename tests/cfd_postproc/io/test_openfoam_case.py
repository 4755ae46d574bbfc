from __future__ import annotations

import shutil

import numpy as np
import pytest

from cfd_postproc.errors import FormatError, MissingFieldError, UnknownPatchError
from cfd_postproc.io import read_surface
from cfd_postproc.io.openfoam_case import case_layout, read_boundary, read_case

from .conftest import patch_face_values


def _by_patch(surface, name):
    m = surface.patch_mask(name)
    return surface.pressure[m], surface.face_areas[m], surface.face_centres[m]


def test_tiny_case_without_foam_file_reads_wall_patches(tiny):
    case = tiny / "serial"
    assert not list(case.glob("*.foam"))
    s = read_surface(case)
    assert s.source.format == "openfoam"
    assert s.patch_names == ("floor", "ramp", "plateau")  # the type-wall patches, file order
    assert s.source.time == pytest.approx(0.003)
    assert s.pressure_kind == "absolute" and s.source.metadata["pressure_dimensions"] == "pressure"
    # 12 x 4 floor faces, 12 x 4 ramp, 16 x 4 plateau (blockMeshDict)
    assert [int(s.patch_mask(n).sum()) for n in s.patch_names] == [48, 48, 64]
    for patch in s.patch_names:
        p, _, _ = _by_patch(s, patch)
        # zeroGradient walls: each face carries its owner cell's value (parsed by hand);
        # VTK's OpenFOAM reader keeps float32
        np.testing.assert_allclose(p, patch_face_values(case, "0.003", "p", patch), rtol=1e-7)


def test_tiny_case_geometry(tiny):
    s = read_case(tiny / "serial", patches=["ramp"])
    _, a, c = _by_patch(s, "ramp")
    # ramp from (0.3, 0) to (0.6, 0.1), 0.2 deep: area sqrt(0.3^2+0.1^2)*0.2, normal into the body
    assert np.linalg.norm(a, axis=1).sum() == pytest.approx(np.hypot(0.3, 0.1) * 0.2, rel=1e-7)
    n = a.sum(axis=0) / np.linalg.norm(a.sum(axis=0))
    np.testing.assert_allclose(n, np.array([0.1, -0.3, 0]) / np.hypot(0.1, 0.3), atol=1e-7)
    np.testing.assert_allclose(c[:, 1], (c[:, 0] - 0.3) / 3.0, atol=1e-7)


def test_time_selection(tiny):
    case = tiny / "serial"
    assert case_layout(case)["reconstructed"] == [0.0, 0.001, 0.002, 0.003]
    s = read_case(case, time=0.001, patches=["plateau"])
    assert s.source.time == pytest.approx(0.001)
    want = patch_face_values(case, "0.001", "p", "plateau")
    np.testing.assert_allclose(s.pressure, want, rtol=1e-7)
    with pytest.raises(ValueError, match=r"no time 0.0015; available: 0, 0.001, 0.002, 0.003"):
        read_case(case, time=0.0015)


def test_decomposed_equals_reconstructed(tiny):
    case = tiny / "parallel"
    assert case_layout(case)["decomposed"] == [0.0, 0.001, 0.002, 0.003]
    rec = read_case(case, case_type="reconstructed")
    dec = read_case(case, case_type="decomposed")
    assert dec.source.metadata["case_type"] == "decomposed"
    for patch in rec.patch_names:
        pr, ar, cr = _by_patch(rec, patch)
        pd_, ad, cd = _by_patch(dec, patch)
        # faces come in another order from the processors: match them by centre
        order_r = np.lexsort(cr.T.round(9))
        order_d = np.lexsort(cd.T.round(9))
        np.testing.assert_allclose(cd[order_d], cr[order_r], atol=1e-7)
        np.testing.assert_array_equal(pd_[order_d], pr[order_r])
        np.testing.assert_allclose(ad[order_d], ar[order_r], atol=1e-9)
    # and the decomposed run agrees with the serial one (same case, 2 processes)
    ser = read_case(tiny / "serial")
    for patch in rec.patch_names:
        f_par = (dec.pressure[dec.patch_mask(patch), None] * dec.face_areas[dec.patch_mask(patch)])
        f_ser = (ser.pressure[ser.patch_mask(patch), None] * ser.face_areas[ser.patch_mask(patch)])
        np.testing.assert_allclose(f_par.sum(0), f_ser.sum(0), rtol=1e-3, atol=1e-6)


def test_auto_case_type_prefers_later_time(tiny, tmp_path):
    case = tmp_path / "par"
    shutil.copytree(tiny / "parallel", case)
    shutil.rmtree(case / "0.003")  # reconstructed now stops at 0: decomposed is later
    s = read_case(case)
    assert s.source.metadata["case_type"] == "decomposed"
    assert s.source.time == pytest.approx(0.003)


def test_incompressible_cavity_needs_rho_inf(vtkdata_openfoam):
    case = vtkdata_openfoam / "cavity"
    assert read_boundary(case / "constant" / "polyMesh" / "boundary") == {
        "movingWall": "wall", "fixedWalls": "wall", "frontAndBack": "empty"}
    with pytest.raises(MissingFieldError, match=r"kinematic .*give rho_inf="):
        read_surface(case / "case.foam")
    s = read_surface(case / "case.foam", rho_inf=1.2)
    assert s.patch_names == ("movingWall", "fixedWalls")
    assert s.pressure_kind == "gauge" and s.source.metadata["rho_inf"] == 1.2
    assert s.source.time == pytest.approx(2.5)
    want = 1.2 * patch_face_values(case, "2.5", "p", "fixedWalls")
    np.testing.assert_allclose(s.pressure[s.patch_mask("fixedWalls")], want, rtol=1e-7)


def test_bad_inputs(tiny, tmp_path):
    with pytest.raises(UnknownPatchError, match=r"'wing'.*available: 'inlet'"):
        read_case(tiny / "serial", patches=["wing"])
    with pytest.raises(MissingFieldError, match=r"no field 'pMean'.*fields: "):
        read_case(tiny / "serial", pressure_field="pMean")
    (tmp_path / "system").mkdir()
    (tmp_path / "system" / "controlDict").write_text("FoamFile {}\n")
    with pytest.raises(FormatError, match="no mesh"):
        read_case(tmp_path)
    with pytest.raises(FileNotFoundError):
        read_case(tmp_path / "nope")
    with pytest.raises(ValueError, match="rho_inf must be a positive"):
        _kinematic_bad(tmp_path, tiny)


def _kinematic_bad(tmp_path, tiny):
    case = tmp_path / "kin"
    shutil.copytree(tiny / "serial", case, ignore=shutil.ignore_patterns("postProcessing"))
    import gzip

    f = case / "0.003" / "p.gz"
    text = gzip.decompress(f.read_bytes()).decode().replace("[1 -1 -2 0 0 0 0]", "[0 2 -2 0 0 0 0]")
    f.write_bytes(gzip.compress(text.encode()))
    read_case(case, rho_inf=-1.0)


def test_garbled_boundary_file(tmp_path):
    f = tmp_path / "boundary"
    f.write_text("FoamFile { class polyBoundaryMesh; }\n1 ( wall1 { nFaces 3; } )\n")
    with pytest.raises(FormatError, match="patch 'wall1' has no type"):
        read_boundary(f)
