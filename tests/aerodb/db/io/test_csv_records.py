"""CSV record files: reading, writing, and every error naming the file and line."""

from __future__ import annotations

import math

import pytest

from aerodb.db.io.csv_records import format_csv, read_csv, write_csv
from aerodb.db.records import ROW_FIELDS
from aerodb.errors import IngestError, RecordFileError, VocabularyError

HEADER = (
    "model,variant,mach,alpha_deg,source_kind,citation,coefficient,value,unit,ref_area_m2,"
    "ref_length_m,moment_ref,grade,uncertainty,uncertainty_kind"
)
ROW = (
    'DREV-ISL,cavity,2.0,1.5,wind tunnel,"Muller et al., Table 2",cm_alpha,-4.52,per_rad,'
    "0.0012566,0.04,cg,printed,5%,PE"
)


def _write(tmp_path, text, name="t.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_read_a_hand_written_table(tmp_path):
    p = _write(tmp_path, f"# a comment line\n\n{HEADER}\n{ROW}\n")
    (rec,) = read_csv(p)
    assert (rec.coefficient, rec.value, rec.unit, rec.source.kind) == (
        "Cmα",
        -4.52,
        "1/rad",
        "wind_tunnel",
    )
    assert rec.source.citation == "Muller et al., Table 2"
    assert rec.condition.alpha_rad == pytest.approx(math.radians(1.5))
    assert (
        rec.uncertainty == pytest.approx(0.05 * 4.52) and rec.uncertainty_kind == "probable_error"
    )
    assert rec.origin == f"{p}, line 4"


def test_write_then_read_is_exact(tmp_path, record, provenance):
    recs = [
        record(
            "Cmα",
            -4.523456789012345,
            alpha_deg=1.0 / 3.0,
            note='multi\nline, "quoted"',
            provenance=provenance,
        ),
        record("CX0", 0.1 + 0.2, ci95_low=0.29, ci95_high=0.31),
    ]
    p = tmp_path / "out.csv"
    assert (
        write_csv(
            recs,
            p,
            comments=["exported", "two lines\nhere"],
            extra=[{"db_key": "k1"}, {"db_key": "k2"}],
        )
        == 2
    )
    back = read_csv(p)
    assert back == recs  # exact floats (repr), radians, provenance, multi-line note
    assert format_csv(recs).splitlines()[0] == ",".join(ROW_FIELDS)


@pytest.mark.parametrize(
    ("text", "exc", "match"),
    [
        ("", RecordFileError, r"t.csv: no header line"),
        (f"{HEADER},colour\n", RecordFileError, r"t.csv, line 1: unknown column\(s\) 'colour'"),
        (f"{HEADER},model\n", RecordFileError, r"line 1: duplicate column\(s\) model"),
        (
            f"{HEADER}\n{ROW}\nDREV-ISL,cavity,2.0\n",
            RecordFileError,
            r"t.csv, line 3: 3 cells, but the header has 15 columns",
        ),
        (
            f"{HEADER}\n{ROW.replace(',-4.52,', ',-4.5x,')}\n",
            RecordFileError,
            r"line 2: column value: '-4.5x' is not a number",
        ),
        (
            f"{HEADER}\n{ROW.replace(',-4.52,', ',nan,')}\n",
            IngestError,
            r"t.csv, line 2: value: nan is not a finite number",
        ),
        (
            f"{HEADER}\n{ROW.replace('cm_alpha', 'cm_beta')}\n",
            VocabularyError,
            r"t.csv, line 2: coefficient: unknown coefficient 'cm_beta'",
        ),
        (
            f"{HEADER}\n{ROW.replace(',per_rad,', ',,')}\n",
            IngestError,
            r"t.csv, line 2: unit: missing for Cmα",
        ),
        (
            f"{HEADER}\n{ROW.replace(',cg,', ',,')}\n",
            IngestError,
            r"line 2: moment_ref: missing moment reference point for Cmα",
        ),
        (
            f'{HEADER}\nDREV-ISL,cavity,2.0,1.5,wind tunnel,"unterminated\n',
            RecordFileError,
            r"t.csv, line \d: 6 cells",
        ),
    ],
)
def test_errors_name_the_file_and_line(tmp_path, text, exc, match):
    with pytest.raises(exc, match=match):
        read_csv(_write(tmp_path, text))


def test_unreadable_file(tmp_path):
    with pytest.raises(RecordFileError, match="cannot read"):
        read_csv(tmp_path / "missing.csv")
    p = tmp_path / "latin1.csv"
    p.write_bytes("model\nd\xe9\n".encode("latin-1"))
    with pytest.raises(RecordFileError, match="not UTF-8"):
        read_csv(p)
