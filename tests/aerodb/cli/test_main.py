"""The ``aerodb`` group: its lazy subcommands and a ``--help`` that imports nothing heavy."""

from __future__ import annotations

import json
import subprocess
import sys

import click
import pytest

from aerodb.cli import COMMANDS, cli


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_entry_resolves_to_a_command_with_help(name):
    ctx = click.Context(cli)
    cmd = cli.get_command(ctx, name)
    assert isinstance(cmd, click.Command)
    assert COMMANDS[name][1] and cmd.help  # both the stored line and the command's own


def test_help_imports_no_subcommand_and_no_numerics():
    """`aerodb --help` lists every command without importing one (issue 19: under 0.3 s)."""
    code = (
        "import sys, json\n"
        "from aerodb.cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "mods = [m for m in ('numpy', 'scipy', 'pandas', 'matplotlib', 'pyvista', 'aerodb.cli.db',"
        " 'aerodb.cli.stereo', 'aerodb.cli.identify', 'aerodb.cli.run') if m in sys.modules]\n"
        "print(json.dumps(mods))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = out.stdout.strip().splitlines()
    assert json.loads(lines[-1]) == []
    assert all(name in out.stdout for name in COMMANDS)


def test_db_is_taken_where_users_put_it(tmp_path):
    """`aerodb log --db X` is `aerodb --db X log` (issue 19); `run` keeps its own --db."""
    from click.testing import CliRunner

    from aerodb.cli import hoist_group_options

    assert hoist_group_options(["log", "--db", "x.sqlite", "-n", "2"], {"run"}) == [
        "--db", "x.sqlite", "log", "-n", "2"]
    assert hoist_group_options(["query", "--db=y"], {"run"}) == ["--db=y", "query"]
    assert hoist_group_options(["run", "case", "--db", "z"], {"run"}) == ["run", "case", "--db", "z"]
    assert hoist_group_options(["tag", "--", "--db"], {"run"}) == ["tag", "--", "--db"]
    db = tmp_path / "here.sqlite"
    res = CliRunner().invoke(cli, ["init", "--db", str(db)])
    assert res.exit_code == 0, res.output
    assert db.is_file()
    res = CliRunner().invoke(cli, ["log", "--db", str(db), "--json"])
    assert res.exit_code == 0, res.output
