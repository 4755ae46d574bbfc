"""Checking (and on request fixing) the orientation of a surface's faces.

The integration assumes face area vectors point out of the fluid into the body
(:mod:`cfd_postproc.surface`).  That is checked, not assumed:

* **Edge consistency** (surfaces with connectivity): every interior edge must be
  traversed in opposite directions by its two faces.  Faces are grouped into
  pieces connected through manifold edges; within each piece the orientation
  that flips the fewest faces is the consistent one (a double-cover graph
  solved with :func:`scipy.sparse.csgraph.connected_components`, no loop over
  faces).  Patches most of whose faces disagree are reported as flipped.
* **Closure**: a surface without boundary edges is closed.  Without
  connectivity the net area vector Σ S_f must vanish instead.
* **Sign**: for a closed surface the enclosed volume
  V = −⅓ Σ c_f · S_f must be positive (S_f into the body means the body's
  outward normal is −S_f; divergence theorem).

Coincident points are merged before the edge analysis (zones exported as
separate blocks share edges only geometrically).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import OrientationError
from .surface import Surface

__all__ = ["OrientationReport", "check_orientation", "fix_orientation"]

_NET_AREA_TOL = 1e-6  # |Σ S_f| / Σ|S_f| below which a point-less surface counts as closed


@dataclass(frozen=True, eq=False)
class OrientationReport:
    """Result of :func:`check_orientation`.

    Attributes
    ----------
    closed : bool
        No boundary edges (with connectivity) or vanishing net area vector
        (without).
    has_connectivity : bool
        Whether edge-level checks could be made.
    n_boundary_edges, n_nonmanifold_edges, n_inconsistent_edges : int
        Edge counts (0 without connectivity).
    orientable : bool
        Whether a consistent orientation exists.
    signed_volume : float
        −⅓ Σ c_f·S_f of the surface as given [m³]; positive for a closed body
        whose normals point into it.
    net_area : (3,) ndarray of float
        Σ S_f [m²].
    faces_to_flip : (F,) ndarray of bool
        Faces to reverse to reach a consistent orientation that, for closed
        pieces, points into the body.
    flipped_patches : tuple of str
        Patches of which more than half the faces are in ``faces_to_flip``.
    messages : tuple of str
        Human-readable findings.
    """

    closed: bool
    has_connectivity: bool
    n_boundary_edges: int
    n_nonmanifold_edges: int
    n_inconsistent_edges: int
    orientable: bool
    signed_volume: float
    net_area: NDArray
    faces_to_flip: NDArray = field(repr=False)
    flipped_patches: tuple[str, ...]
    messages: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True when nothing needs flipping."""
        return self.orientable and not self.faces_to_flip.any()

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "closed": self.closed,
            "has_connectivity": self.has_connectivity,
            "n_boundary_edges": self.n_boundary_edges,
            "n_nonmanifold_edges": self.n_nonmanifold_edges,
            "n_inconsistent_edges": self.n_inconsistent_edges,
            "orientable": self.orientable,
            "signed_volume_m3": self.signed_volume,
            "net_area_m2": self.net_area.tolist(),
            "n_faces_to_flip": int(self.faces_to_flip.sum()),
            "flipped_patches": list(self.flipped_patches),
            "messages": list(self.messages),
        }


def _signed_volume(surface: Surface) -> float:
    return float(-np.einsum("ij,ij->", surface.face_centres, surface.face_areas) / 3.0)


def _merge_coincident(points: NDArray, candidates: NDArray) -> NDArray:
    """Point ids with coincident ``candidates`` merged (within 1e-9 of the extent).

    Only the candidates (vertices of boundary edges) are compared: a closed
    single-block surface costs nothing, and zones exported as separate blocks
    only share points along their borders.
    """
    ids = np.arange(len(points))
    if candidates.size < 2:
        return ids
    span = float(np.ptp(points, axis=0).max())
    tol = max(span, 1e-300) * 1e-9
    keys = np.round(points[candidates] / tol).astype(np.int64)
    order = np.lexsort(keys.T[::-1])
    k = keys[order]
    new_group = np.ones(len(k), dtype=bool)
    new_group[1:] = (k[1:] != k[:-1]).any(axis=1)
    group = np.cumsum(new_group) - 1
    first = order[np.flatnonzero(new_group)]  # representative of each group
    ids[candidates[order]] = candidates[first[group]]
    return ids


def _edges(conn: NDArray, offsets: NDArray, n_faces: int):
    """Sorted undirected edge keys with their direction flag and face."""
    sizes = np.diff(offsets)
    face_of = np.repeat(np.arange(n_faces), sizes)
    nxt = np.arange(conn.size) + 1
    nxt[offsets[1:] - 1] = offsets[:-1]  # last vertex of a face wraps to its first
    a, b = conn, conn[nxt]
    keep = a != b  # degenerate (collapsed) edges carry no orientation
    a, b, f = a[keep], b[keep], face_of[keep]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo.astype(np.int64) * (int(conn.max()) + 1) + hi
    order = np.argsort(key)
    key, forward, f = key[order], (a < b)[order], f[order]
    lo_sorted = lo[order]
    start = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    counts = np.diff(np.append(start, key.size))
    return key, forward, f, start, counts, lo_sorted, hi[order]


def check_orientation(surface: Surface) -> OrientationReport:
    """Check the closure and face orientation of a surface.

    Parameters
    ----------
    surface : Surface
        The (selected) wall surface.

    Returns
    -------
    OrientationReport
    """
    net = surface.face_areas.sum(axis=0)
    volume = _signed_volume(surface)
    n_faces = surface.n_faces
    if not surface.has_connectivity:
        closed = bool(np.linalg.norm(net) <= _NET_AREA_TOL * max(surface.area, 1e-300))
        flip = np.zeros(n_faces, dtype=bool)
        msgs = []
        if closed and volume < 0:
            flip[:] = True
            msgs.append("closed surface with negative enclosed volume: all normals point outward")
        if not closed:
            msgs.append(
                "no connectivity and a non-zero net area vector: the surface is open "
                "(or its patches are inconsistently oriented, which cannot be told apart "
                "without connectivity)"
            )
        return OrientationReport(
            closed, False, 0, 0, 0, True, volume, net, flip,
            _flipped_patches(surface, flip), tuple(msgs),
        )

    conn, offsets = surface.connectivity, surface.offsets
    key, forward, f, start, counts, lo, hi = _edges(conn, offsets, n_faces)
    if (counts == 1).any():  # maybe separate blocks: merge coincident border points, redo
        border = np.unique(np.concatenate([lo[start[counts == 1]], hi[start[counts == 1]]]))
        conn = _merge_coincident(surface.points, border)[conn]
        key, forward, f, start, counts, lo, hi = _edges(conn, offsets, n_faces)
    n_boundary = int((counts == 1).sum())
    n_nonmanifold = int((counts > 2).sum())
    two = start[counts == 2]
    f1, f2 = f[two], f[two + 1]
    same_dir = forward[two] == forward[two + 1]  # same direction = inconsistent pair
    n_inconsistent = int(same_dir.sum())

    # double cover: node i = face i as given, node i + F = face i reversed
    n2 = 2 * n_faces
    rows = np.concatenate([f1, f1 + n_faces])
    cols = np.concatenate([
        np.where(same_dir, f2 + n_faces, f2), np.where(same_dir, f2, f2 + n_faces),
    ])
    graph = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n2, n2))
    _, comp = connected_components(graph, directed=False)
    c_keep, c_flip = comp[:n_faces], comp[n_faces:]
    orientable = bool((c_keep != c_flip).all())
    msgs: list[str] = []
    if not orientable:
        msgs.append("the surface is not orientable (Möbius-like connectivity)")
    # sheet label: keep the lower component id; flip faces whose own node is the higher one
    piece = np.minimum(c_keep, c_flip)
    flip = c_keep != piece
    # per piece, choose the sheet that flips fewer faces (majority orientation)
    n_piece = int(piece.max()) + 1
    flips_per = np.bincount(piece, weights=flip, minlength=n_piece)
    size_per = np.bincount(piece, minlength=n_piece)
    invert = flips_per > 0.5 * size_per
    flip = flip ^ invert[piece]
    # closed pieces must enclose a positive volume once consistent
    edge_piece = piece[f]
    open_edges = np.zeros(n_piece, dtype=bool)
    open_edges[np.unique(edge_piece[start[counts != 2]])] = True
    sign = np.where(flip, -1.0, 1.0)
    vol_per = np.bincount(
        piece,
        weights=-np.einsum("ij,ij->i", surface.face_centres, surface.face_areas) * sign / 3.0,
        minlength=n_piece,
    )
    wrong = (~open_edges) & (vol_per < 0) & (size_per > 0)
    flip = flip ^ wrong[piece]
    closed = n_boundary == 0
    if n_inconsistent:
        msgs.append(f"{n_inconsistent} edge(s) shared by faces of opposite orientation")
    if n_nonmanifold:
        msgs.append(f"{n_nonmanifold} non-manifold edge(s) (shared by more than two faces)")
    if not closed:
        msgs.append(f"open surface: {n_boundary} boundary edge(s)")
    if wrong.any():
        msgs.append("closed piece(s) with outward normals (negative enclosed volume)")
    return OrientationReport(
        closed, True, n_boundary, n_nonmanifold, n_inconsistent, orientable, volume, net,
        flip, _flipped_patches(surface, flip), tuple(msgs),
    )


def _flipped_patches(surface: Surface, flip: NDArray) -> tuple[str, ...]:
    n_p = len(surface.patch_names)
    flipped = np.bincount(surface.patch_ids, weights=flip, minlength=n_p)
    total = np.bincount(surface.patch_ids, minlength=n_p)
    return tuple(
        name for name, k, n in zip(surface.patch_names, flipped, total, strict=True)
        if n and k > 0.5 * n
    )


def fix_orientation(surface: Surface, report: OrientationReport | None = None) -> Surface:
    """Reverse the faces that :func:`check_orientation` says are flipped.

    Raises
    ------
    OrientationError
        If the surface is not orientable.
    """
    report = report or check_orientation(surface)
    if not report.orientable:
        msg = f"{surface.source.describe()}: the surface is not orientable; cannot fix it"
        raise OrientationError(msg)
    if not report.faces_to_flip.any():
        return surface
    return surface.flipped(report.faces_to_flip)
