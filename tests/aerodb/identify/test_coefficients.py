"""Eqs 13-14 against the paper's Table 2 (the regression anchors of reference-aero-data.md §1.3)."""

from __future__ import annotations

import math

import pytest

from aerodb.errors import ConfigError
from aerodb.identify.coefficients import (
    CM_Q_MEANING,
    NORMALISATION,
    ModelReference,
    a_from_cm_q,
    b_from_cm_alpha,
    cm_alpha_from_b,
    cm_q_from_a,
)
from cfd_postproc.flow import FreeStream

TWO_PI = 2 * math.pi


@pytest.mark.parametrize(("f_hz", "paper"), [(29.86, -4.55), (29.53, -4.45)])
def test_paper_table2_cm_alpha_tests_2_and_3(paper_flow, paper_ref, f_hz, paper):
    # Table 2 of the paper, tests #2 and #3, on the CFD free stream (§3.1)
    assert cm_alpha_from_b(TWO_PI * f_hz, paper_flow, paper_ref) == pytest.approx(paper, abs=0.005)


def test_paper_test1_does_not_close(paper_flow, paper_ref):
    """Test #1: 29.60 Hz gives -4.47, the paper prints -4.52 (a typo of 29.76 Hz?).

    The printed pair is inconsistent with Eq 14 and the paper's own tests #2 and
    #3; we reproduce -4.47 and record that -4.52 needs 29.76 Hz.
    """
    cma = cm_alpha_from_b(TWO_PI * 29.60, paper_flow, paper_ref)
    assert cma == pytest.approx(-4.47, abs=0.005)
    assert abs(cma - (-4.52)) > 0.04
    assert cm_alpha_from_b(TWO_PI * 29.76, paper_flow, paper_ref) == pytest.approx(-4.52, abs=0.005)
    # the exact relation (A = -11.09 1/s) does not close the gap either
    exact = cm_alpha_from_b(TWO_PI * 29.60, paper_flow, paper_ref, a_per_s=-11.09, exact=True)
    assert exact == pytest.approx(-4.487, abs=0.002)


def test_paper_cm_q_and_a(paper_flow, paper_ref):
    # Table 2, test #2: Cmq = -37.1 <-> A = -11.09 1/s (the text's "185" is 2*pi*f)
    assert a_from_cm_q(-37.1, paper_flow, paper_ref) == pytest.approx(-11.09, abs=0.005)
    assert cm_q_from_a(-11.09, paper_flow, paper_ref) == pytest.approx(-37.1, abs=0.02)
    assert cm_q_from_a(-185.0, paper_flow, paper_ref) == pytest.approx(-619, rel=0.01)


@pytest.mark.parametrize("f_hz", [29.60, 29.86, 29.53])
def test_stagnation_basis_is_2_4_percent_smaller(paper_flow, paper_ref, f_hz):
    # §4.1's tunnel conditions p0 = 4.1 bar, T0 = 298 K instead of the CFD free stream
    tunnel = FreeStream.from_stagnation(mach=2.0, p0_pa=4.1e5, t0_k=298.0)
    cfd = cm_alpha_from_b(TWO_PI * f_hz, paper_flow, paper_ref)
    st = cm_alpha_from_b(TWO_PI * f_hz, tunnel, paper_ref)
    assert 1 - st / cfd == pytest.approx(0.024, abs=0.001)
    # reference-aero-data.md §1.3 table: -4.362 / -4.439 / -4.341
    expected = {29.60: -4.362, 29.86: -4.439, 29.53: -4.341}[f_hz]
    assert st == pytest.approx(expected, abs=0.001)


def test_exact_relation_and_inverses(paper_flow, paper_ref):
    b = TWO_PI * 29.86
    a = -11.09
    approx = cm_alpha_from_b(b, paper_flow, paper_ref)
    exact = cm_alpha_from_b(b, paper_flow, paper_ref, a_per_s=a, exact=True)
    assert exact / approx == pytest.approx(1 + (a / b) ** 2, rel=1e-12)
    assert b_from_cm_alpha(exact, paper_flow, paper_ref, a_per_s=a, exact=True) == pytest.approx(b)
    assert b_from_cm_alpha(approx, paper_flow, paper_ref) == pytest.approx(b)
    with pytest.raises(ValueError, match="no oscillation"):
        b_from_cm_alpha(+1.0, paper_flow, paper_ref)


def test_reference_area_and_validation():
    ref = ModelReference(0.04, 9.3e-4)
    assert ref.area == pytest.approx(math.pi * 0.04**2 / 4)
    assert ModelReference(0.04, 9.3e-4, 1e-3).area == 1e-3
    with pytest.raises(ConfigError, match="iy_kg_m2 must be a positive"):
        ModelReference(0.04, -1.0)
    with pytest.raises(ConfigError, match="d_m must be a number"):
        ModelReference("0.04", 1.0)  # type: ignore[arg-type]


def test_labels_state_the_convention():
    assert NORMALISATION == "ballistic qd/V"
    assert "Cmq+Cmα̇" in CM_Q_MEANING
