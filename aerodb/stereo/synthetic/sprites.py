"""Fast renderer of the marked body for long synthetic recordings (per-marker sprites).

The ray tracer of :mod:`aerodb.stereo.synthetic.raytrace` is exact but traces every pixel
(about 9 s for a 1024 × 256 frame): fine for a calibration image, far too slow
for the hundreds of frame pairs of a synthetic MiRo test.  This module renders
the *same scene* (:class:`~aerodb.stereo.synthetic.raytrace.BodyOfRevolution`,
:class:`~aerodb.stereo.synthetic.raytrace.Markers`, the same reflectances and the same
marker definitions) in a few milliseconds per frame, vectorised over frames:

1. **Silhouette.**  A body of revolution with a concave profile (ogive on a
   cylinder) is convex, so its image is the convex hull of the images of its
   station circles (exact for the piecewise-linear profile the ray tracer
   uses).  Per image column, the hull gives the top and bottom edge; the
   body's coverage is 1 between them, 0 outside, and the few rows at each edge
   are antialiased with the Gaussian edge profile of step 3.
2. **Markers** (sprites).  Each marker facing the camera is rendered in a
   small window around its projection: for every pixel centre, the exact
   entry point of the pixel's ray into the body (the cone or cylinder of the
   profile segments under the marker: the surface the ray tracer intersects),
   then the marker's functions on the surface, with the ray tracer's
   definitions — disc: ``ρ − |p − c|``; Secchi quadrants: the signs of
   ``(p − c)·e1`` and ``(p − c)·e2`` (meridian and circumferential
   directions).  Each function is divided by the norm of its pixel-space
   gradient (finite differences over the window), which gives the signed
   distance ``s`` [px] of the pixel centre to the marker's edge lines.
3. **Optics.**  An edge seen through a pixel's box footprint and the defocus
   blur of σ_b [px] has the profile of a Gaussian CDF ``Φ(s/σ)`` with
   ``σ² = σ_b² + 1/12`` (the box's variance), to a good approximation; the
   quadrants mix as ``Φa·Φb + (1 − Φa)(1 − Φb)`` (exact for orthogonal edge
   lines).  This replaces the ray tracer's supersampling and image-wide
   blur, which is where its time goes.
4. **Sensor.**  Electrons ``e = reflectance × full_well``; photon noise as a
   Gaussian of variance ``e`` (the Poisson law at the 10²–10⁴ electrons of
   these images), read noise σ_r (Gaussian variates by a 16-bit inverse-CDF
   table: ~5× faster than numpy's ziggurat, tails cut at 4.3σ), quantisation to
   8/12/16 bits, as :class:`~aerodb.stereo.synthetic.raytrace.Sensor`.  Frame ``f`` of
   camera ``c`` draws its noise from the seed ``(seed, c, f)``: a frame is
   the same whatever the chunking or executor.

Extras the ray tracer does not have: hand-painted dots
(:func:`dot_harmonics`, a radius that varies around the dot, as the paper's
manually set dots, §4.5) and :class:`Occluder` (an object hiding part of one
camera's view for some frames).

The ray tracer is the peer: ``tests/aerodb/stereo/test_sprites.py`` renders
the same frames with both and compares the images and the marker centres
detected in them.  Motion blur is not modelled (the SA-Z exposure is 0.5 µs:
a marker moves by less than 0.01 px during it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull
from scipy.special import ndtr, ndtri

from aerodb.errors import SyntheticRigError
from aerodb.stereo.geometry.camera import Camera
from aerodb.stereo.synthetic.raytrace import (
    BACKGROUND,
    BLACK_PAINT,
    BODY,
    WHITE,
    BodyOfRevolution,
    Markers,
    Sensor,
)

__all__ = [
    "Occluder",
    "SpriteScene",
    "dot_harmonics",
    "dot_texture",
    "expose",
    "reflectance_frames",
    "render_frames",
    "silhouette_edges",
]

_EDGE_SIGMAS = 4.0  # rows either side of an edge that get the Gaussian profile
_SPRITE_PIXELS = 1 << 16  # pixels per batch of sprites (temporaries stay in cache)


@dataclass(frozen=True)
class Occluder:
    """An opaque object in front of the model in one camera's view.

    Parameters
    ----------
    camera : int
        Index of the camera (0 or 1) whose view it hides.
    box_px : (u0, v0, u1, v1)
        Pixel rectangle it covers, columns ``u0 ≤ u < u1``, rows ``v0 ≤ v < v1``.
    frames : (a, b)
        Frame numbers ``a ≤ f < b`` during which it is there.
    reflectance : float
        Its grey level (reflectance), dark by default.
    """

    camera: int
    box_px: tuple[int, int, int, int]
    frames: tuple[int, int]
    reflectance: float = 0.015


@dataclass(frozen=True, eq=False)
class SpriteScene:
    """The scene of the fast renderer: a body, its markers and their shapes.

    Parameters
    ----------
    body : BodyOfRevolution
        Must be convex (a non-increasing profile slope), as the ogive-cylinder.
    markers : Markers
        Positions (body frame), kinds, radii.
    dot_shape : (N, K, 2) ndarray, optional
        Hand-painted dots: the dot's radius around its centre is
        ``ρ(θ) = ρ0·(1 + Σ_k a_k cos((k+2)θ) + b_k sin((k+2)θ))`` with
        ``θ = atan2((p−c)·e2, (p−c)·e1)`` (:func:`dot_harmonics`).  Harmonics
        from 2 keep the dot's centroid at its nominal centre to first order.
        Ignored for Secchi markers.
    dot_texture : (N, T, 4) ndarray, optional
        Uneven paint of the dots: the reflectance inside dot ``m`` is
        ``WHITE·(1 + Σ_j A_j sin(kx_j a + ky_j b + φ_j))`` with rows
        ``(kx [rad/m], ky [rad/m], φ [rad], A)`` (:func:`dot_texture`),
        ``a, b`` the surface coordinates along ``e1, e2``.
    """

    body: BodyOfRevolution
    markers: Markers
    dot_shape: NDArray | None = None
    dot_texture: NDArray | None = None
    _frames: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        slopes = np.diff(self.body.r) / np.diff(self.body.x)
        if np.any(np.diff(slopes) > 1e-12):
            msg = "SpriteScene: the body profile must be concave (a convex body)"
            raise SyntheticRigError(msg)
        if self.dot_shape is not None:
            ds = np.asarray(self.dot_shape, float)
            if ds.ndim != 3 or ds.shape[0] != len(self.markers) or ds.shape[2] != 2:
                msg = f"dot_shape must be (N={len(self.markers)}, K, 2), got {ds.shape}"
                raise SyntheticRigError(msg)
            object.__setattr__(self, "dot_shape", ds)
        if self.dot_texture is not None:
            dt = np.asarray(self.dot_texture, float)
            if dt.ndim != 3 or dt.shape[0] != len(self.markers) or dt.shape[2] != 4:
                msg = f"dot_texture must be (N={len(self.markers)}, T, 4), got {dt.shape}"
                raise SyntheticRigError(msg)
            object.__setattr__(self, "dot_texture", dt)
        c, n, e1, e2 = self.body.surface_frame(self.markers.positions)
        object.__setattr__(self, "_frames", (c, n, e1, e2))

    @property
    def surface(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Marker centres on the surface, normals, meridian and circumferential unit vectors."""
        return self._frames


def dot_harmonics(
    n_markers: int, irregularity: float, rng: np.random.Generator, n_harmonics: int = 4
) -> NDArray:
    """Random shapes of hand-painted dots, for :class:`SpriteScene`.

    Parameters
    ----------
    n_markers : int
    irregularity : float
        RMS relative deviation of the radius from a circle (e.g. 0.05 for 5 %).
    rng : numpy.random.Generator
    n_harmonics : int
        Harmonics 2 … n_harmonics + 1, amplitudes falling as 1/k.

    Returns
    -------
    (n_markers, n_harmonics, 2) ndarray
    """
    k = np.arange(2, n_harmonics + 2, dtype=float)
    a = rng.normal(size=(n_markers, n_harmonics, 2)) / k[None, :, None]
    rms = np.sqrt(0.5 * np.sum(a**2, axis=(1, 2), keepdims=True))
    return irregularity * a / np.where(rms > 0, rms, 1.0)


def dot_texture(
    n_markers: int,
    rms: float,
    rng: np.random.Generator,
    wavelength_m: tuple[float, float] = (0.5e-3, 2.0e-3),
    n_waves: int = 8,
) -> NDArray:
    """Random uneven paint of the dots, for :class:`SpriteScene`.

    Parameters
    ----------
    n_markers : int
    rms : float
        RMS relative variation of the dots' reflectance.
    rng : numpy.random.Generator
    wavelength_m : (float, float)
        Range of the waves' wavelengths on the surface [m].
    n_waves : int

    Returns
    -------
    (n_markers, n_waves, 4) ndarray
        ``(kx, ky, phase, amplitude)`` rows.
    """
    lam = rng.uniform(*wavelength_m, (n_markers, n_waves))
    ang = rng.uniform(0, np.pi, (n_markers, n_waves))
    k = 2 * np.pi / lam
    amp = np.full((n_markers, n_waves), rms * np.sqrt(2.0 / n_waves))
    return np.stack(
        [k * np.cos(ang), k * np.sin(ang), rng.uniform(0, 2 * np.pi, (n_markers, n_waves)), amp],
        axis=-1,
    )


# ------------------------------------------------------------------ silhouette
def silhouette_edges(
    camera: Camera, body: BodyOfRevolution, R: NDArray, t: NDArray, n_circle: int = 72
) -> tuple[NDArray, NDArray]:
    """Top and bottom image edge of the body in every column, per frame.

    Parameters
    ----------
    camera : Camera
    body : BodyOfRevolution
    R : (F, 3, 3) ndarray
        Body → world rotation per frame.
    t : (F, 3) ndarray
        Body origin in the world [m].
    n_circle : int
        Points per station circle (the hull's polygonisation of the ellipses).

    Returns
    -------
    top, bottom : (F, W) ndarray of float
        ``v`` [px] of the silhouette's upper and lower edge at each column
        centre ``u = 0 … W−1``; NaN in columns the body does not reach.
    """
    th = np.linspace(0.0, 2 * np.pi, n_circle, endpoint=False)
    pts = []
    for x, r in zip(body.x, body.r, strict=True):
        if r > 0:
            pts.append(np.stack([np.full(n_circle, x), r * np.cos(th), r * np.sin(th)], -1))
        else:
            pts.append(np.array([[x, 0.0, 0.0]]))
    P = np.concatenate(pts)  # body frame, (Q, 3)
    world = np.einsum("fij,qj->fqi", R, P) + t[:, None, :]
    uv = camera.project(world)  # (F, Q, 2)
    w = camera.image_size[0]
    cols = np.arange(w, dtype=float)
    top = np.full((len(R), w), np.nan)
    bot = np.full((len(R), w), np.nan)
    for f in range(len(R)):  # one small hull per frame (~100 µs)
        q = uv[f]
        q = q[np.all(np.isfinite(q), axis=1)]
        if len(q) < 3:
            continue
        hv = q[ConvexHull(q).vertices]  # counter-clockwise in (u, v)
        i0, i1 = int(np.argmin(hv[:, 0])), int(np.argmax(hv[:, 0]))
        roll = np.roll(hv, -i0, axis=0)
        k1 = (i1 - i0) % len(hv)
        a = roll[: k1 + 1]  # leftmost → rightmost one way
        b = np.vstack([roll[k1:], roll[:1]])[::-1]  # and the other way
        inside = (cols >= hv[i0, 0]) & (cols <= hv[i1, 0])
        va = np.interp(cols[inside], a[:, 0], a[:, 1])
        vb = np.interp(cols[inside], b[:, 0], b[:, 1])
        top[f, inside] = np.minimum(va, vb)
        bot[f, inside] = np.maximum(va, vb)
    return top, bot


class _Silhouette:
    """Draws the background and the body's silhouette into a frame buffer, frame by frame."""

    def __init__(self, top: NDArray, bot: NDArray, h: int, sigma: float) -> None:
        have = np.isfinite(top)
        self.vt = np.where(have, top, -1e4)
        self.vb = np.where(have, bot, -1e4)
        # edge normals: a sloping edge is sharper along v by its cos (slope of the edge)
        self.ct = 1.0 / np.sqrt(1.0 + np.gradient(self.vt, axis=1) ** 2) / sigma
        self.cb = 1.0 / np.sqrt(1.0 + np.gradient(self.vb, axis=1) ** 2) / sigma
        band = _EDGE_SIGMAS * sigma
        span = int(np.ceil(band)) + 1
        self.off = np.arange(-span, span + 1)[:, None]
        self.rows = np.arange(h)[:, None]
        self.first = np.clip(np.floor(self.vt + band).astype(np.int64) + 1, 0, h)
        self.last = np.clip(np.ceil(self.vb - band).astype(np.int64), 0, h)  # exclusive
        self.h = h

    def draw(self, f: int, out: NDArray) -> None:
        """Frame ``f`` into ``out`` (H, W) float32."""
        out.fill(BACKGROUND)
        inner = (self.rows >= self.first[f]) & (self.rows < self.last[f])
        np.copyto(out, np.float32(BODY), where=inner)
        vt, vb = self.vt[f], self.vb[f]
        for edge in (vt, vb):
            r = np.clip(np.floor(edge).astype(np.int64) + self.off, 0, self.h - 1)
            cov = ndtr((r - vt) * self.ct[f]) - ndtr((r - vb) * self.cb[f])
            val = BACKGROUND + (BODY - BACKGROUND) * np.clip(cov, 0.0, 1.0)
            np.put_along_axis(out, r, val.astype(np.float32), axis=0)


# --------------------------------------------------------------------- sprites
def _segments_for(body: BodyOfRevolution, x0: float, x1: float) -> NDArray:
    """Indices of the profile segments overlapping [x0, x1]."""
    k = np.nonzero((body.x[1:] >= x0) & (body.x[:-1] <= x1))[0]
    return k


def _entry(
    body: BodyOfRevolution, segs: NDArray, o: tuple[NDArray, ...], d: tuple[NDArray, ...]
) -> NDArray:
    """Distance along rays to their entry into the body through segments ``segs``.

    ``o`` ray origins and ``d`` directions in the body frame, as component
    arrays broadcasting to (K, S, S); ``segs`` (K, J) segment indices per ray
    bundle (−1 = none).  For a convex body, the smaller root of a segment's
    cone, if it lies on the segment, is where the ray enters the body.
    """
    ox, oy, oz = o
    dx, dy, dz = d
    best = np.full(np.broadcast_shapes(dx.shape, dy.shape, dz.shape), np.inf)
    for j in range(segs.shape[1]):
        k = segs[:, j]
        use = (k >= 0)[:, None, None]
        kk = np.where(k >= 0, k, 0)
        xa, xb = body.x[kk][:, None, None], body.x[kk + 1][:, None, None]
        ra, rb = body.r[kk][:, None, None], body.r[kk + 1][:, None, None]
        m = (rb - ra) / (xb - xa)
        c0 = ra + m * (ox - xa)
        c1 = m * dx
        A = dy * dy + dz * dz - c1 * c1
        B = 2.0 * (oy * dy + oz * dz - c0 * c1)
        C = oy * oy + oz * oz - c0 * c0
        disc = B * B - 4.0 * A * C
        with np.errstate(invalid="ignore", divide="ignore"):
            lam = (-B - np.sqrt(disc)) / (2.0 * A)
        xs = ox + lam * dx
        ok = use & (disc >= 0) & (lam > 0) & (xs >= xa) & (xs <= xb) & (c0 + c1 * lam >= 0)
        best = np.where(ok & (lam < best), lam, best)
    return best


def _sprites(
    camera: Camera, scene: SpriteScene, R: NDArray, t: NDArray, sigma: float
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Marker contributions: frame, row, column indices and reflectance increments."""
    c, n, e1, e2 = scene.surface
    mk = scene.markers
    world = np.einsum("fij,nj->fni", R, c) + t[:, None, :]
    nw = np.einsum("fij,nj->fni", R, n)
    C = camera.center
    to_cam = C - world
    # a disc whose centre faces slightly away can still show its near rim
    cos_view = np.einsum("fni,fni->fn", nw, to_cam) / np.linalg.norm(to_cam, axis=-1)
    uv = camera.project(world)
    zc = camera.to_camera(world)[..., 2]
    rho = np.broadcast_to(mk.radius, cos_view.shape)
    if scene.dot_shape is not None:
        grow = 1.0 + np.sum(np.abs(scene.dot_shape), axis=(1, 2))
        rho = rho * grow[None, :]
    local_r = np.maximum(scene.body.radius(c[:, 0]), 1e-9)
    facing = cos_view > -np.sin(np.minimum(np.max(rho, axis=0) / local_r, 1.0))[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        r_px = rho * max(camera.alpha_u, camera.alpha_v) / zc
    w, h = camera.image_size
    rmax = np.nanmax(np.where(facing, r_px, 0.0), initial=1.0)
    half = int(np.ceil(rmax + _EDGE_SIGMAS * sigma)) + 1
    ok = facing & np.all(np.isfinite(uv), axis=-1)
    ok &= (uv[..., 0] > -half) & (uv[..., 0] < w - 1 + half)
    ok &= (uv[..., 1] > -half) & (uv[..., 1] < h - 1 + half)
    fi, mi = np.nonzero(ok)
    # segments under each marker (the profile's frusta its disc may lie on)
    seg_lists = [
        _segments_for(scene.body, c[m, 0] - 1.5 * rho_m, c[m, 0] + 1.5 * rho_m)
        for m, rho_m in enumerate(np.max(rho, axis=0))
    ]
    segs = np.full((len(mk), max(len(x) for x in seg_lists)), -1)
    for m, sl in enumerate(seg_lists):
        segs[m, : len(sl)] = sl
    out: tuple[list[NDArray], ...] = ([], [], [], [])
    per = max(1, _SPRITE_PIXELS // (2 * half + 1) ** 2)  # batches that stay in cache
    for a in range(0, fi.size, per):
        parts = _sprite_batch(
            camera, scene, R, t, sigma, fi[a : a + per], mi[a : a + per], uv, half, segs
        )
        for lst, part in zip(out, parts, strict=True):
            lst.append(part)
    if not out[0]:
        z = np.zeros(0, np.int64)
        return z, z, z, np.zeros(0, np.float32)
    return tuple(np.concatenate(x) for x in out)  # type: ignore[return-value]


def _sprite_batch(
    camera: Camera,
    scene: SpriteScene,
    R: NDArray,
    t: NDArray,
    sigma: float,
    fi: NDArray,
    mi: NDArray,
    uv: NDArray,
    half: int,
    segs: NDArray,
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """One batch of sprites (frame fi, marker mi): pixel indices and increments."""
    c, n, e1, e2 = scene.surface
    mk = scene.markers
    w, h = camera.image_size
    C = camera.center
    o1 = np.arange(-half, half + 1)
    u_i = np.rint(uv[fi, mi, 0]).astype(np.int64)[:, None, None] + o1[None, None, :]
    v_i = np.rint(uv[fi, mi, 1]).astype(np.int64)[:, None, None] + o1[None, :, None]
    Rk = R[fi]
    if camera.has_distortion:
        uu, vv = np.broadcast_arrays(u_i, v_i)
        xy = camera.pixels_to_normalized(np.stack([uu, vv], axis=-1).astype(float))
        x, y = xy[..., 0], xy[..., 1]
    else:
        y = (v_i - camera.v0) / camera.alpha_v  # (K, S, 1)
        x = (u_i - camera.u0 - camera.skew * y) / camera.alpha_u  # (K, S, S)
    # body-frame ray direction: Rᵀ·Rcᵀ·(x, y, 1) = x·M[0] + y·M[1] + M[2], M = Rc·R
    M = np.einsum("aj,kji->kai", camera.R, Rk)
    d = tuple(
        x * M[:, 0, i, None, None] + y * M[:, 1, i, None, None] + M[:, 2, i, None, None]
        for i in range(3)
    )
    ob_v = np.einsum("kji,kj->ki", Rk, C - t[fi])
    o = tuple(ob_v[:, i, None, None] for i in range(3))
    lam = _entry(scene.body, segs[mi], o, d)
    hit = np.isfinite(lam)
    # rays that miss: the marker's tangent plane, so the functions stay smooth (coverage 0)
    cm, nm = c[mi], n[mi]
    oc = [o[i] - cm[:, i, None, None] for i in range(3)]  # origin relative to the centre
    with np.errstate(invalid="ignore", divide="ignore"):
        lam_plane = -sum(oc[i] * nm[:, i, None, None] for i in range(3)) / sum(
            d[i] * nm[:, i, None, None] for i in range(3)
        )
    lam = np.where(hit, lam, lam_plane)
    dm = [(oc[i] + lam * d[i]).astype(np.float32) for i in range(3)]  # metres, µm-exact
    a = sum(dm[i] * e1[mi, i, None, None].astype(np.float32) for i in range(3))
    b = sum(dm[i] * e2[mi, i, None, None].astype(np.float32) for i in range(3))
    dist = np.sqrt(dm[0] * dm[0] + dm[1] * dm[1] + dm[2] * dm[2])
    rad = mk.radius[mi][:, None, None].astype(np.float32)
    if scene.dot_shape is not None:
        th = np.arctan2(b, a)
        sh = scene.dot_shape[mi].astype(np.float32)  # (K, J, 2)
        mod = np.zeros_like(th)
        for j in range(sh.shape[1]):
            kth = (j + 2) * th
            mod += sh[:, j, 0, None, None] * np.cos(kth) + sh[:, j, 1, None, None] * np.sin(kth)
        is_dot = np.array([mk.kinds[m] == "dot" for m in mi])[:, None, None]
        rad = rad * (1.0 + np.where(is_dot, mod, 0.0)).astype(np.float32)
    inv_sigma = np.float32(1.0 / sigma)

    def signed_px(fun: NDArray) -> NDArray:
        gv, gu = np.gradient(fun, axis=(1, 2))
        with np.errstate(invalid="ignore", divide="ignore"):
            return fun * (inv_sigma / np.hypot(gu, gv))

    cov = ndtr(signed_px(rad - dist))
    cov = np.where(hit & np.isfinite(cov), cov, np.float32(0.0))
    val = np.full(cov.shape, WHITE, np.float32)
    if scene.dot_texture is not None:
        tx = scene.dot_texture[mi].astype(np.float32)  # (K, T, 4)
        paint = np.ones_like(a)
        for j in range(tx.shape[1]):
            kx, ky, ph, amp = (tx[:, j, i, None, None] for i in range(4))
            paint += amp * np.sin(kx * a + ky * b + ph)
        is_dot = np.array([mk.kinds[m] == "dot" for m in mi])[:, None, None]
        val = np.where(is_dot, WHITE * paint, val).astype(np.float32)
    secchi = np.array([mk.kinds[m] == "secchi" for m in mi])
    if secchi.any():
        sa = ndtr(signed_px(a[secchi]))
        sb = ndtr(signed_px(b[secchi]))
        white = sa * sb + (1.0 - sa) * (1.0 - sb)
        val[secchi] = BLACK_PAINT + (WHITE - BLACK_PAINT) * np.nan_to_num(white, nan=0.5)
    inc = cov * (val - np.float32(BODY))
    u_i, v_i = np.broadcast_arrays(u_i, v_i)
    inside = (u_i >= 0) & (u_i < w) & (v_i >= 0) & (v_i < h) & (np.abs(inc) > 1e-7)
    fk = np.broadcast_to(fi[:, None, None], inc.shape)
    return fk[inside], v_i[inside], u_i[inside], inc[inside].astype(np.float32)


def _frames(
    camera: Camera,
    scene: SpriteScene,
    R: NDArray,
    t: NDArray,
    sensor: Sensor,
    frame_numbers: NDArray,
    occluders: Sequence[Occluder],
    camera_index: int,
    sink: Callable[[int, NDArray], None],
) -> None:
    """Compose each frame's reflectance in one reused buffer and hand it to ``sink``.

    Everything vectorised over frames is computed first (silhouettes, all
    sprites); frames are then composed one at a time in a reused buffer, so
    no block-sized float temporaries are allocated (fresh memory is slow to
    touch).
    """
    sigma = float(np.sqrt(sensor.blur_sigma_px**2 + 1.0 / 12.0))
    w, h = camera.image_size
    top, bot = silhouette_edges(camera, scene.body, R, t)
    sil = _Silhouette(top, bot, h, sigma)
    fk, vk, uk, inc = _sprites(camera, scene, R, t, sigma)
    order = np.argsort(fk, kind="stable")
    flat = (vk * w + uk)[order]
    inc = inc[order]
    bounds = np.searchsorted(fk[order], np.arange(len(R) + 1))
    buf = np.empty((h, w), np.float32)
    occ = [o for o in occluders if o.camera == camera_index]
    for f in range(len(R)):
        sil.draw(f, buf)
        a, b = bounds[f], bounds[f + 1]
        if b > a:  # sprites of neighbouring markers may overlap: add, do not assign
            np.add.at(buf.reshape(-1), flat[a:b], inc[a:b])
        for o in occ:
            if o.frames[0] <= frame_numbers[f] < o.frames[1]:
                u0, v0, u1, v1 = o.box_px
                buf[max(v0, 0) : max(v1, 0), max(u0, 0) : max(u1, 0)] = o.reflectance
        sink(f, buf)


def reflectance_frames(
    camera: Camera,
    scene: SpriteScene,
    R: ArrayLike,
    t: ArrayLike,
    sensor: Sensor | None = None,
    *,
    frame_numbers: ArrayLike | None = None,
    occluders: Sequence[Occluder] = (),
    camera_index: int = 0,
) -> NDArray:
    """Noise-free images (reflectance, blur included) of the marked body, (F, H, W) float32.

    Parameters
    ----------
    camera : Camera
    scene : SpriteScene
    R : (F, 3, 3) array_like
        Body → world rotation per frame.
    t : (F, 3) array_like
        Body origin in the world [m].
    sensor : Sensor, optional
        Only ``blur_sigma_px`` is used here.
    frame_numbers : (F,) array_like of int, optional
        Frame numbers (for the occluders' frame ranges); default 0 … F−1.
    occluders : sequence of Occluder
    camera_index : int
        Which camera this is (occluders name theirs).
    """
    sensor = sensor or Sensor()
    R = np.asarray(R, float).reshape(-1, 3, 3)
    t = np.asarray(t, float).reshape(-1, 3)
    fn = np.arange(len(R)) if frame_numbers is None else np.asarray(frame_numbers, int)
    w, h = camera.image_size
    out = np.empty((len(R), h, w), np.float32)

    def keep(f: int, buf: NDArray) -> None:
        out[f] = buf

    _frames(camera, scene, R, t, sensor, fn, occluders, camera_index, keep)
    return out


# Standard normal variates by inverse CDF of 16-bit uniform ones: the quantiles
# ndtri((k + ½)/65536).  Exact but for the tails beyond 4.3σ (probability 2·10⁻⁵) and
# a resolution of 10⁻⁴σ, far below a grey level; about 5× faster than the ziggurat.
_NORMAL_LUT = ndtri((np.arange(65536) + 0.5) / 65536.0).astype(np.float32)


class _Exposure:
    """Electrons, noise and quantisation of frames, with reused buffers."""

    def __init__(self, sensor: Sensor, shape: tuple[int, int]) -> None:
        self.sensor = sensor
        self.top = 2**sensor.bits - 1
        self.gain = np.float32(self.top / sensor.full_well_e)
        self.r2 = np.float32(sensor.read_noise_e**2)
        self.fw = np.float32(sensor.full_well_e)
        self.e = np.empty(shape, np.float32)
        self.nz = np.empty(shape, np.float32)

    def __call__(self, reflectance: NDArray, seed: Sequence[int] | None, out: NDArray) -> None:
        e, nz = self.e, self.nz
        np.maximum(reflectance, 0.0, out=e)
        e *= self.fw
        if self.sensor.noise:
            rng = np.random.default_rng(None if seed is None else list(seed))
            u16 = np.frombuffer(rng.bytes(2 * e.size), np.uint16).reshape(e.shape)
            np.take(_NORMAL_LUT, u16, out=nz)
            nz *= np.sqrt(e + self.r2)
            e += nz
        e *= self.gain
        np.rint(e, out=e)
        np.clip(e, 0, self.top, out=e)
        out[...] = e


def expose(
    reflectance: NDArray,
    sensor: Sensor,
    seeds: Sequence[Sequence[int]] | None = None,
) -> NDArray:
    """Electrons, photon and read noise, quantisation (see the module docstring).

    Parameters
    ----------
    reflectance : (F, H, W) ndarray of float
    sensor : Sensor
        ``full_well_e``, ``read_noise_e``, ``bits``, ``noise``.
    seeds : sequence of seed sequences, one per frame
        The noise seed of each frame (ignored without noise).

    Returns
    -------
    (F, H, W) ndarray of uint8 or uint16
    """
    out = np.empty(reflectance.shape, np.uint8 if sensor.bits == 8 else np.uint16)
    ex = _Exposure(sensor, reflectance.shape[1:])
    for f in range(reflectance.shape[0]):  # per frame: its own noise stream
        ex(reflectance[f], None if seeds is None else seeds[f], out[f])
    return out


def render_frames(
    camera: Camera,
    scene: SpriteScene,
    R: ArrayLike,
    t: ArrayLike,
    sensor: Sensor | None = None,
    *,
    seed: int = 0,
    camera_index: int = 0,
    frame_numbers: ArrayLike | None = None,
    occluders: Sequence[Occluder] = (),
) -> NDArray:
    """Render frames of one camera: :func:`reflectance_frames` then :func:`expose`.

    Frame ``f`` draws its noise from the seed ``(seed, camera_index, frame_numbers[f])``.

    Returns
    -------
    (F, H, W) ndarray of uint8 or uint16
    """
    sensor = sensor or Sensor()
    R = np.asarray(R, float).reshape(-1, 3, 3)
    t = np.asarray(t, float).reshape(-1, 3)
    fn = np.arange(len(R)) if frame_numbers is None else np.asarray(frame_numbers, int)
    w, h = camera.image_size
    out = np.empty((len(R), h, w), np.uint8 if sensor.bits == 8 else np.uint16)
    ex = _Exposure(sensor, (h, w))

    def shoot(f: int, buf: NDArray) -> None:
        ex(buf, (int(seed), int(camera_index), int(fn[f])), out[f])

    _frames(camera, scene, R, t, sensor, fn, occluders, camera_index, shoot)
    return out
