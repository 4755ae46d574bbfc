"""Command-line numbers are checked at the edge: nan, inf and out of range are usage errors."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from cfd_postproc.cli import cli

from .synthetic import write_synthetic_case


@pytest.fixture(scope="module")
def surface(tmp_path_factory):
    return write_synthetic_case(tmp_path_factory.mktemp("c")) / "aoa0.vtk"


@pytest.mark.parametrize(("args", "match"), [
    (["--alpha-deg", "nan"], "a finite number"),
    (["--alpha-deg", "1e6"], "outside [-90, 90]"),
    (["--mach", "inf"], "a finite number"),
    (["--mach", "0"], "outside (0, 50]"),
    (["--p-inf", "-5"], "outside (0, 1e+09]"),
    (["--ref-length", "abc"], "is not a number"),
    (["--time", "nan"], "finite time"),
    (["--time", "-1"], "finite time"),
])
def test_bad_numbers_are_usage_errors(surface, args, match):
    res = CliRunner().invoke(cli, ["integrate", str(surface), "--format", "vtk", *args])
    assert res.exit_code == 2, res.output
    assert match in res.output


def test_good_numbers_pass(surface):
    res = CliRunner().invoke(cli, ["integrate", str(surface), "--format", "vtk", "--mach", "2",
                                   "--p-inf", "51122", "--t-inf", "166.7", "--ref-length",
                                   "0.04", "--alpha-deg", "0", "--json"])
    assert res.exit_code == 0, res.output
