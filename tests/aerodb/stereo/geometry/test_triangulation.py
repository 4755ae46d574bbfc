import numpy as np
import pytest

from aerodb.errors import TriangulationError
from aerodb.stereo.geometry.triangulation import triangulate
from aerodb.stereo.synthetic.raytrace import paper_rig


@pytest.fixture(scope="module")
def rig():
    return paper_rig()


def _eq11(c1, c2, uv1, uv2):
    """The paper's Eqs 9–11 written out per point: H (6×5), P (6), (HᵀH)⁻¹HᵀP."""
    out = []
    for a, b in zip(uv1, uv2, strict=True):
        U1 = np.r_[a, 1.0]
        U2 = np.r_[b, 1.0]
        H = np.zeros((6, 5))
        H[:3, :3] = c1.R
        H[3:, :3] = c2.R
        H[:3, 3] = -np.linalg.inv(c1.K) @ U1
        H[3:, 4] = -np.linalg.inv(c2.K) @ U2
        P = np.r_[c1.t, c2.t]
        out.append((-np.linalg.inv(H.T @ H) @ H.T @ P)[:3])
    return np.array(out)


def test_linear_is_the_papers_eq11(rig):
    c1, c2 = rig
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.05, 0.05, (50, 3))
    uv1 = c1.project(X) + rng.normal(0, 0.5, (50, 2))
    uv2 = c2.project(X) + rng.normal(0, 0.5, (50, 2))
    tri = triangulate([c1, c2], [uv1, uv2])
    np.testing.assert_allclose(tri.points, _eq11(c1, c2, uv1, uv2), atol=1e-12)


@pytest.mark.parametrize("method", ["linear", "optimal"])
def test_exact_points_and_frames_shape(rig, method):
    c1, c2 = (c.with_(dist=np.array([-0.05, 0.02, 1e-4, -1e-4, 0.0])) for c in rig)
    X = np.random.default_rng(1).uniform(-0.05, 0.05, (7, 4, 3))  # frames × markers
    uv = [c1.project(X), c2.project(X)]
    uv[0][2, 1] = np.nan  # a marker not seen in one frame
    tri = triangulate([c1, c2], uv, method)
    assert tri.points.shape == (7, 4, 3) and tri.reprojection_px.shape == (7, 4, 2)
    assert np.all(np.isnan(tri.points[2, 1]))
    ok = np.ones((7, 4), bool)
    ok[2, 1] = False
    np.testing.assert_allclose(tri.points[ok], X[ok], atol=1e-10)
    assert np.nanmax(tri.residual_px) < 1e-6


def test_three_cameras(rig):
    c1, c2 = rig
    c3 = c1.with_(R=c2.R @ c1.R.T @ c2.R, t=c2.t * 1.1, name="c3")
    X = np.random.default_rng(2).uniform(-0.03, 0.03, (10, 3))
    tri = triangulate([c1, c2, c3], [c.project(X) for c in (c1, c2, c3)])
    np.testing.assert_allclose(tri.points, X, atol=1e-10)


def test_residual_flags_a_wrong_pairing(rig):
    c1, c2 = rig
    X = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.01]])
    uv2 = c2.project(X)[::-1]  # markers swapped in camera 2
    tri = triangulate([c1, c2], [c1.project(X), uv2], "optimal")
    assert np.all(tri.residual_px > 5.0)


def _first_order_cov(f, uv0, sigma):
    """Covariance of f(uv) for iid N(0, σ²) pixel noise, by central differences."""
    J = np.empty((3, uv0.size))
    h = 1e-4
    for k in range(uv0.size):
        d = np.zeros(uv0.size)
        d[k] = h
        J[:, k] = (f(uv0 + d) - f(uv0 - d)) / (2 * h)
    return sigma**2 * J @ J.T


def test_error_matches_first_order_propagation_at_paper_setup(rig):
    """Acceptance: 0.1 px noise at the paper's setup -> the scatter of the triangulated
    points agrees with the first-order propagation the test computes independently:
    σ²(JᵀJ)⁻¹ of the projection Jacobian for the optimal (ML) point, and the
    derivative of the test's own Eq 11 for the linear one."""
    c1, c2 = rig
    X0 = np.array([0.03, 0.01, -0.02])
    sigma, n = 0.1, 20000
    rng = np.random.default_rng(7)
    uv0 = np.r_[c1.project(X0[None])[0], c2.project(X0[None])[0]]
    noisy = uv0 + rng.normal(0, sigma, (n, 4))
    # ML point: J = d(projections)/dX, cov = σ²(JᵀJ)⁻¹
    J = np.empty((4, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = 1e-6
        J[:, k] = (
            np.r_[c1.project((X0 + d)[None])[0], c2.project((X0 + d)[None])[0]]
            - np.r_[c1.project((X0 - d)[None])[0], c2.project((X0 - d)[None])[0]]
        ) / 2e-6
    cov_ml = sigma**2 * np.linalg.inv(J.T @ J)
    cov_lin = _first_order_cov(lambda u: _eq11(c1, c2, u[None, :2], u[None, 2:])[0], uv0, sigma)
    for method, cov in (("optimal", cov_ml), ("linear", cov_lin)):
        tri = triangulate([c1, c2], [noisy[:, :2], noisy[:, 2:]], method)
        e = tri.points - X0
        emp = np.cov(e.T)
        # std per axis within 3 % (Monte-Carlo: ±0.5 %), correlations within 0.03
        np.testing.assert_allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(cov)), rtol=0.03)
        corr = lambda c: c / np.sqrt(np.outer(np.diag(c), np.diag(c)))  # noqa: E731
        np.testing.assert_allclose(corr(emp), corr(cov), atol=0.03)
        assert np.abs(e.mean(axis=0)).max() < 4 * np.sqrt(np.diag(cov)).max() / np.sqrt(n)
    # closed form of the largest (depth, along the bisector) error: each camera's lateral
    # error Z·σ/α, combined over two cameras 2·(θ/2) apart: Z·σ/α · √2 / (2 sin(θ/2))
    depth = 1.2 * sigma / 5250 * np.sqrt(2) / (2 * np.sin(np.radians(15)))
    assert np.sqrt(np.linalg.eigvalsh(cov_ml).max()) == pytest.approx(depth, rel=0.05)


def test_bad_input(rig):
    c1, c2 = rig
    with pytest.raises(TriangulationError, match="at least 2 cameras"):
        triangulate([c1], [np.zeros((3, 2))])
    with pytest.raises(TriangulationError, match="pair the points"):
        triangulate([c1, c2], [np.zeros((3, 2)), np.zeros((4, 2))])
    with pytest.raises(TriangulationError, match=r"shape \(\.\.\., 2\)"):
        triangulate([c1, c2], [np.zeros((3, 3)), np.zeros((3, 3))])
    with pytest.raises(TriangulationError, match="one per camera"):
        triangulate([c1, c2], [np.zeros((3, 2))])
    with pytest.raises(TriangulationError, match="Bad triangulation method"):
        triangulate([c1, c2], [np.zeros((3, 2))] * 2, "dlt")
