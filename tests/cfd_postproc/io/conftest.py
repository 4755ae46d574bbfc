"""Fixtures of the reader tests: the tiny real OpenFOAM case, the extracted
vtk-data OpenFOAM zip, and hand parsers used to check readers independently."""

from __future__ import annotations

import gzip
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

TINY = Path(__file__).resolve().parents[2] / "data" / "openfoam_tiny"


@pytest.fixture(scope="session")
def tiny() -> Path:
    """tests/data/openfoam_tiny (serial/ and parallel/ runs of OpenFOAM v1912)."""
    assert (TINY / "serial" / "system" / "controlDict").is_file()
    return TINY


@pytest.fixture(scope="session")
def vtkdata_openfoam(samples_dir, tmp_path_factory) -> Path:
    """The vtk-data OpenFOAM.zip sample extracted (cavity/, 64BitFloats/)."""
    out = tmp_path_factory.mktemp("vtkdata_openfoam")
    with zipfile.ZipFile(samples_dir / "openfoam-case" / "vtkdata_OpenFOAM.zip") as z:
        z.extractall(out)
    return out / "OpenFOAM"


def foam_text(path: Path) -> str:
    """Text of an OpenFOAM file, gzipped or not (hand parser, not the reader's)."""
    gz = Path(str(path) + ".gz")
    if path.is_file():
        return path.read_text()
    return gzip.decompress(gz.read_bytes()).decode()


def foam_list(text: str, key: str | None = None) -> list[str]:
    """The entries of the first ``N ( ... )`` list after ``key`` (or the file's first list)."""
    start = text.index(key) if key else text.index("}") + 1  # after the FoamFile header
    m = re.compile(r"(\d+)\s*\(").search(text, start)
    n = int(m.group(1))
    body = text[m.end():]
    values = body[: body.index(")")].split()  # scalar lists: no nested parentheses
    assert len(values) == n
    return values


def patch_face_values(case: Path, time: str, field: str, patch: str) -> np.ndarray:
    """Values a zeroGradient patch carries: the internal value of each face's owner cell."""
    boundary = foam_text(case / "constant" / "polyMesh" / "boundary")
    block = re.search(rf"\b{patch}\s*\{{([^}}]*)\}}", boundary).group(1)
    start = int(re.search(r"startFace\s+(\d+);", block).group(1))
    n = int(re.search(r"nFaces\s+(\d+);", block).group(1))
    owner = np.array(foam_list(foam_text(case / "constant" / "polyMesh" / "owner")), int)
    vals = np.array(foam_list(foam_text(case / time / field), "internalField"), float)
    return vals[owner[start : start + n]]
