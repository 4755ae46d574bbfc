"""The report's summary: the cavity's change per coefficient and the verdict against the paper."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from aerodb.report.document import Report
from aerodb.workflow.report_summary import add_summary, cavity_effect
from cfd_postproc.coefficients import BodyAxes, ReferenceValues, body_coefficients, fit_sweep
from cfd_postproc.integrate import Loads

REF = ReferenceValues(0.04, None, np.zeros(3))
ALPHAS = np.radians([0.0, 1.0, 2.0])
Q = 1.0e5


def _sweep(cx0, cn_alpha, cm_alpha, noise=0.0):
    s = REF.area_m2
    coefs = []
    for k, a in enumerate(ALPHAS):
        wobble = noise * (-1) ** k
        f = np.array([cx0 * Q * s, 0.0, (cn_alpha * a + wobble) * Q * s])
        m = np.array([0.0, (cm_alpha * a + wobble) * Q * s * 0.04, 0.0])
        coefs.append(body_coefficients(Loads(f, m, np.zeros(3), 1.0, 1), q_pa=Q, reference=REF,
                                       axes=BodyAxes(), alpha_rad=a))
    return fit_sweep(ALPHAS, coefs, reference=REF, axes=BodyAxes())


def _analysis(without, with_):
    conf = {"reference": SimpleNamespace(sweep=_sweep(*without),
                                         configuration=SimpleNamespace(cavity_patches=())),
            "cavity": SimpleNamespace(sweep=_sweep(*with_, noise=1e-4),
                                      configuration=SimpleNamespace(cavity_patches=("cavity",)))}
    return SimpleNamespace(configurations=conf)


def test_the_change_and_the_paper_verdict():
    an = _analysis((0.511, 7.06, -4.4), (0.445, 6.95, -4.3))
    rows = {r["coefficient"]: r for r in cavity_effect(an, "reference", "cavity")}
    assert rows["CX0"]["change"] == pytest.approx(0.445 - 0.511)
    assert rows["CX0"]["change_pct"] == pytest.approx(100 * (0.445 - 0.511) / 0.511)
    assert rows["CX0"]["U_change"] is None  # no uncertainty estimated: said, not invented
    assert rows["CNα"]["change"] == pytest.approx(6.95 - 7.06, abs=1e-3)
    assert rows["CNα"]["U_change"] > 0  # the cavity sweep does not lie on a line
    rep = Report("t")
    add_summary(rep, an, "reference")
    text = " ".join(str(i.payload) for i in rep.items)
    assert "Summary: what does the cavity change?" in text
    assert "CX0: 0.511 → 0.445" in text and "paper -12.9 %: reproduced" in text
    assert "paper -1.6 % (barely changes): agrees" in text


def test_an_effect_the_paper_reports_but_we_do_not_is_said_so():
    an = _analysis((0.528, 8.44, -4.45), (0.532, 8.40, -4.34))  # the bundled Euler runs' shape
    rep = Report("t")
    add_summary(rep, an, "reference")
    text = " ".join(str(i.payload) for i in rep.items)
    assert "paper -12.9 %: NOT reproduced" in text and "viscous" in text
