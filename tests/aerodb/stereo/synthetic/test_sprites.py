"""The sprite renderer against its peer, the ray tracer of aerodb.stereo.synthetic.raytrace, on the same frames.

The ray tracer intersects every (supersampled) ray with the body and evaluates
the markers on the surface; the sprite renderer does that only in small
windows and replaces the supersampling and blur by Gaussian edge profiles.
Both are rendered noise-free here, then compared pixel by pixel and through
the marker centres our detectors find in them.
"""

import numpy as np
import pytest

from aerodb.stereo.attitude.layout import revolution_layout
from aerodb.stereo.geometry.rotations import euler_to_matrix
from aerodb.stereo.synthetic.raytrace import (
    BodyOfRevolution,
    Markers,
    Sensor,
    marker_truth,
    paper_rig,
    render_body,
)
from aerodb.stereo.synthetic.sprites import (
    Occluder,
    SpriteScene,
    dot_harmonics,
    expose,
    reflectance_frames,
    render_frames,
    silhouette_edges,
)
from aerodb.stereo.tracking.detect import DetectorConfig, detect_in_windows

BODY = BodyOfRevolution.ogive_cylinder(0.04, 0.22, 0.08, cg_from_base=0.104)
POSE = (euler_to_matrix(0.01, 0.025, 0.15), np.array([1e-4, -5e-5, 8e-5]))


def _layout(kind):
    # one ring: a marker facing the camera, one 40° round the body, one at 70°
    return revolution_layout([-0.02], 0.02, [-90.0, -130.0, -160.0], kind=kind, size_m=0.005)


def _crop(cam, centre_uv, size):
    """A region of interest of ``cam`` centred on a pixel (what the SA-Z records)."""
    w, h = size
    x0 = int(round(centre_uv[0])) - w // 2
    y0 = int(round(centre_uv[1])) - h // 2
    return cam.with_(image_size=(w, h), u0=cam.u0 - x0, v0=cam.v0 - y0)


@pytest.fixture(scope="module", params=["secchi", "dot"])
def pair_of_renders(request):
    kind = request.param
    cam = paper_rig(view_direction=(0.0, -1.0, 0.0), up=(0.0, 0.0, -1.0))[0]
    layout = _layout(kind)
    markers = Markers.from_layout(layout)
    R, t = POSE
    _, uv, _ = marker_truth([cam], BODY, markers, R[None], t[None])
    roi = _crop(cam, uv[0, :2, 0].mean(axis=0), (48, 112))
    sensor = Sensor(noise=False, supersample=16, bits=16)
    rt = render_body(roi, BODY, markers, R, t, sensor).astype(float)
    sp = expose(
        reflectance_frames(roi, SpriteScene(BODY, markers), R[None], t[None], sensor), sensor
    )[0].astype(float)
    world, uv, vis = marker_truth([roi], BODY, markers, R[None], t[None])
    n = R @ layout.normals.T
    to_cam = roi.center - world[0]
    cos = np.einsum("in,ni->n", n, to_cam) / np.linalg.norm(to_cam, axis=1)
    return kind, roi, rt, sp, uv[0, :, 0], cos


def test_images_agree(pair_of_renders):
    """Pixel by pixel: the same scene (mean difference < 1 % of the marker contrast)."""
    kind, _, rt, sp, _, _ = pair_of_renders
    contrast = 0.92 * 65535
    diff = np.abs(rt - sp)
    assert diff.mean() < 0.01 * contrast
    assert np.percentile(diff, 99) < 0.15 * contrast  # only along edges
    np.testing.assert_allclose(sp.mean(), rt.mean(), rtol=0.02)  # same amount of white


def test_detected_centres_agree(pair_of_renders):
    """The marker centres found in both images agree, for markers within 45° of the camera:
    dots to 0.02 px; Secchi markers to 0.08 px — the ray-traced junctions of oblique markers
    sit up to 0.07 px off along the generator line, a shift that does not change with the
    ray tracer's sampling or blur and that the sprites do not have (see the README)."""
    kind, roi, rt, sp, truth, cos = pair_of_renders
    cfg = DetectorConfig(marker_radius_px=11.4)
    sel = np.nonzero(cos > np.cos(np.radians(45)))[0]
    assert len(sel) == 2
    found = [
        detect_in_windows(img[None], np.zeros(len(sel), int), truth[sel], [kind] * len(sel), cfg)
        for img in (rt, sp)
    ]
    assert all(f.ok.all() for f in found)
    tol = 0.08 if kind == "secchi" else 0.02
    np.testing.assert_allclose(found[0].uv, found[1].uv, atol=tol)
    # both near the true projection (dots: the disc on the cylinder is seen off-centre)
    assert np.abs(found[1].uv - truth[sel]).max() < (0.1 if kind == "secchi" else 0.5)


def test_silhouette_matches_the_ray_tracer():
    cam = paper_rig(view_direction=(0.0, -1.0, 0.0), up=(0.0, 0.0, -1.0))[1]
    roi = cam.with_(image_size=(1024, 256), v0=cam.v0 - 384)
    R, t = POSE
    top, bot = silhouette_edges(roi, BODY, R[None], t[None])
    # the ray tracer's silhouette along a few columns: the first and last rows that hit
    # the body, by bisection on single rays
    from aerodb.stereo.synthetic.raytrace import _shade_body  # noqa: PLC2701 (the peer's own shading)

    shade = _shade_body(BODY, Markers(np.zeros((0, 3)), ()), R, t)
    for u in (150.0, 500.0, 900.0):
        vs = np.arange(0.0, 256.0, 0.05)
        d = roi.rays(np.stack([np.full_like(vs, u), vs], -1))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        hit = shade(roi.center, d) > 0.04
        first, last = vs[hit][0], vs[hit][-1]
        assert top[0, int(u)] == pytest.approx(first, abs=0.1)
        assert bot[0, int(u)] == pytest.approx(last, abs=0.1)


def test_noise_statistics():
    """Photon (Poisson, as a Gaussian of variance e) plus read noise, in grey levels."""
    s = Sensor(bits=16, full_well_e=10000, read_noise_e=20)
    img = expose(np.full((4, 128, 128), 0.3, np.float32), s, [(1, 0, f) for f in range(4)])
    e = 0.3 * s.full_well_e
    assert img.mean() == pytest.approx(0.3 * 65535, rel=2e-3)
    assert img.std() == pytest.approx(np.sqrt(e + 400) / s.full_well_e * 65535, rel=0.02)
    # the tails are Gaussian out to 4σ (the inverse-CDF table)
    z = (img.astype(float) - img.mean()) / img.std()
    assert np.mean(np.abs(z) > 3) == pytest.approx(2.7e-3, rel=0.3)


def test_frames_do_not_depend_on_blocking():
    cam = paper_rig(view_direction=(0.0, -1.0, 0.0), up=(0.0, 0.0, -1.0))[0]
    roi = cam.with_(image_size=(256, 128), u0=cam.u0 - 600, v0=cam.v0 - 450)
    scene = SpriteScene(BODY, Markers.from_layout(_layout("secchi")))
    R = euler_to_matrix(np.zeros(6), np.linspace(0, 0.02, 6), np.zeros(6))
    t = np.zeros((6, 3))
    whole = render_frames(roi, scene, R, t, seed=5, camera_index=1)
    parts = [
        render_frames(
            roi, scene, R[a:b], t[a:b], seed=5, camera_index=1, frame_numbers=np.arange(a, b)
        )
        for a, b in ((0, 2), (2, 6))
    ]
    np.testing.assert_array_equal(whole, np.concatenate(parts))
    other = render_frames(roi, scene, R, t, seed=6, camera_index=1)
    assert not np.array_equal(whole, other)


def test_occluder_hides_its_box_in_its_frames():
    cam = paper_rig(view_direction=(0.0, -1.0, 0.0), up=(0.0, 0.0, -1.0))[0]
    roi = cam.with_(image_size=(256, 128), u0=cam.u0 - 600, v0=cam.v0 - 450)
    scene = SpriteScene(BODY, Markers.from_layout(_layout("dot")))
    R = np.repeat(np.eye(3)[None], 4, axis=0)
    occ = Occluder(camera=0, box_px=(10, 20, 50, 60), frames=(1, 3), reflectance=0.5)
    img = reflectance_frames(roi, scene, R, np.zeros((4, 3)), occluders=[occ], camera_index=0)
    assert np.all(img[1:3, 20:60, 10:50] == np.float32(0.5))
    assert not np.any(img[[0, 3], 20:60, 10:50] == np.float32(0.5))
    other = reflectance_frames(roi, scene, R, np.zeros((4, 3)), occluders=[occ], camera_index=1)
    assert not np.any(other == np.float32(0.5))


def test_hand_painted_dots():
    """Irregular dots: the requested RMS irregularity, and the rendered area is the analytic
    area of the shape, π ρ0² (1 + ½ Σ (a_k² + b_k²))."""
    rng = np.random.default_rng(2)
    shape = dot_harmonics(3, 0.08, rng)
    rms = np.sqrt(0.5 * np.sum(shape**2, axis=(1, 2)))
    np.testing.assert_allclose(rms, 0.08)
    cam = paper_rig(view_direction=(0.0, -1.0, 0.0), up=(0.0, 0.0, -1.0))[0]
    markers = Markers(positions=[[-0.02, -0.02, 0.0]], kinds=("dot",), radius=0.0025)
    _, uv, _ = marker_truth([cam], BODY, markers, np.eye(3)[None], np.zeros((1, 3)))
    roi = _crop(cam, uv[0, 0, 0], (64, 64))
    plain = reflectance_frames(roi, SpriteScene(BODY, markers), np.eye(3)[None], np.zeros((1, 3)))
    odd = reflectance_frames(
        roi, SpriteScene(BODY, markers, shape[:1]), np.eye(3)[None], np.zeros((1, 3))
    )
    white = [(img[0] - 0.06).sum() for img in (plain, odd)]
    expected = 1 + 0.5 * np.sum(shape[0] ** 2)
    assert white[1] / white[0] == pytest.approx(expected, rel=0.01)
