"""Issue 21, text inputs: a file that is not UTF-8 is a typed error naming the byte, never a
UnicodeDecodeError or a LookupError (the mutation class "wrong encoding" of the fuzzing run).

Each reader gets an intact-looking file with one Latin-1 byte (``é`` as ``\\xe9``); the
error must be an :class:`~aerodb.errors.InputFileError` (the project's error) that names
the file, the byte offset of that byte and the fix.  A ``.cihx`` also gets a damaged XML
encoding declaration.
"""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from aerodb.errors import AerodbError, InputFileError, RecordingHeaderError
from aerodb.stereo.attitude.layout import read_layout
from aerodb.stereo.calibration.calibfile import load_calibration
from aerodb.stereo.calibration.target import load_picks, load_target
from aerodb.stereo.recordings.mraw import parse_cihx, read_photron_header, write_mraw
from aerodb.workflow.studycase import load_study_case

LATIN1 = "é".encode("latin-1")


def _check(exc: InputFileError, path, pos: int) -> None:
    msg = str(exc)
    assert isinstance(exc, AerodbError) and not isinstance(exc, UnicodeDecodeError)
    assert str(path) in msg and f"byte offset {pos}" in msg and "not UTF-8" in msg
    assert exc.hint and "UTF-8" in exc.hint


@pytest.mark.parametrize(
    ("name", "text", "reader"),
    [
        ("calib.json", '{\n  "name": "caf\u00e9"\n}\n', load_calibration),
        ("layout.toml", 'name = "caf\u00e9"\n', read_layout),
        ("target.toml", 'name = "caf\u00e9"\n', load_target),
        ("picks.toml", '# caf\u00e9\n', load_picks),
    ],
)
def test_non_utf8_text_input_is_an_input_file_error(tmp_path, name, text, reader):
    p = tmp_path / name
    data = text.encode("utf-8").replace("é".encode(), LATIN1)
    p.write_bytes(data)
    with pytest.raises(InputFileError) as exc:
        reader(p)
    _check(exc.value, p, data.index(LATIN1))
    assert exc.value.line == data[: data.index(LATIN1)].count(b"\n") + 1


def test_non_utf8_case_toml_is_an_input_file_error(tmp_path):
    p = tmp_path / "case.toml"
    data = b'# a comment\nname = "caf' + LATIN1 + b'"\n'
    p.write_bytes(data)
    with pytest.raises(InputFileError) as exc:
        load_study_case(tmp_path)
    _check(exc.value, p.resolve(), data.index(LATIN1))
    assert exc.value.line == 2


@pytest.fixture
def cihx(tmp_path):
    frames = np.zeros((2, 4, 6), np.uint16)
    files = write_mraw(tmp_path / "rec", frames, fps=1000, header="cihx", comment="caf\u00e9",
                       timestamp=dt.datetime(2024, 1, 2, 3, 4, 5))
    return files.header


def test_cihx_intact_reads(cihx):
    assert read_photron_header(cihx).n_frames == 2


def test_cihx_with_a_latin1_byte_names_the_byte_offset(cihx):
    data = cihx.read_bytes()
    assert "é".encode() in data
    bad = data.replace("é".encode(), LATIN1)
    cihx.write_bytes(bad)
    with pytest.raises(RecordingHeaderError) as exc:
        read_photron_header(cihx)
    _check(exc.value, cihx, bad.index(LATIN1))


@pytest.mark.parametrize("decl", [b"UTF-\x88", b"UTF-9", b"latin-1", b""])
def test_cihx_damaged_encoding_declaration_is_a_header_error(cihx, decl):
    data = cihx.read_bytes()
    i = data.index(b"encoding=")
    q = data[i + 9 : i + 10]
    j = data.index(q, i + 10)
    bad = data[: i + 10] + decl + data[j:]
    with pytest.raises(RecordingHeaderError, match="encoding") as exc:
        parse_cihx(bad, cihx)
    assert not isinstance(exc.value, LookupError)
    assert str(cihx) in str(exc.value)


POINTS = "frame,marker,u1,v1,u2,v2\n0,1,10.5,20.5,30.5,40.5\n0,2,,,31.0,41.0\n"


def test_points_csv_intact_reads_and_a_marker_not_seen_is_nan(tmp_path):
    from aerodb.cli.stereo import _read_points_csv

    p = tmp_path / "pts.csv"
    p.write_text(POINTS, encoding="utf-8")
    frame, marker, uv1, uv2 = _read_points_csv(str(p))
    assert list(marker) == [1, 2] and np.isnan(uv1[1]).all() and uv2[1, 0] == 31.0


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (POINTS[:-3], "cut short"),  # the last number cut, no newline
        (POINTS.replace("30.5", "inf"), "finite"),
        (POINTS.replace("0,2,", "nan,2,"), "frame and marker must be given"),
        (POINTS.replace("0,2,", "0.5,2,"), "integers"),
        (POINTS.replace(",41.0", ""), "missing field"),
        (POINTS.replace("10.5", "caf\u00e9"), "not a number"),
    ],
)
def test_points_csv_damage_is_an_input_file_error_naming_the_line(tmp_path, text, match):
    from aerodb.cli.stereo import _read_points_csv

    p = tmp_path / "pts.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(InputFileError, match=match) as exc:
        _read_points_csv(str(p))
    assert "café" not in str(exc.value)  # a row is not quoted


def test_points_csv_and_recipe_not_utf8(tmp_path):
    from aerodb.cli.stereo import _read_points_csv, _recipe

    p = tmp_path / "pts.csv"
    data = POINTS.encode().replace(b"10.5", b"1\xe9")
    p.write_bytes(data)
    with pytest.raises(InputFileError) as exc:
        _read_points_csv(str(p))
    _check(exc.value, p, data.index(b"\xe9"))
    r = tmp_path / "recipe.toml"
    data = b'name = "caf' + LATIN1 + b'"\n'
    r.write_bytes(data)
    with pytest.raises(InputFileError) as exc:
        _recipe(str(r))
    _check(exc.value, r, data.index(LATIN1))
