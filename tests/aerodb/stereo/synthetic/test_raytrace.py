import concurrent.futures as cf

import numpy as np
import pytest

from aerodb.stereo.calibration.checkerboard import associate_face
from aerodb.stereo.calibration.target import cube_target
from aerodb.stereo.geometry.features import harris_corners, refine_corners
from aerodb.stereo.geometry.rotations import euler_to_matrix
from aerodb.stereo.synthetic.raytrace import (
    BodyOfRevolution,
    Markers,
    Sensor,
    marker_truth,
    paper_rig,
    render_body,
    render_recording,
    render_target,
    ring_markers,
    stereo_rig,
)


@pytest.fixture(scope="module")
def body_rig():
    """The paper's geometry (1.2 m, 30°) on 384² sensors with 57 µm pixels."""
    return stereo_rig(image_size=(384, 384), pixel_pitch=57e-6)


@pytest.fixture(scope="module")
def body():
    return BodyOfRevolution.ogive_cylinder(calibre=0.04, length=0.2, nose_length=0.08)


@pytest.mark.parametrize(("bits", "dtype"), [(8, np.uint8), (12, np.uint16), (16, np.uint16)])
def test_bit_depths(small_rig, cube, bits, dtype):
    img = render_target(small_rig[0], cube, Sensor(bits=bits, supersample=2))
    assert img.dtype == dtype
    assert img.max() <= 2**bits - 1
    assert img.max() > 0.8 * (2**bits - 1)  # light squares at reflectance 0.9


def test_photon_and_read_noise(small_rig, cube):
    """Noise in a uniform patch (the background, reflectance 0.3) is Poisson + read noise."""
    s = Sensor(bits=16, full_well_e=10000, read_noise_e=20, supersample=2)
    img = render_target(small_rig[0], cube, s, seed=3, background=0.3).astype(float)
    patch = img[:40, :40]  # a corner of the image sees no face
    e = 0.3 * s.full_well_e
    expected = np.sqrt(e + s.read_noise_e**2) / s.full_well_e * (2**16 - 1)
    assert patch.mean() == pytest.approx(0.3 * (2**16 - 1), rel=0.01)
    assert patch.std() == pytest.approx(expected, rel=0.05)


def test_distorted_render_corners_match_projection(cube):
    cam, _ = stereo_rig(
        image_size=(384, 384),
        pixel_pitch=32e-6,
        target=(0.028,) * 3,
        view_direction=(1.0, 1.0, 1.0),
        dist=[-3.0, 20.0, 0.002, -0.001, 0.0],
    )
    img = render_target(cam, cube, Sensor(bits=12, supersample=5), seed=4)
    cand = harris_corners(img, min_distance=2, threshold_rel=0.001)
    errs = []
    for f in cube.faces:
        fc = associate_face(img, f, cam.project(f.extreme_points()), cand)
        errs.append(fc.uv - cam.project(f.points()[fc.index]))
    e = np.concatenate(errs)
    # the distortion moves the corners by pixels, the render puts them where project() says
    shift = np.abs(
        cam.project(cube.points()) - cam.with_(dist=np.zeros(5)).project(cube.points())
    ).max()
    assert shift > 1.0
    assert np.sqrt(np.mean(np.sum(e**2, axis=1))) < 0.06


def test_secchi_and_dot_markers_at_truth(body_rig, body):
    cam = body_rig[0]
    # two markers facing camera 1: a Secchi disc and a white dot
    toward = -cam.center / np.linalg.norm(cam.center)  # from the camera towards the model
    phi = np.arctan2(-toward[2], -toward[1])  # azimuth of the body side facing the camera
    r = body.radius(0.0)
    pos = np.array(
        [[-0.03, r * np.cos(phi), r * np.sin(phi)], [0.03, r * np.cos(phi), r * np.sin(phi)]]
    )
    mk = Markers(positions=pos, kinds=("secchi", "dot"), radius=0.006)
    R, t = np.eye(3), np.zeros(3)
    img = render_body(cam, body, mk, R, t, Sensor(bits=12), seed=1).astype(float)
    _, uv, vis = marker_truth([cam], body, mk, R[None], t[None])
    assert vis[0, :, 0].all()
    q = refine_corners(img, uv[0, 0, 0][None] + [1.0, -0.8], 4)[0]
    np.testing.assert_allclose(q, uv[0, 0, 0], atol=0.1)
    u0, v0 = np.round(uv[0, 1, 0]).astype(int)
    win = img[v0 - 12 : v0 + 13, u0 - 12 : u0 + 13]
    w = np.clip(win - np.median(img), 0, None)
    vv, uu = np.mgrid[v0 - 12 : v0 + 13, u0 - 12 : u0 + 13]
    centroid = np.array([(w * uu).sum() / w.sum(), (w * vv).sum() / w.sum()])
    np.testing.assert_allclose(centroid, uv[0, 1, 0], atol=0.3)


def test_marker_visibility(body_rig, body):
    mk = ring_markers(body, [0.0], per_ring=8, kind="dot")
    _, uv, vis = marker_truth(body_rig, body, mk, np.eye(3)[None], np.zeros((1, 3)))
    assert uv.shape == (1, 8, 2, 2)
    assert 2 <= vis[0, :, 0].sum() <= 5  # roughly the half ring facing the camera
    c, n, _, _ = body.surface_frame(mk.positions)
    facing = (body_rig[0].center - c) @ n.T
    np.testing.assert_array_equal(vis[0, :, 0], np.diag(facing) > 0)


def test_recording_through_executor_is_deterministic(body_rig, body):
    mk = ring_markers(body, [-0.05, 0.0, 0.05], per_ring=4, kind="secchi", radius=0.005)
    R = euler_to_matrix(np.array([0.0, 0.01]), np.array([0.02, -0.01]), np.array([0.0, 0.3]))
    t = np.zeros((2, 3))
    cams = [
        c.with_(image_size=(96, 96), u0=47.5, v0=47.5, alpha_u=c.alpha_u / 4, alpha_v=c.alpha_v / 4)
        for c in body_rig
    ]
    s = Sensor(bits=8, supersample=3)
    with cf.ThreadPoolExecutor(2) as ex:
        rec = render_recording(cams, body, mk, R, t, s, seed=9, executor=ex)
    assert rec.shape == (2, 2, 96, 96) and rec.dtype == np.uint8
    np.testing.assert_array_equal(
        rec[1, 0], render_body(cams[1], body, mk, R[0], t[0], s, seed=(9, 1, 0))
    )
    assert not np.array_equal(rec[0, 0], rec[0, 1])  # the body moved


def test_bad_inputs():
    with pytest.raises(ValueError, match="bits must be 8, 12 or 16"):
        Sensor(bits=10)
    with pytest.raises(ValueError, match="x must increase"):
        BodyOfRevolution(x=[0, 0], r=[1, 1])
    with pytest.raises(ValueError, match="one of 'dot'/'secchi'"):
        Markers(positions=np.zeros((2, 3)), kinds=("dot", "square"))


@pytest.mark.slow
def test_paper_setup_render_corners():
    """The paper's rig at full size (1024², 20 µm, 105 mm, 1.2 m): corners < 0.05 px RMS."""
    tg = cube_target(0.01, 15)
    errs = []
    for cam in paper_rig(target=(0.06,) * 3, view_direction=(1.0, 1.0, 1.0)):
        img = render_target(cam, tg, Sensor(bits=12, supersample=6), seed=11)
        cand = harris_corners(img, min_distance=2, threshold_rel=0.001)
        for f in tg.faces:
            fc = associate_face(img, f, cam.project(f.extreme_points()), cand)
            assert len(fc.index) == fc.n_expected
            errs.append(fc.uv - cam.project(f.points()[fc.index]))
    e = np.concatenate(errs)
    assert np.sqrt(np.mean(np.sum(e**2, axis=1))) < 0.05


def test_markers_from_a_layout(body):
    """A marker layout (aerodb.stereo.attitude.layout) plugs into the renderer's truth."""
    from aerodb.stereo.attitude.layout import revolution_layout

    st = np.array([-0.05, 0.0, 0.01])  # on the cylinder (the ogive starts at x = 0.02 m)
    lay = revolution_layout(st, body.radius(st), [0, 90, 180, 270], kind="dot", size_m=0.008)
    mk = Markers.from_layout(lay)
    assert len(mk) == 12 and set(mk.kinds) == {"dot"}
    np.testing.assert_allclose(mk.radius, 0.004)
    c, n, _, _ = body.surface_frame(mk.positions)
    np.testing.assert_allclose(c, lay.xyz_m, atol=1e-12)  # already on the surface
    np.testing.assert_allclose(n, lay.normals, atol=1e-12)
