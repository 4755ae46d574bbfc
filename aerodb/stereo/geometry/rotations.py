"""Rotation conventions of the project: the one Euler sequence, used everywhere.

**Euler sequence**: intrinsic Z–Y′–X″ (yaw ψ, then pitch θ, then roll φ), the
aerospace sequence.  The matrix

    R = Rz(ψ) · Ry(θ) · Rx(φ)

maps coordinates in the rotated frame (body, or camera) to the reference frame
(world / tunnel): ``x_ref = R @ x_body``.  Angles are in radians; the pitch
range is [−π/2, π/2] and at |θ| = π/2 (gimbal lock) roll is set to 0.

Positive rotations follow the right-hand rule about the reference axes.  What
"nose up" means for a given rig depends on how the reference axes are laid
out; :mod:`aerodb.stereo.attitude.pose` states that for the MiRo attitude.

Camera extrinsics use the same functions: ``X_c = R · X + t`` (paper Eq 1),
with ``R`` the world→camera matrix; its Euler angles are those of
``matrix_to_euler(R)``.

All functions are vectorised over leading dimensions: angles of shape (..., )
give matrices of shape (..., 3, 3).  They are thin wrappers of
:class:`scipy.spatial.transform.Rotation`, which is well tested; the wrapper
exists to fix the convention in one place.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from aerodb.errors import PoseError

__all__ = [
    "EULER_SEQUENCE",
    "euler_to_matrix",
    "matrix_to_euler",
    "matrix_to_rotvec",
    "mean_rotation",
    "rotvec_to_matrix",
]

EULER_SEQUENCE = "ZYX"
"""scipy's name of the sequence: upper case = intrinsic, yaw–pitch–roll."""


def euler_to_matrix(yaw: ArrayLike, pitch: ArrayLike, roll: ArrayLike) -> NDArray:
    """Rotation matrices from yaw ψ, pitch θ, roll φ [rad] (intrinsic Z–Y′–X″).

    Parameters
    ----------
    yaw, pitch, roll : array_like of float
        Angles [rad], broadcast together to shape ``S``.

    Returns
    -------
    (*S, 3, 3) ndarray of float
        ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
    """
    y, p, r = np.broadcast_arrays(
        np.asarray(yaw, float), np.asarray(pitch, float), np.asarray(roll, float)
    )
    shape = y.shape
    angles = np.stack([y.ravel(), p.ravel(), r.ravel()], axis=-1)
    mats = Rotation.from_euler(EULER_SEQUENCE, angles).as_matrix()
    return mats.reshape(*shape, 3, 3)


def matrix_to_euler(matrix: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Yaw, pitch, roll [rad] of rotation matrices (inverse of :func:`euler_to_matrix`).

    Parameters
    ----------
    matrix : (..., 3, 3) array_like of float
        Proper rotation matrices.

    Returns
    -------
    yaw, pitch, roll : ndarray of float
        Angles [rad] of shape ``matrix.shape[:-2]``; yaw and roll in (−π, π],
        pitch in [−π/2, π/2].
    """
    m = np.asarray(matrix, dtype=float)
    shape = m.shape[:-2]
    ang = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_euler(EULER_SEQUENCE)
    ang = ang.reshape(*shape, 3)
    return ang[..., 0], ang[..., 1], ang[..., 2]


def rotvec_to_matrix(rotvec: ArrayLike) -> NDArray:
    """Rotation matrices from rotation vectors (axis × angle [rad]), shape (..., 3)."""
    v = np.asarray(rotvec, dtype=float)
    return Rotation.from_rotvec(v.reshape(-1, 3)).as_matrix().reshape(*v.shape[:-1], 3, 3)


def matrix_to_rotvec(matrix: ArrayLike) -> NDArray:
    """Rotation vectors (axis × angle [rad]) of rotation matrices, shape (..., 3)."""
    m = np.asarray(matrix, dtype=float)
    return Rotation.from_matrix(m.reshape(-1, 3, 3)).as_rotvec().reshape(*m.shape[:-2], 3)


def mean_rotation(rotations: ArrayLike) -> NDArray:
    """Chordal L2 mean of rotation matrices (NaN ones ignored): SVD projection of their sum.

    The rotation closest, in the Frobenius norm, to the arithmetic mean of
    the matrices (Hartley et al., *Rotation averaging*, IJCV 2013, §5.1).
    Used for the tare (mean body attitude at rest) and the stereo
    calibration (mean relative rotation over the views).
    """
    rot = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    ok = np.isfinite(rot).all(axis=(1, 2))
    if not ok.any():
        raise PoseError("no finite rotation to average")
    u, _, vt = np.linalg.svd(rot[ok].sum(axis=0))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, d]) @ vt
