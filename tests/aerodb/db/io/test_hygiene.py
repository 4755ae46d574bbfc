"""Issue 21, the database's readers and writers: one NaN policy, UTF-8 text, exports that
cannot be forged by the control characters of the text they hold.

Each test is built from a mutation class of the fuzzing run: a ``nan``/``inf`` token put
in a numeric field, a byte that is not UTF-8, a control character in a free-text field.
"""

from __future__ import annotations

import csv
import io
import json

import pytest

from aerodb.db import Source
from aerodb.db.io.csv_records import format_csv, read_csv, write_csv
from aerodb.db.io.daveml import read_daveml, write_daveml
from aerodb.db.io.json_records import read_json, write_json
from aerodb.db.io.toml_tables import read_toml
from aerodb.errors import AerodbError, ArgumentError, RecordFileError

TOML = """\
[defaults]
model = "DREV-ISL"
source_kind = "free_flight"
ref_length_m = 0.04
ref_area_m2 = 1.2566370614359172e-3
grade = "printed"

[[value]]
coefficient = "CX0"
mach = 2.0
value = 0.48
unit = "1"
{extra}
"""


def _toml(tmp_path, extra: str):
    p = tmp_path / "ref.toml"
    p.write_text(TOML.format(extra=extra), encoding="utf-8")
    return p


@pytest.mark.parametrize("token", ["nan", "+nan", "-nan", "inf", "-inf"])
@pytest.mark.parametrize("field", ["t0_k", "p0_pa", "reynolds", "uncertainty", "value"])
def test_toml_non_finite_scalar_is_an_error_naming_file_line_and_field(tmp_path, field, token):
    """The defect: ``t0_k = nan`` was committed as if t0_k were not given."""
    body = TOML.format(extra="").replace("value = 0.48\n", "") if field == "value" else None
    p = tmp_path / "ref.toml"
    if body is not None:
        p.write_text(body + f"value = {token}\n", encoding="utf-8")
    else:
        p = _toml(tmp_path, f"{field} = {token}")
    with pytest.raises(RecordFileError) as exc:
        read_toml(p)
    msg = str(exc.value)
    assert str(p) in msg and "line 8" in msg and field in msg and "not a finite number" in msg
    assert exc.value.line == 8


@pytest.mark.parametrize(
    ("where", "text"),
    [
        ("defaults", 't0_k = nan\n'),
        ("parameters", "parameters = { frequency_hz = nan }"),
        ("regress", "regress = { abs = inf }"),
    ],
)
def test_toml_non_finite_in_defaults_parameters_regress(tmp_path, where, text):
    if where == "defaults":
        p = tmp_path / "ref.toml"
        p.write_text(TOML.format(extra="").replace("[defaults]\n", "[defaults]\n" + text),
                     encoding="utf-8")
    else:
        p = _toml(tmp_path, text)
    with pytest.raises(RecordFileError, match="not a finite number"):
        read_toml(p)


def test_toml_series_gap_is_explicit_and_inf_in_a_series_is_an_error(tmp_path):
    series = """
[[series]]
coefficient = "CX0"
unit = "1"
mach = [1.5, 2.0, 3.0]
value = [0.5, {gap}, 0.4]
t0_k = [290.0, 291.0, {t0}]
"""
    p = tmp_path / "s.toml"
    p.write_text(TOML.format(extra="") + series.format(gap="nan", t0='""'), encoding="utf-8")
    recs = read_toml(p).records
    assert [r.condition.mach for r in recs] == [2.0, 1.5, 3.0]
    assert recs[2].condition.t0_k is None  # "" is the gap of a series array
    p.write_text(TOML.format(extra="") + series.format(gap='""', t0="291.0"), encoding="utf-8")
    assert len(read_toml(p).records) == 3
    p.write_text(TOML.format(extra="") + series.format(gap="inf", t0="291.0"), encoding="utf-8")
    with pytest.raises(RecordFileError, match=r"\[\[series\]\] #1: value\[1\] is inf"):
        read_toml(p)
    p.write_text(TOML.format(extra="") + "\n[[series]]\ncoefficient = \"CX0\"\nunit = \"1\"\n"
                 "t0_k = nan\nmach = [1.5]\nvalue = [0.5]\n", encoding="utf-8")
    with pytest.raises(RecordFileError, match="t0_k is nan"):
        read_toml(p)  # a scalar of a series is not a gap


@pytest.mark.parametrize("token", ["nan", "NaN", "inf", "-Infinity"])
def test_csv_non_finite_cell_is_an_error(tmp_path, record, token):
    p = tmp_path / "r.csv"
    write_csv([record()], p)
    header, row = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
    row[header.index("t0_k")] = token
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([header, row])
    p.write_text(buf.getvalue(), encoding="utf-8")
    with pytest.raises(AerodbError, match=r"line 2.*t0_k.*not a finite number"):
        read_csv(p)
    row[header.index("t0_k")] = ""  # an empty cell is "not given"
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([header, row])
    p.write_text(buf.getvalue(), encoding="utf-8")
    assert read_csv(p)[0].condition.t0_k is None


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity"])
def test_json_non_finite_number_is_an_error(tmp_path, record, token):
    p = tmp_path / "r.json"
    write_json([record()], p)
    doc = json.loads(p.read_text(encoding="utf-8"))
    doc["records"][0]["t0_k"] = 0.5
    text = json.dumps(doc).replace('"t0_k": 0.5', f'"t0_k": {token}')
    p.write_text(text, encoding="utf-8")
    with pytest.raises(AerodbError, match=r"records\[0\].*t0_k.*not a finite number"):
        read_json(p)


@pytest.mark.parametrize("suffix", ["csv", "json", "toml"])
def test_non_utf8_record_file_names_the_byte_and_the_fix(tmp_path, record, suffix):
    p = tmp_path / f"r.{suffix}"
    if suffix == "toml":
        p = _toml(tmp_path, 'note = "caf\u00e9"')
    elif suffix == "csv":
        write_csv([record(note="café")], p)
    else:
        write_json([record(note="café")], p)
    good = p.read_bytes()
    bad = good.replace("é".encode(), b"\xe9")  # the same note in Latin-1
    p.write_bytes(bad)
    with pytest.raises(RecordFileError) as exc:
        {"csv": read_csv, "json": read_json, "toml": read_toml}[suffix](p)
    pos = bad.index(b"\xe9")
    msg = str(exc.value)
    assert f"byte offset {pos}" in msg and "not UTF-8" in msg and "iconv" in msg
    assert exc.value.line == bad[:pos].count(b"\n") + 1
    assert not isinstance(exc.value, UnicodeDecodeError)


def test_utf8_bom_is_accepted_by_every_record_reader(tmp_path, record):
    for write, read, name in ((write_csv, read_csv, "b.csv"), (write_json, read_json, "b.json")):
        p = tmp_path / name
        write([record()], p)
        p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
        assert read(p) == [record()]


CONTROL = "a\x1b[31mred\x07\x00b"


def test_daveml_export_of_control_characters_is_valid_xml_and_reads_back(tmp_path, record):
    """The defect: a note holding ESC made an export that then failed to ingest."""
    recs = [
        record(note=CONTROL),
        record(mach=3.0, note="\ud800\ufffe"),
        record(source=Source("cfd", program="te\x1bst", test_number="#1\x0c", citation="A\x1b, 2001")),
    ]
    p = tmp_path / "x.dml"
    history = [{"id": "abc", "committed_at": "2026-01-01", "author": "me\x1b",
                "message": "first\nforged\x1b[2J"}]
    write_daveml(recs, p, history=history)
    back = read_daveml(p)
    assert sorted(back, key=repr) == sorted(recs, key=repr)
    raw = p.read_bytes()
    assert not any(b in raw for b in (b"\x1b", b"\x00", b"\x07", b"\x0c"))
    assert b"\\x1b" in raw  # display fields show the character


def test_csv_export_refuses_control_characters_and_escapes_comments(tmp_path, record):
    with pytest.raises(ArgumentError, match=r"record 1 .*note.*U\+001B.*JSON"):
        format_csv([record(note=CONTROL)])
    # tab and newline are quoted by CSV and read back
    p = tmp_path / "ok.csv"
    write_csv([record(note="line 1\nline\t2")], p, comments=["as of abc: msg\x1b[2J"])
    assert read_csv(p) == [record(note="line 1\nline\t2")]
    assert "\x1b" not in p.read_text(encoding="utf-8")
    assert "# as of abc: msg\\x1b[2J" in p.read_text(encoding="utf-8")


def test_json_export_escapes_control_characters_and_reads_back(tmp_path, record):
    p = tmp_path / "x.json"
    note = CONTROL + "\x9b\x7f\u2028"
    write_json([record(note=note)], p)
    raw = p.read_text(encoding="utf-8")
    assert not any(c in raw for c in "\x1b\x00\x07\x9b\x7f\u2028")
    assert "\\u001b" in raw and "\\u009b" in raw
    assert read_json(p) == [record(note=note)]


SECRET = "TOP-SECRET-7f3a"


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("f.csv", f"{SECRET},other\n1,2\n"),
        ("f.toml", f'{SECRET} = "x"\n[owner]\nname = "{SECRET}"\n'),
        ("g.toml", f"{SECRET}\n"),
        ("f.json", f'{{"{SECRET}": 1}}\n'),
        ("g.json", f"{SECRET}\n"),
    ],
)
def test_a_foreign_file_is_refused_without_quoting_it(tmp_path, name, text):
    """A path gone astray (``../../../../etc/hostname``) must not leak the file's contents."""
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    reader = {"csv": read_csv, "toml": read_toml, "json": read_json}[name.split(".")[1]]
    with pytest.raises(RecordFileError) as exc:
        reader(p)
    assert SECRET not in str(exc.value) and str(p) in str(exc.value)
