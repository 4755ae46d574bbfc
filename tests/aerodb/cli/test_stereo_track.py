"""`aerodb stereo track`: the attitude table from two recordings, errors and exit codes."""

import json
import shutil

import numpy as np
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.stereo.attitude.table import read_attitude
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.mraw import write_mraw


def _args(rec, out, *extra):
    return [
        "stereo",
        "track",
        "--calib",
        str(rec.calibration),
        "--layout",
        str(rec.layout),
        "--cam1",
        str(rec.cam1),
        "--cam2",
        str(rec.cam2),
        "--out",
        str(out),
        "--workers",
        "1",
        *extra,
    ]


def test_track_writes_the_attitude_table(secchi_rec, tmp_path):
    out = tmp_path / "att.parquet"
    res = CliRunner().invoke(
        cli,
        _args(
            secchi_rec,
            out,
            "--frames",
            "10:40",
            "--json",
            "--markers-out",
            str(tmp_path / "mk.csv"),
        ),
    )
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["frames"] == [10, 40] and summary["valid_frames"] == 30
    table = read_attitude(out)
    assert list(table["frame"]) == list(range(10, 40))
    truth = read_attitude(secchi_rec.truth).set_index("frame").loc[10:39]
    assert np.abs(table["pitch_deg"].to_numpy() - truth["pitch_deg"].to_numpy()).max() < 0.02
    assert table.attrs["frames"] == [10, 40] and "tracking" in table.attrs
    assert (tmp_path / "mk.csv").read_text().startswith("frame,marker,camera,u_px,v_px")


def test_track_csv_and_tunnel_axes(secchi_rec, tmp_path):
    """--flow/--up: the tunnel axes of the calibration's world frame (here: the same axes,
    given as the lab would: the flow along -x, up along -z)."""
    out = tmp_path / "att.csv"
    res = CliRunner().invoke(
        cli, _args(secchi_rec, out, "--frames", ":12", "--flow=-1,0,0", "--up=0,0,-1")
    )
    assert res.exit_code == 0, res.output
    assert "tracked 12 frame pairs" in res.stdout
    table = read_attitude(out)
    truth = read_attitude(secchi_rec.truth).iloc[:12]
    assert np.abs(table["pitch_deg"] - truth["pitch_deg"]).max() < 0.02
    # --tare on the first frames: the attitude relative to them
    res = CliRunner().invoke(
        cli, _args(secchi_rec, tmp_path / "t.csv", "--frames", ":12", "--tare", "0:1")
    )
    assert res.exit_code == 0, res.output
    tared = read_attitude(tmp_path / "t.csv")
    assert abs(tared["pitch_deg"].iloc[0]) < 1e-9 and abs(tared["roll_deg"].iloc[0]) < 1e-9


def test_help_has_an_example():
    res = CliRunner().invoke(cli, ["stereo", "track", "--help"])
    assert res.exit_code == 0 and "Example" in res.output and "--frames" in res.output


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--frames", "1-5"], "expected A:B"),
        (["--flow", "1,0,0"], "--flow and --up go together"),
        (["--flow", "1,0", "--up", "0,0,1"], "expected three numbers"),
        (["--tare", "0:2", "--flow", "1,0,0", "--up", "0,0,1"], "not both"),
    ],
)
def test_bad_usage_exits_2(secchi_rec, tmp_path, extra, match):
    res = CliRunner().invoke(cli, _args(secchi_rec, tmp_path / "a.parquet", *extra))
    assert res.exit_code == 2 and match in res.output


def test_mismatched_cameras_exit_1(secchi_rec, tmp_path):
    """Acceptance (bad input): different frame counts, then frame sizes, between cameras."""
    frames = open_recording(secchi_rec.cam2).frames(0, 50)
    short = write_mraw(tmp_path / "short", frames, bit_depth=16, fps=2000.0).header
    res = CliRunner().invoke(cli, _args(secchi_rec, tmp_path / "a.parquet", "--cam2", str(short)))
    assert res.exit_code == 1
    assert "different frame counts: 120 and 50" in res.output
    small = write_mraw(
        tmp_path / "small", np.zeros((120, 128, 1024), np.uint16), bit_depth=16, fps=2000.0
    ).header
    res = CliRunner().invoke(cli, _args(secchi_rec, tmp_path / "a.parquet", "--cam2", str(small)))
    assert res.exit_code == 1 and "different frame sizes" in res.output


def test_layout_with_two_markers_exit_1(secchi_rec, tmp_path):
    """Acceptance (bad input): a layout with fewer than 3 markers."""
    text = secchi_rec.layout.read_text()
    head, *markers = text.split("[[marker]]")
    bad = tmp_path / "two.toml"
    bad.write_text(head + "[[marker]]" + "[[marker]]".join(markers[:2]))
    res = CliRunner().invoke(cli, _args(secchi_rec, tmp_path / "a.parquet", "--layout", str(bad)))
    assert res.exit_code == 1
    assert "two.toml: 2 marker(s) in the layout; a rigid-body pose needs at least 3" in res.output


def test_unreadable_header_exit_1(secchi_rec, tmp_path):
    """Acceptance (bad input): a header that does not parse names the file and the field."""
    cam = tmp_path / "cam1.cihx"
    shutil.copy(secchi_rec.cam1.with_suffix(".mraw"), tmp_path / "cam1.mraw")
    text = secchi_rec.cam1.read_bytes()
    cam.write_bytes(text.replace(b"<recordRate>", b"<rate>").replace(b"</recordRate>", b"</rate>"))
    res = CliRunner().invoke(cli, _args(secchi_rec, tmp_path / "a.parquet", "--cam1", str(cam)))
    assert res.exit_code == 1
    assert "cam1.cihx" in res.output and "recordRate" in res.output
    garbage = tmp_path / "junk.cih"
    garbage.write_bytes(b"\x00\x01 not a header")
    res = CliRunner().invoke(cli, _args(secchi_rec, tmp_path / "a.parquet", "--cam1", str(garbage)))
    assert res.exit_code == 1 and "junk.cih" in res.output


def test_image_sequences_need_a_frame_rate(secchi_rec, tmp_path):
    """TIFF frames have no frame rate: without --fps the run stops before tracking;
    with it, the times are frame / fps."""
    from aerodb.stereo.recordings.imageseq import write_image_sequence

    for k, src in ((1, secchi_rec.cam1), (2, secchi_rec.cam2)):
        write_image_sequence(open_recording(src).frames(0, 6), tmp_path / f"seq{k}")
    args = _args(
        secchi_rec,
        tmp_path / "a.csv",
        "--cam1",
        str(tmp_path / "seq1"),
        "--cam2",
        str(tmp_path / "seq2"),
    )
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 1 and "frame rate is unknown" in res.output
    res = CliRunner().invoke(cli, [*args, "--fps", "2000"])
    assert res.exit_code == 0, res.output
    table = read_attitude(tmp_path / "a.csv")
    np.testing.assert_allclose(table["t_s"], np.arange(6) / 2000.0)
    truth = read_attitude(secchi_rec.truth).iloc[:6]
    assert np.abs(table["pitch_deg"] - truth["pitch_deg"]).max() < 0.02
