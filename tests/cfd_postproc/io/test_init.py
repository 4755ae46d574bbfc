from __future__ import annotations

import pytest

from cfd_postproc.errors import FormatError, UnsupportedFormatError
from cfd_postproc.io import available_formats, detect_format, read_forces, read_surface

SAMPLES = {
    "openfoam-forces/v2312_force.dat": "openfoam-forces",
    "openfoam-forces/of4.1_forces.dat": "openfoam-forces",
    "openfoam-forcecoeffs/v2006_coefficient.dat": "openfoam-coeffs",
    "openfoam-forcecoeffs/of4.1_forceCoeffs.dat": "openfoam-coeffs",
    "openfoam-surface-raw/p_freeSurface.raw": "openfoam-raw",
    "openfoam-sets/centreLine_T.xy": "openfoam-sets",
    "openfoam-sets/centreLine_U.csv": "openfoam-sets",
    "openfoam-surface-vtp/v2412_cuttingPlane_yNormal.vtp": "openfoam-surface",
    "fluent-cff-h5/room.cas.h5": "fluent-cff",
    "fluent-report-out/torque-rfile.out": "fluent-report",
    "tecplot-ascii/tecplot_ascii.dat": "tecplot",
    "ensight-gold/naca.bin.case": "ensight",
    "cgns/sqnz_s.adf.cgns": "cgns",
}


@pytest.mark.parametrize("rel,fmt", SAMPLES.items())
def test_detect_samples_by_content(samples_dir, rel, fmt):
    assert detect_format(samples_dir / rel) == fmt


def test_registry_names():
    names = available_formats()
    for n in ("openfoam", "openfoam-surface", "openfoam-raw", "fluent-cff", "fluent-ascii",
              "cgns", "ensight", "vtk"):
        assert n in names
    assert available_formats("profiles") == ["openfoam-sets", "fluent-xy"]


def test_unknown_and_wrong_kind(samples_dir, tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("hello\n")
    with pytest.raises(UnsupportedFormatError, match=r"not a recognised CFD export; supported: openfoam"):
        read_surface(f)
    with pytest.raises(UnsupportedFormatError, match=r"unknown format 'star'; supported: openfoam,"):
        read_surface(f, format="star")
    with pytest.raises(UnsupportedFormatError, match=r"gives forces: use read_forces\(\)"):
        read_surface(samples_dir / "openfoam-forces" / "v2312_force.dat")
    empty = tmp_path / "e.dat"
    empty.write_text("")
    with pytest.raises(FormatError, match="empty"):
        detect_format(empty)
    with pytest.raises(FileNotFoundError):
        read_forces(tmp_path / "nothing")


def test_legacy_fluent_case_gets_a_clear_refusal(tmp_path):
    from cfd_postproc.errors import UnsupportedFormatError
    from cfd_postproc.io import read_surface

    cas = tmp_path / "old.cas"
    cas.write_text('(0 "fluent6.3.26")\n(2 3)\n(10 (0 1 2e8 0))\n')
    with pytest.raises(UnsupportedFormatError, match=r"legacy Fluent.*\.cas\.h5"):
        read_surface(cas)
