"""The effect of the ``aerodb run`` options no other test exercises (issue 22).

The synthetic CFD case of tests/cfd_postproc/synthetic.py (closed-form loads,
no solver).  tests/test_cli_options.py names the test of each option.
"""

from __future__ import annotations

import json
import textwrap

from click.testing import CliRunner

from aerodb.cli import cli
from tests.cfd_postproc.synthetic import write_synthetic_case

MIRO = """
[miro]
variant = "reference"

[[miro.tests]]
name = "#2"
markers = "secchi"
[miro.tests.synthetic]
frequency_hz = 29.86
damping_per_s = -11.09
duration_s = 0.14
fps = 1000.0
markers = "secchi"
seed = 5
"""


def test_run_author_is_the_commit_author(tmp_path):
    (tmp_path / "case").mkdir()
    case = write_synthetic_case(tmp_path / "case")
    db = str(tmp_path / "db.sqlite")
    res = CliRunner().invoke(cli, ["run", str(case), "--db", db, "--out", str(tmp_path / "rep"),
                                   "--author", "Ada Lovelace", "--json"])
    assert res.exit_code == 0, res.output
    log = CliRunner().invoke(cli, ["--db", db, "log", "--json"])
    commits = json.loads(log.output)
    assert [c["author"] for c in commits] == ["Ada Lovelace"]
    # --json: one summary document naming that commit and the report written to --out
    summary = json.loads(res.stdout)
    text = json.dumps(summary)
    assert commits[0]["id"] in text
    assert str(tmp_path / "rep") in text and any((tmp_path / "rep").iterdir())


def test_run_workers_reach_the_miro_step(tmp_path, monkeypatch):
    """--workers N is the process count the MiRo step (rendering, tracking) is given; without
    it the step gets None (its executor's default: the CPU count).  The MiRo step is replaced
    by a spy: rendering takes tens of seconds and is tested in tests/aerodb/workflow."""
    import aerodb.workflow.miro as miro

    (tmp_path / "case").mkdir()
    case = write_synthetic_case(tmp_path / "case", extra=textwrap.dedent(MIRO))
    text = (case / "case.toml").read_text().replace("[model]\n", "[model]\niy_kg_m2 = 9.3e-4\n", 1)
    (case / "case.toml").write_text(text)
    seen = []

    def spy(case, *, workers=None, **kw):
        seen.append(workers)

    monkeypatch.setattr(miro, "run_miro", spy)
    for extra, want in ((["--workers", "3"], 3), ([], None)):
        res = CliRunner().invoke(cli, ["run", str(case), "--db", str(tmp_path / "db.sqlite"),
                                       "--out", str(tmp_path / "rep"), *extra])
        assert res.exit_code == 0, res.output
        assert seen[-1] == want
    assert len(seen) == 2
    res = CliRunner().invoke(cli, ["run", str(case), "--workers", "0"])
    assert res.exit_code == 2  # at least one process
