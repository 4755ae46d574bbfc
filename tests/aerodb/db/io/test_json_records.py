"""The aerodb.records JSON format."""

from __future__ import annotations

import json

import pytest

from aerodb.db.io.json_records import FORMAT, read_json, write_json
from aerodb.errors import IngestError, RecordFileError


def test_round_trip_is_exact(tmp_path, record, provenance):
    recs = [record("Cmα", -4.55, alpha_deg=2.0, provenance=provenance), record("CX0", 0.511)]
    p = tmp_path / "r.json"
    assert (
        write_json(
            recs, p, meta={"as_of": {"commit": "abc"}}, extra=[{"db_key": "1"}, {"db_key": "2"}]
        )
        == 2
    )
    doc = json.loads(p.read_text())
    assert doc["format"] == FORMAT and doc["as_of"] == {"commit": "abc"}
    assert doc["records"][0]["parameters"] == {"window_s": [0.02, 0.4]}
    assert read_json(p) == recs


@pytest.mark.parametrize(
    ("text", "exc", "match"),
    [
        (
            '{"format": "aerodb.records",\n "records": [}',
            RecordFileError,
            r"r.json, line 2: invalid JSON",
        ),
        ('{"tests": []}', RecordFileError, r"not an aerodb.records document"),
        (
            '{"format": "aerodb.records", "format_version": 2, "records": []}',
            RecordFileError,
            "format_version 2",
        ),
        (
            '{"format": "aerodb.records", "format_version": 1, "records": [1]}',
            RecordFileError,
            r"records\[0\] is not an object",
        ),
        (
            '{"format": "aerodb.records", "format_version": 1, "records": [{"model": "M"}]}',
            IngestError,
            r"r.json, records\[0\]: mach: missing",
        ),
    ],
)
def test_errors(tmp_path, text, exc, match):
    p = tmp_path / "r.json"
    p.write_text(text)
    with pytest.raises(exc, match=match):
        read_json(p)
