"""Tracking of synthetic MiRo recordings against the truth they were rendered from.

The recordings (fixtures of conftest.py) are rendered by
:func:`aerodb.stereo.synthetic.recipe.render_recipe`: the true attitude, centre and
marker image positions are known exactly (the truth table and
:func:`aerodb.stereo.synthetic.raytrace.marker_truth`), independently of the tracker.
"""

import concurrent.futures as cf

import numpy as np
import pytest

from aerodb.errors import TrackingError
from aerodb.stereo.attitude.layout import MarkerLayout, read_layout, revolution_layout
from aerodb.stereo.attitude.pose import PoseFlag
from aerodb.stereo.attitude.table import read_attitude
from aerodb.stereo.calibration.calibfile import load_calibration
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.recordings.mraw import write_mraw
from aerodb.stereo.synthetic.raytrace import Markers, marker_truth
from aerodb.stereo.synthetic.recipe import SyntheticRecipe, recipe_motion
from aerodb.stereo.tracking.chunk import MarkerFlag, TrackerConfig, TrackFlag, track_chunk
from aerodb.stereo.tracking.pipeline import track


def _open(rec):
    pair = RecordingPair(open_recording(rec.cam1), open_recording(rec.cam2))
    return pair, load_calibration(rec.calibration), read_layout(rec.layout)


def _errors(table, truth, valid=None):
    ok = np.ones(len(table), bool) if valid is None else valid
    err = {c: (table[c] - truth[c]).to_numpy()[ok] for c in ("pitch_deg", "yaw_deg", "roll_deg")}
    xyz = ["x_m", "y_m", "z_m"]
    d = table[xyz].to_numpy()[ok] - truth[xyz].to_numpy()[ok]
    rms = {c: float(np.sqrt(np.mean(e**2))) for c, e in err.items()}
    rms["centre_m"] = float(np.sqrt(np.mean(np.sum(d**2, axis=1))))
    return rms


@pytest.fixture(scope="module")
def secchi_track(secchi_rec):
    pair, calib, layout = _open(secchi_rec)
    return track(pair, calib, layout, workers=2, keep_markers=True)


@pytest.fixture(scope="module")
def dot_track(dot_rec):
    pair, calib, layout = _open(dot_rec)
    return track(pair, calib, layout, workers=2)


def test_secchi_accuracy(secchi_rec, secchi_track):
    """Acceptance: RMS attitude error <= 0.02° in pitch and yaw, centre <= 0.02 mm (Secchi)."""
    table = secchi_track.table
    truth = read_attitude(secchi_rec.truth)
    assert len(table) == secchi_rec.n_frames
    assert (table["flags"] & int(PoseFlag.TOO_FEW_MARKERS | PoseFlag.DEGENERATE) == 0).all()
    assert table["n_markers"].min() >= 8
    rms = _errors(table, truth)
    assert rms["pitch_deg"] <= 0.02
    assert rms["yaw_deg"] <= 0.02
    assert rms["centre_m"] <= 0.02e-3
    # the times are the recording's (frame / fps from the trigger)
    np.testing.assert_allclose(table["t_s"], truth["t_s"], atol=1e-12)


def test_dots_noisier_than_secchi(secchi_rec, secchi_track, dot_rec, dot_track):
    """Acceptance: the same test with hand-painted dots is measurably worse (paper §4.5)."""
    s = _errors(secchi_track.table, read_attitude(secchi_rec.truth))
    d = _errors(dot_track.table, read_attitude(dot_rec.truth))
    assert d["pitch_deg"] > 2.0 * s["pitch_deg"]
    assert d["yaw_deg"] > 1.5 * s["yaw_deg"]
    assert d["pitch_deg"] < 0.05  # noisier, not broken


def test_identities_are_never_wrong(secchi_rec, secchi_track):
    """Every marker used is where the truth puts that layout marker (< 0.5 px)."""
    recipe = secchi_rec.recipe
    pair, calib, layout = _open(secchi_rec)
    from aerodb.stereo.synthetic.recipe import _body

    motion = recipe_motion(recipe)
    _, uv_true, _ = marker_truth(
        calib.cameras, _body(recipe), Markers.from_layout(layout), motion["R"], motion["centre_m"]
    )
    mk = secchi_track.markers
    used = np.isfinite(mk.points[..., 0])
    assert used.sum() > 8 * len(mk.frame)
    err = np.linalg.norm(mk.uv - uv_true, axis=-1)  # (F, N, 2)
    assert np.all(err[used] < 0.5)
    assert np.all(mk.flags[used] & MarkerFlag.DETECTED)


def test_markers_leaving_the_view_and_occlusion(occluded_rec):
    """Acceptance: markers leave the window and one is hidden: the run completes, those frames
    are flagged, the marker is reacquired, the other frames keep their accuracy."""
    pair, calib, layout = _open(occluded_rec)
    res = track(pair, calib, layout, workers=2, keep_markers=True)
    table, mk = res.table, res.markers
    truth = read_attitude(occluded_rec.truth)
    flags = table["flags"].to_numpy()
    assert (flags & int(PoseFlag.TOO_FEW_MARKERS) == 0).all()  # every frame has a pose
    # out of view: the upper marker of the first ring crosses the top of the window
    out = (flags & TrackFlag.MARKERS_OUT_OF_VIEW) != 0
    assert 5 < out.sum() < len(flags) - 5
    # the hidden marker: the one the occluder box covers in camera 1 during [40, 80)
    recipe = occluded_rec.recipe
    occ = recipe.occluders[0]
    from aerodb.stereo.synthetic.recipe import _body

    motion = recipe_motion(recipe)
    _, uv_true, _ = marker_truth(
        calib.cameras, _body(recipe), Markers.from_layout(layout), motion["R"], motion["centre_m"]
    )
    u0, v0, u1, v1 = occ.box_px
    inside = (
        (uv_true[..., 0, 0] > u0 + 12)
        & (uv_true[..., 0, 0] < u1 - 12)
        & (uv_true[..., 0, 1] > v0 + 12)
        & (uv_true[..., 0, 1] < v1 - 12)
    )
    hidden = np.nonzero(inside[occ.frames[0] : occ.frames[1]].all(axis=0))[0]
    assert len(hidden) == 1
    m = int(hidden[0])
    during = slice(occ.frames[0], occ.frames[1])
    f_cam1 = mk.flags[during, m, 0]
    assert np.all((f_cam1 & (MarkerFlag.LOST | MarkerFlag.LOW_QUALITY)) != 0)
    assert np.all(np.isnan(mk.points[during, m]))
    assert np.all((flags[during] & TrackFlag.MARKERS_LOST) != 0)
    before = mk.flags[: occ.frames[0] - 1, m, 0]
    after = mk.flags[occ.frames[1] + 3 :, m, 0]
    assert np.all(before & MarkerFlag.DETECTED) and np.all(after & MarkerFlag.DETECTED)
    assert np.any(mk.flags[occ.frames[1] : occ.frames[1] + 3, m, 0] & MarkerFlag.ACQUIRED)
    # the other frames (and these too) keep the accuracy
    clean = (flags & (TrackFlag.MARKERS_LOST | TrackFlag.MARKERS_OUT_OF_VIEW)) == 0
    assert clean.sum() > 10
    for sel in (clean, ~clean):
        rms = _errors(table, truth, sel)
        assert rms["pitch_deg"] <= 0.02 and rms["yaw_deg"] <= 0.02
        assert rms["centre_m"] <= 0.02e-3
    # and every marker used is the right one
    used = np.isfinite(mk.points[..., 0])
    assert np.all(np.linalg.norm(mk.uv - uv_true, axis=-1)[used] < 0.5)


def test_chunks_reseed_to_the_same_answer(secchi_rec, secchi_track):
    """Chunks start afresh (full-frame detection, pose search) and agree with one long chunk."""
    pair, calib, layout = _open(secchi_rec)
    res = track(pair, calib, layout, chunk_frames=40, executor=cf.ThreadPoolExecutor(2))
    assert res.stats["chunks"] == 3 and res.stats["starts"] == 3
    a, b = res.table, secchi_track.table
    assert ((a["flags"] & int(TrackFlag.REINITIALISED)) != 0).sum() == 3
    # the refinements start from other places and converge to the same corners (2e-4 px);
    # now and then a marginal marker passes the quality gates in one run only
    for c in ("pitch_deg", "yaw_deg", "roll_deg"):
        d = np.abs(a[c] - b[c])
        assert np.mean(d < 2e-4) > 0.9
        # a marker more or less in a frame moves the pose by about its noise
        assert d.max() < (0.02 if c == "roll_deg" else 5e-3)
    np.testing.assert_allclose(a["y_m"], b["y_m"], atol=1e-6)


def test_executors_give_the_same_table(secchi_rec, secchi_track):
    """A thread pool and the default process pool give bit-identical tables; progress is
    reported per chunk up to the total."""
    pair, calib, layout = _open(secchi_rec)
    seen = []
    with cf.ThreadPoolExecutor(2) as ex:
        res = track(
            pair, calib, layout, executor=ex, workers=2, progress=lambda k, n: seen.append((k, n))
        )
    cols = ["pitch_deg", "yaw_deg", "roll_deg", "x_m", "y_m", "z_m", "rms_m", "n_markers"]
    np.testing.assert_array_equal(res.table[cols].to_numpy(), secchi_track.table[cols].to_numpy())
    assert seen == sorted(seen) and seen[-1] == (secchi_rec.n_frames, secchi_rec.n_frames)


def test_frame_range_and_offset(secchi_rec, secchi_track):
    pair, calib, layout = _open(secchi_rec)
    res = track(pair, calib, layout, frames=(30, 70), executor=cf.ThreadPoolExecutor(1))
    assert list(res.table["frame"]) == list(range(30, 70))
    ref = secchi_track.table.set_index("frame").loc[30:69]
    np.testing.assert_allclose(res.table["pitch_deg"], ref["pitch_deg"], atol=2e-4)


@pytest.mark.slow
def test_accuracy_on_ray_traced_frames(tmp_path):
    """The peer renderer: frames of the same test ray-traced (synth.render_recording, exact
    geometry, supersampled) with noise, tracked as one-frame chunks: the RMS accuracy holds
    (the centre error is 15–21 µm on these, most of it the curvature bias of the Secchi
    junctions; see the README)."""
    from aerodb.stereo.geometry.rotations import matrix_to_euler
    from aerodb.stereo.synthetic.raytrace import Sensor, render_recording
    from aerodb.stereo.synthetic.recipe import _body, recipe_cameras, recipe_layout
    from tests.aerodb.stereo.conftest import SHORT_RECIPE

    recipe = SyntheticRecipe(**SHORT_RECIPE)
    cams = recipe_cameras(recipe)
    layout = recipe_layout(recipe, cams)
    motion = recipe_motion(recipe)
    idx = [0, 45, 90]
    with cf.ProcessPoolExecutor(2) as ex:
        frames = render_recording(
            cams,
            _body(recipe),
            Markers.from_layout(layout),
            motion["R"][idx],
            motion["centre_m"][idx],
            Sensor(bits=12),
            seed=1,
            executor=ex,
        )
    for k in range(2):
        write_mraw(
            tmp_path / f"cam{k + 1}",
            frames[k],
            bit_depth=16,
            fps=recipe.fps,
            effective_bit_depth=12,
        )
    pair = RecordingPair(
        open_recording(tmp_path / "cam1.cihx"), open_recording(tmp_path / "cam2.cihx")
    )
    table = track(pair, cams, layout, chunk_frames=1, executor=cf.ThreadPoolExecutor(2)).table
    yaw, pitch, _ = matrix_to_euler(motion["R"][idx])
    assert np.sqrt(np.mean((table["pitch_deg"] - np.degrees(pitch)) ** 2)) < 0.02
    assert np.sqrt(np.mean((table["yaw_deg"] - np.degrees(yaw)) ** 2)) < 0.02
    err = table[["x_m", "y_m", "z_m"]].to_numpy() - motion["centre_m"][idx]
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.02e-3


@pytest.mark.slow
def test_dask_client(secchi_rec, secchi_track):
    """A dask.distributed Client is accepted (through its concurrent.futures executor)."""
    import distributed  # the test extra: missing, this fails instead of skipping
    pair, calib, layout = _open(secchi_rec)
    with distributed.Client(
        processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None
    ) as client:
        res = track(pair, calib, layout, executor=client, workers=2)
    np.testing.assert_allclose(res.table["pitch_deg"], secchi_track.table["pitch_deg"], atol=1e-9)


# ----------------------------------------------------------------- bad input
def test_calibration_of_another_image_size(secchi_rec):
    pair, calib, layout = _open(secchi_rec)
    cams = [c.with_(image_size=(1024, 1024)) for c in calib.cameras]
    with pytest.raises(
        TrackingError,
        match=r"calibrated for 1024x1024 px images but the "
        r"recordings are 1024x256",
    ):
        track_chunk(pair, cams, layout, 0, 10)


def test_recording_without_markers(tmp_path, secchi_rec):
    """Frames where nothing can be found: a clear error, not an all-NaN table."""
    dark = np.full((12, 256, 1024), 150, np.uint16)
    for k in (1, 2):
        write_mraw(tmp_path / f"c{k}", dark, bit_depth=16, fps=2000.0)
    pair = RecordingPair(open_recording(tmp_path / "c1.cihx"), open_recording(tmp_path / "c2.cihx"))
    _, calib, layout = _open(secchi_rec)
    with pytest.raises(TrackingError, match=r"tracking never started.*stereo candidates"):
        track(pair, calib, layout, executor=cf.ThreadPoolExecutor(1))


def test_symmetric_layout_is_refused(secchi_rec):
    """Rings of evenly spaced markers have a roll symmetry: the pose search says so."""
    pair, calib, real = _open(secchi_rec)
    r = float(np.hypot(*real.xyz_m[0, 1:]))
    sym = revolution_layout(
        sorted(set(np.round(real.xyz_m[:, 0], 6))),
        r,
        np.arange(10) * 36.0,
        kind="secchi",
        size_m=0.005,
    )
    with pytest.raises(TrackingError, match="symmetric"):
        track_chunk(pair, calib.cameras, sym, 0, 3)


def test_bad_frame_range(secchi_rec):
    pair, calib, layout = _open(secchi_rec)
    with pytest.raises(TrackingError, match=r"frame range \[100, 500\) is not inside"):
        track(pair, calib, layout, frames=(100, 500), executor=cf.ThreadPoolExecutor(1))


def test_layout_without_sizes_needs_a_radius(secchi_rec):
    pair, calib, layout = _open(secchi_rec)
    bare = MarkerLayout(
        ids=layout.ids, kinds=layout.kinds, xyz_m=layout.xyz_m, normals=layout.normals
    )
    with pytest.raises(TrackingError, match="no marker size_m"):
        track_chunk(pair, calib.cameras, bare, 0, 3)
    ct = track_chunk(pair, calib.cameras, bare, 0, 3, TrackerConfig(marker_radius_px=11.4))
    assert np.isfinite(ct.rotation).all()


def test_config_checks():
    with pytest.raises(TrackingError, match="max_view_angle_deg"):
        TrackerConfig(max_view_angle_deg=95)
    with pytest.raises(TrackingError, match="min_markers"):
        TrackerConfig(min_markers=2)


def test_short_recipe_is_paper_like():
    """The fixtures' recipe is the acceptance's: 2°, 29.7 Hz, A = −11 1/s, some roll drift."""
    from tests.aerodb.stereo.conftest import SHORT_RECIPE

    r = SyntheticRecipe(**SHORT_RECIPE)
    assert (r.amplitude_deg, r.frequency_hz, r.damping_per_s) == (2.0, 29.7, -11.0)
    assert r.roll_rate_deg_s != 0 and r.noise and r.bit_depth == 12
