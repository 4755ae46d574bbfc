"""Synthetic MiRo recipes: the format, the motion (Eq 12 exactly), what render_recipe writes."""

import concurrent.futures as cf
import json

import numpy as np
import pytest

from aerodb.errors import ConfigError
from aerodb.stereo.attitude.layout import read_layout
from aerodb.stereo.attitude.table import read_attitude
from aerodb.stereo.calibration.calibfile import load_calibration
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.mraw import read_photron_header
from aerodb.stereo.synthetic.raytrace import Markers, Sensor
from aerodb.stereo.synthetic.recipe import (
    SyntheticRecipe,
    recipe_cameras,
    recipe_layout,
    recipe_motion,
    render_recipe,
)
from aerodb.stereo.synthetic.sprites import SpriteScene, render_frames


def test_defaults_are_the_paper_setup():
    r = SyntheticRecipe()
    assert r.n_frames == 700 and r.fps == 2000.0
    assert r.image_size_px == (1024, 256) and r.roi_origin == (0, 384)
    cams = recipe_cameras(r)
    assert [c.image_size for c in cams] == [(1024, 256)] * 2
    axes = [c.R[2] for c in cams]
    assert np.degrees(np.arccos(axes[0] @ axes[1])) == pytest.approx(30.0)
    assert np.linalg.norm(cams[0].center) == pytest.approx(1.2)
    assert cams[0].alpha_u == pytest.approx(0.105 / 20e-6)


def test_from_mapping_and_back():
    table = {
        "frequency_hz": 29.86,
        "damping_per_s": -11.09,
        "markers": "dot",
        "image_size_px": [512, 200],
        "roi_origin_px": [256, 400],
        "stations_m": [-0.05, 0.0],
        "seed": 4,
        "noise": False,
        "occluders": [{"camera": 2, "box_px": [1, 2, 30, 40], "t_s": [0.01, 0.02]}],
    }
    r = SyntheticRecipe.from_mapping(table, where="case.toml [miro.tests] t2.synthetic")
    assert (r.frequency_hz, r.damping_per_s, r.markers, r.seed) == (29.86, -11.09, "dot", 4)
    assert r.roi_origin == (256, 400) and r.stations_m == (-0.05, 0.0)
    occ = r.occluders[0]
    assert occ.camera == 1 and occ.box_px == (1, 2, 30, 40) and occ.frames == (20, 40)
    again = SyntheticRecipe.from_mapping(r.to_mapping())
    assert again == r
    json.dumps(r.to_mapping())  # JSON-friendly


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"frequncy_hz": 30.0}, r"t2\.synthetic: unknown key 'frequncy_hz'"),
        ({"frequency_hz": "30"}, r"t2\.synthetic: frequency_hz must be a number"),
        ({"damping_per_s": 11.0}, r"damping_per_s = 11.0 must be <= 0"),
        ({"markers": "ring"}, r"markers = 'ring' must be 'dot' or 'secchi'"),
        ({"seed": 1.5}, r"seed must be an integer"),
        ({"noise": 1}, r"noise must be true or false"),
        ({"image_size_px": [1024]}, r"image_size_px must be two integers"),
        ({"roi_origin_px": [900, 0]}, r"roi_origin_px = \[900, 0\] puts the 1024x256 window"),
        ({"rig": "mine"}, r"the only rig preset is 'paper'"),
        ({"duration_s": 0.001}, r"at least 8 are needed"),
        ({"storage_bits": 8}, r"storage_bits = 8 must be 8, 12 or 16 and hold bit_depth = 12"),
        (
            {"occluders": [{"camera": 3, "box_px": [0, 0, 1, 1], "t_s": [0, 1]}]},
            r"occluders\[0\]\.camera must be 1 or 2",
        ),
        ({"occluders": [{"camera": 1, "t_s": [0, 1]}]}, r"occluders\[0\]: missing key 'box_px'"),
        ({"stations_m": [0.5]}, r"stations_m .* must lie on the body"),
        ("not a table", r"must be a table"),
    ],
)
def test_bad_recipes_name_the_key(table, match):
    with pytest.raises(ConfigError, match=match):
        r = SyntheticRecipe.from_mapping(table, where="t2.synthetic")
        recipe_layout(r)


def test_motion_is_eq12_exactly():
    r = SyntheticRecipe(
        frequency_hz=29.86,
        damping_per_s=-11.09,
        amplitude_deg=2.0,
        phase_deg=35.0,
        offset_deg=0.1,
        t_perturbation_s=0.02,
        perturbation_deg=1.0,
        roll_rate_deg_s=20.0,
        roll_deg=5.0,
    )
    m = recipe_motion(r)
    t = m["t_s"]
    np.testing.assert_allclose(np.diff(t), 1 / 2000.0)
    eq12 = np.radians(0.1) + np.exp(-11.09 * t) * np.radians(2.0) * np.sin(
        2 * np.pi * 29.86 * t + np.radians(35.0)
    )
    after = t >= 0.02
    np.testing.assert_allclose(m["pitch_rad"][after], eq12[after], atol=1e-15)
    # the perturbation's transient fades into Eq 12 smoothly
    dev = m["pitch_rad"] - eq12
    early = ~after
    np.testing.assert_allclose(dev[early], np.radians(1.0) * (1 - t[early] / 0.02) ** 3, atol=1e-15)
    np.testing.assert_allclose(np.degrees(m["roll_rad"]), 5.0 + 20.0 * t)
    assert np.max(np.abs(m["centre_m"])) <= 1e-4 + 1e-12
    assert np.max(np.abs(m["centre_m"])) > 0.3e-4
    # yaw: same A and B, its own amplitude and phase
    yaw = (
        np.exp(-11.09 * t)
        * np.radians(r.yaw_amplitude_deg)
        * np.sin(2 * np.pi * 29.86 * t + np.radians(r.yaw_phase_deg))
    )
    np.testing.assert_allclose(m["yaw_rad"], yaw, atol=1e-15)


def test_layout_has_no_symmetry_and_sees_both_cameras():
    r = SyntheticRecipe()
    lay = recipe_layout(r)
    assert len(lay) == 50 and set(lay.kinds) == {"secchi"}
    np.testing.assert_allclose(np.linalg.norm(lay.xyz_m[:, 1:], axis=1), 0.02)
    phi = np.sort(np.degrees(np.arctan2(lay.xyz_m[:10, 1], -lay.xyz_m[:10, 2])) % 360)
    assert np.ptp(np.diff(phi)) > 3.0  # not evenly spaced
    assert lay.visibility.all(axis=1).sum() >= 15


@pytest.mark.parametrize(("storage", "header"), [(16, "cihx"), (12, "cih")])
def test_render_recipe_writes_a_test(tmp_path, storage, header):
    r = SyntheticRecipe(duration_s=0.005, storage_bits=storage, header=header, seed=2)
    seen = []
    with cf.ThreadPoolExecutor(2) as ex:
        rec = render_recipe(
            r, tmp_path, executor=ex, progress=lambda k, n: seen.append((k, n)), block_frames=4
        )
    assert seen[-1] == (20, 20) and seen == sorted(seen)
    assert rec.cam1.suffix == f".{header}" and rec.n_frames == 10
    for path in (rec.cam1, rec.cam2):
        h = read_photron_header(path)
        assert (h.n_frames, h.width, h.height, h.fps) == (10, 1024, 256, 2000.0)
        assert h.bit_depth == storage and h.effective_bit_depth == 12
        assert h.shutter_s == pytest.approx(0.5e-6)
        assert b"SYNTHETIC recording" in path.read_bytes()
    calib = load_calibration(rec.calibration)
    assert "tunnel axes" in calib.world and "synthetic" in calib.method
    lay = read_layout(rec.layout)
    assert "SYNTHETIC" in lay.name
    truth = read_attitude(rec.truth)
    m = recipe_motion(r)
    np.testing.assert_allclose(np.radians(truth["pitch_deg"]), m["pitch_rad"], atol=1e-12)
    np.testing.assert_allclose(truth["alpha_deg"], truth["pitch_deg"], atol=1e-12)
    np.testing.assert_allclose(truth["x_m"], m["centre_m"][:, 0])
    assert truth.attrs["synthetic"] is True
    meta = json.loads(rec.recipe_file.read_text())
    assert meta["synthetic"] and SyntheticRecipe.from_mapping(meta["recipe"]) == r
    # the recordings hold exactly the rendered frames (bit-exact write and read)
    cams = recipe_cameras(r)
    scene = SpriteScene(rec_body(r), Markers.from_layout(lay))
    sensor = Sensor(
        bits=12,
        full_well_e=r.full_well_e,
        read_noise_e=r.read_noise_e,
        blur_sigma_px=r.blur_sigma_px,
    )
    for k, path in enumerate((rec.cam1, rec.cam2)):
        expect = render_frames(
            cams[k], scene, m["R"], m["centre_m"], sensor, seed=r.seed, camera_index=k
        )
        np.testing.assert_array_equal(open_recording(path).frames(0, 10), expect)


def rec_body(r):
    from aerodb.stereo.synthetic.recipe import _body

    return _body(r)


def test_rendering_does_not_depend_on_the_executor(tmp_path):
    r = SyntheticRecipe(duration_s=0.004)
    a = render_recipe(r, tmp_path / "a", executor=cf.ThreadPoolExecutor(1), block_frames=3)
    b = render_recipe(r, tmp_path / "b", executor=cf.ProcessPoolExecutor(2), block_frames=8)
    for x, y in ((a.cam1, b.cam1), (a.cam2, b.cam2)):
        assert x.with_suffix(".mraw").read_bytes() == y.with_suffix(".mraw").read_bytes()
        assert x.read_bytes() == y.read_bytes()  # the header too (fixed date)


def test_a_stored_render_is_found_only_for_its_own_complete_recipe(tmp_path):
    from aerodb.stereo.synthetic.recipe import SyntheticRecipe, load_rendered, render_recipe

    recipe = SyntheticRecipe.from_mapping({"duration_s": 0.005, "fps": 2000.0, "seed": 2})
    assert load_rendered(recipe, tmp_path / "none") is None
    made = render_recipe(recipe, tmp_path / "r")
    found = load_rendered(recipe, tmp_path / "r")
    assert found is not None
    for name in ("cam1", "cam2", "calibration", "layout", "truth", "recipe_file"):
        assert getattr(found, name) == getattr(made, name)
    assert found.n_frames == made.n_frames == 10
    other = SyntheticRecipe.from_mapping({"duration_s": 0.005, "fps": 2000.0, "seed": 3})
    assert load_rendered(other, tmp_path / "r") is None  # another recipe: render it
    (tmp_path / "r" / "cam2.mraw").unlink()
    assert load_rendered(recipe, tmp_path / "r") is None  # an incomplete render
