"""The effect of the ``aerodb stereo`` options no other test exercises (issue 22).

The rendered Secchi recording of tests/aerodb/stereo/conftest.py (``secchi_rec``,
with the renderer's true attitude per frame) is tracked with each option; the
expectation comes from the truth and from the option's definition (a pairing
shifted by the offset, chunks of the given length).  tests/test_cli_options.py
names the test of each option.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from aerodb.cli import cli
from aerodb.stereo.attitude.table import read_attitude
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.mraw import write_mraw


def _track(rec, out, *extra, cam1=None, cam2=None, code=0):
    args = ["stereo", "track", "--calib", str(rec.calibration), "--layout", str(rec.layout),
            "--cam1", str(cam1 or rec.cam1), "--cam2", str(cam2 or rec.cam2), "--out", str(out),
            "--workers", "1", "--json", *extra]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == code, res.output
    return json.loads(res.stdout.strip().splitlines()[-1]) if code == 0 else res


def _truth(rec):
    return read_attitude(rec.truth).set_index("frame")


def test_offset_pairs_camera_2_frames_that_many_later(secchi_rec, tmp_path):
    """Camera 1 written from its frame K on, camera 2 from its frame 0: the same instant is
    camera-2 index = camera-1 index + K.  With --offset K pair frame j is the instant j + K
    (the truth's pitch there); without it, frames K apart are paired and the poses are off."""
    k, n = 4, 100
    fps = open_recording(secchi_rec.cam1).fps
    cam1 = write_mraw(tmp_path / "late1", open_recording(secchi_rec.cam1).frames(k, k + n),
                      bit_depth=16, fps=fps).header
    cam2 = write_mraw(tmp_path / "early2", open_recording(secchi_rec.cam2).frames(0, n),
                      bit_depth=16, fps=fps).header
    truth = _truth(secchi_rec)["pitch_deg"].to_numpy()
    out = tmp_path / "shifted.csv"
    summary = _track(secchi_rec, out, "--offset", str(k), "--frames", "0:16", cam1=cam1, cam2=cam2)
    assert summary["valid_frames"] == 16
    pitch = read_attitude(out)["pitch_deg"].to_numpy()
    assert np.abs(pitch - truth[k:k + 16]).max() < 0.02
    # the same recordings paired without the offset: the two views are 2 ms apart
    res = CliRunner().invoke(cli, ["stereo", "track", "--calib", str(secchi_rec.calibration),
                                   "--layout", str(secchi_rec.layout), "--cam1", str(cam1),
                                   "--cam2", str(cam2), "--out", str(tmp_path / "unshifted.csv"),
                                   "--workers", "1", "--frames", "0:16"])
    if res.exit_code == 0:
        bad = read_attitude(tmp_path / "unshifted.csv")
        err = np.abs(bad["pitch_deg"].to_numpy() - truth[k:k + 16])
        assert np.nanmax(err) > 0.1 or (bad["flags"] > 0).any()


def test_chunk_sets_the_frames_per_chunk(secchi_rec, tmp_path):
    """--chunk 10 on 30 frames: 3 chunks; --chunk 15: 2; the attitude is the truth's in both."""
    truth = _truth(secchi_rec).loc[0:29, "pitch_deg"].to_numpy()
    for chunk, n_chunks in ((10, math.ceil(30 / 10)), (15, math.ceil(30 / 15))):
        out = tmp_path / f"c{chunk}.csv"
        summary = _track(secchi_rec, out, "--frames", "0:30", "--chunk", str(chunk))
        assert summary["chunks"] == n_chunks and summary["valid_frames"] == 30
        assert np.abs(read_attitude(out)["pitch_deg"].to_numpy() - truth).max() < 0.02
    res = CliRunner().invoke(cli, ["stereo", "track", "--calib", str(secchi_rec.calibration),
                                   "--layout", str(secchi_rec.layout), "--cam1",
                                   str(secchi_rec.cam1), "--cam2", str(secchi_rec.cam2),
                                   "--out", str(tmp_path / "x.csv"), "--chunk", "9"])
    assert res.exit_code == 2  # at least 10 frames per chunk


def _markers(rec, tmp_path, name, *extra):
    mk = tmp_path / f"{name}.csv"
    _track(rec, tmp_path / f"{name}_att.csv", "--frames", "0:6", "--markers-out", str(mk), *extra)
    return pd.read_csv(mk)


def _calibration(rec):
    doc = json.loads(rec.calibration.read_text())
    cams = doc["cameras"][:2]
    centres = [-np.array(c["R"]).T @ np.array(c["t"]) for c in cams]
    return cams, centres


def _layout(rec):
    import tomllib

    doc = tomllib.loads(rec.layout.read_text())
    ids = [m["id"] for m in doc["marker"]]
    xyz = np.array([m["xyz_m"] for m in doc["marker"]])
    normal = np.array([m["normal"] for m in doc["marker"]])
    return ids, xyz, normal, doc["marker"][0]["size_m"]


def test_marker_radius_px_is_the_detector_s_marker_size(secchi_rec, tmp_path):
    """The markers' true image radius f·(size/2)/distance (about 11 px: f = 5250 px, 5 mm
    markers 1.2 m away) tracks as well as the default from the layout; twice that finds no
    marker of that size in either camera (exit 1)."""
    cams, centres = _calibration(secchi_rec)
    _, _, _, size = _layout(secchi_rec)
    radius = cams[0]["K"][0][0] * (size / 2) / float(np.linalg.norm(centres[0]))
    assert 10 < radius < 12
    truth = _truth(secchi_rec).loc[0:5, "pitch_deg"].to_numpy()
    out = tmp_path / "r.csv"
    summary = _track(secchi_rec, out, "--frames", "0:6", "--marker-radius-px", f"{radius:.3f}")
    assert summary["valid_frames"] == 6
    assert np.abs(read_attitude(out)["pitch_deg"].to_numpy() - truth).max() < 0.02
    res = _track(secchi_rec, tmp_path / "r2.csv", "--frames", "0:6", "--marker-radius-px",
                 f"{2 * radius:.3f}", code=1)
    assert "0 stereo candidates" in res.output


def _view_angles(rec):
    """Frame -> {marker: the larger of its two view angles [deg]}, from the truth: the layout's
    normal turned by the true pose, against the direction to each camera centre."""
    _, centres = _calibration(rec)
    ids, xyz, normal, _ = _layout(rec)
    truth = _truth(rec)

    def angles(frame):
        row = truth.loc[frame]
        rot = np.array([[row[f"r{i}{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)])
        pos = row[["x_m", "y_m", "z_m"]].to_numpy(float) + xyz @ rot.T
        n = normal @ rot.T
        worst = np.zeros(len(ids))
        for c in centres:
            view = c - pos
            view /= np.linalg.norm(view, axis=1)[:, None]
            worst = np.maximum(worst, np.degrees(np.arccos(np.clip((n * view).sum(1), -1, 1))))
        return dict(zip(ids, worst, strict=True))

    return angles


def _used(rec, tmp_path, name, *extra):
    """{(frame, marker)} triangulated, and the frames that were (re)started by the search."""
    mk = _markers(rec, tmp_path, name, *extra)
    m = mk[mk["x_m"].notna()]
    att = read_attitude(tmp_path / f"{name}_att.csv")
    restarts = set(att["frame"][(att["flags"] & REINITIALISED) != 0].astype(int))
    return {(int(f), str(k)) for f, k in zip(m["frame"], m["marker"], strict=True)}, restarts


REINITIALISED = 1024  # aerodb.stereo.tracking.chunk.TrackFlag.REINITIALISED
MAX_ANGLE = 40.0
SLACK = 0.5  # [deg] the tracker decides on its own pose, not on the truth


def test_max_view_angle_drops_markers_turned_away(secchi_rec, tmp_path):
    """--max-view-angle 40: in every tracked frame each triangulated marker faces both cameras
    within 40° (angles from the truth, ± 0.5° of pose error); with the default (55°) tracked
    frames use markers beyond 40°."""
    angles = _view_angles(secchi_rec)
    narrow, restarts = _used(secchi_rec, tmp_path, "narrow", "--max-view-angle", str(MAX_ANGLE))
    tracked = {(f, k) for f, k in narrow if f not in restarts}
    assert len({f for f, _ in tracked}) >= 3
    beyond = {(f, k): round(angles(f)[k], 1) for f, k in tracked
              if angles(f)[k] > MAX_ANGLE + SLACK}
    assert beyond == {}
    wide, restarts = _used(secchi_rec, tmp_path, "wide")
    assert any(angles(f)[k] > MAX_ANGLE + SLACK for f, k in wide if f not in restarts)


def test_max_view_angle_bounds_restarted_frames_too(secchi_rec, tmp_path):
    angles = _view_angles(secchi_rec)
    narrow, restarts = _used(secchi_rec, tmp_path, "narrow", "--max-view-angle", str(MAX_ANGLE))
    assert restarts
    beyond = {(f, k): round(angles(f)[k], 1) for f, k in narrow
              if f in restarts and angles(f)[k] > MAX_ANGLE + SLACK}
    assert beyond == {}


# ------------------------------------------------------------------ calibration
DIST_FREE = {"none": [], "radial": [0, 1], "full": [0, 1, 2, 3, 4]}
"""Which of OpenCV's (k1, k2, p1, p2, k3) each --distortion model estimates."""


def _check_free(dist, model):
    free = DIST_FREE[model]
    for k, v in enumerate(dist):
        assert (v != 0.0) == (k in free), (model, dist)


@pytest.fixture(scope="module")
def synth_cube(tmp_path_factory):
    from tests.aerodb.cli.test_stereo import RECIPE

    d = tmp_path_factory.mktemp("cube")
    (d / "recipe.toml").write_text(RECIPE)
    res = CliRunner().invoke(cli, ["stereo", "synth", "target", str(d / "recipe.toml"),
                                   "--out", str(d / "out")])
    assert res.exit_code == 0, res.output
    return d / "out"


def _calibrate(args, out):
    res = CliRunner().invoke(cli, [*args, "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output[res.output.index("{"):])
    return summary, json.loads(out.read_text())["cameras"]


def test_cube_distortion_models(synth_cube, tmp_path):
    """--distortion none / radial / full: exactly the model's coefficients are estimated, the
    others are zero; the fits are nested, so the stereo RMS does not rise with more freedom."""
    d = synth_cube
    args = ["stereo", "calibrate", "cube", "--image1", str(d / "camera1.tif"), "--image2",
            str(d / "camera2.tif"), "--target", str(d / "target.toml"), "--picks",
            str(d / "picks.toml")]
    rms = {}
    for model in ("none", "radial", "full"):
        summary, cams = _calibrate([*args, "--distortion", model], tmp_path / f"{model}.json")
        for cam in cams:
            _check_free(cam["dist"], model)
        rms[model] = summary["stereo_rms_px"]
    assert rms["none"] >= rms["radial"] - 1e-9 >= rms["full"] - 2e-9


@pytest.fixture(scope="module")
def board_args(samples_dir):
    d = samples_dir / "opencv-stereo"
    return ["stereo", "calibrate", "board", "--cols", "9", "--rows", "6", "--square", "1",
            "--images1", str(d / "left0[1-4].jpg"), "--images2", str(d / "right0[1-4].jpg")]


@pytest.fixture(scope="module")
def board_default(board_args, tmp_path_factory):
    return _calibrate(board_args, tmp_path_factory.mktemp("board") / "full.json")


def test_board_distortion_models(board_args, board_default, tmp_path):
    """OpenCV's sample lens has a strong barrel distortion (k1 about −0.25 by OpenCV's own
    calibrateCamera on these views): --distortion none estimates nothing and leaves an RMS
    several times the radial one; radial estimates k1 < 0 and k2 only; the default, full,
    all five; the RMS does not rise with more freedom (nested fits)."""
    full, cams = board_default
    for cam in cams:
        _check_free(cam["dist"], "full")
    none, cams_none = _calibrate([*board_args, "--distortion", "none"], tmp_path / "n.json")
    radial, cams_radial = _calibrate([*board_args, "--distortion", "radial"], tmp_path / "r.json")
    for a, b in zip(cams_none, cams_radial, strict=True):
        _check_free(a["dist"], "none")
        _check_free(b["dist"], "radial")
        assert -0.4 < b["dist"][0] < -0.15
    assert none["stereo_rms_px"] > 3 * radial["stereo_rms_px"]
    assert radial["stereo_rms_px"] >= full["stereo_rms_px"] - 1e-9


def test_board_refine_intrinsics_moves_the_intrinsics(board_args, board_default, tmp_path):
    """With --refine-intrinsics the stereo fit frees K as well (without it, each camera's
    single-camera K is held): K moves, and the stereo RMS, a minimum over more parameters,
    does not rise."""
    fixed, cams_fixed = board_default
    free, cams_free = _calibrate([*board_args, "--refine-intrinsics"], tmp_path / "f.json")
    assert free["stereo_rms_px"] <= fixed["stereo_rms_px"] + 1e-9
    moved = [abs(b["K"][0][0] - a["K"][0][0]) / a["K"][0][0]
             for a, b in zip(cams_fixed, cams_free, strict=True)]
    assert max(moved) > 1e-4


def _project(cam, xyz):
    """Pinhole projection K (R X + t) of the calibration file's camera (no distortion)."""
    assert not any(cam["dist"])
    x = (np.array(cam["K"]) @ (np.array(cam["R"]) @ xyz.T + np.array(cam["t"])[:, None])).T
    return x[:, :2] / x[:, 2:]


def test_triangulate_method_optimal_minimises_the_reprojection_error(synth_cube, tmp_path):
    """Image points with 0.5 px of noise: --method optimal (Hartley-Sturm) gives, point by
    point, a reprojection error no larger than --method linear's (it is the minimum over all
    3-D points), and not the same points."""
    calib = synth_cube / "truth.json"
    cams = json.loads(calib.read_text())["cameras"][:2]
    rng = np.random.default_rng(4)
    xyz = rng.uniform(0.01, 0.06, (12, 3))
    uv = [_project(c, xyz) + rng.normal(0.0, 0.5, (12, 2)) for c in cams]
    pts = tmp_path / "pts.csv"
    pd.DataFrame({"frame": np.arange(12) // 4, "marker": np.arange(12) % 4,
                  "u1": uv[0][:, 0], "v1": uv[0][:, 1], "u2": uv[1][:, 0], "v2": uv[1][:, 1]}
                 ).to_csv(pts, index=False)

    def reprojection(method):
        out = tmp_path / f"{method}.csv"
        res = CliRunner().invoke(cli, ["stereo", "triangulate", "--calib", str(calib), str(pts),
                                       "--out", str(out), "--method", method, "--json"])
        assert res.exit_code == 0, res.output
        assert json.loads(res.output)["method"] == method
        got = pd.read_csv(out)[["x_m", "y_m", "z_m"]].to_numpy()
        err = sum(((_project(c, got) - u) ** 2).sum(axis=1) for c, u in zip(cams, uv,
                                                                         strict=True))
        return got, err

    lin, e_lin = reprojection("linear")
    opt, e_opt = reprojection("optimal")
    assert (e_opt <= e_lin * (1 + 1e-9) + 1e-12).all()
    assert np.abs(opt - lin).max() > 1e-9
    assert np.abs(opt - xyz).max() < 2e-3  # both near the truth: 0.5 px at 1.2 m


# ------------------------------------------------------------------ --workers
class _SpyPool:
    """Stands in for concurrent.futures.ProcessPoolExecutor: records max_workers and runs the
    work in threads of that many (the process count is what the option sets)."""

    seen: list = []

    def __new__(cls, max_workers=None, **kw):
        import concurrent.futures as cf

        cls.seen.append(max_workers)
        return cf.ThreadPoolExecutor(max_workers=max_workers or 2)


@pytest.fixture
def spy_pool(monkeypatch):
    import concurrent.futures as cf

    _SpyPool.seen = []
    monkeypatch.setattr(cf, "ProcessPoolExecutor", _SpyPool)
    return _SpyPool.seen


def test_track_workers_is_the_process_count(secchi_rec, tmp_path, spy_pool):
    """--workers 3: the tracking pool is made with 3 processes (a spy pool records it), and
    the attitude is the truth's as with one."""
    out = tmp_path / "w3.csv"
    args = ["stereo", "track", "--calib", str(secchi_rec.calibration), "--layout",
            str(secchi_rec.layout), "--cam1", str(secchi_rec.cam1), "--cam2",
            str(secchi_rec.cam2), "--out", str(out), "--frames", "0:30", "--chunk", "10"]
    res = CliRunner().invoke(cli, [*args, "--workers", "3"])
    assert res.exit_code == 0, res.output
    assert spy_pool == [3]
    truth = _truth(secchi_rec).loc[0:29, "pitch_deg"].to_numpy()
    assert np.abs(read_attitude(out)["pitch_deg"].to_numpy() - truth).max() < 0.02


def test_synth_recording_workers_is_the_process_count(tmp_path, spy_pool):
    """--workers 3: the rendering pool has 3 processes; the seeded render is the same as with
    --workers 1, frame for frame."""
    (tmp_path / "rec.toml").write_text(
        "duration_s = 0.004\nfps = 2000.0\nmarkers = 'secchi'\nseed = 4\n"
        "t_perturbation_s = 0.0\nphase_deg = 30.0\n")
    frames = {}
    for w in (3, 1):
        res = CliRunner().invoke(cli, ["stereo", "synth", "recording", str(tmp_path / "rec.toml"),
                                       "--out", str(tmp_path / f"w{w}"), "--workers", str(w)])
        assert res.exit_code == 0, res.output
        rec = open_recording(tmp_path / f"w{w}" / "cam1.cihx")
        frames[w] = rec.frames(0, len(rec))
    assert spy_pool == [3, 1]
    np.testing.assert_array_equal(frames[3], frames[1])
