"""The CFD tables of case.toml: parsing and key-naming errors."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from cfd_postproc.case import load_case
from cfd_postproc.errors import CaseFileError

GOOD = """
name = "demo"
title = "A demo case"

[model]
name = "body"
d_m = 0.04
cg_m = [0.135, 0.0, 0.0]
base_m = [0.24, 0.0, 0.0]
iy_kg_m2 = 9.3e-4

[flow]
mach = 2.0
p_pa = 51122.0
t_k = 166.7

[[cfd]]
variant = "reference"
patches = ["body", "base"]
cavity_patches = ["cavity"]
  [[cfd.runs]]
  alpha_deg = 2.0
  surface = "a2.vtk"
  [[cfd.runs]]
  alpha_deg = 0.0
  surface = "a0.vtk"

[[miro]]
name = "not validated here"
"""


def _write(tmp_path, text, files=("a0.vtk", "a2.vtk")):
    for f in files:
        (tmp_path / f).write_text("x")
    (tmp_path / "case.toml").write_text(textwrap.dedent(text))
    return tmp_path


def test_good_case(tmp_path):
    case = load_case(_write(tmp_path, GOOD))
    assert case.name == "demo" and case.model.d_m == 0.04
    assert case.model.reference.area_m2 == pytest.approx(math.pi * 0.04**2 / 4)
    np.testing.assert_allclose(case.model.axes.nose, [-1, 0, 0])
    assert case.model.x_from_base_m(case.model.cg_m) == pytest.approx(0.105)
    cfg = case.configuration("reference")
    assert [r.alpha_deg for r in cfg.runs] == [0.0, 2.0]  # sorted
    assert cfg.runs[0].surface == (tmp_path / "a0.vtk").resolve()
    assert cfg.patches == ("body", "base") and cfg.cavity_patches == ("cavity",)
    assert case.flow.q == pytest.approx(143141.6, rel=1e-6)
    with pytest.raises(CaseFileError, match="no \\[\\[cfd\\]\\] variant 'cavity'"):
        case.configuration("cavity")


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("d_m = 0.04", "d_m = 0.04\ncalibre = 3", r"\[model\]: unknown key\(s\) calibre"),
        ("d_m = 0.04", "d_m = -0.04", r"\[model\]: key 'd_m' must be positive"),
        ("cg_m = [0.135, 0.0, 0.0]", "cg_m = [0.135, 0.0]", r"'cg_m' must be a list of 3"),
        ("base_m = [0.24, 0.0, 0.0]", "", r"\[model\]: missing key 'base_m'"),
        ("t_k = 166.7", "t0_k = 298.0", r"\[flow\]: give either p_pa and t_k"),
        ('surface = "a2.vtk"', 'surface = "nope.vtk"', r"runs\[0\]: surface = 'nope.vtk': no such"),
        ("alpha_deg = 2.0", "alpha_deg = 0.0", r"duplicate alpha_deg"),
        ("alpha_deg = 2.0", 'alpha_deg = "two"', r"'alpha_deg' must be a finite number"),
        ('patches = ["body", "base"]', "patches = []", r"'patches' must be a non-empty list"),
        ('variant = "reference"', 'variant = "reference"\nmesh = 1', r"unknown key\(s\) mesh"),
        ('name = "demo"', "", r"missing key 'name'"),
    ],
)
def test_bad_keys_are_named(tmp_path, old, new, match):
    assert old in GOOD
    with pytest.raises(CaseFileError, match=match):
        load_case(_write(tmp_path, GOOD.replace(old, new, 1)))


def test_not_toml_and_missing_file(tmp_path):
    (tmp_path / "case.toml").write_text("name = [unclosed\n")
    with pytest.raises(CaseFileError, match="not valid TOML"):
        load_case(tmp_path)
    with pytest.raises(CaseFileError, match="no such case file"):
        load_case(tmp_path / "missing")
