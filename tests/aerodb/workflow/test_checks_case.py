"""A case's checks by kind: the reference points checked on load, the closure truth, the
check section and the exit rule (validation reported, never a failure of the run).

No CFD export is read here (the case is only loaded), so these run without the readers.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from aerodb.db.regress import RegressionReport
from aerodb.db.store import Commit
from aerodb.errors import ConfigError
from aerodb.identify import ModelReference, cm_alpha_from_b, cm_q_from_a
from aerodb.report.document import Report
from aerodb.workflow.coefficient_records import closure_reference
from aerodb.workflow.run import StudyResult, _check_sections
from aerodb.workflow.studycase import load_study_case
from cfd_postproc.flow import FreeStream

from ...cfd_postproc.synthetic import write_synthetic_case

REPO = Path(__file__).resolve().parents[3]
S = math.pi * 0.04**2 / 4

# the synthetic case: CG 0.135 m behind the nose, base at 0.24 m -> 0.105 m ahead of the base
TABLE = f"""
[table]
title = "a Cmα about the CG"
[defaults]
model = "cone-cylinder"
variant = "reference"
mach = 2.0
ref_length_m = 0.04
ref_area_m2 = {S!r}
grade = "printed"
source_kind = "wind_tunnel"
unit = "1/rad"
cg_x_m = {{cg}}
cg_datum = "base"
[[value]]
coefficient = "Cmα"
value = -4.55
moment_ref = "cg"
moment_ref_x_m = {{cg}}
moment_ref_datum = "base"
[regress]
kind = "validation"
[regress.select]
source_kind = "cfd"
"""


def _case(tmp_path: Path, cg: float, regression: str, transfer: str = "") -> Path:
    folder = tmp_path / "case"
    (folder / "reference").mkdir(parents=True)
    (folder / "reference" / "t.toml").write_text(TABLE.format(cg=cg) + transfer)
    write_synthetic_case(folder, extra=textwrap.dedent(regression))
    return folder


def test_a_table_1_mm_off_the_cases_cg_is_refused_naming_both_values(tmp_path):
    case = _case(tmp_path, 0.104, '[regression]\nvalidation = ["reference/t.toml"]\n')
    with pytest.raises(ConfigError) as err:
        load_study_case(case)
    msg = str(err.value)
    assert "t.toml" in msg and "0.104 m from the base" in msg and "0.105 m from the base" in msg
    assert "[regress.transfer]" in msg  # what to do about it


def test_the_stated_transfer_is_accepted_and_shown(tmp_path):
    xfer = '[regress.transfer]\nx_m = 0.105\ndatum = "base"\ncn_alpha = 7.0\n'
    case = load_study_case(
        _case(tmp_path, 0.104, '[regression]\nvalidation = ["reference/t.toml"]\n', xfer))
    path = case.references[0]
    assert case.check_kinds[path] == "validation"
    assert case.transfers[path].startswith("transferred from 0.104 m to 0.105 m")


def test_a_table_listed_under_another_kind_than_its_own_is_refused(tmp_path):
    case = _case(tmp_path, 0.105, '[regression]\nconsistency = ["reference/t.toml"]\n')
    with pytest.raises(ConfigError, match="listed as a consistency check but its .* 'validation'"):
        load_study_case(case)
    # under the kind-neutral list it takes the table's own kind
    text = (case / "case.toml").read_text().replace("consistency =", "references =")
    (case / "case.toml").write_text(text)
    assert list(load_study_case(case).check_kinds.values()) == ["validation"]


def test_a_recipe_rendering_another_cg_than_the_cases_is_refused(tmp_path):
    miro = """
    [miro]
    [[miro.tests]]
    name = "#2"
    [miro.tests.synthetic]
    frequency_hz = 29.86
    damping_per_s = -11.09
    cg_from_base_m = 0.104
    """
    case = _case(tmp_path, 0.105, textwrap.dedent(miro))
    text = (case / "case.toml").read_text().replace("[model]\n", "[model]\niy_kg_m2 = 9.3e-4\n", 1)
    (case / "case.toml").write_text(text)
    with pytest.raises(ConfigError, match=r"cg_from_base_m = 0\.104 m .* 0\.105 m"):
        load_study_case(case)


def test_the_bundled_cases_name_their_checks():
    drev = load_study_case(REPO / "cases/drev_isl_m2")
    kinds = {p.name: k for p, k in drev.check_kinds.items()}
    assert kinds == {"solver_forcecoeffs.toml": "consistency", "table1.toml": "validation",
                     "table2.toml": "validation"}
    t2 = next(p for p in drev.references if p.name == "table2.toml")
    assert drev.transfers[t2].startswith("transferred from 0.104 m to 0.105 m")
    finner = load_study_case(REPO / "cases/basic_finner")
    assert {p.name: k for p, k in finner.check_kinds.items()} == {
        "solver_forcecoeffs.toml": "consistency", "table9.toml": "validation"}


def test_the_closure_truth_is_the_recipes_not_the_papers():
    case = load_study_case(REPO / "cases/drev_isl_m2")
    flow = FreeStream.from_static(2.0, 51122.0, 166.7)  # [miro] flow of the case
    ref = ModelReference(d_m=0.04, iy_kg_m2=9.3e-4)
    truths = {"#1": {"cm_alpha": cm_alpha_from_b(2 * math.pi * 29.60, flow, ref),
                     "cm_q": cm_q_from_a(-11.09, flow, ref)}}
    table = closure_reference(case.cfd, "cavity", truths, flow, where="case.toml")
    assert table.regress["kind"] == "closure"
    cm = next(r for r in table.records if r.coefficient == "Cmα")
    # Eq 14 from the rendered 29.60 Hz gives −4.471 (reference-aero-data.md §1.3), not the
    # paper's printed −4.52
    assert cm.value == pytest.approx(-4.471, abs=5e-4)
    assert cm.source.kind == "synthetic" and cm.source.test_number == "#1"
    assert cm.moment_ref_x_m == pytest.approx(0.105)


def _report(kind: str, status: str) -> RegressionReport:
    table = pd.DataFrame([{"check": kind, "status": status, "coefficient": "CNα",
                           "variant": "reference", "test_number": "", "moment_ref": "",
                           "reference": 7.06, "value": 8.44, "delta": 1.38, "tolerance": 0.02,
                           "u_ref": 0.005, "u_value": 0.01, "u_basis": "b", "db_method": "m",
                           "note": ""}])
    commit = Commit(1, "0" * 40, None, "m", "a", "2026-01-01T00:00:00Z", "ingest", None, 1, 0)
    return RegressionReport(f"{kind}.toml", commit, table, kind=kind)


def test_a_failed_validation_is_reported_but_does_not_fail_the_run(tmp_path):
    checks = [_report("consistency", "pass"), _report("validation", "FAIL")]
    res = StudyResult(None, None, None, None, checks, {})
    assert res.passed and not res.validated
    assert not StudyResult(None, None, None, None, [_report("closure", "FAIL")], {}).passed
    rep = Report("t")
    _check_sections(rep, checks)
    paths = rep.write(tmp_path)
    md = paths["markdown"].read_text()
    assert md.index("### Consistency") < md.index("### Validation")
    assert "OUTSIDE U" in md and "not a failure of the run" in md
