"""One name per quantity across the command lines (README "Command-line names")."""

from __future__ import annotations

import click

from aerodb.cli import COMMANDS, cli
from cfd_postproc.cli import cli as cfd_cli

CANONICAL = {"d": "--ref-length", "d_m": "--ref-length", "area": "--ref-area",
             "ref_length": "--ref-length", "ref_area": "--ref-area"}
"""Parameter name of a reference length or area → the option name users type."""


def _commands(group: click.Group, ctx: click.Context, prefix: str = ""):
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, click.Context(cmd, parent=ctx), f"{prefix}{name} ")
        elif cmd is not None:
            yield f"{prefix}{name}", cmd


def _all():
    yield from _commands(cli, click.Context(cli), "aerodb ")
    yield from _commands(cfd_cli, click.Context(cfd_cli), "cfd-postproc ")


def test_reference_quantities_have_one_name_everywhere():
    wrong = []
    for where, cmd in _all():
        for p in cmd.params:
            if isinstance(p, click.Option) and p.name in CANONICAL:
                if p.opts[0] != CANONICAL[p.name]:
                    wrong.append(f"{where}: {p.opts[0]} (use {CANONICAL[p.name]})")
    assert wrong == []


def test_every_aerodb_command_is_walked():
    walked = {w.split()[1] for w, _ in _commands(cli, click.Context(cli), "aerodb ")}
    assert walked == set(COMMANDS)
