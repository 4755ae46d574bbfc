"""The aerodb database subcommands, end to end through click, on both back ends."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.db.schema import LATEST_VERSION

REPO = Path(__file__).resolve().parents[3]
TABLE1 = str(REPO / "cases/drev_isl_m2/reference/table1.toml")
TABLE2 = str(REPO / "cases/drev_isl_m2/reference/table2.toml")
TABLE9 = str(REPO / "cases/basic_finner/reference/table9.toml")
TABLE8 = str(REPO / "cases/basic_finner/reference/table8.csv")


@pytest.fixture
def run(db_url):
    runner = CliRunner()

    def invoke(*args: str, code: int = 0):
        res = runner.invoke(cli, ["--db", db_url, *args], catch_exceptions=False)
        assert res.exit_code == code, (args, res.output, res.stderr)
        return res

    return invoke


def test_full_cycle(run, tmp_path):
    assert f"schema v{LATEST_VERSION}" in run("init").output
    assert f"schema v{LATEST_VERSION}" in run("init").output  # safe to repeat
    out = run("ingest", TABLE1, TABLE2, "-m", "Paper Tables 1 and 2", "--author", "lm").output
    assert out.startswith("committed ") and "16 added" in out
    assert "nothing to commit: all 16 values" in run("ingest", TABLE1, TABLE2, "-m", "again").output
    run("ingest", TABLE9, TABLE8, "-m", "Basic Finner")
    log = run("log").output.splitlines()
    assert len(log) == 2 and log[0].endswith("+132 -0 Basic Finner") and " lm " in log[1]
    first = log[1].split()[0]
    run("tag", "paper-v1", first, "-m", "as published")
    assert "paper-v1 ->" in run("tag").output
    assert "(paper-v1)" in run("log").output
    # query: table, csv, json, as of the tag
    out = run(
        "query",
        "--coef",
        "Cmα",
        "--config",
        "DREV-ISL",
        "--source",
        "wind_tunnel",
        "--variant",
        "cavity",
    ).output
    lines = out.splitlines()
    assert len(lines) == 4 and lines[0].split()[:3] == ["coefficient", "value", "unit"]
    assert [ln.split()[1] for ln in lines[1:]] == ["-4.52", "-4.55", "-4.45"]
    doc = json.loads(run("query", "--as-of", "paper-v1", "--json").output)
    assert len(doc["records"]) == 16
    csv_text = run(
        "query", "--coef", "CX0", "--mach-min", "1", "--mach-max", "1.1", "--format", "csv"
    ).output
    assert csv_text.splitlines()[0].startswith("model,variant,") and len(csv_text.splitlines()) == 4
    assert "no values match" in run("query", "--config", "nothing").output
    # diff between the tag and HEAD
    out = run("diff", "paper-v1", "HEAD").output
    assert out.splitlines()[0].endswith(": 132 added, 0 removed, 0 changed")
    d = json.loads(run("diff", "paper-v1", "HEAD", "--coef", "CX0", "--json").output)
    assert d["added"] == 33 and {c["change"] for c in d["changes"]} == {"added"}
    run("diff", "paper-v1", "HEAD", "--exit-code", code=1)
    run("diff", "HEAD", "HEAD", "--exit-code")
    # export and revert
    out_file = tmp_path / "all.dml"
    # one table per source and coefficient: 100 Table VIII shots' values, 4 Table IX Mach
    # series, 9 + 7 values of Tables 1 and 2 (each its own source/coefficient)
    assert (
        "148 values in 120 tables"
        in run("export", "--format", "daveml", "--out", str(out_file)).output
    )
    rev = run("revert", "HEAD", "-m", "drop the Basic Finner again").output
    assert rev.startswith("committed ") and "-132" in rev
    assert len(json.loads(run("query", "--json").output)["records"]) == 16
    assert "nothing to commit" not in run("ingest", str(out_file), "-m", "back from DAVE-ML").output
    # the DAVE-ML file brought back exactly the state before the revert
    d = json.loads(run("diff", "HEAD~2", "HEAD", "--json").output)
    assert (d["added"], d["removed"], d["changed"]) == (0, 0, 0)


DRIFT = """
[table]
title = "frozen baseline of the prediction"
[defaults]
model = "Basic Finner"
mach = 2.375
source_kind = "cfd"
ref_area_m2 = 0.0007068583470577034
grade = "computed"
[[value]]
coefficient = "CX0"
value = 0.50
unit = "1"
[regress]
kind = "drift"
match = ["coefficient", "model", "mach"]
[regress.select]
source_kind = "cfd"
[regress.tolerance]
default = { abs = 0.01 }
"""


def test_regress_exit_codes(run, tmp_path):
    """Exit 1 for a check that checks nothing and for a drift beyond its tolerance; a
    validation's outcome is reported with exit 0, inside U or not (README)."""
    run("init")
    run("ingest", TABLE9, "-m", "reference")
    res = run("regress", TABLE9, code=1)  # nothing to compare: the reference is not its own check
    assert "nothing was compared" in res.output and "0 pass, 0 fail, 32 missing" in res.output
    pred = tmp_path / "cfd.csv"
    pred.write_text(
        "model,mach,source_kind,program,coefficient,value,unit,ref_area_m2,grade\n"
        "Basic Finner,2.375,cfd,rhoCentralFoam,CX0,0.484,1,0.0007068583470577034,computed\n"
    )
    run("ingest", str(pred), "-m", "prediction")
    out = run("regress", TABLE9).output  # Δ = 0 against the printed 0.484
    assert "1 pass, 0 fail, 31 missing" in out
    doc = json.loads(run("regress", TABLE9, "--json").output)
    assert [c["status"] for c in doc["comparisons"]].count("pass") == 1
    pred.write_text(pred.read_text().replace(",0.484,", ",0.70,"))
    run("ingest", str(pred), "-m", "worse prediction")
    out = run("regress", TABLE9).output  # outside U: reported, not a failure of the command
    assert "0 pass, 1 fail" in out and "VALIDATION REPORTED" in out
    run("regress", TABLE9, "--as-of", "HEAD~1")
    drift = tmp_path / "baseline.toml"
    drift.write_text(DRIFT)
    assert "FAIL" in run("regress", str(drift), code=1).output  # 0.70 drifted from 0.50
    run("regress", str(drift), "--as-of", "HEAD~1", code=1)  # 0.484: 0.016 > 0.01 too
    drift.write_text(DRIFT.replace("abs = 0.01", "abs = 0.02"))
    run("regress", str(drift), "--as-of", "HEAD~1")  # 0.016 <= 0.02: passes, exit 0


def test_errors_are_messages_with_exit_1(run, tmp_path, db_url):
    res = run("log", code=1)
    assert "not initialised" in res.stderr or "no database at" in res.stderr
    run("init")
    bad = tmp_path / "bad.csv"
    bad.write_text("model,mach,source_kind,coefficient,value\nM,2,cfd,CXX,1\n")
    res = run("ingest", str(bad), "-m", "bad", code=1)
    assert "bad.csv, line 2" in res.stderr and "unknown coefficient 'CXX'" in res.stderr
    res = run("ingest", str(tmp_path / "none.csv"), "-m", "x", code=1)
    assert "no such file" in res.stderr
    res = run("ingest", str(tmp_path / "x.xlsx"), "-m", "x", code=1)
    res = run("diff", "HEAD", "nope", code=1)
    assert "no commits yet" in res.stderr
    run("ingest", TABLE1, "-m", "t1")
    res = run("tag", "v1")
    res = run("tag", "v1", code=1)
    assert "already exists" in res.stderr
    assert "unknown reference 'nope'" in run("query", "--as-of", "nope", code=1).stderr
    assert "unknown coefficient" in run("query", "--coef", "Cxx", code=1).stderr
    run("revert", "HEAD", code=2)  # -m is required: bad usage
    run("ingest", TABLE1, code=2)
    run("export", "--format", "xls", "--out", "x", code=2)


def test_help_has_examples():
    runner = CliRunner()
    for cmd in ("init", "ingest", "query", "log", "diff", "tag", "revert", "export", "regress"):
        res = runner.invoke(cli, [cmd, "--help"])
        assert res.exit_code == 0 and "Example" in res.output, cmd


@pytest.mark.parametrize(
    "command", ["init", "ingest", "query", "log", "diff", "tag", "revert", "export", "regress"]
)
def test_help_examples_keep_their_lines(command):
    # click keeps a paragraph's lines only after a real \x08 marker, not a literal "\b"
    out = CliRunner().invoke(cli, [command, "--help"]).output
    assert "\\b" not in out
    if "Example" in out:
        example = out.split("Example", 1)[1].splitlines()[1]
        assert example.strip().startswith(("aerodb", "cfd-postproc"))
