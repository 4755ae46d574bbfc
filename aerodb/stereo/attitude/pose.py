"""Attitude of the model: rigid-body fit of the marker layout, frames and angles of the rig.

This module states, once, the reference frame of the MiRo rig and the angles
every other part of :mod:`aerodb` uses.

Frames
------
**Body axes** (:mod:`aerodb.stereo.attitude.layout`): origin at the centre of rotation
(the Cardan joint, at the model's centre of gravity), ``x_b`` towards the
nose, ``y_b`` to starboard, ``z_b`` down (the model's reference "lower" side).

**Tunnel axes** (the reference frame of the attitude table): origin at the
nominal centre of rotation, ``x_t`` **upstream** (against the free stream: the
direction the model "flies"), ``z_t`` **down** (gravity), ``y_t = z_t × x_t``
(to starboard of a model pointing upstream).  The free-stream velocity is
``V∞ = −V x_t``.  At zero attitude (nose upstream, reference side down) the
body axes coincide with the tunnel axes, ``R = I``.

These are the flight-mechanics axes (ISO 1151 / DIN 9300: x forward, z down),
chosen so that the zero attitude is ``R = I`` and the right-hand rule of the
project's Euler sequence gives the signs aerodynamicists expect.  A lab frame
with x downstream and z up (``x_lab = −x_t``, ``y_lab = y_t``,
``z_lab = −z_t``) is the tunnel frame turned by 180° about ``y``, the pitch
axis both share.

**World axes**: the calibration's frame, in which triangulated points come.
:class:`TunnelFrame` maps world to tunnel axes, from the flow and up
directions measured in world axes, or from a "tare" (frames where the model
is locked at zero attitude before the blow-down).

Rotation and Euler angles
-------------------------
``R`` maps body to reference coordinates, ``x_ref = R · x_b + c`` with ``c``
the centre of rotation in the reference frame.  Euler angles follow the
project's sequence (:mod:`aerodb.stereo.geometry.rotations`): intrinsic Z–Y′–X″, yaw
ψ, pitch θ, roll φ, ``R = Rz(ψ) Ry(θ) Rx(φ)``.  In tunnel axes:

* pitch θ > 0: **nose up** (the nose moves towards −z_t);
* yaw ψ > 0: **nose to starboard** (towards +y_t);
* roll φ > 0: starboard side down (clockwise seen from behind the model).

Aerodynamic angles
------------------
The model's velocity relative to the air is ``+V x_t``.  Expressed in the
*non-rolling* body axes (the body axes with roll removed, ``Rz(ψ) Ry(θ)``)
its components are ``(u, v, w) = V (cos α cos β, sin β, sin α cos β)``,
which defines

* angle of attack ``α = atan2(w, u)``, positive **nose up**;
* sideslip ``β = asin(v / V)``, positive for the **nose to port** (wind from
  starboard);
* total angle ``α_t = arccos(cos α cos β)``: the angle between the model's
  axis and the free stream (the "α in the plane of incidence" of Eq 12).

Non-rolling axes keep α and β independent of the random roll drift of the
model (paper Fig 17), as in aeroballistics.  With the ZYX sequence they are
exactly ``α = θ`` and ``β = −ψ`` (computed here from ``R``:
``α = asin(−r31)``, ``β = atan2(−r21, r11)``, ``α_t = arccos(r11)``).

Flags
-----
Per frame, a bitmask (:class:`PoseFlag`); bits 0–7 are the pose fit's, bits
8–15 are reserved for detection/tracking:

====  ======================  ==================================================
bit   name                    meaning
====  ======================  ==================================================
1     ``MISSING_MARKERS``     some layout markers had no 3-D point (NaN)
2     ``OUTLIERS_REJECTED``   markers were rejected by their residual
4     ``TOO_FEW_MARKERS``     fewer than ``min_markers`` usable: pose is NaN
8     ``DEGENERATE``          usable markers (nearly) collinear: pose is NaN
16    ``HIGH_RESIDUAL``       RMS residual above ``max_rms_m``: pose kept, suspect
====  ======================  ==================================================

The attitude table
------------------
:func:`aerodb.stereo.attitude.table.attitude_table` gives one row per frame with the
columns of :data:`~aerodb.stereo.attitude.table.ATTITUDE_COLUMNS`: ``frame`` (int),
``t_s`` [s], ``roll_deg``,
``pitch_deg``, ``yaw_deg`` [deg], ``x_m``, ``y_m``, ``z_m`` (centre of rotation
in tunnel axes [m]), ``alpha_deg``, ``beta_deg`` [deg], ``r11 … r33`` (``R``
row by row, body→tunnel), ``rms_m`` (RMS marker residual [m]),
``n_markers`` (markers used) and ``flags``.  Frames without a pose have NaN
angles, positions and matrix.  :mod:`aerodb.stereo.attitude.table` writes and
reads it (Parquet, CSV).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerodb.errors import PoseError
from aerodb.stereo.attitude.layout import MarkerLayout
from aerodb.stereo.geometry.rotations import mean_rotation

__all__ = [
    "AngularPolar",
    "PoseFit",
    "PoseFlag",
    "TunnelFrame",
    "aerodynamic_angles",
    "angular_polar",
    "fit_pose",
    "kabsch",
    "total_angle",
]


class PoseFlag(enum.IntFlag):
    """Per-frame flags of the pose fit (bits 0–7; 8–15 are tracking's)."""

    MISSING_MARKERS = 1
    OUTLIERS_REJECTED = 2
    TOO_FEW_MARKERS = 4
    DEGENERATE = 8
    HIGH_RESIDUAL = 16


INVALID = PoseFlag.TOO_FEW_MARKERS | PoseFlag.DEGENERATE
"""Flags of frames that have no pose."""

_CHI3_MEDIAN = 1.5381722544550522
"""Median of the norm of a 3-D standard normal vector: sqrt(chi2(3).ppf(0.5))."""

_COLLINEAR_TOL = 1e-3


# ------------------------------------------------------------------ Kabsch
def _kabsch(body: NDArray, pts: NDArray, w: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Weighted Kabsch for F frames; ``pts`` is zero where ``w`` is 0.

    Returns R (F,3,3), t (F,3) with ``pts ≈ R body + t``, and the eigenvalues
    (ascending) of the used body points' covariance (F,3), for degeneracy tests.
    """
    n = w.sum(axis=1)
    ns = np.where(n > 0, n, 1.0)[:, None]
    c_b = (w @ body) / ns
    c_p = (w[:, None, :] @ pts)[:, 0, :] / ns
    b_c = body[None, :, :] - c_b[:, None, :]
    wb_t = np.swapaxes(w[:, :, None] * b_c, 1, 2)  # (F, 3, N), batched matmuls below
    h = wb_t @ (pts - c_p[:, None, :])
    u, _, vt = np.linalg.svd(h)
    v = np.swapaxes(vt, 1, 2)
    ut = np.swapaxes(u, 1, 2)
    d = np.sign(np.linalg.det(v @ ut))
    d[d == 0] = 1.0
    v[:, :, 2] *= d[:, None]  # reflection → proper rotation (Umeyama's S matrix)
    r = v @ ut
    t = c_p - np.einsum("fij,fj->fi", r, c_b)
    cov = (wb_t @ b_c) / ns[:, :, None]
    return r, t, np.linalg.eigvalsh(cov)


def kabsch(
    body_xyz: ArrayLike, points: ArrayLike, mask: ArrayLike | None = None
) -> tuple[NDArray, NDArray]:
    """Least-squares rotation and translation of body points onto measured points.

    Minimises ``Σ_i m_i |R b_i + t − p_i|²`` over proper rotations ``R`` and
    translations ``t`` (no scale): Kabsch's SVD solution with Umeyama's
    reflection correction, vectorised over frames.

    Parameters
    ----------
    body_xyz : (N, 3) array_like of float
        Points in the body frame.
    points : (F, N, 3) or (N, 3) array_like of float
        Measured points; NaN rows are ignored.
    mask : (F, N) or (N,) array_like of bool, optional
        Points to use (default: the finite ones).

    Returns
    -------
    rotation : (F, 3, 3) ndarray
        ``R`` (body → measurement frame).
    translation : (F, 3) ndarray
        ``t``: the body origin in the measurement frame.
    """
    b = np.asarray(body_xyz, dtype=float)
    p = np.asarray(points, dtype=float)
    if p.ndim == 2:
        p = p[None]
    m = np.isfinite(p).all(axis=-1)
    if mask is not None:
        m &= np.broadcast_to(np.asarray(mask, dtype=bool), m.shape)
    r, t, _ = _kabsch(b, np.where(m[..., None], p, 0.0), m.astype(float))
    return r, t


def _masked_median(values: NDArray, mask: NDArray) -> NDArray:
    """Row medians of ``values`` over ``mask`` (NaN for empty rows), without warnings."""
    v = np.where(mask, values, np.inf)
    v.sort(axis=1)
    n = mask.sum(axis=1)
    lo = np.clip((n - 1) // 2, 0, None)
    hi = np.clip(n // 2, 0, None)
    rows = np.arange(v.shape[0])
    med = 0.5 * (v[rows, lo] + v[rows, hi])
    return np.where(n > 0, med, np.nan)


# ---------------------------------------------------------------- pose fit
@dataclass(frozen=True, eq=False)
class PoseFit:
    """Per-frame rigid-body poses of the layout.

    Attributes
    ----------
    rotation : (F, 3, 3) ndarray of float
        ``R`` (body → reference), NaN for frames without a pose.
    centre_m : (F, 3) ndarray of float
        Centre of rotation (body origin) in the reference frame [m].
    rms_m : (F,) ndarray of float
        RMS distance between the used markers and their fitted positions [m].
    n_markers : (F,) ndarray of int
        Markers used in the fit.
    flags : (F,) ndarray of int
        :class:`PoseFlag` bits.
    residuals_m : (F, N) ndarray of float
        Distance of every measured marker (used or rejected) to its fitted
        position [m]; NaN where not measured or no pose.
    used : (F, N) ndarray of bool
        Markers used in the final fit.
    """

    rotation: NDArray
    centre_m: NDArray
    rms_m: NDArray
    n_markers: NDArray
    flags: NDArray
    residuals_m: NDArray
    used: NDArray

    def __len__(self) -> int:
        return int(self.rotation.shape[0])

    @property
    def valid(self) -> NDArray:
        """(F,) bool: frames with a pose."""
        return (self.flags & int(INVALID)) == 0

    def in_frame(self, tunnel: TunnelFrame) -> PoseFit:
        """Express the poses in ``tunnel`` axes (rotation and centre transformed)."""
        return PoseFit(
            tunnel.apply_rotation(self.rotation),
            tunnel.apply(self.centre_m),
            self.rms_m,
            self.n_markers,
            self.flags,
            self.residuals_m,
            self.used,
        )


def fit_pose(
    layout: MarkerLayout | ArrayLike,
    points: ArrayLike,
    *,
    min_markers: int = 3,
    reject_outliers: bool = True,
    threshold_sigma: float = 5.0,
    min_threshold_m: float = 1e-6,
    max_residual_m: float | None = None,
    max_rms_m: float | None = None,
) -> PoseFit:
    """Fit the marker layout to triangulated points, frame by frame (vectorised).

    Each frame's pose is the least-squares rigid motion (Kabsch/Umeyama, no
    scale) of the layout onto the measured markers.  Outlier markers are
    then rejected one at a time: the marker with the largest residual is
    dropped and the frame refitted while that residual exceeds

        ``threshold = max(min_threshold_m, threshold_sigma · σ̂)``,
        ``σ̂ = median(residuals) / 1.538``

    (``σ̂`` is a robust per-axis noise estimate: 1.538 is the median of the
    norm of a 3-D standard normal vector; ``max_residual_m`` caps the
    threshold for gross mismatches) and more than ``min_markers`` remain.

    Parameters
    ----------
    layout : MarkerLayout or (N, 3) array_like
        Marker positions in body axes [m].
    points : (F, N, 3) or (N, 3) array_like of float
        Triangulated marker positions in the reference frame [m], in layout
        order; NaN (any coordinate) for a marker not measured in a frame.
    min_markers : int, default 3
        Fewest markers to fit a pose (≥ 3).
    reject_outliers : bool, default True
        Reject markers by residual.
    threshold_sigma : float, default 5.0
        Rejection threshold in robust standard deviations (with 20 markers of
        Gaussian noise, 5 rejects an inlier in well under 1 % of frames).
    min_threshold_m : float, default 1e-6
        Floor of the threshold [m], so that noise-free data reject nothing.
    max_residual_m : float, optional
        Upper bound of the threshold [m].
    max_rms_m : float, optional
        Flag frames whose RMS residual exceeds this [m] (``HIGH_RESIDUAL``).

    Returns
    -------
    PoseFit
        Frames without a pose (``TOO_FEW_MARKERS``, ``DEGENERATE``) are NaN.

    Raises
    ------
    PoseError
        Shapes that do not match the layout, or invalid settings.
    """
    body = layout.xyz_m if isinstance(layout, MarkerLayout) else np.asarray(layout, float)
    if body.ndim != 2 or body.shape[1] != 3:
        raise PoseError(f"layout positions must be (N, 3), got {body.shape}")
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 2:
        pts = pts[None]
    if pts.ndim != 3 or pts.shape[1:] != body.shape:
        raise PoseError(
            f"points must be (F, {body.shape[0]}, 3) for a layout of {body.shape[0]} "
            f"markers, got {np.asarray(points).shape}"
        )
    if int(min_markers) < 3:
        raise PoseError(f"min_markers must be >= 3 (a rigid pose), got {min_markers}")
    if not threshold_sigma > 0 or not min_threshold_m >= 0:
        raise PoseError("threshold_sigma must be > 0 and min_threshold_m >= 0")
    min_markers = int(min_markers)
    n_frames, n = pts.shape[:2]
    measured = np.isfinite(pts).all(axis=-1)
    p0 = np.where(measured[..., None], pts, 0.0)
    used = measured.copy()
    flags = np.zeros(n_frames, dtype=np.int64)
    flags[~measured.all(axis=1)] |= PoseFlag.MISSING_MARKERS
    rows = np.arange(n_frames)

    def residuals(r: NDArray, t: NDArray, p: NDArray) -> NDArray:
        fitted = np.einsum("fij,nj->fni", r, body) + t[:, None, :]
        return np.linalg.norm(fitted - p, axis=-1)

    if reject_outliers:
        # only frames that lost a marker in the last pass can lose another
        active = rows
        for _ in range(max(0, n - min_markers)):
            u_a = used[active]
            r, t, _ = _kabsch(body, p0[active], u_a.astype(float))
            res = residuals(r, t, p0[active])
            thr = np.maximum(
                min_threshold_m, threshold_sigma * _masked_median(res, u_a) / _CHI3_MEDIAN
            )
            if max_residual_m is not None:
                thr = np.minimum(thr, max_residual_m)
            with np.errstate(invalid="ignore", divide="ignore"):
                score = np.where(u_a, res / thr[:, None], -np.inf)
            worst = np.argmax(score, axis=1)
            k = np.arange(len(active))
            drop = (score[k, worst] > 1.0) & (u_a.sum(axis=1) > min_markers)
            if not drop.any():
                break
            active = active[drop]
            used[active, worst[drop]] = False
            flags[active] |= PoseFlag.OUTLIERS_REJECTED

    r, t, eig = _kabsch(body, p0, used.astype(float))
    res = np.where(measured, residuals(r, t, p0), np.nan)
    n_used = used.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(np.square(np.where(used, res, 0.0)).sum(axis=1) / n_used)
    too_few = n_used < min_markers
    degenerate = ~too_few & (eig[:, 1] < _COLLINEAR_TOL**2 * eig[:, 2])
    flags[too_few] |= PoseFlag.TOO_FEW_MARKERS
    flags[degenerate] |= PoseFlag.DEGENERATE
    bad = too_few | degenerate
    r[bad] = np.nan
    t[bad] = np.nan
    rms[bad] = np.nan
    res[bad] = np.nan
    if max_rms_m is not None:
        flags[~bad & (rms > max_rms_m)] |= PoseFlag.HIGH_RESIDUAL
    return PoseFit(r, t, rms, n_used.astype(np.int64), flags, res, used)


# ----------------------------------------------------------- tunnel frame
@dataclass(frozen=True)
class TunnelFrame:
    """The tunnel axes (see the module docstring) relative to the world (calibration) axes.

    Attributes
    ----------
    rotation : (3, 3) ndarray
        World → tunnel: ``x_t = rotation · (x_w − origin_m)``.
    origin_m : (3,) ndarray
        The tunnel origin (nominal centre of rotation) in world axes [m].
    """

    rotation: NDArray
    origin_m: NDArray

    def __post_init__(self) -> None:
        r = np.array(self.rotation, dtype=float)
        o = np.array(self.origin_m, dtype=float)
        if r.shape != (3, 3) or o.shape != (3,):
            raise PoseError(
                f"TunnelFrame needs a (3, 3) rotation and a (3,) origin, got "
                f"{r.shape} and {o.shape}"
            )
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0:
            raise PoseError("TunnelFrame.rotation is not a proper rotation matrix")
        r.setflags(write=False)
        o.setflags(write=False)
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "origin_m", o)

    @classmethod
    def identity(cls) -> TunnelFrame:
        """World axes are tunnel axes."""
        return cls(np.eye(3), np.zeros(3))

    @classmethod
    def from_flow(
        cls, flow_direction: ArrayLike, up: ArrayLike, origin_m: ArrayLike = (0.0, 0.0, 0.0)
    ) -> TunnelFrame:
        """Tunnel axes from the free-stream direction and the vertical, in world axes.

        Parameters
        ----------
        flow_direction : (3,) array_like
            Direction the air flows (downstream) in world axes; ``x_t`` is its opposite.
        up : (3,) array_like
            The upward vertical in world axes (made perpendicular to the flow);
            ``z_t`` is its opposite.
        origin_m : (3,) array_like
            Nominal centre of rotation in world axes [m].
        """
        x = -np.asarray(flow_direction, dtype=float)
        nx = np.linalg.norm(x)
        if nx == 0:
            raise PoseError("flow_direction must be non-zero")
        x /= nx
        z = -np.asarray(up, dtype=float)
        z = z - (z @ x) * x
        nz = np.linalg.norm(z)
        if nz < 1e-9:
            raise PoseError("up must not be parallel to the flow direction")
        z /= nz
        y = np.cross(z, x)
        return cls(np.stack([x, y, z]), np.asarray(origin_m, dtype=float))

    @classmethod
    def from_reference_pose(
        cls,
        rotation: ArrayLike,
        centre_m: ArrayLike,
        frames: slice | Sequence[int] | NDArray = slice(None),
    ) -> TunnelFrame:
        """Tunnel axes as the body axes at rest ("tare").

        The model locked at zero attitude (before the blow-down) defines the
        tunnel axes: their orientation is the mean body attitude over
        ``frames`` (:func:`~aerodb.stereo.geometry.rotations.mean_rotation`)
        and their origin the mean centre.

        Parameters
        ----------
        rotation : (F, 3, 3) array_like
            Body → world rotations, NaN for frames without a pose.
        centre_m : (F, 3) array_like
            Centres of rotation in world axes [m].
        frames : slice or sequence of int
            The frames with the model at rest at zero attitude.
        """
        rot = np.asarray(rotation, dtype=float)[frames]
        cen = np.asarray(centre_m, dtype=float)[frames]
        ok = np.isfinite(rot).all(axis=(-2, -1))
        if not np.any(ok):
            raise PoseError("no valid pose in the reference frames")
        mean = mean_rotation(rot[ok])
        origin = cen[ok].mean(axis=0)
        return cls(mean.T, origin)

    def apply_rotation(self, rotation: ArrayLike) -> NDArray:
        """Body → world rotations (…, 3, 3) as body → tunnel rotations."""
        return np.einsum("ij,...jk->...ik", self.rotation, np.asarray(rotation, float))

    def apply(self, points_world: ArrayLike) -> NDArray:
        """Points (…, 3) from world to tunnel axes."""
        return (np.asarray(points_world, float) - self.origin_m) @ self.rotation.T


# ---------------------------------------------------------- angles, table
def aerodynamic_angles(rotation: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Angle of attack, sideslip and total angle [rad] from body→tunnel rotations.

    Parameters
    ----------
    rotation : (..., 3, 3) array_like
        ``R`` in tunnel axes (see the module docstring).

    Returns
    -------
    alpha, beta, alpha_total : ndarray
        ``α = asin(−r31)`` (> 0 nose up), ``β = atan2(−r21, r11)`` (> 0 nose
        to port), ``α_t = arccos(r11)``; NaN where ``R`` is NaN.
    """
    r = np.asarray(rotation, dtype=float)
    r11, r21, r31 = r[..., 0, 0], r[..., 1, 0], r[..., 2, 0]
    alpha = np.arcsin(np.clip(-r31, -1.0, 1.0))
    beta = np.arctan2(-r21, r11)
    total = np.arccos(np.clip(r11, -1.0, 1.0))
    return alpha, beta, total


def total_angle(alpha: ArrayLike, beta: ArrayLike) -> NDArray:
    """Total angle ``α_t = arccos(cos α cos β)`` [rad] from α and β [rad]."""
    return np.arccos(np.clip(np.cos(alpha) * np.cos(beta), -1.0, 1.0))


# ---------------------------------------------------------- angular polar
@dataclass(frozen=True)
class AngularPolar:
    """The angular polar (β, α) of a motion and how planar it is (paper Fig 20).

    Attributes
    ----------
    alpha, beta : (F,) ndarray
        Angle of attack and sideslip [rad] (NaN frames kept).
    alpha_total : (F,) ndarray
        Total angle [rad].
    centre : (2,) ndarray
        Mean (β, α) [rad].
    plane_angle : float
        Orientation of the plane of oscillation [rad]: the angle of the
        polar's principal axis from the α axis towards the β axis, in
        (−π/2, π/2]; 0 for a pure pitch oscillation, ±π/2 for pure yaw.
    amplitude_major, amplitude_minor : float
        RMS spread [rad] along and across the principal axis.
    planarity : float
        ``amplitude_minor / amplitude_major``: 0 for a planar motion, 1 for a
        circular (coning) one.
    """

    alpha: NDArray
    beta: NDArray
    alpha_total: NDArray
    centre: NDArray
    plane_angle: float
    amplitude_major: float
    amplitude_minor: float
    planarity: float


def angular_polar(alpha: ArrayLike, beta: ArrayLike) -> AngularPolar:
    """Angular polar of α(t), β(t) [rad] and its principal axes.

    Parameters
    ----------
    alpha, beta : (F,) array_like of float
        Angle of attack and sideslip [rad]; NaN frames are ignored in the
        statistics.

    Raises
    ------
    PoseError
        Fewer than 3 finite frames.
    """
    a = np.asarray(alpha, dtype=float)
    b = np.asarray(beta, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise PoseError(f"alpha and beta must be 1-D of one length, got {a.shape}, {b.shape}")
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        raise PoseError(f"the angular polar needs at least 3 finite frames, got {int(ok.sum())}")
    pts = np.stack([b[ok], a[ok]], axis=1)  # (β, α)
    centre = pts.mean(axis=0)
    cov = np.cov((pts - centre).T, bias=True)
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, 1]
    angle = float(np.arctan2(major[0], major[1]))  # from the α axis towards β
    if angle <= -np.pi / 2:
        angle += np.pi
    elif angle > np.pi / 2:
        angle -= np.pi
    amp_major = float(np.sqrt(max(evals[1], 0.0)))
    amp_minor = float(np.sqrt(max(evals[0], 0.0)))
    return AngularPolar(
        alpha=a,
        beta=b,
        alpha_total=total_angle(a, b),
        centre=centre,
        plane_angle=angle,
        amplitude_major=amp_major,
        amplitude_minor=amp_minor,
        planarity=amp_minor / amp_major if amp_major > 0 else float("nan"),
    )
