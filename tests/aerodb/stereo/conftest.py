"""Fixtures of the stereo tests: a seeded generator, a small synthetic rig, the cube target,
rendered views."""

from __future__ import annotations

import numpy as np
import pytest

from aerodb.stereo.calibration.target import cube_target
from aerodb.stereo.synthetic.raytrace import Sensor, render_target, stereo_rig

SQUARE = 0.01
SQUARES = 8
L = SQUARE * SQUARES


@pytest.fixture(scope="session")
def cube():
    """The paper's 3-D target: three inner cube faces, 8 × 8 squares of 10 mm."""
    return cube_target(SQUARE, SQUARES)


@pytest.fixture(scope="session")
def small_rig():
    """Two 384² cameras (32 µm pixels, 105 mm) 1.2 m from the cube, 30° apart."""
    return stereo_rig(
        image_size=(384, 384),
        pixel_pitch=32e-6,
        target=(0.35 * L,) * 3,
        view_direction=(1.0, 1.0, 1.0),
    )


@pytest.fixture(scope="session")
def cube_images(small_rig, cube):
    """12-bit renders of the cube in both cameras (noise and 0.7 px blur)."""
    return [
        render_target(cam, cube, Sensor(bits=12), seed=(7, k)) for k, cam in enumerate(small_rig)
    ]


@pytest.fixture(scope="session")
def cube_picks(small_rig, cube):
    """True extreme corners of each face, with 1 px of 'manual' pick noise."""
    rng = np.random.default_rng(5)
    return [
        {f.name: cam.project(f.extreme_points()) + rng.normal(0, 1.0, (4, 2)) for f in cube.faces}
        for cam in small_rig
    ]


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator (each test gets the same stream)."""
    return np.random.default_rng(20240506)


# ------------------------------------------------ synthetic MiRo recordings (tracking)
import concurrent.futures as _cf  # noqa: E402

from aerodb.stereo.synthetic.recipe import SyntheticRecipe, render_recipe  # noqa: E402

#: a short paper-like test: 2°, 29.7 Hz, A = −11 1/s, roll drift, 2000 fps, 1024 × 256
SHORT_RECIPE = dict(duration_s=0.06, t_perturbation_s=0.0, phase_deg=30.0, seed=3)


def _render(tmp_path_factory, name: str, **kw):
    recipe = SyntheticRecipe.from_mapping({**SHORT_RECIPE, **kw}, where=f"fixture {name}")
    with _cf.ThreadPoolExecutor(2) as ex:
        return render_recipe(recipe, tmp_path_factory.mktemp(name), executor=ex)


@pytest.fixture(scope="session")
def secchi_rec(tmp_path_factory):
    """120 frame pairs of the paper-like oscillation with Secchi markers."""
    return _render(tmp_path_factory, "secchi", markers="secchi")


@pytest.fixture(scope="session")
def dot_rec(tmp_path_factory):
    """The same motion and noise with hand-painted dots."""
    return _render(tmp_path_factory, "dot", markers="dot")


@pytest.fixture(scope="session")
def occluded_rec(tmp_path_factory):
    """Secchi markers; the window is moved down so that the upper markers leave it as the
    model pitches, and an object hides one marker from camera 1 in frames 40-80."""
    return _render(
        tmp_path_factory,
        "occluded",
        markers="secchi",
        roi_origin_px=[0, 430],
        occluders=[{"camera": 1, "box_px": [615, 95, 662, 145], "t_s": [0.02, 0.04]}],
        label="occlusion test",
    )
