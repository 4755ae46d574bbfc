"""The two data types every reader returns: :class:`Surface` and :class:`Profile`.

Conventions (used throughout the package)
-----------------------------------------
* Lengths in metres, pressures in pascal, shear stress in pascal.
* **Face area vectors point out of the fluid, into the body** (OpenFOAM's
  ``Sf`` on wall patches, Fluent's boundary-face normals).  A positive gauge
  pressure therefore pushes the body along ``S_f`` and the pressure force is
  ``F = Σ (p − p_ref) S_f``.
* Face centres and area vectors of polygons are computed exactly as OpenFOAM's
  ``primitiveMesh`` does (triangle fan about the vertex average, area-weighted
  centroids), so that integrals match the solver's own ``forces`` output.

A surface comes in one of two shapes:

* with connectivity (``points``, ``offsets``, ``connectivity``): any polygonal
  surface; pressure may be per face (``"cell"``) or per point (``"point"``);
* without connectivity: only face centres and area vectors (OpenFOAM ``raw``
  surfaces written with ``normal yes``, Fluent ASCII exports with
  ``x-face-area`` …); pressure must be per face.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._frozen import FrozenDict
from .errors import (
    InsufficientDataError,
    InvalidArgumentError,
    InvalidArgumentTypeError,
    MissingConnectivityError,
    NonFiniteDataError,
    ProfileError,
    UnknownPatchError,
)

__all__ = [
    "PressureKind",
    "PressureLocation",
    "Profile",
    "ProfileSide",
    "SourceInfo",
    "Surface",
    "polygon_centres_and_areas",
]

PressureLocation = Literal["cell", "point"]
"""Where pressure values sit: on faces (``"cell"``) or on points (``"point"``)."""
PressureKind = Literal["absolute", "gauge", "kinematic"]
"""``absolute`` [Pa]; ``gauge`` [Pa] relative to ``pressure_offset``; ``kinematic``
p/ρ [m²/s²] (incompressible OpenFOAM solvers; readers convert it with ρ∞)."""
ProfileSide = Literal["upper", "lower", "base", "unknown"]
"""Which generator of the body a profile follows: ``upper`` (leeward, towards the
normal-force direction at positive α), ``lower`` (windward), ``base`` (radial
line across the base), or ``unknown``."""


@dataclass(frozen=True)
class SourceInfo:
    """Where data came from.

    Attributes
    ----------
    path : str
        File or directory read ('' for data made in memory).
    format : str
        Reader name, e.g. ``"openfoam-surface"``.
    time : float or None
        Solution time [s] or iteration, when the format has one.
    program : str or None
        Writing program and version when the file says so.
    metadata : Mapping
        Anything else the reader found (pRef, CofR, operating pressure...).
    """

    path: str = ""
    format: str = "memory"
    time: float | None = None
    program: str | None = None
    metadata: Mapping[str, Any] = field(default_factory=lambda: FrozenDict({}))

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", os.fspath(self.path))
        if not isinstance(self.metadata, FrozenDict):
            object.__setattr__(self, "metadata", FrozenDict(dict(self.metadata)))

    def describe(self) -> str:
        """Short human-readable origin for error messages."""
        return self.path or f"<{self.format}>"


def _float_array(name: str, value: ArrayLike, shape_tail: tuple[int, ...], where: str) -> NDArray:
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(n" + "".join(f", {s}" for s in shape_tail) + ")"
        msg = f"{where}: {name} must have shape {want}, got {arr.shape}"
        raise InvalidArgumentError(msg)
    return arr


def _check_finite(name: str, arr: NDArray, where: str) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.flatnonzero(bad.reshape(len(arr), -1).any(axis=1))
        msg = (
            f"{where}: field {name!r} has {idx.size} non-finite value(s) (NaN or inf), "
            f"first at index {int(idx[0])}; fix or remove those entries in the export "
            "before integrating"
        )
        raise NonFiniteDataError(msg)


def polygon_centres_and_areas(
    points: NDArray, offsets: NDArray, connectivity: NDArray
) -> tuple[NDArray, NDArray]:
    """Face centres and area vectors of polygons, as OpenFOAM computes them.

    Triangles: centroid and ½ (p1 − p0) × (p2 − p0).  Larger polygons: a fan of
    triangles about the vertex average; the area vector is the sum of the fan's
    area vectors and the centre the fan centroids weighted by triangle area
    magnitude (``primitiveMeshFaceCentresAndAreas.C``).  Vectorised by polygon
    size.

    Parameters
    ----------
    points : (N, 3) ndarray of float
        Point coordinates [m].
    offsets : (F + 1,) ndarray of int
        Start of each face in ``connectivity``; ``offsets[-1] == len(connectivity)``.
    connectivity : (K,) ndarray of int
        Point indices of all faces, concatenated; vertex order gives the normal
        by the right-hand rule.

    Returns
    -------
    centres : (F, 3) ndarray of float
        Face centres [m].
    areas : (F, 3) ndarray of float
        Face area vectors [m²].
    """
    n_faces = len(offsets) - 1
    sizes = np.diff(offsets)
    centres = np.empty((n_faces, 3))
    areas = np.empty((n_faces, 3))
    for k in np.unique(sizes):
        sel = np.flatnonzero(sizes == k)
        idx = offsets[sel][:, None] + np.arange(k)[None, :]
        verts = points[connectivity[idx]]  # (m, k, 3)
        if k == 3:
            centres[sel] = verts.mean(axis=1)
            areas[sel] = 0.5 * np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0])
            continue
        fc = verts.mean(axis=1)  # (m, 3)
        nxt = np.roll(verts, -1, axis=1)
        c = verts + nxt + fc[:, None, :]
        n = np.cross(nxt - verts, fc[:, None, :] - verts)
        a = np.linalg.norm(n, axis=2)
        sum_a = a.sum(axis=1)
        sum_ac = (a[:, :, None] * c).sum(axis=1)
        tiny = sum_a < 1e-300
        with np.errstate(invalid="ignore", divide="ignore"):
            centres[sel] = np.where(tiny[:, None], fc, sum_ac / (3.0 * sum_a[:, None]))
        areas[sel] = np.where(tiny[:, None], 0.0, 0.5 * n.sum(axis=1))
    return centres, areas


@dataclass(frozen=True, eq=False)
class Surface:
    """A wall surface with pressure, split into named patches.

    Use :meth:`from_polygons` or :meth:`from_face_vectors` rather than the
    constructor; they compute the face geometry and validate the input.

    Attributes
    ----------
    face_centres : (F, 3) ndarray of float
        Face centres [m].
    face_areas : (F, 3) ndarray of float
        Face area vectors [m²], out of the fluid into the body.
    patch_ids : (F,) ndarray of int
        Index into ``patch_names`` for each face.
    patch_names : tuple of str
        Patch (OpenFOAM) or zone (Fluent) names.
    pressure : (F,) or (N,) ndarray of float
        Pressure, per face or per point (``pressure_location``).
    pressure_location : {"cell", "point"}
        Where the pressure values sit.
    pressure_kind : {"absolute", "gauge"}
        ``absolute`` [Pa], or ``gauge`` [Pa] relative to ``pressure_offset``.
        (Readers convert kinematic pressure to Pa before building a surface.)
    pressure_offset : float
        Add this to gauge pressure to get absolute pressure [Pa] (Fluent's
        operating pressure); 0 for absolute pressure.
    points : (N, 3) ndarray of float or None
        Point coordinates [m] when the surface has connectivity.
    offsets, connectivity : ndarray of int or None
        Polygon connectivity (VTK's offsets/connectivity layout).
    wall_shear : (F, 3) ndarray of float or None
        Wall shear stress exerted by the fluid on the wall [Pa], per face.
    source : SourceInfo
        Origin of the data.
    """

    face_centres: NDArray
    face_areas: NDArray
    patch_ids: NDArray
    patch_names: tuple[str, ...]
    pressure: NDArray
    pressure_location: PressureLocation = "cell"
    pressure_kind: Literal["absolute", "gauge"] = "absolute"
    pressure_offset: float = 0.0
    points: NDArray | None = None
    offsets: NDArray | None = None
    connectivity: NDArray | None = None
    wall_shear: NDArray | None = None
    source: SourceInfo = field(default_factory=SourceInfo)

    # ------------------------------------------------------------------ build
    @classmethod
    def from_polygons(
        cls,
        points: ArrayLike,
        faces: Sequence[Sequence[int]] | tuple[ArrayLike, ArrayLike],
        pressure: ArrayLike,
        *,
        pressure_location: PressureLocation = "cell",
        patch_ids: ArrayLike | None = None,
        patch_names: Sequence[str] = ("wall",),
        pressure_kind: Literal["absolute", "gauge"] = "absolute",
        pressure_offset: float = 0.0,
        wall_shear: ArrayLike | None = None,
        source: SourceInfo | None = None,
    ) -> Surface:
        """Surface from points and polygons.

        Parameters
        ----------
        points : (N, 3) array_like of float
            Point coordinates [m].
        faces : list of index sequences, or (offsets, connectivity)
            Polygons, vertex order giving the normal (right-hand rule) out of
            the fluid into the body.
        pressure : (F,) or (N,) array_like of float
            Pressure [Pa] per face or per point.
        pressure_location : {"cell", "point"}
            Where ``pressure`` sits.
        patch_ids : (F,) array_like of int, optional
            Patch index of each face; all faces in patch 0 by default.
        patch_names : sequence of str
            Names of the patches.
        pressure_kind, pressure_offset
            See the class attributes.
        wall_shear : (F, 3) array_like of float, optional
            Wall shear stress per face [Pa].
        source : SourceInfo, optional
            Origin of the data.

        Returns
        -------
        Surface
        """
        src = source or SourceInfo()
        where = src.describe()
        pts = _float_array("points", points, (3,), where)
        if isinstance(faces, tuple) and len(faces) == 2 and not np.isscalar(faces[0]):
            offsets = np.asarray(faces[0], dtype=np.int64)
            conn = np.asarray(faces[1], dtype=np.int64)
        else:
            face_list = [np.asarray(f, dtype=np.int64) for f in faces]
            sizes = np.array([len(f) for f in face_list], dtype=np.int64)
            offsets = np.concatenate([[0], np.cumsum(sizes)])
            conn = np.concatenate(face_list) if face_list else np.zeros(0, np.int64)
        n_faces = len(offsets) - 1
        if n_faces < 1:
            msg = f"{where}: the surface has no faces"
            raise InsufficientDataError(msg)
        sizes = np.diff(offsets)
        if offsets[0] != 0 or offsets[-1] != len(conn) or (sizes < 3).any():
            msg = f"{where}: bad polygon connectivity (every face needs >= 3 points)"
            raise InvalidArgumentError(msg)
        if conn.size and (conn.min() < 0 or conn.max() >= len(pts)):
            msg = (
                f"{where}: face connectivity refers to point {int(conn.max())} "
                f"but there are only {len(pts)} points"
            )
            raise InvalidArgumentError(msg)
        centres, areas = polygon_centres_and_areas(pts, offsets, conn)
        return cls._build(
            centres,
            areas,
            pressure,
            pressure_location,
            patch_ids,
            patch_names,
            pressure_kind,
            pressure_offset,
            pts,
            offsets,
            conn,
            wall_shear,
            src,
        )

    @classmethod
    def from_face_vectors(
        cls,
        face_centres: ArrayLike,
        face_areas: ArrayLike,
        pressure: ArrayLike,
        *,
        patch_ids: ArrayLike | None = None,
        patch_names: Sequence[str] = ("wall",),
        pressure_kind: Literal["absolute", "gauge"] = "absolute",
        pressure_offset: float = 0.0,
        wall_shear: ArrayLike | None = None,
        source: SourceInfo | None = None,
    ) -> Surface:
        """Surface from face centres and area vectors only (no connectivity).

        Pressure must be per face.  Orientation can then only be checked
        through the net area vector and the signed volume.
        """
        src = source or SourceInfo()
        where = src.describe()
        centres = _float_array("face_centres", face_centres, (3,), where)
        areas = _float_array("face_areas", face_areas, (3,), where)
        if len(centres) != len(areas):
            msg = f"{where}: {len(centres)} face centres but {len(areas)} area vectors"
            raise InvalidArgumentError(msg)
        if len(centres) < 1:
            msg = f"{where}: the surface has no faces"
            raise InsufficientDataError(msg)
        return cls._build(
            centres,
            areas,
            pressure,
            "cell",
            patch_ids,
            patch_names,
            pressure_kind,
            pressure_offset,
            None,
            None,
            None,
            wall_shear,
            src,
        )

    @classmethod
    def _build(
        cls,
        centres,
        areas,
        pressure,
        location,
        patch_ids,
        patch_names,
        kind,
        offset,
        points,
        offsets,
        conn,
        wall_shear,
        src,
    ) -> Surface:
        where = src.describe()
        n_faces = len(centres)
        if location not in ("cell", "point"):
            msg = f"{where}: pressure_location must be 'cell' or 'point', got {location!r}"
            raise InvalidArgumentError(msg)
        if kind not in ("absolute", "gauge"):
            msg = (
                f"{where}: pressure_kind must be 'absolute' or 'gauge', got {kind!r} "
                "(convert kinematic pressure p/rho to Pa with rho_inf first)"
            )
            raise InvalidArgumentError(msg)
        p = np.ascontiguousarray(pressure, dtype=np.float64).reshape(-1)
        n_expected = n_faces if location == "cell" else (0 if points is None else len(points))
        if location == "point" and points is None:
            msg = f"{where}: point pressure needs a surface with points and faces"
            raise MissingConnectivityError(msg)
        if p.size != n_expected:
            msg = (
                f"{where}: {p.size} pressure values for {n_expected} "
                f"{'faces' if location == 'cell' else 'points'}"
            )
            raise InvalidArgumentError(msg)
        names = tuple(str(n) for n in patch_names)
        if patch_ids is None:
            pid = np.zeros(n_faces, dtype=np.int32)
        else:
            pid = np.ascontiguousarray(patch_ids, dtype=np.int32).reshape(-1)
            if pid.size != n_faces:
                msg = f"{where}: {pid.size} patch ids for {n_faces} faces"
                raise InvalidArgumentError(msg)
        if pid.size and (pid.min() < 0 or pid.max() >= len(names)):
            msg = f"{where}: patch id {int(pid.max())} but only {len(names)} patch names"
            raise InvalidArgumentError(msg)
        if len(set(names)) != len(names):
            msg = f"{where}: duplicate patch names {names}"
            raise InvalidArgumentError(msg)
        shear = None
        if wall_shear is not None:
            shear = _float_array("wall_shear", wall_shear, (3,), where)
            if len(shear) != n_faces:
                msg = f"{where}: {len(shear)} wall-shear vectors for {n_faces} faces"
                raise InvalidArgumentError(msg)
            _check_finite("wall_shear", shear, where)
        _check_finite("pressure", p, where)
        _check_finite("face area vectors", areas, where)
        if points is not None:
            _check_finite("points", points, where)
        else:
            _check_finite("face centres", centres, where)
        return cls(
            face_centres=centres,
            face_areas=areas,
            patch_ids=pid,
            patch_names=names,
            pressure=p,
            pressure_location=location,
            pressure_kind=kind,
            pressure_offset=float(offset),
            points=points,
            offsets=offsets,
            connectivity=conn,
            wall_shear=shear,
            source=src,
        )

    # ----------------------------------------------------------- properties
    @property
    def n_faces(self) -> int:
        """Number of faces."""
        return len(self.face_centres)

    @property
    def n_points(self) -> int:
        """Number of points (0 without connectivity)."""
        return 0 if self.points is None else len(self.points)

    @property
    def has_connectivity(self) -> bool:
        """Whether points and polygons are known."""
        return self.points is not None

    @cached_property
    def face_area_magnitudes(self) -> NDArray:
        """Face areas |S_f| [m²] (computed once)."""
        a = self.face_areas
        return np.sqrt(np.einsum("ij,ij->i", a, a))

    @property
    def area(self) -> float:
        """Total wetted area Σ|S_f| [m²]."""
        return float(self.face_area_magnitudes.sum())

    def absolute_pressure(self) -> NDArray:
        """Absolute pressure [Pa] at the pressure locations."""
        return self.pressure + self.pressure_offset

    def patch_mask(self, names: str | Iterable[str]) -> NDArray:
        """Boolean face mask of the given patches; unknown names raise."""
        wanted = [names] if isinstance(names, str) else list(names)
        ids = []
        for n in wanted:
            if n not in self.patch_names:
                msg = (
                    f"{self.source.describe()}: unknown patch {n!r}; "
                    f"the surface has {', '.join(map(repr, self.patch_names))}"
                )
                raise UnknownPatchError(msg)
            ids.append(self.patch_names.index(n))
        return np.isin(self.patch_ids, ids)

    # ----------------------------------------------------------- transforms
    def select_patches(self, names: str | Iterable[str]) -> Surface:
        """The sub-surface made of the given patches (names are validated)."""
        wanted = [names] if isinstance(names, str) else list(dict.fromkeys(names))
        mask = self.patch_mask(wanted)
        return self._subset(mask, tuple(wanted))

    def _subset(self, mask: NDArray, names: tuple[str, ...]) -> Surface:
        remap = np.full(len(self.patch_names), -1, dtype=np.int32)
        for new, n in enumerate(names):
            remap[self.patch_names.index(n)] = new
        pid = remap[self.patch_ids[mask]]
        shear = None if self.wall_shear is None else self.wall_shear[mask]
        offsets = conn = None
        pressure = self.pressure[mask] if self.pressure_location == "cell" else self.pressure
        if self.has_connectivity:
            sizes = np.diff(self.offsets)[mask]
            starts = self.offsets[:-1][mask]
            offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
            conn = _gather_ranges(self.connectivity, starts, sizes)
        return replace(
            self,
            face_centres=self.face_centres[mask],
            face_areas=self.face_areas[mask],
            patch_ids=pid,
            patch_names=names,
            pressure=pressure,
            offsets=offsets,
            connectivity=conn,
            wall_shear=shear,
        )

    def flipped(self, mask: NDArray | None = None) -> Surface:
        """A copy with the faces in ``mask`` (all by default) reversed."""
        if mask is None:
            mask = np.ones(self.n_faces, dtype=bool)
        mask = np.asarray(mask, dtype=bool)
        areas = self.face_areas.copy()
        areas[mask] *= -1.0
        conn = None
        if self.has_connectivity:
            conn = self.connectivity.copy()
            sizes = np.diff(self.offsets)
            for k in np.unique(sizes[mask]):
                sel = np.flatnonzero(mask & (sizes == k))
                idx = self.offsets[sel][:, None] + np.arange(k)[None, :]
                conn[idx] = conn[idx[:, ::-1]]
        return replace(self, face_areas=areas, connectivity=conn)

    def face_pressure(self) -> NDArray:
        """Pressure per face [Pa]: the cell values, or the mean of each face's points."""
        if self.pressure_location == "cell":
            return self.pressure
        sizes = np.diff(self.offsets)
        face_of = np.repeat(np.arange(self.n_faces), sizes)
        sums = np.bincount(
            face_of, weights=self.pressure[self.connectivity], minlength=self.n_faces
        )
        return sums / sizes

    def to_pyvista(self):
        """The surface as a :class:`pyvista.PolyData` (cell data ``p``, ``patch_id``).

        Needs connectivity.  Point pressure goes to point data ``p``; the patch
        names go to the field array ``patch_names``, so that the ``vtk`` reader
        gives the same patches back.
        """
        import pyvista as pv

        if not self.has_connectivity:
            msg = f"{self.source.describe()}: a surface without connectivity has no PolyData form"
            raise MissingConnectivityError(msg)
        sizes = np.diff(self.offsets)
        cells = np.insert(self.connectivity, self.offsets[:-1], sizes)
        mesh = pv.PolyData(self.points, faces=cells)
        if self.pressure_location == "cell":
            mesh.cell_data["p"] = self.pressure
        else:
            mesh.point_data["p"] = self.pressure
        mesh.cell_data["patch_id"] = self.patch_ids
        mesh.field_data["patch_names"] = np.array(self.patch_names)
        return mesh

    def __repr__(self) -> str:
        conn = f"{self.n_points} points" if self.has_connectivity else "no connectivity"
        return (
            f"Surface({self.n_faces} faces, {conn}, patches={list(self.patch_names)}, "
            f"pressure={self.pressure_location}/{self.pressure_kind}, "
            f"source={self.source.describe()!r})"
        )


def _gather_ranges(values: NDArray, starts: NDArray, sizes: NDArray) -> NDArray:
    """Concatenate ``values[s:s+n]`` for every (s, n) without a Python loop."""
    total = int(sizes.sum())
    if total == 0:
        return np.zeros(0, dtype=values.dtype)
    out_off = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    idx = np.arange(total) - np.repeat(out_off, sizes) + np.repeat(starts, sizes)
    return values[idx]


@dataclass(frozen=True, eq=False)
class Profile:
    """A 1-D pressure curve along a wall line.

    Attributes
    ----------
    x : (K,) ndarray of float
        Coordinate along the profile [m]: the axial station for body profiles,
        the radial station for base profiles, or the distance along the
        sampling line when nothing better is known (see ``coordinate``).
    pressure : (K,) ndarray of float
        Pressure [Pa] (absolute unless ``pressure_kind`` is ``"gauge"``).
    side : {"upper", "lower", "base", "unknown"}
        Which generator the profile follows.
    label : str
        Name: the patch, zone, curve title or set name.
    coordinate : str
        What ``x`` is: ``"x"``, ``"y"``, ``"z"``, ``"distance"``, ``"axial"``,
        ``"radial"``.
    points : (K, 3) ndarray of float or None
        Wall points [m], when known.
    radius : (K,) ndarray of float or None
        Distance from the body axis [m], when known.
    pressure_kind : {"absolute", "gauge"}
        As for :class:`Surface`.
    pressure_offset : float
        Gauge offset [Pa].
    source : SourceInfo
        Origin.
    """

    x: NDArray
    pressure: NDArray
    side: ProfileSide = "unknown"
    label: str = ""
    coordinate: str = "x"
    points: NDArray | None = None
    radius: NDArray | None = None
    pressure_kind: Literal["absolute", "gauge"] = "absolute"
    pressure_offset: float = 0.0
    source: SourceInfo = field(default_factory=SourceInfo)

    def __post_init__(self) -> None:
        where = f"{self.source.describe()} (profile {self.label!r})"
        x = np.ascontiguousarray(self.x, dtype=np.float64).reshape(-1)
        p = np.ascontiguousarray(self.pressure, dtype=np.float64).reshape(-1)
        if x.size != p.size:
            msg = f"{where}: {x.size} coordinates but {p.size} pressure values"
            raise ProfileError(msg)
        if x.size < 2:
            msg = f"{where}: a profile needs at least 2 points, got {x.size}"
            raise InsufficientDataError(msg)
        if self.side not in ("upper", "lower", "base", "unknown"):
            msg = f"{where}: side must be upper, lower, base or unknown, got {self.side!r}"
            raise ProfileError(msg)
        _check_finite("coordinate", x, where)
        _check_finite("pressure", p, where)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "pressure", p)
        if self.points is not None:
            pts = _float_array("points", self.points, (3,), where)
            if len(pts) != x.size:
                msg = f"{where}: {len(pts)} points for {x.size} samples"
                raise ProfileError(msg)
            object.__setattr__(self, "points", pts)
        if self.radius is not None:
            r = np.ascontiguousarray(self.radius, dtype=np.float64).reshape(-1)
            if r.size != x.size:
                msg = f"{where}: {r.size} radii for {x.size} samples"
                raise ProfileError(msg)
            object.__setattr__(self, "radius", r)
        if not isinstance(self.source, SourceInfo):
            msg = f"{where}: source must be a SourceInfo"
            raise InvalidArgumentTypeError(msg)

    @property
    def n(self) -> int:
        """Number of samples."""
        return self.x.size

    def absolute_pressure(self) -> NDArray:
        """Absolute pressure [Pa]."""
        return self.pressure + self.pressure_offset

    def sorted(self) -> Profile:
        """A copy sorted by ``x`` (stable)."""
        order = np.argsort(self.x, kind="stable")
        return replace(
            self,
            x=self.x[order],
            pressure=self.pressure[order],
            points=None if self.points is None else self.points[order],
            radius=None if self.radius is None else self.radius[order],
        )

    def with_side(self, side: ProfileSide) -> Profile:
        """A copy labelled with another side."""
        return replace(self, side=side)

    def __repr__(self) -> str:
        return (
            f"Profile({self.label!r}, side={self.side}, n={self.n}, "
            f"{self.coordinate}=[{self.x.min():.6g}, {self.x.max():.6g}])"
        )
