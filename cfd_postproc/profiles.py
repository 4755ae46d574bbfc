"""Wall pressure profiles in the inclination plane.

The *inclination plane* is the plane through the body axis that contains the
normal-force direction ``up`` rolled by ``roll_rad`` about the axis (roll 0:
the plane of the vertical fins, the model's plane of symmetry in the paper's
§3.2).  It cuts a body of revolution along two generators: the **upper**
(leeward, on the +up side) and the **lower** (windward) one.  The base and
the cavity bottom, normal to the axis, are cut along a radial line.

Coordinates of the profiles (SI):
* axial profiles: ``x`` = distance aft of the nose tip along the axis [m]
  (x/d is then the paper's X/d of Figs 10–12), ``coordinate = "axial"``;
* base profiles: ``x`` = signed radial distance from the axis, positive on the
  upper side [m], ``coordinate = "radial"`` (Fig 13).

Profiles are extracted from a 3-D surface by slicing its faces with the plane
(:func:`inclination_plane_profiles`), or taken from exported profiles (OpenFOAM
sets, Fluent XY plots) and split into upper and lower by the side of the
plane's normal coordinate (:func:`split_upper_lower`).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from .coefficients import BodyAxes
from .errors import MissingConnectivityError, ProfileError
from .flow import FreeStream
from .integrate import triangulate
from .surface import Profile, SourceInfo, Surface

__all__ = [
    "classify_exported",
    "inclination_plane_profiles",
    "normalised",
    "split_upper_lower",
    "to_axial",
]


def _plane_frame(axes: BodyAxes, roll_rad: float) -> tuple[NDArray, NDArray, NDArray]:
    rolled = axes.rolled(roll_rad)
    aft = -rolled.nose  # axial coordinate grows from the nose to the base
    return aft, rolled.up, rolled.pitch  # pitch = normal of the inclination plane


def inclination_plane_profiles(
    surface: Surface,
    *,
    axes: BodyAxes | None = None,
    nose_m: ArrayLike = (0.0, 0.0, 0.0),
    roll_rad: float = 0.0,
    patches: Iterable[str] | None = None,
    base_threshold: float = 0.9,
) -> list[Profile]:
    """Cut a surface with the inclination plane: upper/lower (or base) profiles per patch.

    Every face crossing the plane contributes one sample at the midpoint of its
    cut segment: the face value for cell pressure, the mean of the two
    edge-interpolated values for point pressure; the two extreme segment ends
    are added so that a profile spans its patch from end to end.  Vertices exactly on the plane
    count as being on its positive (pitch-axis) side, so a plane running along
    mesh edges takes the faces of one side only, consistently.

    Parameters
    ----------
    surface : Surface
        Wall surface with connectivity.
    axes : BodyAxes, optional
        Body axes (default nose −x, up +z).
    nose_m : (3,) array_like
        Nose tip [m]: origin of the axial coordinate, a point of the axis.
    roll_rad : float
        Roll of the inclination plane about the axis [rad].
    patches : iterable of str, optional
        Patches to cut (default all), one profile set per patch.
    base_threshold : float
        Faces with |n̂·axis| above this (normal within ~26° of the axis for
        0.9) are discs across the axis (base, cavity bottom, flat nose tip):
        they give a radial ``base`` profile, the others axial profiles.

    Returns
    -------
    list of Profile
        For each patch crossing the plane: its ``upper`` and ``lower`` axial
        profiles and, where it has faces across the axis, a ``base`` radial
        profile; labels are patch names.
    """
    axes = axes or BodyAxes()
    if not surface.has_connectivity:
        msg = (
            f"{surface.source.describe()}: cutting profiles needs a surface with faces; "
            "export line samples (OpenFOAM sets, Fluent XY plots) instead"
        )
        raise MissingConnectivityError(msg)
    nose = np.asarray(nose_m, dtype=float).reshape(3)
    aft, up, normal = _plane_frame(axes, roll_rad)
    names = list(surface.patch_names if patches is None else patches)
    sub = surface.select_patches(names)
    tris, face_of = triangulate(sub.offsets, sub.connectivity)
    rel = sub.points - nose
    dist = rel @ normal
    pos = dist[tris] >= 0.0  # (T, 3)
    cut = pos.any(axis=1) & ~pos.all(axis=1)
    tris, face_of, pos = tris[cut], face_of[cut], pos[cut]
    # the lone vertex (the one on the minority side) and its two edges
    lone_is_pos = pos.sum(axis=1) == 1
    lone = np.where(lone_is_pos, np.argmax(pos, axis=1), np.argmin(pos, axis=1))
    k = np.arange(len(tris))
    v0 = tris[k, lone]
    v1 = tris[k, (lone + 1) % 3]
    v2 = tris[k, (lone + 2) % 3]

    def edge_point(a, b):
        da, db = dist[a], dist[b]
        t = da / (da - db)
        return rel[a] + t[:, None] * (rel[b] - rel[a]), t

    pa, ta = edge_point(v0, v1)
    pb, tb = edge_point(v0, v2)
    # a vertex lying on the plane gives zero-length cuts in the faces around it: drop them
    scale = float(np.ptp(sub.points, axis=0).max())
    real = np.linalg.norm(pa - pb, axis=1) > 1e-12 * scale
    pa, pb, ta, tb = pa[real], pb[real], ta[real], tb[real]
    v0, v1, v2, face_of = v0[real], v1[real], v2[real], face_of[real]
    mid = 0.5 * (pa + pb)
    if sub.pressure_location == "point":
        p = sub.absolute_pressure()
        va, vb = p[v0] + ta * (p[v1] - p[v0]), p[v0] + tb * (p[v2] - p[v0])
    else:
        va = vb = sub.absolute_pressure()[face_of]
    val = 0.5 * (va + vb)
    # several triangles of one polygon may be cut: one sample per cut segment is fine
    patch_of = sub.patch_ids[face_of]
    n_hat = sub.face_areas / np.maximum(sub.face_area_magnitudes, 1e-300)[:, None]
    disc = np.abs(n_hat @ aft)[face_of] > base_threshold  # faces normal to the axis
    vert = mid @ up
    src = sub.source
    meta = SourceInfo(src.path, src.format, src.time, src.program,
                      {**src.metadata, "cut": "inclination plane", "roll_rad": roll_rad})
    out: list[Profile] = []

    def emit(m: NDArray, side: str, direction: NDArray, kind: str, name: str) -> None:
        """Add one profile: segment midpoints plus the two extreme segment ends.

        The ends make the profile span the whole cut, not half a face short.
        """
        if m.sum() < 2:
            return
        ends = np.concatenate([pa[m], pb[m]])
        end_vals = np.concatenate([va[m], vb[m]])
        end_c = ends @ direction
        lo, hi = int(np.argmin(end_c)), int(np.argmax(end_c))
        pts = np.concatenate([ends[[lo]], mid[m], ends[[hi]]])
        vals = np.concatenate([end_vals[[lo]], val[m], end_vals[[hi]]])
        coord = pts @ direction
        order = np.argsort(coord, kind="stable")
        rad = np.linalg.norm(pts - np.outer(pts @ aft, aft), axis=1)
        out.append(Profile(
            x=coord[order], pressure=vals[order], side=side, label=name,
            coordinate=kind, points=(pts + nose)[order], radius=rad[order],
            pressure_kind="absolute", source=meta,
        ))

    for pid, name in enumerate(sub.patch_names):
        sel = patch_of == pid
        emit(sel & ~disc & (vert >= 0.0), "upper", aft, "axial", name)
        emit(sel & ~disc & (vert < 0.0), "lower", aft, "axial", name)
        emit(sel & disc, "base", up, "radial", name)
    if not out:
        msg = (
            f"{surface.source.describe()}: the inclination plane (roll {np.degrees(roll_rad):g}°) "
            f"does not cut patches {names}; check the axes and the nose position"
        )
        raise ProfileError(msg)
    return out


def to_axial(
    profile: Profile, *, axes: BodyAxes | None = None, nose_m: ArrayLike = (0.0, 0.0, 0.0)
) -> Profile:
    """Re-express a profile with points on the axial coordinate (distance aft of the nose)."""
    axes = axes or BodyAxes()
    if profile.points is None:
        msg = (
            f"{profile.source.describe()}: profile {profile.label!r} has no point coordinates "
            "(only a distance); export the set with axis xyz to locate it on the body"
        )
        raise ProfileError(msg)
    rel = profile.points - np.asarray(nose_m, float)
    aft = -axes.nose
    axial = rel @ aft
    radius = np.linalg.norm(rel - np.outer(axial, aft), axis=1)
    return Profile(axial, profile.pressure, profile.side, profile.label, "axial", profile.points,
                   radius, profile.pressure_kind, profile.pressure_offset, profile.source).sorted()


def split_upper_lower(
    profile: Profile,
    *,
    axes: BodyAxes | None = None,
    nose_m: ArrayLike = (0.0, 0.0, 0.0),
    roll_rad: float = 0.0,
) -> tuple[Profile, Profile]:
    """Split an exported wall line (both generators mixed) into upper and lower profiles.

    Samples are assigned by the sign of their coordinate along the rolled
    ``up`` axis and sorted by axial station (:func:`to_axial`).
    """
    axes = axes or BodyAxes()
    axial = to_axial(profile, axes=axes, nose_m=nose_m)
    up = axes.rolled(roll_rad).up
    vert = (axial.points - np.asarray(nose_m, float)) @ up
    parts = []
    for side, keep in (("upper", vert >= 0.0), ("lower", vert < 0.0)):
        if keep.sum() < 2:
            msg = (
                f"{profile.source.describe()}: profile {profile.label!r} has "
                f"{int(keep.sum())} sample(s) on the {side} side; both generators are needed"
            )
            raise ProfileError(msg)
        parts.append(Profile(
            axial.x[keep], axial.pressure[keep], side, profile.label, "axial",
            axial.points[keep], axial.radius[keep], profile.pressure_kind,
            profile.pressure_offset, profile.source,
        ))
    return parts[0], parts[1]


def classify_exported(
    profile: Profile,
    *,
    axes: BodyAxes | None = None,
    nose_m: ArrayLike = (0.0, 0.0, 0.0),
    roll_rad: float = 0.0,
) -> list[Profile]:
    """An exported wall line located on the body: upper/lower axial profiles, or a base line.

    A line whose points span the axis direction less than a tenth of their
    spread across it runs across a disc (base, cavity bottom): it becomes one
    radial ``base`` profile (signed radius along the rolled ``up``).  Any other
    line is split into its upper and lower generators (a line on one side only
    gives that side).  Lines without point coordinates are returned unchanged.
    """
    axes = axes or BodyAxes()
    if profile.points is None:
        return [profile]
    rel = profile.points - np.asarray(nose_m, float)
    aft, up, _normal = _plane_frame(axes, roll_rad)
    axial, vert = rel @ aft, rel @ up
    if np.ptp(axial) < 0.1 * np.ptp(vert):
        radius = np.linalg.norm(rel - np.outer(axial, aft), axis=1)
        return [Profile(vert, profile.pressure, "base", profile.label, "radial",
                        profile.points, radius, profile.pressure_kind,
                        profile.pressure_offset, profile.source).sorted()]
    sides = [("upper", vert >= 0.0), ("lower", vert < 0.0)]
    if all(keep.sum() >= 2 for _, keep in sides):
        return list(split_upper_lower(profile, axes=axes, nose_m=nose_m, roll_rad=roll_rad))
    side = "upper" if (vert >= 0).sum() >= (vert < 0).sum() else "lower"
    return [to_axial(profile, axes=axes, nose_m=nose_m).with_side(side)]


def normalised(profile: Profile, free_stream: FreeStream, d_m: float) -> pd.DataFrame:
    """A profile as the paper plots it: x/d, p/p∞ and Cp = (p − p∞)/q∞.

    Returns
    -------
    pandas.DataFrame
        Columns ``x_over_d``, ``p_over_pinf``, ``cp``, ``x_m``, ``p_pa``,
        ``side``, ``label``.
    """
    p = profile.absolute_pressure()
    return pd.DataFrame({
        "x_over_d": profile.x / d_m,
        "p_over_pinf": p / free_stream.p,
        "cp": (p - free_stream.p) / free_stream.q,
        "x_m": profile.x,
        "p_pa": p,
        "side": profile.side,
        "label": profile.label,
    })
