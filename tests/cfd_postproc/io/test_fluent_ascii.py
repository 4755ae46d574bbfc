from __future__ import annotations

import gzip

import numpy as np
import pytest

from cfd_postproc.errors import (
    FormatError,
    MissingConnectivityError,
    MissingFieldError,
    NonFiniteDataError,
    TruncatedFileError,
    UnknownPatchError,
)
from cfd_postproc.io import detect_format, read_surface
from cfd_postproc.io.fluent_ascii import read_ascii_table

NAMES = ["cellnumber", "x-coordinate", "y-coordinate", "z-coordinate", "pressure",
         "x-face-area", "y-face-area", "z-face-area"]


def cube_faces(n=4):
    """Faces of the unit cube (n x n per side), area vectors into the cube (the body)."""
    u = (np.arange(n) + 0.5) / n
    a, b = np.meshgrid(u, u, indexing="ij")
    a, b = a.ravel(), b.ravel()
    centres, areas = [], []
    for axis in range(3):
        for side, sign in ((0.0, 1.0), (1.0, -1.0)):
            c = np.zeros((n * n, 3))
            others = [k for k in range(3) if k != axis]
            c[:, axis], c[:, others[0]], c[:, others[1]] = side, a, b
            s = np.zeros((n * n, 3))
            s[:, axis] = sign / n**2
            centres.append(c)
            areas.append(s)
    return np.concatenate(centres), np.concatenate(areas)


def write_export(path, sep=", ", pad=True, p=None):
    c, s = cube_faces()
    p = 1000.0 + 50.0 * c[:, 2] if p is None else p
    head = sep.join(f"{n:>16}" if pad else n for n in NAMES)
    rows = [sep.join(f"{v:16.9E}" if k else f"{int(v):10d}" for k, v in enumerate(r))
            for r in np.column_stack([np.arange(1, len(c) + 1), c, p, s])]
    path.write_text(head + "\n" + "\n".join(rows) + "\n")
    return c, s, p


@pytest.mark.parametrize("sep", [", ", " "])
def test_export_with_face_areas(tmp_path, sep):
    f = tmp_path / "wall-body.csv"
    c, s, p = write_export(f, sep=sep)
    assert detect_format(f) == "fluent-ascii"
    surf = read_surface(f, operating_pressure=101325.0)
    assert surf.patch_names == ("wall-body",) and not surf.has_connectivity
    np.testing.assert_allclose(surf.face_centres, c, rtol=1e-9)
    np.testing.assert_allclose(surf.face_areas, s, rtol=1e-9)
    np.testing.assert_allclose(surf.pressure, p, rtol=1e-9)
    assert surf.pressure_kind == "gauge" and surf.pressure_offset == 101325.0
    # p = 1000 + 50 z on the unit cube, areas into the body: sum p S = -V grad p = (0, 0, -50)
    np.testing.assert_allclose((surf.pressure[:, None] * surf.face_areas).sum(0), [0, 0, -50],
                               atol=1e-9)


def test_gzip_and_column_table(tmp_path):
    f = tmp_path / "wall.csv"
    c, _, _ = write_export(f)
    gz = tmp_path / "wall.csv.gz"
    gz.write_bytes(gzip.compress(f.read_bytes()))
    surf = read_surface(gz)
    np.testing.assert_allclose(surf.face_centres, c, rtol=1e-9)
    df = read_ascii_table(f, ["pressure"])
    assert list(df.columns) == ["pressure"] and len(df) == 96


def test_bad_exports(tmp_path):
    f = tmp_path / "wall.csv"
    write_export(f)
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:-1] + [lines[-1][:40]]) + "\n")
    with pytest.raises(TruncatedFileError, match=r"line 97: the last row has \d of 8"):
        read_surface(f)
    f.write_text("\n".join(lines[:10] + [lines[10].replace("E+00", "Q+00", 1)] + lines[11:]) + "\n")
    with pytest.raises(FormatError, match=r"line 11: not a number"):
        read_surface(f)
    p = np.full(96, 1.0)
    p[5] = np.nan
    write_export(f, p=p)
    with pytest.raises(NonFiniteDataError, match=r"line 7: NaN"):
        read_surface(f)
    f.write_text("\n".join(lines[0].replace("pressure", "velocity").split("\n") + lines[1:]) + "\n")
    with pytest.raises(MissingFieldError, match=r"no pressure column 'pressure'.*velocity"):
        read_surface(f)
    f.write_text(lines[0].replace("cellnumber", "nodenumber") + "\n" + "\n".join(lines[1:]) + "\n")
    with pytest.raises(MissingConnectivityError, match=r"node values carry no faces"):
        read_surface(f, format="fluent-ascii")
    cols = [ln.split(",")[:5] for ln in lines]
    f.write_text("\n".join(",".join(r) for r in cols) + "\n")
    with pytest.raises(MissingConnectivityError, match=r"connectivity or face area vectors"):
        read_surface(f)
    write_export(f)
    with pytest.raises(UnknownPatchError, match="one patch, here 'wall'"):
        read_surface(f, patches=["body"])
    f.write_text(lines[0] + "\n")
    with pytest.raises(FormatError):
        read_surface(f)
