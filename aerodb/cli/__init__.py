"""The ``aerodb`` command line: a thin layer over the library.

Subcommands are loaded lazily (importing the stereo pipeline or the database
driver costs time that ``aerodb --help`` should not pay).  Each entry of
:data:`COMMANDS` maps a subcommand to ``"module:attribute"`` of a
:class:`click.Command`; the parts of the package register theirs there.

Exit codes: 0 success; 1 bad data or a failed check (a regression that drifted,
a fit that did not converge, a malformed file); 2 bad usage (click's own).
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import click

from aerodb.errors import AerodbError

__all__ = ["COMMANDS", "cli", "main", "run_safely"]

COMMANDS: dict[str, str] = {
    # name: "module:attribute"   (keep sorted within each block)
    # coefficient database (aerodb.db)
    "diff": "aerodb.cli.db:diff_cmd",
    "export": "aerodb.cli.db:export_cmd",
    "ingest": "aerodb.cli.db:ingest_cmd",
    "init": "aerodb.cli.db:init_cmd",
    "log": "aerodb.cli.db:log_cmd",
    "query": "aerodb.cli.db:query_cmd",
    "regress": "aerodb.cli.db:regress_cmd",
    "revert": "aerodb.cli.db:revert_cmd",
    "tag": "aerodb.cli.db:tag_cmd",
    # the study (aerodb.workflow)
    "run": "aerodb.cli.run:run_cmd",
    # stereo pipeline (aerodb.stereo)
    "stereo": "aerodb.cli.stereo:stereo",
    # identification (aerodb.identify)
    "identify": "aerodb.cli.identify:identify_command",
}

DEFAULT_DB = "aerodb.sqlite"


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(COMMANDS))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        cmd = super().get_command(ctx, cmd_name)
        if cmd is not None or cmd_name not in COMMANDS:
            return cmd
        module_name, attr = COMMANDS[cmd_name].split(":")
        module = importlib.import_module(module_name)
        return getattr(module, attr)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--db",
    "db_url",
    envvar="AERODB_URL",
    default=DEFAULT_DB,
    show_default=True,
    help="Database: an SQLite file path or sqlite:///PATH, or postgresql://user@host/name. "
    "AERODB_URL overrides the default.",
)
@click.version_option(package_name="aerodb", message="%(prog)s %(version)s")
@click.pass_context
def cli(ctx: click.Context, db_url: str) -> None:
    """aerodb: versioned aerodynamic coefficients, the MiRo stereo pipeline, the study.

    \b
    Examples:
      aerodb run cases/drev_isl_m2            # the whole study, to reports/drev_isl_m2
      aerodb stereo calibrate cube --help     # camera calibration
      aerodb identify attitude.parquet --case cases/drev_isl_m2/case.toml
      aerodb query --coef Cmα --format table  # the database
    """
    ctx.ensure_object(dict)
    ctx.obj["db_url"] = db_url


def run_safely(func: Any, *args: Any, **kwargs: Any) -> Any:
    """Call ``func``; turn an :class:`AerodbError` into a message on stderr and exit 1."""
    try:
        return func(*args, **kwargs)
    except AerodbError as exc:
        click.echo(f"error: {exc}", err=True)
        raise SystemExit(1) from exc


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point."""
    try:
        cli.main(args=argv, prog_name="aerodb", standalone_mode=True)
    except AerodbError as exc:  # a subcommand that did not catch its own
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)


if __name__ == "__main__":  # pragma: no cover
    main()
