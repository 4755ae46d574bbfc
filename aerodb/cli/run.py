"""``aerodb run CASE_DIR``: the study of a case from one command."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from aerodb.errors import AerodbError

__all__ = ["run_cmd"]


@click.command("run")
@click.argument("case_dir", type=click.Path(exists=True, path_type=Path))
@click.option("--db", "db_url", metavar="URL",
              help="Database (SQLite path or postgresql:// URL); the same as aerodb --db URL "
                   "[default: $AERODB_URL or ./aerodb.sqlite].")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Report folder (default reports/<case name>).")
@click.option("--workers", type=click.IntRange(1, None),
              help="Processes for frame-by-frame work (default: the CPU count).")
@click.option("--author", help="Commit author (default $AERODB_AUTHOR or the login name).")
@click.option("--json", "as_json", is_flag=True, help="Print the run summary as JSON.")
@click.pass_context
def run_cmd(ctx: click.Context, case_dir: Path, db_url: str | None, out_dir: Path | None,
            workers: int | None, author: str | None, as_json: bool) -> None:
    """Run the whole study of a case: CFD, MiRo tests, database commit, regression, report.

    Reads CASE_DIR/case.toml; integrates every CFD configuration and angle
    (CX0, CNα, Cmα, the cavity comparison), renders (synthetic recipes only),
    tracks and identifies every MiRo test (Cmα, Cmq), stores all results as one
    database commit (none when nothing changed), checks them against the case's
    reference tables and writes the report (HTML, PNG/SVG, Markdown).  Steps
    whose inputs are unchanged are taken from the cache.  Exit code 1 when a
    consistency, closure or drift check fails or an input is broken (the
    database is then untouched); validations against independent data are
    reported, never a failure.

    \b
    Example:
      aerodb run cases/drev_isl_m2
      aerodb run cases/basic_finner --db postgresql://me@dbhost/aero --json
    """
    from aerodb.workflow.run import run_study

    db_url = db_url or ctx.obj["db_url"]
    try:
        result = run_study(case_dir, db_url=db_url, out_dir=out_dir, workers=workers,
                           author=author, progress=lambda msg: click.echo(f"· {msg}", err=True))
    except AerodbError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)
    if as_json:
        click.echo(json.dumps(result.to_dict(), indent=2, default=str))
    else:
        head = result.ingest.head
        click.echo(f"commit {head.id if head else '-'}"
                   + (" (new)" if result.ingest.created else " (no change: no new commit)"))
        for r in result.regressions:
            if r.gates:  # consistency, closure, drift: a failure fails the run
                verdict = "PASS" if r.passed else "FAIL"
            else:  # validation: reported, never a failure of the run
                verdict = "all inside U" if r.passed else "reported: not all inside U"
            click.echo(f"{r.kind} {Path(r.reference).name}: {verdict} ({r.n_compared} "
                       f"compared, {r.n_failed} {'outside' if not r.gates else 'failed'})")
        click.echo(f"report {result.report['html']}")
        for step, sec in result.timings.items():
            click.echo(f"  {step:<22} {sec:7.2f} s")
    if not result.passed:
        sys.exit(1)
