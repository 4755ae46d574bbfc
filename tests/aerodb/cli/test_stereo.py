import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.stereo.attitude.table import read_attitude
from aerodb.stereo.calibration.calibfile import load_calibration
from aerodb.stereo.recordings import open_recording

RECIPE = """seed = 3
[rig]
image_size = [384, 384]
pixel_pitch = 32e-6
[sensor]
bits = 12
supersample = 6
[target]
square = 0.01
squares = 8
pick_noise_px = 1.5
"""


@pytest.fixture(scope="module")
def synth_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("synth")
    (d / "recipe.toml").write_text(RECIPE)
    res = CliRunner().invoke(
        cli, ["stereo", "synth", "target", str(d / "recipe.toml"), "--out", str(d / "out")]
    )
    assert res.exit_code == 0, res.output
    return d / "out"


def test_synth_then_calibrate_cube(synth_dir, tmp_path):
    out = tmp_path / "calib.json"
    args = [
        "stereo",
        "calibrate",
        "cube",
        "--image1",
        str(synth_dir / "camera1.tif"),
        "--image2",
        str(synth_dir / "camera2.tif"),
        "--target",
        str(synth_dir / "target.toml"),
        "--picks",
        str(synth_dir / "picks.toml"),
        "--out",
        str(out),
        "--json",
    ]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    truth = load_calibration(synth_dir / "truth.json")
    est = load_calibration(out)
    assert summary["baseline_m"] == pytest.approx(truth.baseline, rel=3e-3)
    assert summary["optical_axes_angle_deg"] == pytest.approx(30.0, abs=0.2)
    assert summary["relative_rotation_deg"] == pytest.approx(truth.relative_rotation_deg, abs=0.2)
    for t, e, s in zip(truth.cameras, est.cameras, summary["cameras"], strict=True):
        assert e.alpha_u == pytest.approx(t.alpha_u, rel=3e-3)
        assert s["rms_px"] < 0.06
        np.testing.assert_allclose(e.center, t.center, atol=3e-3)
    # corners_truth.csv lists every inner corner of both cameras
    with (synth_dir / "corners_truth.csv").open() as fh:
        assert sum(1 for _ in fh) == 1 + 2 * 3 * 49


def test_triangulate_csv(synth_dir, tmp_path):
    truth = load_calibration(synth_dir / "truth.json")
    c1, c2 = truth.cameras
    X = np.random.default_rng(0).uniform(0.01, 0.06, (6, 3))
    uv1, uv2 = c1.project(X), c2.project(X)
    pts = tmp_path / "pts.csv"
    with pts.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frame", "marker", "u1", "v1", "u2", "v2"])
        for k in range(6):
            w.writerow([k // 3, k % 3, *uv1[k], *uv2[k]])
    out = tmp_path / "xyz.csv"
    res = CliRunner().invoke(
        cli,
        [
            "stereo",
            "triangulate",
            "--calib",
            str(synth_dir / "truth.json"),
            str(pts),
            "--out",
            str(out),
            "--method",
            "optimal",
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    got = np.array([[float(r["x_m"]), float(r["y_m"]), float(r["z_m"])] for r in rows])
    np.testing.assert_allclose(got, X, atol=1e-8)
    assert json.loads(res.output)["points"] == 6
    # a bad file: exit 1 with the file and the missing column named
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,u1,v1\n0,1,2\n")
    res = CliRunner().invoke(
        cli,
        [
            "stereo",
            "triangulate",
            "--calib",
            str(synth_dir / "truth.json"),
            str(bad),
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 1
    assert "bad.csv, line 1: missing column(s) ['marker', 'u2', 'v2']" in res.output


def test_calibrate_board_on_opencv_pairs(samples_dir, tmp_path):
    d = samples_dir / "opencv-stereo"
    out = tmp_path / "board.json"
    res = CliRunner().invoke(
        cli,
        [
            "stereo",
            "calibrate",
            "board",
            "--cols",
            "9",
            "--rows",
            "6",
            "--square",
            "1",
            "--images1",
            str(d / "left0[1-4].jpg"),
            "--images2",
            str(d / "right0[1-4].jpg"),
            "--out",
            str(out),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    s = json.loads(res.output[res.output.index("{") :])
    assert s["stereo_rms_px"] < 0.3
    assert s["baseline_m"] == pytest.approx(3.33, rel=0.02)  # OpenCV's sample rig: 3.3 squares
    assert load_calibration(out).world == "board frame of view 1"


def test_bad_usage_and_bad_data(tmp_path, samples_dir):
    r = CliRunner().invoke(
        cli,
        [
            "stereo",
            "calibrate",
            "board",
            "--cols",
            "9",
            "--rows",
            "6",
            "--square",
            "1",
            "--images1",
            str(tmp_path / "none*.jpg"),
            "--images2",
            "x",
            "--out",
            "o.json",
        ],
    )
    assert r.exit_code == 2 and "no file matches" in r.output
    (tmp_path / "r.toml").write_text("[target]\nsquare = 0.01\nshape = 'round'\n")
    r = CliRunner().invoke(
        cli, ["stereo", "synth", "target", str(tmp_path / "r.toml"), "--out", str(tmp_path / "o")]
    )
    assert r.exit_code == 1 and "unknown key(s) ['shape'] in [target]" in r.output
    # images of different sizes for one camera
    from PIL import Image

    a = Image.open(samples_dir / "opencv-stereo" / "left01.jpg")
    a.save(tmp_path / "l1.png")
    a.resize((320, 240)).save(tmp_path / "l2.png")
    r = CliRunner().invoke(
        cli,
        [
            "stereo",
            "calibrate",
            "board",
            "--cols",
            "9",
            "--rows",
            "6",
            "--square",
            "1",
            "--images1",
            str(tmp_path / "l*.png"),
            "--images2",
            str(tmp_path / "l*.png"),
            "--out",
            str(tmp_path / "o.json"),
        ],
    )
    assert r.exit_code == 1 and "images of different sizes" in r.output


@pytest.mark.parametrize(
    "cmd",
    [
        ["stereo"],
        ["stereo", "calibrate", "cube"],
        ["stereo", "calibrate", "board"],
        ["stereo", "triangulate"],
        ["stereo", "synth", "target"],
        ["stereo", "synth", "recording"],
    ],
)
def test_help_has_example(cmd):
    r = CliRunner().invoke(cli, [*cmd, "--help"])
    assert r.exit_code == 0 and "Example" in r.output


def test_synth_recording_renders_the_recipe_format_and_track_reads_it(tmp_path):
    """`synth recording` takes the recipe of case.toml's [synthetic] table and writes what
    `track` reads; tracking the render gives back the renderer's truth (closure)."""
    (tmp_path / "rec.toml").write_text(
        "[synthetic]\nduration_s = 0.01\nfps = 2000.0\nmarkers = 'secchi'\nseed = 4\n"
        "t_perturbation_s = 0.0\nphase_deg = 30.0\n"
    )
    rec = tmp_path / "rec"
    r = CliRunner().invoke(
        cli,
        [
            "stereo",
            "synth",
            "recording",
            str(tmp_path / "rec.toml"),
            "--out",
            str(rec),
            "--workers",
            "1",
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    written = json.loads(r.output.strip().splitlines()[-1])
    assert written["frames"] == 20 and written["fps"] == 2000.0
    assert len(open_recording(rec / "cam1.cihx")) == 20
    att = tmp_path / "att.csv"
    r = CliRunner().invoke(
        cli,
        [
            "stereo",
            "track",
            "--calib",
            str(rec / "calibration.json"),
            "--layout",
            str(rec / "markers.toml"),
            "--cam1",
            str(rec / "cam1.cihx"),
            "--cam2",
            str(rec / "cam2.cihx"),
            "--workers",
            "1",
            "--out",
            str(att),
        ],
    )
    assert r.exit_code == 0, r.output
    got, truth = read_attitude(att), read_attitude(rec / "truth.parquet")
    ok = got["flags"].to_numpy() < 4
    assert ok.sum() >= 18
    err = np.abs(got["pitch_deg"].to_numpy()[ok] - truth["pitch_deg"].to_numpy()[ok])
    assert err.max() < 0.02  # degrees: the tracking accuracy of the README's table


def test_synth_recording_refuses_the_old_schema(tmp_path):
    (tmp_path / "old.toml").write_text("[motion]\nframes = 2\ndecay_per_s = 10.0\n")
    r = CliRunner().invoke(
        cli,
        ["stereo", "synth", "recording", str(tmp_path / "old.toml"), "--out", str(tmp_path / "o")],
    )
    assert r.exit_code == 1 and "unknown key 'motion'" in r.output
