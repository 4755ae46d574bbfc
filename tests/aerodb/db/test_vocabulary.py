"""The controlled vocabulary: names, aliases, units and SI factors."""

from __future__ import annotations

import math

import pytest

from aerodb.db import vocabulary as voc
from aerodb.errors import VocabularyError


@pytest.mark.parametrize(
    ("name", "canonical"),
    [
        ("CX0", "CX0"), ("cx0", "CX0"), ("cn_alpha", "CNα"), ("CNa", "CNα"), ("cm_alpha", "Cmα"),
        ("Cma", "Cmα"), ("cm_q", "Cmq"), ("Cmq+Cmα̇", "Cmq+Cmα̇"), ("cmq_plus_cmadot", "Cmq+Cmα̇"),
        ("pdm", "Cmq+Cmα̇"), ("Cmα̇", "Cmα̇"), ("cn_q_plus_cn_alphadot", "CNq+CNα̇"), (" Cmα ", "Cmα"),
    ],
)  # fmt: skip
def test_names_and_aliases(name, canonical):
    assert voc.canonical_coefficient(name).name == canonical


def test_case_matters_for_coefficients():
    # aircraft notation: Cn is the yawing moment, not the normal force CN
    with pytest.raises(
        VocabularyError, match=r"unknown coefficient 'Cn'; accepted: CX0 \(cx0\), CX \(cx\)"
    ):
        voc.canonical_coefficient("Cn")
    with pytest.raises(VocabularyError, match="coefficient: missing"):
        voc.canonical_coefficient("")


def test_every_entry_is_consistent():
    seen = set()
    for c in voc.COEFFICIENTS.values():
        assert c.kind in ("static", "slope", "rate")
        for alias in (c.name, c.ascii, *c.aliases):
            assert alias not in seen
            seen.add(alias)
            assert voc.canonical_coefficient(alias) is c


def test_units_kinds_and_si_factors():
    assert voc.canonical_unit("per_deg") == "1/deg" and voc.canonical_unit("/RAD") == "1/rad"
    assert voc.canonical_unit("nd") == "1"
    assert voc.si_factor("1/deg") == pytest.approx(180 / math.pi)
    assert voc.si_factor("1/rad", "qd/2V") == 0.5 and voc.si_factor("1/rad", "qd/V") == 1.0
    assert voc.canonical_normalisation("ballistic") == "qd/V"
    assert voc.canonical_normalisation("aircraft") == "qd/2V"
    assert voc.canonical_uncertainty_kind("PE") == "probable_error"
    assert voc.canonical_uncertainty_kind("σ") == "sigma"
    assert voc.canonical_source_kind("wind tunnel") == "wind_tunnel"
    assert voc.canonical_source_kind("aeroballistic range") == "free_flight"
    assert voc.canonical_grade("digitized") == "digitised"
    assert voc.canonical_rating("a-") == "A-"
    for func, bad, match in (
        (voc.canonical_unit, "1/s", r"unit: unknown unit '1/s'; accepted: 1 \(, -, nd"),
        (voc.canonical_normalisation, "qd/3V", "unknown normalisation 'qd/3V'"),
        (voc.canonical_source_kind, "rumour", "unknown source kind 'rumour'"),
        (voc.canonical_rating, "C", "unknown rating 'C'"),
        (voc.canonical_grade, 3, "expected a grade"),
        (voc.canonical_datum, None, "datum: missing"),
    ):
        with pytest.raises(VocabularyError, match=match):
            func(bad)
