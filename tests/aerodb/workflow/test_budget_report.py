"""case.toml's [miro.uncertainty] reaches the identification and the report (issue 17)."""

from __future__ import annotations

import math

import pytest

from aerodb.errors import ConfigError
from aerodb.workflow.run import run_study
from aerodb.workflow.studycase import load_study_case

from .test_miro import _case

UNC = """
[miro.uncertainty]
iy_kg_m2 = { u = 2.0e-5, type = "B", note = "assumed" }
p_pa = 1000.0
"""


def _with(case, text):
    path = case / "case.toml"
    body = path.read_text()
    i = body.index("[[miro.tests]]")
    path.write_text(body[:i] + text + "\n" + body[i:])
    return case


def test_the_budget_is_in_the_identification_and_the_report(tmp_path):
    case = _with(_case(tmp_path), UNC)
    res = run_study(case, db_url=f"sqlite:///{tmp_path / 'db.sqlite'}", out_dir=tmp_path / "r",
                    workers=2)
    ident = res.miro.tests[0].identification
    c = ident.budget.coefficients["cm_alpha"]
    # Eq 14: Cmα ∝ Iy, so u(Cmα) from Iy alone is |Cmα|·u(Iy)/Iy = |Cmα|·2e-5/9.3e-4,
    # and p enters through ρV² ∝ p at fixed M, T: |Cmα|·1000/51122
    cm = abs(ident["cm_alpha"].value)
    expect = cm * math.hypot(2.0e-5 / 9.3e-4, 1000.0 / 51122.0)
    assert c.u_systematic == pytest.approx(expect, rel=0.02)
    assert c.expanded == pytest.approx(2 * math.hypot(c.u_statistical, c.u_systematic))
    html = res.report["html"].read_text()
    assert "Uncertainty budget (GUM)" in html and "U (k=2)" in html


def test_a_bad_uncertainty_table_names_the_key(tmp_path):
    case = _with(_case(tmp_path), "[miro.uncertainty]\niy_kg_m2 = { u = -1.0 }\n")
    with pytest.raises(ConfigError, match="iy_kg_m2"):
        load_study_case(case)
