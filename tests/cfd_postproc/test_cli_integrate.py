"""`cfd-postproc integrate` on a folder of surfaces: the model's patches are chosen, not assumed."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from cfd_postproc.cli import cli

REPO = Path(__file__).resolve().parents[2]
CASE = REPO / "cases" / "drev_isl_m2"
SURFACES = CASE / "cfd" / "cavity" / "aoa0" / "postProcessing" / "surfaces"
MODEL = ["nose", "body", "fins", "base", "cavity"]  # case.toml's cavity patches: no sting


def _total(*args):
    res = CliRunner().invoke(cli, ["integrate", str(SURFACES), "--p-ref", "51122", "--json",
                                   *args])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    return doc["force"], sorted(doc["patches"])


def test_a_folder_with_several_patches_asks_which_are_the_model(tmp_path):
    res = CliRunner().invoke(cli, ["integrate", str(SURFACES)])
    assert res.exit_code == 2
    assert "holds the patches base, body, cavity, fins, nose, sting" in res.output
    assert "--case" in res.output and "--all-patches" in res.output


def test_case_patches_are_the_configuration_s_and_leave_the_sting_out():
    by_case, names = _total("--case", str(CASE), "--variant", "cavity")
    assert names == sorted(MODEL)
    by_list, _ = _total("--patches", ",".join(MODEL))
    assert by_case == by_list
    everything, names_all = _total("--all-patches")
    assert "sting" in names_all and everything != by_case


def test_conflicting_choices_are_usage_errors():
    runner = CliRunner()
    res = runner.invoke(cli, ["integrate", str(SURFACES), "--all-patches", "--patches", "base"])
    assert res.exit_code == 2 and "not --patches and --all-patches" in res.output
    res = runner.invoke(cli, ["integrate", str(SURFACES), "--variant", "cavity"])
    assert res.exit_code == 2 and "--variant goes with --case" in res.output
    res = runner.invoke(cli, ["integrate", str(SURFACES), "--case", str(CASE)])
    assert res.exit_code == 2 and "choose one with --variant" in res.output
