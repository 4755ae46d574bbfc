"""Synthetic stereo rig: render the cube target and a marked body of revolution.

Images are ray-traced, not drawn: every pixel is the mean of ``s × s`` rays
through sub-pixel positions ``u = j + (a + ½)/s − ½`` (the OpenCV pixel
convention of :mod:`aerodb.stereo.geometry.camera`: pixel ``image[i, j]`` covers
``[j − ½, j + ½] × [i − ½, i + ½]``), traced back through the camera's own
model (distortion included, inverted by Newton's method).  So a corner or a
marker centre is exactly where :meth:`Camera.project` puts it, which is the
truth the renderer writes.  Then: Gaussian blur (defocus, σ in px), photon
(Poisson) and read (Gaussian) noise in electrons, quantisation to 8, 12 or 16
bits (12-bit data in uint16, as high-speed cameras store it).

Scenes:

* the calibration target (:class:`aerodb.stereo.calibration.target.Target`, e.g. the
  cube of :func:`~aerodb.stereo.calibration.target.cube_target`): checkerboards with dark
  and light squares (``Face.first`` is the colour of square (0, 0));
* a dark body of revolution (:class:`BodyOfRevolution`, axis = body x, nose
  towards +x) with white dot or Secchi (quadrant) markers given in the body
  frame as an (N, 3) array plus kinds (:class:`Markers`), at a pose
  ``X_world = R·X_body + t`` per frame — the interface a marker layout
  (:mod:`aerodb.stereo.attitude.layout`) plugs into.

:func:`paper_rig` is the paper's setup: two Photron SA-Z (1024 × 1024 px,
20 µm pixels) with 105 mm lenses, 1.2 m from the model, 30° between the
optical axes.  The paper also says "0.6 m apart"; two cameras 1.2 m from the
model with 30° between their axes are 2·1.2·sin 15° = 0.621 m apart, which
we take as that figure rounded.

Frame-by-frame rendering of a recording goes through a
:class:`concurrent.futures.Executor` (a process pool by default); each frame's
noise is seeded by (seed, camera, frame), so results do not depend on the
executor.
"""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from aerodb.errors import SyntheticRigError
from aerodb.stereo.calibration.target import Target
from aerodb.stereo.geometry.camera import Camera

__all__ = [
    "BodyOfRevolution",
    "Markers",
    "Sensor",
    "marker_truth",
    "paper_rig",
    "render_body",
    "render_recording",
    "render_target",
    "ring_markers",
    "stereo_rig",
]

DARK, LIGHT = 0.08, 0.90  # reflectances of checkerboard squares
BODY, WHITE, BLACK_PAINT, BACKGROUND = 0.06, 0.92, 0.02, 0.03


@dataclass(frozen=True)
class Sensor:
    """Image formation after the optics.

    Parameters
    ----------
    bits : {8, 12, 16}
        Quantisation; 12- and 16-bit images are uint16.
    full_well_e : float
        Electrons at a reflectance of 1 (sets the photon noise) [e⁻].
    read_noise_e : float
        Read noise σ [e⁻].
    blur_sigma_px : float
        Defocus blur, Gaussian σ [px].
    supersample : int
        Rays per pixel along each axis where the pixel is not uniform
        (adaptive: 2 × 2 elsewhere).
    noise : bool
        Add photon and read noise.
    """

    bits: int = 12
    full_well_e: float = 20000.0
    read_noise_e: float = 10.0
    blur_sigma_px: float = 0.7
    supersample: int = 8
    noise: bool = True

    def __post_init__(self) -> None:
        if self.bits not in (8, 12, 16):
            msg = f"Sensor.bits must be 8, 12 or 16, got {self.bits!r}"
            raise SyntheticRigError(msg)
        if self.supersample < 1:
            msg = "Sensor.supersample must be ≥ 1"
            raise SyntheticRigError(msg)

    def expose(self, radiance: NDArray, rng: np.random.Generator) -> NDArray:
        """Blur, add noise and quantise a reflectance image in [0, 1]."""
        img = radiance
        if self.blur_sigma_px > 0:
            img = ndimage.gaussian_filter(img, self.blur_sigma_px, mode="nearest")
        e = np.clip(img, 0, None) * self.full_well_e
        if self.noise:
            e = rng.poisson(e).astype(float) + rng.normal(0.0, self.read_noise_e, e.shape)
        top = 2**self.bits - 1
        dn = np.clip(np.rint(e / self.full_well_e * top), 0, top)
        return dn.astype(np.uint8 if self.bits == 8 else np.uint16)


# -------------------------------------------------------------------- rigs
def stereo_rig(
    *,
    image_size: tuple[int, int] = (1024, 1024),
    pixel_pitch: float = 20e-6,
    focal_length: float = 0.105,
    distance: float = 1.2,
    angle_deg: float = 30.0,
    target: ArrayLike = (0.0, 0.0, 0.0),
    view_direction: ArrayLike = (0.0, -1.0, 0.0),
    up: ArrayLike = (0.0, 0.0, 1.0),
    dist: ArrayLike | None = None,
) -> tuple[Camera, Camera]:
    """Two cameras aimed at ``target`` from ``distance`` [m], ``angle_deg`` apart.

    ``view_direction`` points from the target towards the middle of the rig;
    the cameras sit at ±angle/2 from it, rotated about the part of ``up``
    normal to it (camera 1 on the negative side), so the optical axes are
    ``angle_deg`` apart and the baseline is ``2·distance·sin(angle/2)``.
    α_u = α_v = focal_length / pixel_pitch, principal point
    at the image centre.
    """
    w, h = image_size
    f = focal_length / pixel_pitch
    c0 = np.asarray(target, float)
    d = np.asarray(view_direction, float)
    d /= np.linalg.norm(d)
    # rotate about the part of `up` normal to the viewing direction, so that the
    # optical axes are exactly angle_deg apart
    k = np.asarray(up, float)
    k = k - (k @ d) * d
    k /= np.linalg.norm(k)
    cams = []
    for i, sgn in enumerate((-1.0, 1.0)):
        a = sgn * np.radians(angle_deg) / 2
        # Rodrigues rotation of d about k by a
        dr = d * np.cos(a) + np.cross(k, d) * np.sin(a) + k * (k @ d) * (1 - np.cos(a))
        cams.append(
            Camera.look_at(
                c0 + distance * dr,
                c0,
                up,
                alpha_u=f,
                alpha_v=f,
                u0=(w - 1) / 2,
                v0=(h - 1) / 2,
                image_size=(w, h),
                dist=np.zeros(5) if dist is None else dist,
                name=f"camera{i + 1}",
            )
        )
    return cams[0], cams[1]


def paper_rig(**overrides) -> tuple[Camera, Camera]:
    """The paper's setup (§4.2): SA-Z 1024², 20 µm, 105 mm, 1.2 m, 30° (see module doc)."""
    return stereo_rig(**overrides)


# --------------------------------------------------------------- ray casting
def _render(
    camera: Camera, shade, sensor: Sensor, rng: np.random.Generator, chunk: int = 2**21
) -> NDArray:
    """Pixel means of the scene radiance, adaptively supersampled.

    A first pass traces 2 × 2 rays per pixel; pixels whose rays disagree
    (edges, corners, marker rims) are traced again with ``s × s`` rays
    (``s = sensor.supersample``).  Rays are stratified (one at a random place
    in each sub-cell), which turns the aliasing of a regular grid — a bias of
    edge and corner positions — into noise.
    """
    w, h = camera.image_size
    C = camera.center
    jitter = np.random.default_rng(0)

    def trace(pix_u: NDArray, pix_v: NDArray, s: int) -> NDArray:
        """Mean radiance of pixels (u, v) with s × s stratified rays each."""
        out = np.empty(len(pix_u))
        per = max(1, chunk // (s * s))
        a = np.arange(s) / s - 0.5
        gu, gv = np.meshgrid(a, a)
        for k in range(0, len(pix_u), per):
            pu, pv = pix_u[k : k + per, None], pix_v[k : k + per, None]
            uu = pu + gu.ravel() + jitter.random((len(pu), s * s)) / s
            vv = pv + gv.ravel() + jitter.random((len(pu), s * s)) / s
            d = camera.rays(np.stack([uu.ravel(), vv.ravel()], axis=-1))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            out[k : k + per] = shade(C, d).reshape(len(pu), s * s).mean(axis=1)
        return out

    vv, uu = np.mgrid[0:h, 0:w]
    uu, vv = uu.ravel().astype(float), vv.ravel().astype(float)
    first = np.empty((len(uu), 4))
    per = chunk // 4
    a = np.array([-0.25, 0.25])
    gu, gv = (x.ravel() for x in np.meshgrid(a, a))
    for k in range(0, len(uu), per):
        d = camera.rays(
            np.stack(
                [(uu[k : k + per, None] + gu).ravel(), (vv[k : k + per, None] + gv).ravel()], -1
            )
        )
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        first[k : k + per] = shade(C, d).reshape(-1, 4)
    img = first.mean(axis=1)
    s = sensor.supersample
    if s > 2:
        # pixels whose rays disagree, or that differ from a neighbour, and their
        # neighbours: an edge can cross a pixel between its first four rays
        img2 = img.reshape(h, w)
        mark = (first.max(axis=1) > first.min(axis=1)).reshape(h, w)
        mark |= ndimage.maximum_filter(img2, size=3) > ndimage.minimum_filter(img2, size=3)
        edge = np.nonzero(ndimage.binary_dilation(mark).ravel())[0]
        if edge.size:
            img[edge] = trace(uu[edge], vv[edge], s)
    return sensor.expose(img.reshape(h, w), rng)


def _shade_target(target: Target, background: float):
    def shade(C: NDArray, d: NDArray) -> NDArray:
        best = np.full(len(d), np.inf)
        val = np.full(len(d), background)
        dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
        for f in target.faces:
            n = f.normal
            den = dx * n[0] + dy * n[1] + dz * n[2]
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = ((f.origin - C) @ n) / den
            # face coordinates of the hit point C + lam·d, in squares
            cu, cv = (C - f.origin) @ f.u, (C - f.origin) @ f.v
            a = (cu + lam * (dx * f.u[0] + dy * f.u[1] + dz * f.u[2])) / f.square
            b = (cv + lam * (dx * f.v[0] + dy * f.v[1] + dz * f.v[2])) / f.square
            hit = (
                (lam > 0)
                & (lam < best)
                & (a >= 0)
                & (a < f.squares[0])
                & (b >= 0)
                & (b < f.squares[1])
            )
            parity = (np.floor(a[hit]).astype(int) + np.floor(b[hit]).astype(int)) % 2
            dark_first = f.first == "dark"
            val[hit] = np.where((parity == 0) == dark_first, DARK, LIGHT)
            best[hit] = lam[hit]
        return val

    return shade


def render_target(
    camera: Camera,
    target: Target,
    sensor: Sensor | None = None,
    *,
    seed: int | Sequence[int] = 0,
    background: float = 0.3,
) -> NDArray:
    """Render one camera's image of a calibration target.

    Parameters
    ----------
    camera : Camera
        Pose relative to the target frame (= world).
    target : Target
    sensor : Sensor, optional
    seed : int or sequence of int
        Noise seed.
    background : float
        Reflectance seen where no face is hit.

    Returns
    -------
    (H, W) ndarray of uint8 or uint16
    """
    sensor = sensor or Sensor()
    return _render(camera, _shade_target(target, background), sensor, np.random.default_rng(seed))


# ---------------------------------------------------------- body and markers
@dataclass(frozen=True, eq=False)
class BodyOfRevolution:
    """A body of revolution about its x axis, from a piecewise-linear profile.

    Parameters
    ----------
    x : (K,) array_like
        Axial stations [m], increasing (base first, nose last).
    r : (K,) array_like
        Radius at each station [m] (0 at a pointed nose).
    """

    x: NDArray
    r: NDArray

    def __post_init__(self) -> None:
        x = np.asarray(self.x, float)
        r = np.asarray(self.r, float)
        if (
            x.ndim != 1
            or x.shape != r.shape
            or len(x) < 2
            or np.any(np.diff(x) <= 0)
            or np.any(r < 0)
        ):
            msg = "BodyOfRevolution: x must increase, r ≥ 0, same length ≥ 2"
            raise SyntheticRigError(msg)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "r", r)

    @classmethod
    def ogive_cylinder(
        cls,
        calibre: float = 0.040,
        length: float = 0.200,
        nose_length: float = 0.080,
        cg_from_base: float | None = None,
        n_nose: int = 16,
    ) -> BodyOfRevolution:
        """Tangent-ogive nose on a cylinder; body origin at the CG (default mid-length)."""
        R = calibre / 2
        rho = (R * R + nose_length**2) / (2 * R)  # ogive radius
        xn = np.linspace(0.0, nose_length, n_nose)  # from the shoulder forwards
        rn = np.sqrt(np.clip(rho**2 - xn**2, 0, None)) + R - rho
        rn[-1] = 0.0
        cg = length / 2 if cg_from_base is None else cg_from_base
        x = np.r_[0.0, length - nose_length + xn] - cg
        r = np.r_[R, rn]
        return cls(x=x, r=r)

    def radius(self, x: ArrayLike) -> NDArray:
        """Radius at stations x [m] (0 outside the body)."""
        return np.interp(x, self.x, self.r, left=0.0, right=0.0)

    def slope(self, x: ArrayLike) -> NDArray:
        """dr/dx at stations x."""
        k = np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, len(self.x) - 2)
        return (self.r[k + 1] - self.r[k]) / (self.x[k + 1] - self.x[k])

    def intersect(self, o: NDArray, d: NDArray) -> NDArray:
        """Distance along rays (body frame) to the first surface hit; inf if none."""
        best = np.full(len(d), np.inf)
        for k in range(len(self.x) - 1):
            x0, x1 = self.x[k], self.x[k + 1]
            m = (self.r[k + 1] - self.r[k]) / (x1 - x0)
            c0 = self.r[k] + m * (o[:, 0] - x0)
            c1 = m * d[:, 0]
            A = d[:, 1] ** 2 + d[:, 2] ** 2 - c1**2
            B = 2 * (o[:, 1] * d[:, 1] + o[:, 2] * d[:, 2] - c0 * c1)
            Cq = o[:, 1] ** 2 + o[:, 2] ** 2 - c0**2
            disc = B * B - 4 * A * Cq
            ok = disc >= 0
            sq = np.sqrt(np.where(ok, disc, 0))
            with np.errstate(divide="ignore", invalid="ignore"):
                for lam in ((-B - sq) / (2 * A), (-B + sq) / (2 * A)):
                    xs = o[:, 0] + lam * d[:, 0]
                    good = (
                        ok
                        & (lam > 0)
                        & (xs >= x0)
                        & (xs <= x1)
                        & (c0 + c1 * lam >= 0)
                        & (lam < best)
                    )
                    best[good] = lam[good]
        for xe, re in ((self.x[0], self.r[0]), (self.x[-1], self.r[-1])):  # flat end caps
            if re <= 0:
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = (xe - o[:, 0]) / d[:, 0]
            p = o + lam[:, None] * d
            good = (lam > 0) & (p[:, 1] ** 2 + p[:, 2] ** 2 <= re * re) & (lam < best)
            best[good] = lam[good]
        return best

    def surface_frame(self, points: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Project body-frame points radially onto the surface; return them with
        the outward normal, the meridian tangent (towards the nose) and the
        circumferential direction, each (N, 3).
        """
        p = np.atleast_2d(np.asarray(points, float))
        rho = np.hypot(p[:, 1], p[:, 2])
        if np.any(rho <= 0):
            msg = "marker positions must be off the body axis (radial direction undefined)"
            raise SyntheticRigError(msg)
        er = np.stack([np.zeros(len(p)), p[:, 1] / rho, p[:, 2] / rho], axis=1)
        rs = self.radius(p[:, 0])
        c = np.c_[p[:, 0], np.zeros(len(p)), np.zeros(len(p))] + rs[:, None] * er
        m = self.slope(p[:, 0])[:, None]
        ex = np.array([1.0, 0.0, 0.0])
        n = (er - m * ex) / np.sqrt(1 + m * m)
        e1 = (ex + m * er) / np.sqrt(1 + m * m)
        e2 = np.cross(n, e1)
        return c, n, e1, e2


@dataclass(frozen=True, eq=False)
class Markers:
    """Markers on a body, in the body frame.

    Parameters
    ----------
    positions : (N, 3) array_like
        Centres [m] in the body frame (projected radially onto the surface).
    kinds : sequence of {"dot", "secchi"}
        White disc, or a Secchi disc (white and black quadrants; its centre is
        an X-junction).
    radius : float or (N,) array_like
        Disc radius [m].
    """

    positions: NDArray
    kinds: tuple[str, ...]
    radius: NDArray = field(default_factory=lambda: np.array(0.004))

    def __post_init__(self) -> None:
        p = np.atleast_2d(np.asarray(self.positions, float))
        if p.ndim != 2 or p.shape[1] != 3:
            msg = f"Markers.positions must be (N, 3), got {p.shape}"
            raise SyntheticRigError(msg)
        kinds = tuple(self.kinds) if not isinstance(self.kinds, str) else (self.kinds,) * len(p)
        if len(kinds) != len(p) or not set(kinds) <= {"dot", "secchi"}:
            msg = "Markers.kinds: one of 'dot'/'secchi' per marker"
            raise SyntheticRigError(msg)
        object.__setattr__(self, "positions", p)
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(
            self, "radius", np.broadcast_to(np.asarray(self.radius, float), (len(p),)).copy()
        )

    def __len__(self) -> int:
        return len(self.positions)

    @classmethod
    def from_layout(cls, layout, default_radius: float = 0.004) -> Markers:
        """Markers of a :class:`aerodb.stereo.attitude.layout.MarkerLayout` (positions, kinds;
        radius = half the layout's ``size_m`` where given).
        """
        size = layout.size_m
        r = np.full(len(layout.kinds), default_radius)
        if size is not None:
            r = np.where(np.isfinite(size), 0.5 * np.asarray(size, float), default_radius)
        return cls(positions=np.asarray(layout.xyz_m, float), kinds=tuple(layout.kinds), radius=r)


def ring_markers(
    body: BodyOfRevolution,
    stations: Sequence[float],
    per_ring: int = 6,
    kind: str = "secchi",
    radius: float = 0.004,
    stagger: bool = True,
) -> Markers:
    """Markers in rings at axial stations [m] of the body frame, ``per_ring`` each."""
    pos = []
    for k, xs in enumerate(stations):
        phase = (np.pi / per_ring) * (k % 2) if stagger else 0.0
        phi = phase + 2 * np.pi * np.arange(per_ring) / per_ring
        r = float(body.radius(xs))
        pos += [[xs, r * np.cos(f), r * np.sin(f)] for f in phi]
    return Markers(positions=np.array(pos), kinds=(kind,) * len(pos), radius=radius)


def _shade_body(body: BodyOfRevolution, markers: Markers, R: NDArray, t: NDArray):
    c, n, e1, e2 = body.surface_frame(markers.positions)
    secchi = np.array([k == "secchi" for k in markers.kinds])
    half = 0.5 * (body.x[-1] - body.x[0])
    centre = np.array([body.x[0] + half, 0, 0])
    rad = np.sqrt(half**2 + body.r.max() ** 2)

    def shade(C: NDArray, d: NDArray) -> NDArray:
        val = np.full(len(d), BACKGROUND)
        o = R.T @ (C - t)  # camera centre in the body frame
        db = d @ R
        oc = o - centre  # bounding-sphere cull
        b = db @ oc
        cand = np.nonzero(b * b - (oc @ oc - rad * rad) >= 0)[0]
        if cand.size == 0:
            return val
        lam = body.intersect(np.broadcast_to(o, (cand.size, 3)), db[cand])
        hit = np.isfinite(lam)
        idx = cand[hit]
        p = o + lam[hit, None] * db[idx]
        v = np.full(len(idx), BODY)
        for m in range(len(markers)):
            dm = p - c[m]
            inside = (np.einsum("ij,ij->i", dm, dm) < markers.radius[m] ** 2) & (
                dm @ n[m] > -markers.radius[m]
            )
            if not inside.any():
                continue
            if secchi[m]:
                q = (dm[inside] @ e1[m]) * (dm[inside] @ e2[m])
                v[inside] = np.where(q > 0, WHITE, BLACK_PAINT)
            else:
                v[inside] = WHITE
        val[idx] = v
        return val

    return shade


def render_body(
    camera: Camera,
    body: BodyOfRevolution,
    markers: Markers,
    R: ArrayLike,
    t: ArrayLike,
    sensor: Sensor | None = None,
    *,
    seed: int | Sequence[int] = 0,
) -> NDArray:
    """Render one camera's image of the marked body at pose ``X_w = R·X_b + t``.

    Returns
    -------
    (H, W) ndarray of uint8 or uint16
    """
    sensor = sensor or Sensor()
    shade = _shade_body(body, markers, np.asarray(R, float), np.asarray(t, float))
    return _render(camera, shade, sensor, np.random.default_rng(seed))


def marker_truth(
    cameras: Sequence[Camera],
    body: BodyOfRevolution,
    markers: Markers,
    R: ArrayLike,
    t: ArrayLike,
) -> tuple[NDArray, NDArray, NDArray]:
    """True marker centres: world points and image positions per frame and camera.

    Parameters
    ----------
    cameras : sequence of Camera
    body, markers
    R : (F, 3, 3) array_like
        Body→world rotation per frame.
    t : (F, 3) array_like
        Body origin in the world per frame [m].

    Returns
    -------
    world : (F, N, 3) ndarray
        Marker centres on the surface, world frame [m].
    uv : (F, N, C, 2) ndarray
        Their image positions [px] (:meth:`Camera.project`).
    visible : (F, N, C) ndarray of bool
        Facing the camera and inside the image.  (The body is convex, so a
        marker facing the camera is not hidden by the body.)
    """
    R = np.asarray(R, float).reshape(-1, 3, 3)
    t = np.asarray(t, float).reshape(-1, 3)
    c, n, _, _ = body.surface_frame(markers.positions)
    world = np.einsum("fij,nj->fni", R, c) + t[:, None, :]
    nw = np.einsum("fij,nj->fni", R, n)
    uv = np.stack([cam.project(world) for cam in cameras], axis=2)
    facing = np.stack(
        [np.einsum("fni,fni->fn", nw, cam.center - world) > 0 for cam in cameras], axis=2
    )
    inside = np.stack([cam.in_image(uv[:, :, k]) for k, cam in enumerate(cameras)], axis=2)
    return world, uv, facing & inside


def _frame_job(args) -> NDArray:
    camera, body, markers, R, t, sensor, seed = args
    return render_body(camera, body, markers, R, t, sensor, seed=seed)


def render_recording(
    cameras: Sequence[Camera],
    body: BodyOfRevolution,
    markers: Markers,
    R: ArrayLike,
    t: ArrayLike,
    sensor: Sensor | None = None,
    *,
    seed: int = 0,
    executor: cf.Executor | None = None,
    progress=None,
) -> NDArray:
    """Render a recording frame by frame through an executor.

    Parameters
    ----------
    cameras : sequence of Camera
    body, markers
    R : (F, 3, 3) array_like
        Body→world rotation per frame.
    t : (F, 3) array_like
        Body origin per frame [m].
    sensor : Sensor, optional
    seed : int
        Frame f of camera c uses the noise seed ``(seed, c, f)``.
    executor : concurrent.futures.Executor, optional
        Default: a process pool of ``os.cpu_count()`` workers.
    progress : callable, optional
        Called with the number of frames done after each frame.

    Returns
    -------
    (C, F, H, W) ndarray of uint8 or uint16
    """
    sensor = sensor or Sensor()
    R = np.asarray(R, float).reshape(-1, 3, 3)
    t = np.asarray(t, float).reshape(-1, 3)
    jobs = [
        (cam, body, markers, R[f], t[f], sensor, (seed, c, f))
        for c, cam in enumerate(cameras)
        for f in range(len(R))
    ]
    own = executor is None
    ex: cf.Executor = cf.ProcessPoolExecutor() if executor is None else executor
    try:
        frames = []
        for k, img in enumerate(ex.map(_frame_job, jobs)):
            frames.append(img)
            if progress is not None:
                progress(k + 1)
    finally:
        if own:
            ex.shutdown()
    w, h = cameras[0].image_size
    return np.stack(frames).reshape(len(cameras), len(R), h, w)
