"""TOML reference tables: defaults, [[value]], [[series]], regress entries, errors with lines."""

from __future__ import annotations

import pytest

from aerodb.db.io.toml_tables import read_toml
from aerodb.errors import IngestError, RecordFileError, VocabularyError

GOOD = """
[table]
title = "test table"
citation = "A. Author, A Report, 1997, Table 9"

[defaults]
model = "Basic Finner"
source_kind = "free_flight"
ref_length_m = 0.03
ref_area_m2 = 7.0685834705770345e-4
grade = "printed"
rating = "A-"
parameters = { range = "DREV" }

[[value]]
coefficient = "CX0"
mach = 2.375
value = 0.484
unit = "1"
regress = { rel = 0.03 }

[[series]]
coefficient = "Cmq+Cmα̇"
unit = "1/rad"
normalisation = "qd/V"
moment_ref = "cg"
moment_ref_x_m = 0.165
moment_ref_datum = "nose"
mach = [1.077, 1.293, 1.832]
value = [-322.4, nan, -377.7]
uncertainty = ["5%", "6%", "4%"]
uncertainty_kind = "probable_error"
parameters = { mean_dbsq_deg2 = [0.9, 1.5, 0.7] }
regress = { abs = [10.0, 20.0, 30.0] }

[regress]
missing = "skip"
"""


def _write(tmp_path, text):
    p = tmp_path / "t.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_defaults_values_series_and_checks(tmp_path):
    t = read_toml(_write(tmp_path, GOOD))
    assert [r.coefficient for r in t.records] == [
        "CX0",
        "Cmq+Cmα̇",
        "Cmq+Cmα̇",
    ]  # the nan element is skipped
    cx0, q1, q3 = t.records
    assert (cx0.value, cx0.source.citation, cx0.rating) == (
        0.484,
        "A. Author, A Report, 1997, Table 9",
        "A-",
    )
    assert cx0.provenance.params == {"range": "DREV"}
    assert (q1.condition.mach, q3.condition.mach) == (1.077, 1.832)
    assert q1.uncertainty == pytest.approx(0.05 * 322.4) and q3.uncertainty == pytest.approx(
        0.04 * 377.7
    )
    assert q3.provenance.params == {"range": "DREV", "mean_dbsq_deg2": 0.7}
    assert t.checks == ({"rel": 0.03}, {"abs": 10.0}, {"abs": 30.0})
    assert t.regress == {"missing": "skip"} and t.meta["title"] == "test table"
    assert cx0.origin.endswith("t.toml, line 15")
    assert q3.origin.endswith("t.toml, line 22 (element 3)")


@pytest.mark.parametrize(
    ("edit", "exc", "match"),
    [
        (
            ("value = 0.484", "value = 0.484 0.5"),
            RecordFileError,
            r"t.toml, line 18: TOML syntax error",
        ),
        (("[regress]", "[regres]"), RecordFileError, r"unknown section\(s\) regres"),
        (
            ('unit = "1"\n', 'unit = "1"\ncolour = "red"\n'),
            RecordFileError,
            r"t.toml, line 15: \[\[value\]\] #1: unknown field\(s\) colour",
        ),
        (
            ("mach = [1.077, 1.293, 1.832]", "mach = [1.077, 1.293]"),
            RecordFileError,
            r"line 22: \[\[series\]\] #1: arrays of different lengths \(mach: 2, .*value: 3",
        ),
        (
            ('coefficient = "CX0"', 'coefficient = "CY0"'),
            VocabularyError,
            r"t.toml, line 15: coefficient: unknown coefficient 'CY0'",
        ),
        (
            ('moment_ref = "cg"\n', ""),
            IngestError,
            r"line 22 \(element 1\): moment_ref: missing moment reference point",
        ),
        (
            ('normalisation = "qd/V"\n', ""),
            IngestError,
            r"normalisation: missing for the rate derivative Cmq\+Cmα̇",
        ),
        (("mach = 2.375", "mach = -2.375"), IngestError, r"line 15: mach: must be positive"),
        (
            ("value = 0.484", 'value = "0.484"'),
            IngestError,
            r"line 15: value: expected a number, got '0.484'",
        ),
    ],
)
def test_errors(tmp_path, edit, exc, match):
    old, new = edit
    assert old in GOOD
    with pytest.raises(exc, match=match):
        read_toml(_write(tmp_path, GOOD.replace(old, new, 1)))


def test_a_table_without_values_is_an_error(tmp_path):
    with pytest.raises(RecordFileError, match="no values"):
        read_toml(_write(tmp_path, "[table]\ntitle = 'empty'\n"))
