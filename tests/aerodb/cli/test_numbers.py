"""Issue 21, command-line numbers: ``nan``, ``inf``, overflow and out-of-range values are a
one-line usage error, exit 2, before anything is read (the mutation class "NaN, inf and
1e308 tokens" applied to the command line).

Every float option of ``aerodb`` is an :class:`aerodb.cli._types.FiniteFloat`; click's
FloatRange let ``nan`` through.
"""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.cli._types import FRAME_RATE, FiniteFloat, finite_vector

BAD = ["nan", "NaN", "inf", "-inf", "1e400", "abc", ""]


def _usage_error(args: list[str], option: str) -> str:
    res = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert res.exit_code == 2, res.output
    errors = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and option in errors[0], res.output
    assert "Traceback" not in res.output
    return errors[0]


def _db(tmp_path) -> list[str]:
    return ["--db", str(tmp_path / "never-made.sqlite")]


@pytest.mark.parametrize("value", BAD + ["-1", "51"])
@pytest.mark.parametrize("option", ["--mach-min", "--mach-max"])
@pytest.mark.parametrize("command", [["query"], ["export", "--format", "csv", "--out", "x.csv"],
                                     ["diff", "HEAD~1", "HEAD"], ["compare", "Cmα"]])
def test_db_filters_refuse_nan_and_impossible_mach(tmp_path, command, option, value):
    _usage_error([*_db(tmp_path), *command, option, value], option)
    assert not (tmp_path / "never-made.sqlite").exists()


@pytest.mark.parametrize("value", [*BAD, "-0.1"])
@pytest.mark.parametrize("option", ["--atol", "--rtol"])
def test_diff_tolerances_refuse_nan_and_negative(tmp_path, option, value):
    _usage_error([*_db(tmp_path), "diff", "a", "b", option, value], option)


@pytest.mark.parametrize("value", [*BAD, "105"])  # 105: millimetres given for metres
def test_ingest_cg_x_refuses_nan_and_a_value_in_mm(tmp_path, value):
    f = tmp_path / "r.json"
    f.write_text("{}", encoding="utf-8")
    msg = _usage_error([*_db(tmp_path), "ingest", str(f), "--model", "M", "--cg-x", value],
                       "--cg-x")
    if value == "105":
        assert "outside -100 <= x <= 100 m" in msg


@pytest.mark.parametrize("value", [*BAD, "0", "10"])
def test_calibrate_board_square_refuses_nan_zero_and_mm(value):
    _usage_error(["stereo", "calibrate", "board", "--square", value], "--square")


@pytest.mark.parametrize(
    ("option", "value"),
    [*[("--fps", v) for v in [*BAD, "0", "0.03", "5", "2e6"]],
     *[("--marker-radius-px", v) for v in [*BAD, "0", "-3"]],
     *[("--max-view-angle", v) for v in [*BAD, "0", "90"]],
     ("--flow", "nan,0,0"), ("--up", "0,inf,1"), ("--flow", "1,0")],
)
def test_track_numbers_are_checked_before_anything_is_read(tmp_path, option, value):
    args = ["stereo", "track", option, value]
    if option in ("--flow", "--up"):  # checked after the required options: give them
        for name in ("calib.json", "layout.toml"):
            (tmp_path / name).write_text("not read\n", encoding="utf-8")
        other = "--up" if option == "--flow" else "--flow"
        args += [other, "0,0,1", "--calib", str(tmp_path / "calib.json"),
                 "--layout", str(tmp_path / "layout.toml"), "--cam1", "a", "--cam2", "b",
                 "--out", str(tmp_path / "o.parquet")]
    msg = _usage_error(args, option)
    if option == "--fps" and value in ("0.03", "5", "2e6"):
        assert "10 <= x <= 1e+06 Hz" in msg  # a frame rate in another unit says so


def test_finite_float_accepts_what_it_should():
    t = FiniteFloat(0, 1, lo_open=True, unit="m")
    assert t.convert("0.5", None, None) == 0.5
    assert t.convert("1", None, None) == 1.0
    assert t.convert(0.25, None, None) == 0.25
    with pytest.raises(click.BadParameter, match=r"outside 0 < x <= 1 m"):
        t.convert("0", None, None)
    assert FRAME_RATE.convert("1000", None, None) == 1000.0
    assert FiniteFloat().convert("-1e300", None, None) == -1e300
    assert FiniteFloat().describe() == "a finite number"
    assert finite_vector("1, 0,0", "--flow") == (1.0, 0.0, 0.0)
    assert finite_vector(None, "--flow") is None
    with pytest.raises(click.BadParameter, match="must be finite"):
        finite_vector("nan,0,0", "--flow")


def test_no_aerodb_command_takes_a_bare_float():
    """Every float option of every aerodb command is a FiniteFloat."""
    ctx = click.Context(cli)
    bare = []

    def walk(cmd: click.Command, path: str) -> None:
        if isinstance(cmd, click.Group):
            for name in cmd.list_commands(ctx):
                walk(cmd.get_command(ctx, name), f"{path} {name}")
            return
        for p in cmd.params:
            if isinstance(p.type, click.types.FloatParamType | click.FloatRange):
                bare.append(f"{path} {p.opts[0]}")

    for name in cli.list_commands(ctx):
        walk(cli.get_command(ctx, name), f"aerodb {name}")
    assert bare == []


@pytest.mark.parametrize(
    ("option", "value"),
    [("--t-start", "nan"), ("--t-start", "inf"), ("--t-end", "nan"), ("--mach", "nan"),
     ("--mach", "-2"), ("--p-inf", "0"), ("--t-inf", "nan"), ("--ref-length", "nan"),
     ("--ref-length", "400"), ("--iy", "-1"), ("--ref-area", "inf"),
     ("--fps", "0.03"), ("--u-mach", "nan"), ("--u-iy", "-1"), ("--cg-offset", "nan"),
     ("--cn-alpha", "inf")],
)
def test_identify_numbers_are_usage_errors(tmp_path, option, value):
    """The defect: ``aerodb identify ... --t-start nan`` ended in an IndexError."""
    table = tmp_path / "a.csv"
    table.write_text("t_s,alpha_deg\n0,1\n0.001,2\n", encoding="utf-8")
    _usage_error(["identify", str(table), option, value], option)
