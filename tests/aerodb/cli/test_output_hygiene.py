"""Issue 21, output hygiene of the command line and the report: a commit message, tag,
author or note that holds a newline or a terminal escape cannot forge a line of ``aerodb
log`` or act on a terminal or a page (the mutation class "control characters in text").
"""

from __future__ import annotations

import csv
import json

import pandas as pd
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.db.io.csv_records import write_csv
from aerodb.db.io.json_records import read_json, write_json
from aerodb.report.document import Report

from ..db.conftest import make_record

FORGED = "real message\nabc1234 2026-01-01 admin +999 -0 forged line\x1b[2J\x1b]0;title\x07"


@pytest.fixture
def run(db_url):
    runner = CliRunner()

    def invoke(*args: str, code: int = 0):
        res = runner.invoke(cli, ["--db", db_url, *args], catch_exceptions=False)
        assert res.exit_code == code, (args, res.output)
        return res

    return invoke


@pytest.fixture
def records_csv(tmp_path):
    p = tmp_path / "r.csv"
    write_csv([make_record(note="fine")], p)
    return p


def test_log_shows_the_first_line_of_a_message_with_controls_escaped(run, records_csv):
    run("init")
    run("ingest", str(records_csv), "-m", FORGED, "--author", "me\x1b[31m")
    out = run("log").output
    lines = out.splitlines()
    assert len(lines) == 1, out  # the newline did not make a second commit line
    assert lines[0].endswith("real message …")
    assert "\x1b" not in out and "forged" not in out
    assert "me\\x1b[31m" in lines[0]
    # the full message is still there, exact, for who asks for it as JSON
    (doc,) = json.loads(run("log", "--json").output)
    assert doc["message"] == FORGED


def test_tag_list_escapes_the_tag_message(run, records_csv):
    run("init")
    run("ingest", str(records_csv), "-m", "one")
    run("tag", "v1", "-m", "as published\nv2 -> 0000000 forged")
    out = run("tag").output
    assert len(out.splitlines()) == 1 and "forged" not in out


def test_query_table_escapes_a_note(run, tmp_path):
    p = tmp_path / "n.json"
    write_json([make_record(note="a\x1b[31mred")], p)
    run("init")
    run("ingest", str(p), "-m", "note with ESC")
    out = run("query").output
    assert "\x1b" not in out
    out = run("query", "--format", "json").output
    assert "\x1b" not in out and json.loads(out)["records"][0]["note"] == "a\x1b[31mred"


def test_export_csv_of_a_note_with_esc_is_refused_and_json_works(run, tmp_path):
    p = tmp_path / "n.json"
    write_json([make_record(note="a\x1bb")], p)
    run("init")
    run("ingest", str(p), "-m", "note with ESC")
    res = run("export", "--format", "csv", "--out", str(tmp_path / "o.csv"), code=1)
    assert "control character" in res.output and "JSON" in res.output
    run("export", "--format", "json", "--out", str(tmp_path / "o.json"))
    assert [r.note for r in read_json(tmp_path / "o.json")] == ["a\x1bb"]
    run("export", "--format", "daveml", "--out", str(tmp_path / "o.dml"))
    assert b"\x1b" not in (tmp_path / "o.dml").read_bytes()
    run("ingest", str(tmp_path / "o.dml"), "-m", "round trip")  # the backup ingests


def test_report_escapes_control_characters_in_html_and_markdown(tmp_path):
    rep = Report("title\x1b[2J")
    rep.heading("head\x00ing")
    rep.paragraph("para\x1b]0;x\x07graph <b>")
    rep.table(pd.DataFrame({"note\x1b": ["a\x1bb", "c\x9bd"]}), "cap\x1b")
    paths = rep.write(tmp_path / "r")
    for key in ("html", "markdown"):
        text = paths[key].read_text(encoding="utf-8")
        assert not any(c in text for c in "\x1b\x00\x07\x9b"), key
        assert "\\x1b" in text
    assert "&lt;b&gt;" in paths["html"].read_text(encoding="utf-8")


def test_csv_comment_lines_cannot_be_forged(tmp_path):
    p = tmp_path / "c.csv"
    write_csv([make_record()], p, comments=[FORGED])
    rows = list(csv.reader(p.read_text(encoding="utf-8").splitlines()))
    assert "\x1b" not in p.read_text(encoding="utf-8")
    assert all(r[0].startswith("#") for r in rows[:2])
