"""Stereo candidates (epipolar) and the robust pose search of the layout among them."""

import numpy as np
import pytest

from aerodb.errors import TrackingError
from aerodb.stereo.attitude.layout import revolution_layout
from aerodb.stereo.geometry.rotations import euler_to_matrix
from aerodb.stereo.synthetic.raytrace import paper_rig
from aerodb.stereo.tracking.correspond import match_layout, rotation_angle, stereo_candidates


@pytest.fixture(scope="module")
def rig():
    return paper_rig(view_direction=(0.0, -1.0, 0.0), up=(0.0, 0.0, -1.0))


@pytest.fixture(scope="module")
def layout():
    rng = np.random.default_rng(4)
    st = [-0.085, -0.055, -0.025, 0.005, 0.03]
    rolls = [np.arange(10) * 36.0 + 18.0 * (k % 2) + rng.uniform(-8, 8, 10) for k in range(5)]
    return revolution_layout(st, 0.02, rolls, size_m=0.005)


def test_stereo_candidates_keep_true_pairs(rig):
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.05, 0.05, (12, 3))
    uv1, uv2 = rig[0].project(X), rig[1].project(X)
    perm = rng.permutation(12)
    sc = stereo_candidates(rig, uv1, uv2[perm], max_residual_px=0.5)
    pairs = set(zip(sc.i1.tolist(), perm[sc.i2].tolist(), strict=True))
    assert {(i, i) for i in range(12)} <= pairs  # every true pair, at its index
    true = sc.i1 == perm[sc.i2]
    np.testing.assert_allclose(sc.points[true], X[sc.i1[true]], atol=1e-9)
    assert np.all(sc.residual_px[true] < 1e-6)
    assert np.all(sc.residual_px <= 0.5)
    empty = stereo_candidates(rig, np.zeros((0, 2)), uv2)
    assert len(empty) == 0


def _scene(layout, n_true, n_false, noise, seed):
    rng = np.random.default_rng(seed)
    R = euler_to_matrix(*rng.uniform(-0.05, 0.05, 2), rng.uniform(-np.pi, np.pi))
    R = R.reshape(3, 3)
    t = rng.uniform(-0.01, 0.01, 3)
    idx = rng.choice(len(layout), n_true, replace=False)
    true = layout.xyz_m[idx] @ R.T + t + rng.normal(0, noise, (n_true, 3))
    fake = rng.uniform(-0.1, 0.1, (n_false, 3)) * [1.0, 0.3, 0.3] + t
    pts = np.vstack([true, fake])
    order = rng.permutation(len(pts))
    return pts[order], R, t, idx, order


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pose_search_among_outliers(layout, seed):
    """15 true markers among 25 spurious points (more false than true): pose and identities."""
    pts, R, t, idx, order = _scene(layout, 15, 25, 1e-5, seed)
    m = match_layout(layout.xyz_m, pts, tol_m=5e-4)
    assert np.degrees(rotation_angle(m.rotation, R)) < 0.01
    np.testing.assert_allclose(m.translation, t, atol=2e-5)
    assert m.n_inliers == 15 and not m.ambiguous
    # the candidate assigned to each true marker is that marker's point
    pos = np.argsort(order)  # candidate index of original row
    for k, marker in enumerate(idx):
        assert m.assignment[marker] == pos[k]
    assert np.sum(m.assignment >= 0) == 15


def test_pose_search_is_reproducible(layout):
    pts, *_ = _scene(layout, 12, 20, 1e-5, 7)
    a = match_layout(layout.xyz_m, pts, rng=np.random.default_rng(3))
    b = match_layout(layout.xyz_m, pts, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a.rotation, b.rotation)
    np.testing.assert_array_equal(a.assignment, b.assignment)


def test_symmetric_layout_is_ambiguous():
    """Evenly spaced markers on rings in line: a roll by one spacing gives the same picture."""
    sym = revolution_layout([-0.06, -0.02, 0.02], 0.02, np.arange(8) * 45.0)
    R = euler_to_matrix(0.0, 0.0, 0.3)
    vis = sym.xyz_m[:, 2] < 0.005  # the markers one side sees
    pts = sym.xyz_m[vis] @ R.T
    m = match_layout(sym.xyz_m, pts)
    assert m.ambiguous and m.runner_up >= m.n_inliers - 1


def test_too_few_or_no_pose(layout):
    with pytest.raises(TrackingError, match="2 stereo candidates"):
        match_layout(layout.xyz_m, np.zeros((2, 3)))
    rng = np.random.default_rng(0)
    with pytest.raises(TrackingError, match="no pose of the layout explains 4 or more"):
        match_layout(layout.xyz_m, rng.uniform(-1, 1, (8, 3)), max_triplets=256)


def test_rotation_angle():
    Ra = euler_to_matrix(0.1, 0.2, 0.3)
    Rb = Ra @ euler_to_matrix(0.0, 0.0, 0.05)
    assert rotation_angle(Ra, Rb) == pytest.approx(0.05)
    assert rotation_angle(Ra, Ra) == pytest.approx(0.0, abs=1e-7)
