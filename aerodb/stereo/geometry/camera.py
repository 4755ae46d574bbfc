"""Pinhole camera model of the paper (Eqs 1–6) with optional OpenCV distortion.

**Model.**  A world point ``X`` goes to the camera frame by ``X_c = R·X + t``
(Eq 1), is projected onto the normalised image plane ``x = X_c/Z_c``,
``y = Y_c/Z_c`` (Eq 2 with ``f = 1``), optionally distorted, and mapped to
pixels (Eqs 4–6)::

    u = alpha_u·x_d + skew·y_d + u0
    v = alpha_v·y_d + v0

``alpha_u = f·p_u`` and ``alpha_v = f·p_v`` are the focal lengths in pixels
(Eq 6).  The skew is 0 by default (the paper takes θ = π/2).

**Distortion** (off by default, as in the paper) is OpenCV's radial–tangential
model with coefficients ``(k1, k2, p1, p2, k3)``, so that results compare with
OpenCV like for like::

    r² = x² + y²
    x_d = x·(1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2 x²)
    y_d = y·(1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 y²) + 2 p2 x y

**Pixel convention** (OpenCV's, used by the whole stereo package and by the
renderer of :mod:`aerodb.stereo.synthetic.raytrace`): ``u`` runs along image columns (to
the right), ``v`` along rows (down); the *centre* of the top-left pixel is
``(u, v) = (0, 0)`` and pixel ``image[i, j]`` covers
``[j − ½, j + ½] × [i − ½, i + ½]``.  The camera frame is x right, y down,
z forward along the optical axis.

**Euler angles** of ``R`` follow the project's sequence
(:mod:`aerodb.stereo.geometry.rotations`: intrinsic Z–Y′–X″, ``R = Rz·Ry·Rx``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerodb.errors import CameraModelError
from aerodb.stereo.geometry.rotations import euler_to_matrix, matrix_to_euler

__all__ = [
    "DISTORTION_NAMES",
    "Camera",
    "DistortionModel",
    "distort",
    "distortion_mask",
    "undistort",
]

DISTORTION_NAMES = ("k1", "k2", "p1", "p2", "k3")
"""Names of the distortion coefficients, in OpenCV's order."""

DistortionModel = Literal["none", "radial", "full"]
"""Which distortion coefficients a calibration estimates: none; k1, k2 (radial);
all five k1, k2, p1, p2, k3 (full, OpenCV's default model)."""


def distortion_mask(model: DistortionModel) -> NDArray[np.bool_]:
    """Which of ``(k1, k2, p1, p2, k3)`` a distortion model frees.

    Parameters
    ----------
    model : {"none", "radial", "full"}
        ``"radial"`` frees k1 and k2, ``"full"`` all five.

    Returns
    -------
    (5,) ndarray of bool
    """
    masks = {
        "none": [False] * 5,
        "radial": [True, True, False, False, False],
        "full": [True] * 5,
    }
    if model not in masks:
        msg = f"Bad distortion model {model!r}: expected one of 'none', 'radial', 'full'."
        raise CameraModelError(msg)
    return np.array(masks[model])


def distort(xy: NDArray, dist: ArrayLike) -> NDArray:
    """Apply the radial–tangential distortion to normalised coordinates.

    Parameters
    ----------
    xy : (..., 2) ndarray of float
        Ideal normalised coordinates ``(X_c/Z_c, Y_c/Z_c)``.
    dist : (5,) array_like of float
        ``(k1, k2, p1, p2, k3)``.

    Returns
    -------
    (..., 2) ndarray of float
        Distorted normalised coordinates.
    """
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([xd, yd], axis=-1)


def undistort(xy_d: NDArray, dist: ArrayLike, *, iterations: int = 20) -> NDArray:
    """Invert :func:`distort` by Newton's method (vectorised).

    Newton's method with the analytic 2×2 Jacobian converges in a few steps
    where OpenCV's fixed-point iteration needs many (or diverges) at the image
    corners of strongly distorted lenses.

    Parameters
    ----------
    xy_d : (..., 2) ndarray of float
        Distorted normalised coordinates.
    dist : (5,) array_like of float
        ``(k1, k2, p1, p2, k3)``.
    iterations : int
        Newton steps (each costs a few array operations).

    Returns
    -------
    (..., 2) ndarray of float
        Ideal normalised coordinates; NaN where the inversion did not converge
        to 1e-10 (outside the region where the distortion map is one-to-one).
    """
    k1, k2, p1, p2, k3 = np.asarray(dist, dtype=float)
    xy_d = np.asarray(xy_d, dtype=float)
    if not np.any(np.asarray(dist, dtype=float)):
        return xy_d.copy()
    x = xy_d[..., 0].copy()
    y = xy_d[..., 1].copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        drad = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d(radial)/d(r²)
        fx = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) - xy_d[..., 0]
        fy = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y - xy_d[..., 1]
        a = radial + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x
        b = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y
        c = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y
        d = radial + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x
        det = a * d - b * c
        with np.errstate(divide="ignore", invalid="ignore"):
            x = x - (d * fx - b * fy) / det
            y = y - (a * fy - c * fx) / det
        if not np.nanmax(np.abs(fx) + np.abs(fy), initial=0.0) > 1e-15:  # converged (quadratically)
            break
    out = np.stack([x, y], axis=-1)
    back = distort(out, dist)
    bad = ~(np.abs(back - xy_d).max(axis=-1) < 1e-10)
    out[bad] = np.nan
    return out


def _rotate(X: NDArray, R: NDArray) -> NDArray:
    """``X @ R.T`` for (..., 3) points, column by column: numpy's matmul of a tall
    (N, 3) array by a 3×3 one is several times slower than three fused products.
    """
    x, y, z = X[..., 0:1], X[..., 1:2], X[..., 2:3]
    return x * R[:, 0] + y * R[:, 1] + z * R[:, 2]


def _as_points(points: ArrayLike, name: str, dim: int) -> NDArray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim < 1 or arr.shape[-1] != dim:
        msg = f"`{name}` must have shape (..., {dim}), got {arr.shape}."
        raise CameraModelError(msg)
    return arr


@dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated pinhole camera (paper Eqs 1–6).

    Parameters
    ----------
    alpha_u, alpha_v : float
        Focal lengths in pixels along u and v (Eq 6, ``f·p_u``, ``f·p_v``).
    u0, v0 : float
        Principal point [px], OpenCV pixel convention (see module docstring).
    R : (3, 3) array_like of float
        World→camera rotation of Eq 1, ``X_c = R·X + t``.
    t : (3,) array_like of float
        Translation of Eq 1 [m]: the world origin in the camera frame.
    image_size : (int, int)
        ``(width, height)`` [px].
    dist : (5,) array_like of float
        ``(k1, k2, p1, p2, k3)``, zeros for the paper's distortion-free model.
    skew : float
        ``K[0, 1]`` [px], 0 for orthogonal pixel rows and columns.
    name : str
        Label used in calibration files and messages.
    """

    alpha_u: float
    alpha_v: float
    u0: float
    v0: float
    R: NDArray = field(default_factory=lambda: np.eye(3))
    t: NDArray = field(default_factory=lambda: np.zeros(3))
    image_size: tuple[int, int] = (1024, 1024)
    dist: NDArray = field(default_factory=lambda: np.zeros(5))
    skew: float = 0.0
    name: str = "camera"

    def __post_init__(self) -> None:
        R = np.array(self.R, dtype=float).reshape(3, 3)
        t = np.array(self.t, dtype=float).reshape(3)
        dist = np.zeros(5)
        d = np.asarray(self.dist, dtype=float).ravel()
        if d.size > 5:
            msg = f"camera {self.name!r}: at most 5 distortion coefficients, got {d.size}."
            raise CameraModelError(msg)
        dist[: d.size] = d
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t)) and np.all(np.isfinite(dist))):
            msg = f"camera {self.name!r}: R, t and dist must be finite."
            raise CameraModelError(msg)
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            msg = f"camera {self.name!r}: R is not a proper rotation matrix (R·Rᵀ ≠ I or det < 0)."
            raise CameraModelError(msg)
        for key in ("alpha_u", "alpha_v", "u0", "v0", "skew"):
            val = float(getattr(self, key))
            if not np.isfinite(val):
                msg = f"camera {self.name!r}: {key} must be finite, got {val}."
                raise CameraModelError(msg)
            object.__setattr__(self, key, val)
        if self.alpha_u <= 0 or self.alpha_v <= 0:
            msg = f"camera {self.name!r}: alpha_u and alpha_v must be > 0."
            raise CameraModelError(msg)
        w, h = (int(v) for v in self.image_size)
        object.__setattr__(self, "image_size", (w, h))
        for arr in (R, t, dist):
            arr.setflags(write=False)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "dist", dist)

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_K(
        cls,
        K: ArrayLike,
        R: ArrayLike | None = None,
        t: ArrayLike | None = None,
        **kwargs,
    ) -> Camera:
        """Camera from an intrinsic matrix ``K`` (3×3) and optional extrinsics."""
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 3) or not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
            msg = f"K must be upper triangular 3×3 with last row (0, 0, 1), got {K.tolist()}."
            raise CameraModelError(msg)
        return cls(
            alpha_u=K[0, 0],
            alpha_v=K[1, 1],
            u0=K[0, 2],
            v0=K[1, 2],
            skew=K[0, 1],
            R=np.eye(3) if R is None else R,
            t=np.zeros(3) if t is None else t,
            **kwargs,
        )

    @classmethod
    def from_euler(cls, yaw: float, pitch: float, roll: float, t: ArrayLike, **kwargs) -> Camera:
        """Camera whose world→camera rotation has the given Euler angles [rad]."""
        return cls(R=euler_to_matrix(yaw, pitch, roll), t=t, **kwargs)

    @classmethod
    def look_at(
        cls,
        position: ArrayLike,
        target: ArrayLike,
        up: ArrayLike = (0.0, 0.0, 1.0),
        **kwargs,
    ) -> Camera:
        """Camera at ``position`` [m] with its optical axis through ``target``.

        The image ``v`` axis (camera y, down) points away from ``up`` as far
        as the viewing direction allows.
        """
        c = np.asarray(position, dtype=float)
        z = np.asarray(target, dtype=float) - c
        z /= np.linalg.norm(z)
        x = np.cross(z, np.asarray(up, dtype=float))
        if np.linalg.norm(x) < 1e-9:
            msg = "look_at: `up` is parallel to the viewing direction."
            raise CameraModelError(msg)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        return cls(R=R, t=-R @ c, **kwargs)

    # ------------------------------------------------------------- properties
    @property
    def K(self) -> NDArray:
        """Intrinsic matrix (3, 3) of Eq 5."""
        return np.array(
            [[self.alpha_u, self.skew, self.u0], [0.0, self.alpha_v, self.v0], [0.0, 0.0, 1.0]]
        )

    @property
    def P(self) -> NDArray:
        """Projection matrix ``K·[R | t]`` (3, 4) of the distortion-free model."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def center(self) -> NDArray:
        """Optical centre in the world frame [m], ``−Rᵀ·t``."""
        return -self.R.T @ self.t

    @property
    def euler(self) -> tuple[float, float, float]:
        """Yaw, pitch, roll [rad] of ``R`` (the project's Z–Y′–X″ sequence)."""
        y, p, r = matrix_to_euler(self.R)
        return float(y), float(p), float(r)

    @property
    def has_distortion(self) -> bool:
        """True if any distortion coefficient is non-zero."""
        return bool(np.any(self.dist != 0.0))

    def with_(self, **changes) -> Camera:
        """A copy with some fields changed (``dataclasses.replace``)."""
        return replace(self, **changes)

    # ------------------------------------------------------------- projection
    def to_camera(self, points: ArrayLike) -> NDArray:
        """World points (..., 3) [m] → camera-frame points (..., 3) (Eq 1)."""
        X = _as_points(points, "points", 3)
        return _rotate(X, self.R) + self.t

    def project(self, points: ArrayLike) -> NDArray:
        """Pixel coordinates of world points (Eq 5 plus distortion).

        Parameters
        ----------
        points : (..., 3) array_like of float
            World coordinates [m], e.g. (N, 3) markers or (F, N, 3) frames × markers.

        Returns
        -------
        (..., 2) ndarray of float
            ``(u, v)`` [px]; NaN for points at or behind the camera (Z_c ≤ 0).
        """
        Xc = self.to_camera(points)
        z = Xc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = Xc[..., :2] / np.where(z > 0, z, np.nan)[..., None]
        return self.normalized_to_pixels(xy)

    def normalized_to_pixels(self, xy: NDArray) -> NDArray:
        """Ideal normalised coordinates (..., 2) → pixels (distortion applied)."""
        if self.has_distortion:
            xy = distort(xy, self.dist)
        u = self.alpha_u * xy[..., 0] + self.skew * xy[..., 1] + self.u0
        v = self.alpha_v * xy[..., 1] + self.v0
        return np.stack([u, v], axis=-1)

    def pixels_to_normalized(self, uv: ArrayLike) -> NDArray:
        """Pixels (..., 2) → ideal (undistorted) normalised coordinates (..., 2)."""
        uv = _as_points(uv, "uv", 2)
        y = (uv[..., 1] - self.v0) / self.alpha_v
        x = (uv[..., 0] - self.u0 - self.skew * y) / self.alpha_u
        xy = np.stack([x, y], axis=-1)
        return undistort(xy, self.dist) if self.has_distortion else xy

    def undistort_pixels(self, uv: ArrayLike) -> NDArray:
        """Pixels of the distortion-free camera with the same K (..., 2)."""
        xy = self.pixels_to_normalized(uv)
        u = self.alpha_u * xy[..., 0] + self.skew * xy[..., 1] + self.u0
        v = self.alpha_v * xy[..., 1] + self.v0
        return np.stack([u, v], axis=-1)

    def rays(self, uv: ArrayLike) -> NDArray:
        """World-frame directions (..., 3) of the rays through pixels ``uv`` (not unit)."""
        xy = self.pixels_to_normalized(uv)
        x, y = xy[..., 0:1], xy[..., 1:2]
        R = self.R
        return x * R[0] + y * R[1] + R[2]  # Rᵀ·(x, y, 1), elementwise (faster than matmul here)

    def in_image(self, uv: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """True where pixel coordinates fall inside the image (pixel edges at −½, w − ½)."""
        uv = np.asarray(uv, dtype=float)
        w, h = self.image_size
        return (
            (uv[..., 0] >= -0.5 + margin)
            & (uv[..., 0] <= w - 0.5 - margin)
            & (uv[..., 1] >= -0.5 + margin)
            & (uv[..., 1] <= h - 0.5 - margin)
        )

    def __repr__(self) -> str:
        return (
            f"Camera(name={self.name!r}, alpha_u={self.alpha_u:.6g}, alpha_v={self.alpha_v:.6g}, "
            f"u0={self.u0:.6g}, v0={self.v0:.6g}, image_size={self.image_size}, "
            f"center={np.round(self.center, 6).tolist()})"
        )
