"""Legacy VTK files with string field arrays (a writer's patch names) pass the pre-check."""

from __future__ import annotations

import pytest

from cfd_postproc.errors import TruncatedFileError
from cfd_postproc.io import read_surface

TRIANGLE = """# vtk DataFile Version 5.1
vtk output
ASCII
DATASET POLYDATA
FIELD FieldData 1
patch_names 1 2 string
nose
base
POINTS 3 double
0 0 0 1 0 0 0 1 0
POLYGONS 2 3
OFFSETS vtktypeint64
0 3
CONNECTIVITY vtktypeint64
0 1 2
CELL_DATA 1
SCALARS p double 1
LOOKUP_TABLE default
101325.0
"""


def test_a_string_field_array_is_stepped_over(tmp_path):
    path = tmp_path / "t.vtk"
    path.write_text(TRIANGLE)
    surf = read_surface(path, format="vtk")
    assert surf.n_faces == 1 and float(surf.pressure[0]) == 101325.0


def test_strings_cut_short_are_a_truncated_file(tmp_path):
    path = tmp_path / "t.vtk"
    path.write_text(TRIANGLE.split("base")[0].replace("1 2 string", "1 3 string"))
    with pytest.raises(TruncatedFileError, match="strings declared"):
        read_surface(path, format="vtk")
