from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from cfd_postproc.errors import MissingFieldError, UnknownPatchError
from cfd_postproc.io import detect_format, read_surface
from cfd_postproc.io.fluent_cff import read_cff_zones


def test_room_wall_zones_against_h5py(samples_dir):
    cas = samples_dir / "fluent-cff-h5" / "room.cas.h5"
    assert detect_format(cas) == "fluent-cff"
    s = read_surface(cas)
    assert s.patch_names == ("wall-4", "wall-5", "wall-6")
    assert s.pressure_kind == "gauge" and s.pressure_offset == 101325.0
    assert s.source.program.startswith("ANSYS_FLUENT 20.2")
    assert s.source.metadata["faces_towards_c0"] == 0
    with h5py.File(cas) as f, h5py.File(cas.with_name("room.dat.h5")) as d:
        nodes = f["meshes/1/nodes/coords/1"][()]
        nn = f["meshes/1/faces/nodes/1/nnodes"][()]
        fn = f["meshes/1/faces/nodes/1/nodes"][()] - 1
        sv_p = d["results/1/phase-1/faces/SV_P/1"][()]
    off = np.concatenate([[0], np.cumsum(nn)])
    for name, (lo, hi) in {"wall-4": (21, 252), "wall-5": (253, 352), "wall-6": (353, 452)}.items():
        m = s.patch_mask(name)
        ids = np.arange(lo - 1, hi)
        np.testing.assert_array_equal(s.pressure[m], sv_p[ids].astype(float))
        p0, p1 = nodes[fn[off[ids]]], nodes[fn[off[ids] + 1]]
        # 2-D: area = depth (1 m) x edge length; normal (dy, -dx)
        np.testing.assert_allclose(s.face_areas[m][:, 0], (p1 - p0)[:, 1], rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(s.face_areas[m][:, 1], -(p1 - p0)[:, 0], rtol=1e-6, atol=1e-7)


def test_zones_and_settings(samples_dir):
    info = read_cff_zones(samples_dir / "fluent-cff-h5" / "room.cas.h5")
    assert info["zones"]["inlet"] == ("velocity-inlet", 453, 462)
    assert info["settings"]["operating-pressure"] == 101325.0
    assert info["settings"]["dimension"] == 2


def test_choices_and_errors(samples_dir, tmp_path):
    cas = samples_dir / "fluent-cff-h5" / "room.cas.h5"
    s = read_surface(cas, patches=["inlet"], operating_pressure=0.0)
    assert s.pressure_offset == 0.0 and s.source.metadata["operating_pressure_source"] == "argument"
    with pytest.raises(UnknownPatchError, match=r"'wing'.*available: 'interior', 'wall-4'"):
        read_surface(cas, patches=["wing"])
    with pytest.raises(MissingFieldError, match=r"no 'SV_NOPE'.*arrays: "):
        read_surface(cas, pressure_field="SV_NOPE")
    only = tmp_path / "room.cas.h5"
    shutil.copy(cas, only)
    with pytest.raises(MissingFieldError, match=r"no data file room.dat.h5"):
        read_surface(only)
    bad = tmp_path / "bad.cas.h5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    from cfd_postproc.errors import FormatError

    with pytest.raises(FormatError, match="not a readable HDF5 Fluent case"):
        read_surface(bad)
