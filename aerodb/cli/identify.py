"""``aerodb identify``: Cmα and Cmq (+Cmα̇) from attitude tables, on the command line."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import click

from aerodb.errors import AerodbError, ConfigError
from aerodb.identify.attitude_io import read_attitude_record
from aerodb.identify.case_io import read_miro_case
from aerodb.identify.coefficients import CM_Q_MEANING, ModelReference
from aerodb.identify.multi import joint_fit, pool
from aerodb.identify.reduction import MODELS, identify
from cfd_postproc.errors import CfdPostprocError
from cfd_postproc.flow import FreeStream

__all__ = ["identify_command"]

_FLOW_OPTS = ("mach", "p_inf", "t_inf", "d", "iy")


def _conditions(
    case: str | None,
    opts: dict[str, float | None],
    area: float | None,
) -> tuple[FreeStream, ModelReference]:
    given = [k for k in _FLOW_OPTS if opts[k] is not None]
    if case is not None:
        if given or area is not None:
            flags = ", ".join("--" + k.replace("_", "-") for k in given)
            raise click.UsageError(f"give either --case or the conditions, not both ({flags})")
        return read_miro_case(case)
    missing = [k for k in _FLOW_OPTS if opts[k] is None]
    if missing:
        flags = ", ".join("--" + k.replace("_", "-") for k in missing)
        raise click.UsageError(f"give --case case.toml, or all of the conditions (missing {flags})")
    vals = {k: float(v) for k, v in opts.items() if v is not None}
    try:
        flow = FreeStream.from_static(vals["mach"], vals["p_inf"], vals["t_inf"])
    except CfdPostprocError as exc:
        raise ConfigError(str(exc)) from exc
    return flow, ModelReference(vals["d"], vals["iy"], area)


def _fmt(e: Any, digits: int) -> str:
    if e is None or e.value is None or not math.isfinite(e.value):
        return "-"
    half = 0.5 * (e.ci95[1] - e.ci95[0])  # the 95 % half-width (Student t when pooled)
    return f"{e.value:.{digits}f} ± {half:.{digits}f}"


def _text_table(results: list, pooled: dict, joint: Any) -> str:
    head = f"{'test':<20} {'f [Hz]':>18} {'A [1/s]':>18} {'Cmα':>18} {'Cmq+Cmα̇':>18}"
    lines = [head, "-" * len(head)]

    def line(label: str, est: dict) -> str:
        return (
            f"{label:<20} {_fmt(est.get('frequency_hz'), 3):>18} "
            f"{_fmt(est.get('A_per_s'), 3):>18} {_fmt(est.get('cm_alpha'), 4):>18} "
            f"{_fmt(est.get('cm_q'), 2):>18}"
        )

    for r in results:
        lines.append(line(r.label, r.estimates))
        extra = (
            f"{'':<20} paper's way: FFT {r.fft_frequency_hz:.3f} Hz -> Cmα "
            f"{r.cm_alpha_fft:.4f}; log decrement A {r.logdec_a_per_s:.3f} 1/s; window "
            f"{r.provenance.window['t_start_s']:.4f}–{r.provenance.window['t_end_s']:.4f} s "
            f"({r.provenance.window['method']})"
        )
        lines.append(extra)
        if r.provenance.n_skipped:
            lines.append(
                f"{'':<20} skipped {r.provenance.n_skipped} NaN rows in "
                f"{r.provenance.n_gaps} gap(s)"
            )
        pl = r.planarity
        if pl is not None:
            if pl.get("is_planar") is None:
                lines.append(f"{'':<20} planarity: {pl.get('note')}")
            else:
                verdict = "adequate" if pl["planar_fit_adequate"] else "INADEQUATE"
                lines.append(
                    f"{'':<20} motion {'planar' if pl['is_planar'] else 'NON-PLANAR'} "
                    f"(nonplanarity {pl['max_nonplanarity']:.3f}); planar fit {verdict}"
                )
    if len(results) > 1:
        lines.append(line("pooled (mean)", pooled))
        if joint is not None:
            lines.append(line("joint fit", joint.estimates))
            lines.extend(f"  note: {n}" for n in joint.notes)
    lines.append(
        "± is the 95 % interval: per test and joint from the covariance corrected for coloured "
        "residuals, pooled from the between-test scatter (Student t)"
    )
    lines.append("Cmq+Cmα̇ is " + CM_Q_MEANING)
    return "\n".join(lines)


@click.command(
    "identify",
    context_settings={"help_option_names": ["-h", "--help"]},
)
@click.argument("attitude", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "--case",
    "case",
    type=click.Path(dir_okay=False),
    help="case.toml with [model] d_m, iy_kg_m2 (area_m2) and the free stream: "
    "[miro] flow when the case has one, else [flow].",
)
@click.option("--mach", type=float, help="Free-stream Mach number.")
@click.option("--p-inf", "p_inf", type=float, help="Free-stream static pressure [Pa].")
@click.option("--t-inf", "t_inf", type=float, help="Free-stream static temperature [K].")
@click.option("--ref-length", "--d", "d", type=float,
              help="Reference length, calibre d [m] (--d: the former name).")
@click.option("--iy", "iy", type=float, help="Transverse inertia about the pivot Iy [kg m²].")
@click.option("--ref-area", "--area", "area", type=float,
              help="Reference area S [m²] (default πd²/4; --area: the former name).")
@click.option(
    "--t-start",
    "t_start",
    type=float,
    help="Start of the fit window [s] (default: the largest swing, after the perturbation).",
)
@click.option(
    "--t-end",
    "t_end",
    type=float,
    help="End of the fit window [s] (default: where the envelope sinks into the noise).",
)
@click.option(
    "--model",
    type=click.Choice(MODELS),
    default="planar",
    show_default=True,
    help="planar: damped sine (Eq 12) on alpha; epicyclic: two arms on beta + i alpha.",
)
@click.option("--exact", is_flag=True, help="Cmα from ω0² = B² + A² instead of the paper's B².")
@click.option(
    "--bootstrap",
    "n_boot",
    type=click.IntRange(min=0),
    default=1000,
    show_default=True,
    help="Block-bootstrap resamples (0: none).",
)
@click.option(
    "--bootstrap-kind",
    "boot_kind",
    type=click.Choice(("block", "sieve")),
    default="block",
    show_default=True,
    help="Resample the residuals in moving blocks, or by their AR model (sieve).",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Bootstrap seed.")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False),
    help="Write the pitch angle and fitted damped sine (Fig 21) to this PNG/SVG.",
)
def identify_command(
    attitude: tuple[str, ...],
    case: str | None,
    mach: float | None,
    p_inf: float | None,
    t_inf: float | None,
    d: float | None,
    iy: float | None,
    area: float | None,
    t_start: float | None,
    t_end: float | None,
    model: str,
    exact: bool,
    n_boot: int,
    boot_kind: str,
    seed: int,
    as_json: bool,
    plot_path: str | None,
) -> None:
    """Identify Cmα and Cmq+Cmα̇ from free-oscillation attitude tables.

    Each ATTITUDE table (CSV or Parquet) needs t_s and alpha_deg (beta_deg
    optional, used for the planarity check and the epicyclic model).  The
    damped sine α = α_max·e^{At}·sin(Bt + φ0) + α0 (paper Eq 12) is fitted by
    least squares; Cmq+Cmα̇ = 4·Iy·A/(ρSVd²) (Eq 13, ballistic qd/V) and
    Cmα = −2·Iy·B²/(ρSV²d) (Eq 14).  Intervals are 95 %, corrected for
    coloured residuals; a block bootstrap is given beside them.  With several
    tables: per test, the pooled mean and a joint fit with shared Cmα, Cmq.

    \b
    Example:
      aerodb identify test2.parquet test3.parquet --mach 2 --p-inf 51122 \\
          --t-inf 166.7 --ref-length 0.040 --iy 9.3e-4 --plot fit.png
      aerodb identify attitude.csv --case cases/drev_isl_m2/case.toml --json
    """  # noqa: D301 (click's \b keeps the example's lines)
    from aerodb.cli import run_safely
    from aerodb.stereo.attitude.plots import FIGURE_FORMATS

    if plot_path and not plot_path.lower().endswith(FIGURE_FORMATS):
        raise click.BadParameter(
            f"{plot_path}: use one of {', '.join(FIGURE_FORMATS)}", param_hint="--plot"
        )
    flow, ref = run_safely(
        _conditions, case, {"mach": mach, "p_inf": p_inf, "t_inf": t_inf, "d": d, "iy": iy}, area
    )

    def work() -> tuple[list, list]:
        records, results = [], []
        show = not as_json and sys.stderr.isatty()
        with click.progressbar(
            attitude, label="identifying", file=sys.stderr, hidden=not show
        ) as files:
            for path in files:
                rec = read_attitude_record(path)
                records.append(rec)
                results.append(
                    identify(
                        rec,
                        flow,
                        ref,
                        model=model,
                        t_start_s=t_start,
                        t_end_s=t_end,
                        exact=exact,
                        n_bootstrap=n_boot,
                        bootstrap_kind=boot_kind,
                        seed=seed,
                    )
                )
        return records, results

    records, results = run_safely(work)
    pooled = pool(results)
    joint = None
    if len(results) > 1:
        try:
            joint = joint_fit(results, exact=exact)
        except AerodbError as exc:
            click.echo(f"warning: joint fit not possible: {exc}", err=True)
    if plot_path:
        from aerodb.identify.plot import plot_fits

        run_safely(plot_fits, results, records, plot_path)
    if as_json:
        doc = {
            "tests": [r.to_dict() for r in results],
            "pooled": {q: p.to_dict() for q, p in pooled.items()},
            "joint": None if joint is None else joint.to_dict(),
        }
        click.echo(json.dumps(doc, indent=2, ensure_ascii=False))
    else:
        click.echo(_text_table(results, pooled, joint))
        if plot_path:
            click.echo(f"figure: {plot_path}")
