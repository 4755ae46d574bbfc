"""Marker detection: X-junction refinement, Gaussian dot fit, full-frame search, quality gates.

Truths: analytic images (an X-junction or a spot at a known sub-pixel place,
blurred by a Gaussian CDF edge profile), and the synthetic rig's marker
projections (:func:`aerodb.stereo.synthetic.raytrace.marker_truth`).  Peer: the
cornerSubPix-like refinement of :mod:`aerodb.stereo.geometry.features`.
"""

import numpy as np
import pytest
from scipy.special import ndtr

from aerodb.errors import TrackingError
from aerodb.stereo.geometry.features import refine_corners
from aerodb.stereo.tracking.detect import (
    DetectorConfig,
    detect_in_windows,
    detect_markers,
    extract_windows,
    fit_gaussian_windows,
    refine_secchi_windows,
)

S = 41
C0 = 20.0


def x_junction(cx, cy, *, angle=0.3, sigma=0.76, lo=200.0, hi=3700.0, skew=0.0):
    """Quadrant pattern centred at (cx, cy), edges blurred by Φ(d/σ)."""
    jj, ii = np.meshgrid(np.arange(S, dtype=float), np.arange(S, dtype=float))
    x, y = jj - cx, ii - cy
    a = -x * np.sin(angle) + y * np.cos(angle)
    b = x * np.cos(angle + skew) + y * np.sin(angle + skew)
    pa, pb = ndtr(a / sigma), ndtr(b / sigma)
    return lo + (hi - lo) * (pa * pb + (1 - pa) * (1 - pb))


def gaussian_spot(cx, cy, *, sx=4.0, sy=2.5, rho=0.3, amp=3000.0, bg=200.0):
    jj, ii = np.meshgrid(np.arange(S, dtype=float), np.arange(S, dtype=float))
    x, y = jj - cx, ii - cy
    cov = np.array([[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]])
    p, q, _, r = np.linalg.inv(cov).ravel()
    return bg + amp * np.exp(-0.5 * (p * x * x + 2 * q * x * y + r * y * y))


def disc(cx, cy, radius=9.0, sigma=0.76, lo=200.0, hi=3700.0):
    jj, ii = np.meshgrid(np.arange(S, dtype=float), np.arange(S, dtype=float))
    return lo + (hi - lo) * ndtr((radius - np.hypot(jj - cx, ii - cy)) / sigma)


CFG = DetectorConfig(marker_radius_px=11.0)


@pytest.mark.parametrize(("dx", "dy"), [(0.0, 0.0), (0.37, -0.21), (-0.45, 0.49)])
def test_x_junction_is_found_where_it_is(dx, dy):
    img = x_junction(C0 + dx, C0 + dy)
    det = refine_secchi_windows(img[None], [[C0, C0]], CFG)
    assert det.ok[0]
    np.testing.assert_allclose(det.uv[0], [C0 + dx, C0 + dy], atol=2e-3)
    assert det.xness[0] > 10 and det.contrast[0] > 0.8 * 3500


def test_no_pixel_locking_unlike_cornersubpix():
    """Moving the junction across a pixel: our error stays flat (< 0.003 px peak to peak);
    the bilinear resampling of cornerSubPix (corners.refine_corners, the peer) locks to the
    grid by a few hundredths — why the tracker uses the pixel-grid estimator."""
    ours, peer = [], []
    for f in np.linspace(0.0, 1.0, 21):
        truth = np.array([C0 + 0.3 * f, C0 + f])
        img = x_junction(*truth)
        ours.append(refine_secchi_windows(img[None], [[C0, C0]], CFG).uv[0] - truth)
        peer.append(refine_corners(img, [[C0, C0]], 5)[0] - truth)
    ours, peer = np.array(ours), np.array(peer)
    assert np.ptp(ours, axis=0).max() < 3e-3
    assert np.abs(ours).max() < 3e-3
    assert np.ptp(peer, axis=0).max() > 0.015
    # the peer agrees within its own locking amplitude
    assert np.abs(peer).max() < 0.06


def test_oblique_junction_and_noise():
    """Non-orthogonal edges (a marker seen at an angle) and photon noise: unbiased, and the
    scatter over noise draws is what the residual says."""
    rng = np.random.default_rng(1)
    truth = np.array([C0 + 0.2, C0 - 0.3])
    base = x_junction(*truth, skew=0.5)
    errs = []
    for _ in range(40):
        img = base + rng.normal(0, np.sqrt(base / 4.9))  # 20 000 e⁻ full well in 12 bit
        errs.append(refine_secchi_windows(img[None], [[C0, C0]], CFG).uv[0] - truth)
    errs = np.array(errs)
    assert np.all(np.abs(errs.mean(axis=0)) < 0.01)
    assert np.all(errs.std(axis=0) < 0.03)


@pytest.mark.parametrize(
    ("name", "image"),
    [
        ("L-corner", None),
        ("edge", None),
        ("flat", None),
        ("low contrast", None),
    ],
)
def test_quality_gates_reject_what_is_not_an_x_junction(name, image):
    jj, ii = np.meshgrid(np.arange(S, dtype=float), np.arange(S, dtype=float))
    img = {
        "L-corner": 200 + 3500 * ndtr((jj - C0) / 0.76) * ndtr((ii - C0) / 0.76),
        "edge": 200 + 3500 * ndtr((jj - C0) / 0.76),
        "flat": np.full((S, S), 1000.0),
        "low contrast": x_junction(C0, C0, lo=1000.0, hi=1030.0),
    }[name]
    det = refine_secchi_windows(img[None], [[C0, C0]], CFG)
    assert not det.ok[0]
    assert np.isnan(det.uv[0]).all()


def test_gaussian_fit_of_a_gaussian_spot():
    """The model itself: the fit returns its centre (elliptical, rotated).  The shape is the
    moments' (scaled for discs), so the amplitude and residual are approximate."""
    spots = [gaussian_spot(C0 + dx, C0 + dy) for dx, dy in [(0.3, -0.2), (-1.1, 0.7), (0, 0)]]
    det = fit_gaussian_windows(np.array(spots, np.float32), CFG)
    np.testing.assert_allclose(
        det.uv, [[C0 + 0.3, C0 - 0.2], [C0 - 1.1, C0 + 0.7], [C0, C0]], atol=2e-3
    )
    assert np.all(det.residual < 0.05)
    np.testing.assert_allclose(det.contrast, 3000.0, rtol=0.25)


@pytest.mark.parametrize(("dx", "dy"), [(0.0, 0.0), (0.25, -0.4)])
def test_disc_centre_in_a_centred_window(dx, dy):
    """A flat-top disc is not a Gaussian, but it is symmetric: in a window re-centred on it
    the fit finds its centre; the relative residual says the model is only approximate."""
    img = np.pad(disc(C0 + dx, C0 + dy), 20, constant_values=200.0)
    c = C0 + 20
    det = detect_in_windows(img[None], [0], [[c + 1.7, c - 1.3]], ["dot"], CFG)
    assert det.ok[0]
    np.testing.assert_allclose(det.uv[0], [c + dx, c + dy], atol=0.03)
    assert 0.05 < det.residual[0] < CFG.max_dot_residual


def test_full_frame_detection_on_a_rendered_frame(secchi_rec, dot_rec):
    """Every well-visible marker is found within 0.1 px of its true image; nothing else."""
    from aerodb.stereo.attitude.layout import read_layout
    from aerodb.stereo.calibration.calibfile import load_calibration
    from aerodb.stereo.recordings import open_recording
    from aerodb.stereo.synthetic.raytrace import Markers, marker_truth
    from aerodb.stereo.synthetic.recipe import _body, recipe_motion

    for rec, kind in ((secchi_rec, "secchi"), (dot_rec, "dot")):
        calib = load_calibration(rec.calibration)
        layout = read_layout(rec.layout)
        motion = recipe_motion(rec.recipe)
        world, uv, vis = marker_truth(
            calib.cameras,
            _body(rec.recipe),
            Markers.from_layout(layout),
            motion["R"][:1],
            motion["centre_m"][:1],
        )
        cam = calib.cameras[0]
        img = open_recording(rec.cam1).frame(0)
        cfg = DetectorConfig(marker_radius_px=11.4)
        det = detect_markers(img, kind, cfg)
        n_world = np.einsum("ij,nj->ni", motion["R"][0], layout.normals)
        to_cam = cam.center - world[0]
        cos = np.einsum("ni,ni->n", n_world, to_cam) / np.linalg.norm(to_cam, axis=1)
        well = vis[0, :, 0] & (cos > np.cos(np.radians(40)))
        truth = uv[0, :, 0]
        d = np.linalg.norm(det.uv[:, None, :] - truth[None], axis=-1)
        far = 1.0 if kind == "secchi" else 3.0  # dots near the limb: biased centroids
        assert np.all(d.min(axis=1) < far), "a detection that is no marker"
        nearest = d[:, well].min(axis=0)
        tol = 0.1 if kind == "secchi" else 0.5  # dots: curved, hand-painted (biased centroid)
        assert np.all(nearest < tol), f"{kind}: markers missed or off: {nearest}"


def test_windows_at_the_image_edge_are_not_detected():
    img = np.pad(x_junction(C0, C0), ((0, 0), (0, 30)), constant_values=200.0)
    det = detect_in_windows(img[None], [0, 0], [[C0, C0], [C0 - 15, C0]], ["secchi", "secchi"], CFG)
    assert det.ok[0] and not det.ok[1]
    win, inside = extract_windows(img[None], [0, 0], [[20, 20], [3, 20]], 10)
    assert inside.tolist() == [True, False] and win.shape == (2, 21, 21)


def test_bad_input():
    with pytest.raises(TrackingError, match="2-D grey image"):
        detect_markers(np.zeros((3, 10, 10)), "dot", CFG)
    with pytest.raises(TrackingError, match="unknown marker kind 'ring'"):
        detect_markers(np.zeros((10, 10)), "ring", CFG)  # type: ignore[arg-type]
    with pytest.raises(TrackingError, match="at least 2 px"):
        DetectorConfig(marker_radius_px=1.0)
    assert len(detect_markers(np.full((64, 64), 100, np.uint16), "dot", CFG)) == 0
    assert len(detect_markers(np.full((64, 64), 100, np.uint16), "secchi", CFG)) == 0


def test_compiled_corner_kernel_agrees_with_the_numpy_reference():
    """The numba kernel (what tracking runs) and the vectorised numpy form of the same
    estimator, on noisy oblique junctions at random sub-pixel places and starts."""
    from aerodb.stereo.tracking.detect import _forstner, _forstner_numpy

    rng = np.random.default_rng(5)
    n = 150
    truth = C0 + rng.uniform(-0.5, 0.5, (n, 2))
    wins = np.stack([
        x_junction(*t, angle=rng.uniform(0, np.pi / 2), skew=rng.uniform(-0.4, 0.4))
        for t in truth
    ])
    wins = (wins + rng.normal(0, 8.0, wins.shape)).astype(np.float32)
    wins[-1] = 1000.0  # flat: degenerate normal equations
    q0 = truth + rng.uniform(-1.0, 1.0, (n, 2))
    scale = rng.uniform(2.5, 4.0, n)
    shift = np.full(n, 2.5)
    shift[0] = 1e-3  # must be rejected for moving too far
    q_jit, r_jit, ok_jit = _forstner(wins, q0, scale, shift)
    q_np, r_np, ok_np = _forstner_numpy(wins, q0, scale, shift)
    np.testing.assert_array_equal(np.isnan(q_jit), np.isnan(q_np))
    np.testing.assert_array_equal(ok_jit, ok_np)
    assert np.isnan(q_jit[0]).all() and np.isnan(q_jit[-1]).all()
    good = ~np.isnan(q_np[:, 0])
    assert good.sum() > 140
    # the same corners to well under the noise of the estimate (float32 sums in numpy)
    np.testing.assert_allclose(q_jit[good], q_np[good], atol=5e-4)
    np.testing.assert_allclose(r_jit[good], r_np[good], rtol=1e-3, atol=1e-3)
    assert np.abs(q_jit[good] - truth[good]).max() < 0.05


def test_windows_are_the_frames_pixels_with_edges_repeated():
    rng = np.random.default_rng(2)
    frames = rng.integers(0, 4096, (5, 40, 50), dtype=np.uint16)
    fi = rng.integers(0, 5, 300)
    c = np.stack([rng.integers(-6, 56, 300), rng.integers(-6, 46, 300)], axis=1)
    win, inside = extract_windows(frames, fi, c, 4)
    o = np.arange(-4, 5)
    rows = np.clip(c[:, 1, None] + o, 0, 39)
    cols = np.clip(c[:, 0, None] + o, 0, 49)
    np.testing.assert_array_equal(win, frames[fi[:, None, None], rows[:, :, None], cols[:, None, :]])
    want = (c[:, 0] >= 4) & (c[:, 0] <= 45) & (c[:, 1] >= 4) & (c[:, 1] <= 35)
    np.testing.assert_array_equal(inside, want)
    with pytest.raises(IndexError, match="frame index"):
        extract_windows(frames, [5], [[10, 10]], 4)


def test_kernel_refuses_windows_it_cannot_index_and_odd_frames_are_gathered():
    from aerodb.stereo.tracking.detect import _forstner

    for shape in ((2, 23, 5), (2, 5, 23), (2, 1, 1), (23, 23)):
        with pytest.raises(ValueError, match="corner windows must be"):
            _forstner(np.zeros(shape, np.float32), np.zeros((2, 2)), 3.0, 2.0)
    frames = np.random.default_rng(3).integers(0, 2000, (2, 20, 30)).astype(np.uint16)
    ref, _ = extract_windows(frames, [0, 1], [[4, 4], [29, 0]], 3)
    for dt in (">u2", np.float16, np.int32, np.float64):
        got, _ = extract_windows(frames.astype(dt), [0, 1], [[4, 4], [29, 0]], 3)
        np.testing.assert_array_equal(got, ref)
