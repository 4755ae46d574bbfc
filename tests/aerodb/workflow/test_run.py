"""aerodb run on a synthetic CFD case with closed-form answers."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.db.query import query
from aerodb.db.store import open_db
from aerodb.errors import ConfigError, WorkflowError
from aerodb.workflow.run import run_study

from ...cfd_postproc.synthetic import X_CG, _exact, write_synthetic_case

REFERENCE = """
[table]
title = "closed-form values of the synthetic case"
citation = "tests/cfd_postproc/synthetic.py: F = -V grad p on the exact polyhedron"

[defaults]
model = "cone-cylinder"
variant = "reference"
mach = 2.0
ref_length_m = 0.04
ref_area_m2 = {area}
grade = "computed"
unit = "1/rad"
source_kind = "literature"

[[value]]
coefficient = "CNα"
value = {cn_alpha}

[[value]]
coefficient = "Cmα"
value = {cm_alpha}
moment_ref = "cg"

[regress]
kind = "closure"
match = ["coefficient", "model", "variant", "moment_ref_label", "mach"]
[regress.select]
source_kind = "cfd"
program = "synthetic linear pressure"
[regress.tolerance]
"CNα" = {{ rel = 1e-6 }}
"Cmα" = {{ rel = 1e-5 }}
"""


def _case(tmp_path, cn_alpha=None):
    a1 = math.radians(1.0)
    _, cn1, cm1 = _exact(a1, X_CG)
    ref = REFERENCE.format(area=math.pi * 0.04**2 / 4, cn_alpha=cn_alpha or cn1 / a1,
                           cm_alpha=cm1 / a1)
    (tmp_path / "reference").mkdir(parents=True)
    (tmp_path / "reference" / "closed_form.toml").write_text(ref)
    extra = textwrap.dedent("""
        [regression]
        closure = ["reference/closed_form.toml"]
        """)
    write_synthetic_case(tmp_path, extra=extra)
    text = (tmp_path / "case.toml").read_text().replace(
        'format = "vtk"', 'format = "vtk"\nsolver = "synthetic linear pressure"')
    (tmp_path / "case.toml").write_text(text)
    return tmp_path


@pytest.fixture
def study(tmp_path):
    case = _case(tmp_path / "case")
    return case, f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path / "report"


def test_run_commits_checks_and_reports(study):
    case, db, out = study
    res = run_study(case, db_url=db, out_dir=out)
    assert res.ingest.created and res.passed
    assert res.regressions[0].n_compared == 2 and res.regressions[0].kind == "closure"
    with open_db(db) as d:
        df = query(d, coefficient="CNα", source_kind="cfd")
    a1 = math.radians(1.0)
    surf = df[df["program"] == "synthetic linear pressure"]
    assert surf["value"].iloc[0] == pytest.approx(_exact(a1, X_CG)[1] / a1, rel=1e-9)
    html = (out / "index.html").read_text()
    assert "Table 1 analogue" in html and "data:image/png;base64," in html
    assert (out / "summary.md").is_file()
    assert (out / "figures" / "coefficients_vs_alpha.svg").is_file()
    assert res.commit_id in html


def test_rerun_recomputes_nothing_and_makes_no_commit(study):
    case, db, out = study
    first = run_study(case, db_url=db, out_dir=out)
    second = run_study(case, db_url=db, out_dir=out)
    assert not second.ingest.created
    assert second.commit_id == first.commit_id
    assert [s.computed for s in second.steps] == [False] * len(second.steps)
    with open_db(db) as d:
        assert len(d.log()) == 1


def test_a_changed_input_changes_the_report_and_makes_a_new_commit(study):
    import pyvista as pv

    case, db, out = study
    first = run_study(case, db_url=db, out_dir=out)
    # raise the pressure on one face of the 2° export: CN at 2° and CNα must move
    path = case / "aoa2.vtk"
    mesh = pv.read(path)
    p = np.array(mesh.point_data["p"])
    p[10] += 5.0e4
    mesh.point_data["p"] = p
    mesh.save(path, binary=False)
    second = run_study(case, db_url=db, out_dir=out)
    assert second.ingest.created and second.commit_id != first.commit_id
    cfd_step = [s for s in second.steps if s.step == "cfd"]
    assert cfd_step and cfd_step[0].computed
    with open_db(db) as d:
        from aerodb.db.query import diff

        changes = diff(d, first.commit_id, second.commit_id).table
    changed = set(changes[changes["change"] == "changed"]["coefficient"])
    assert {"CNα", "CN"} <= changed
    # the report shows the new numbers
    assert f"{second.cfd.configurations['reference'].sweep.cn_alpha:.4g}" in (
        out / "summary.md").read_text()


def test_failed_regression_exits_1(tmp_path):
    case = _case(tmp_path / "case", cn_alpha=1.0)
    # `run --db URL` (the form) is the group's `aerodb --db URL run`
    res = CliRunner().invoke(cli, ["run", str(case), "--db", str(tmp_path / "db.sqlite"),
                                   "--out", str(tmp_path / "rep")])
    assert res.exit_code == 1, res.output
    assert "FAIL" in res.output
    with open_db(str(tmp_path / "db.sqlite")) as d:
        assert len(d.log()) == 1  # the results are stored; the regression failed on them


def test_broken_inputs_stop_before_the_database(study):
    case, db, out = study
    run_study(case, db_url=db, out_dir=out)
    text = (case / "case.toml").read_text()
    (case / "case.toml").write_text(text.replace("d_m =", "calibre ="))
    with pytest.raises(ConfigError, match=r"\[model\].*calibre"):
        run_study(case, db_url=db, out_dir=out)
    (case / "case.toml").write_text(text)
    (case / "aoa1.vtk").unlink()
    with pytest.raises(ConfigError, match=r"aoa1.vtk.*no such file"):
        run_study(case, db_url=db, out_dir=out)
    (case / "aoa1.vtk").write_text("# vtk DataFile Version 3.0\ngarbage\n")
    with pytest.raises(WorkflowError, match="aoa1.vtk"):
        run_study(case, db_url=db, out_dir=out)
    with open_db(db) as d:
        assert len(d.log()) == 1  # untouched
    res = CliRunner().invoke(cli, ["--db", db.removeprefix("sqlite:///"), "run", str(case)])
    assert res.exit_code == 1 and "aoa1.vtk" in res.output
