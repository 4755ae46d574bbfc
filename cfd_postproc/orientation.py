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
from scipy.sparse import csr_matrix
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


_KEY_BITS = 64  # width of the packed sort keys (uint64); tests lower it to exercise the fallbacks
_MAX_KEY_CHUNKS = 16  # beyond this many key ranges a plain argsort is cheaper than the passes
_BLOCK = 1 << 12  # faces per block when building the keys (temporaries stay in cache)
_DEGENERATE = np.uint64(2**64 - 1)  # key of a collapsed edge: sorts last, never a real key


def _pair_index(a: NDArray, b: NDArray) -> tuple[NDArray, NDArray]:
    """Index hi(hi − 1)/2 + lo of the undirected edge {a, b} (a ≠ b), and a < b."""
    forward = a < b
    lo = np.where(forward, a, b).astype(np.uint64)
    tri = np.where(forward, b, a).astype(np.uint64)
    tri *= tri - np.uint64(1)
    tri >>= np.uint64(1)
    tri += lo
    return tri, forward


def _pair_vertices(tri: NDArray) -> tuple[NDArray, NDArray]:
    """Inverse of :func:`_pair_index`: the vertices lo < hi of each edge index."""
    t = tri.astype(np.uint64)
    hi = np.floor((1.0 + np.sqrt(1.0 + 8.0 * t.astype(np.float64))) / 2.0).astype(np.uint64)
    for _ in range(2):  # the float estimate may be one off either way
        hi -= ((hi * (hi - np.uint64(1))) >> np.uint64(1)) > t
        hi += ((hi * (hi + np.uint64(1))) >> np.uint64(1)) <= t
    lo = t - ((hi * (hi - np.uint64(1))) >> np.uint64(1))
    return lo.astype(np.int64), hi.astype(np.int64)


def _next_vertex(conn: NDArray, offsets: NDArray, k: int) -> NDArray:
    """For each corner, the following vertex of its polygon (the last wraps to the first)."""
    if k:
        return np.roll(conn.reshape(-1, k), -1, axis=1).reshape(-1)
    nxt = np.arange(conn.size) + 1
    nxt[offsets[1:] - 1] = offsets[:-1]
    return conn[nxt]


def _sorted_edge_keys(conn: NDArray, offsets: NDArray, n_faces: int, k: int):
    """The directed edges as sorted keys ``edge index << bits | face << 1 | a < b``.

    Packing the face and the direction into the low bits lets a value sort (a
    SIMD sort, several times faster than ``argsort``) group the edges.  Keys
    that do not fit into 64 bits are sorted by ranges of the edge index, one
    after the other; past ``_MAX_KEY_CHUNKS`` ranges ``argsort`` is used.
    Degenerate (collapsed) edges carry no orientation and are left out.

    Returns
    -------
    key : (E,) ndarray of uint64
        The sorted keys (low ``bits`` bits: face and direction); only those low
        bits when ``group`` is given.
    group : (E,) ndarray of uint64 or None
        The edge index of each key when it is not ``key >> bits`` (ranges, argsort).
    bits : int
    """
    face_bits = max(int(n_faces - 1).bit_length(), 1) + 1
    n_vert = int(conn.max()) + 1 if conn.size else 1
    top = (n_vert * (n_vert - 1)) // 2  # one above the largest edge index
    room = _KEY_BITS - face_bits
    n_chunks = -(-(top + 1) // (1 << room)) if room > 0 else _MAX_KEY_CHUNKS + 1
    shift = np.uint64(face_bits)
    if k and n_chunks == 1:  # one polygon size, one range: build the keys block by block
        rows = conn.reshape(-1, k)
        key = np.empty((n_faces, k), dtype=np.uint64)
        roll = np.roll(np.arange(k), -1)
        one = np.uint64(1)
        for f0 in range(0, n_faces, _BLOCK):
            a = rows[f0:f0 + _BLOCK].astype(np.uint64)
            b = a[:, roll]
            lo, tri, forward = np.minimum(a, b), np.maximum(a, b), a < b
            tri *= tri - one
            tri >>= one
            tri += lo
            tri <<= shift
            tri |= (np.arange(f0, f0 + len(a), dtype=np.uint64) << one)[:, None]
            tri |= forward
            degenerate = a == b
            if degenerate.any():
                tri[degenerate] = _DEGENERATE
            key[f0:f0 + len(a)] = tri
        key = key.reshape(-1)
        key.sort()
        n_real = int(np.searchsorted(key, _DEGENERATE)) if key.size else 0
        return key[:n_real], None, face_bits
    b = _next_vertex(conn, offsets, k)
    face = np.repeat(np.arange(n_faces, dtype=np.uint64), np.diff(offsets))
    keep = conn != b
    if not keep.all():
        conn, b, face = conn[keep], b[keep], face[keep]
    tri, forward = _pair_index(conn, b)
    low = (face << np.uint64(1)) | forward
    if n_chunks > _MAX_KEY_CHUNKS:
        order = np.argsort(tri)
        return low[order], tri[order], face_bits
    if n_chunks == 1:
        key = (tri << shift) | low
        key.sort()
        return key, None, face_bits
    width = np.uint64(1 << room)
    chunk = tri >> np.uint64(room)
    keys, groups = [], []
    for c in range(n_chunks):
        sel = np.flatnonzero(chunk == c)
        kc = ((tri[sel] - np.uint64(c) * width) << shift) | low[sel]
        kc.sort()
        keys.append(kc)
        groups.append((kc >> shift) + np.uint64(c) * width)
    low_mask = np.uint64((1 << face_bits) - 1)
    return np.concatenate(keys) & low_mask, np.concatenate(groups), face_bits


def _sorted_unique(values: NDArray) -> NDArray:
    """The distinct values, sorted (a value sort and a diff; ``np.unique`` hashes, slower)."""
    s = np.sort(values)
    keep = np.empty(s.size, dtype=bool)
    keep[:1] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


@dataclass(frozen=True)
class _EdgeMatch:
    """Undirected edges of a surface, matched by sorting its directed edges.

    ``f1, f2`` are the two faces of each manifold edge (shared by exactly two
    faces) and ``same_dir`` whether both traverse it the same way
    (inconsistent).  ``open_faces`` are the faces on boundary or non-manifold
    edges; ``border`` the points of the boundary edges.
    """

    n_boundary: int
    n_nonmanifold: int
    f1: NDArray
    f2: NDArray
    same_dir: NDArray
    open_faces: NDArray
    border: NDArray


def _match_edges(conn: NDArray, offsets: NDArray, n_faces: int) -> _EdgeMatch:
    """Match the directed edges of the polygons (``conn``, ``offsets``) into undirected edges."""
    sizes = np.diff(offsets)
    k = int(sizes[0]) if sizes.size and (sizes == sizes[0]).all() else 0
    key, group, bits = _sorted_edge_keys(conn, offsets, n_faces, k)
    low_mask = np.uint64((1 << bits) - 1)
    itype = np.int32 if n_faces < 2**31 else np.int64

    def faces_dirs(low: NDArray) -> tuple[NDArray, NDArray]:
        return (low >> np.uint64(1)).astype(itype), (low & np.uint64(1)).astype(bool)

    n = key.size
    if group is None and n % 2 == 0:  # closed manifold surfaces: the keys come in pairs
        x, y = key[0::2], key[1::2]
        if not ((x ^ y) >> np.uint64(bits)).any() and (
            ((y[:-1] ^ x[1:]) >> np.uint64(bits)).all()
        ):
            f1, d1 = faces_dirs(x & low_mask)
            f2, d2 = faces_dirs(y & low_mask)
            empty = np.zeros(0, dtype=itype)
            return _EdgeMatch(0, 0, f1, f2, d1 == d2, empty, np.zeros(0, dtype=np.int64))
    g = key >> np.uint64(bits) if group is None else group
    new = np.empty(n, dtype=bool)
    new[:1] = True
    np.not_equal(g[1:], g[:-1], out=new[1:])
    start = np.flatnonzero(new)
    counts = np.diff(np.append(start, n))
    low = key & low_mask if group is None else key
    two = start[counts == 2]
    f1, d1 = faces_dirs(low[two])
    f2, d2 = faces_dirs(low[two + 1])
    odd = counts != 2
    open_faces, _ = faces_dirs(low[np.repeat(odd, counts)])
    lo, hi = _pair_vertices(g[start[counts == 1]])
    return _EdgeMatch(
        n_boundary=int(lo.size),
        n_nonmanifold=int((counts > 2).sum()),
        f1=f1,
        f2=f2,
        same_dir=d1 == d2,
        open_faces=open_faces,
        border=_sorted_unique(np.concatenate([lo, hi])),
    )


def _pieces(edges: _EdgeMatch, n_faces: int) -> tuple[NDArray, NDArray | None, bool]:
    """Pieces of the surface and, per piece, the faces off its first face's orientation.

    Faces connected through manifold edges form a piece.  Orientation is the
    orientation double cover's business: node i is face i as given, node
    i + F face i reversed; a consistent edge joins f1–f2 and f1'–f2', an
    inconsistent one f1–f2' and f1'–f2.  The graph is contracted before
    :func:`~scipy.sparse.csgraph.connected_components` sees it: every face
    hooks onto its lowest-numbered neighbour (when lower than itself), with
    the parity of that edge, and the hooks are followed to their roots by
    pointer jumping; each tree is one node per sheet of the contracted graph.

    Returns
    -------
    piece : (F,) ndarray of int
        Piece label of each face (labels below F, not necessarily contiguous).
    flip : (F,) ndarray of bool or None
        Faces whose orientation differs from that of their piece's
        lowest-numbered face (None: no inconsistent edge, nothing differs).
    orientable : bool
        Whether no face's two nodes are connected (no Möbius-like piece).
    """
    f1, f2, same = edges.f1, edges.f2, edges.same_dir
    twisted = bool(same.any())
    itype = f1.dtype
    lo, hi = np.minimum(f1, f2), np.maximum(f1, f2)
    idx = np.arange(n_faces, dtype=itype)
    if twisted:  # hook = 2 × parent + parity of the edge to it
        hook = 2 * idx.astype(np.int64)
        np.minimum.at(hook, hi, 2 * lo.astype(np.int64) + same)
        parent, par = (hook >> 1).astype(itype), (hook & 1).astype(bool)
    else:
        parent, par = idx.copy(), None
        np.minimum.at(parent, hi, lo)
    grand = np.empty_like(parent)
    while True:
        np.take(parent, parent, out=grand)
        if np.array_equal(grand, parent):
            break
        if twisted:
            par ^= par[parent]
        parent, grand = grand, parent
    roots = np.flatnonzero(parent == idx)  # the lowest face of a piece is always a root
    n_root = roots.size
    compact = np.zeros(n_faces, dtype=itype)
    compact[roots] = np.arange(n_root, dtype=itype)
    r1, r2 = parent[f1], parent[f2]
    if not twisted:  # one sheet is enough: the other is its mirror
        cross = r1 != r2
        u, v = compact[r1[cross]], compact[r2[cross]]
        n_nodes = n_root
    else:
        p1, p2 = par[f1], par[f2] ^ same
        cross = (r1 != r2) | (p1 != p2)
        n1, n2, p1, p2 = compact[r1[cross]], compact[r2[cross]], p1[cross], p2[cross]
        n_nodes = 2 * n_root
        u = np.concatenate([n1 + n_root * p1, n1 + n_root * ~p1])
        v = np.concatenate([n2 + n_root * p2, n2 + n_root * ~p2])
    key = _sorted_unique(np.minimum(u, v).astype(np.int64) * n_nodes + np.maximum(u, v))
    rows, cols = key // n_nodes, key % n_nodes
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n_nodes), out=indptr[1:])
    graph = csr_matrix((np.ones(cols.size), cols, indptr), shape=(n_nodes, n_nodes))
    # components come numbered in the order of their lowest node: of a piece's two
    # sheets, the one holding its lowest face as given (a root, sheet 0) comes first
    _, comp = connected_components(graph, directed=False)
    if not twisted:
        return comp[compact[parent]], None, True
    node = compact[parent]
    c_keep, c_flip = comp[node + n_root * par], comp[node + n_root * ~par]
    piece = np.minimum(c_keep, c_flip)
    return piece, c_keep != piece, bool((c_keep != c_flip).all())


def check_orientation(surface: Surface) -> OrientationReport:
    """Check the closure and face orientation of a surface.

    Parameters
    ----------
    surface : Surface
        The (selected) wall surface.

    Returns
    -------
    OrientationReport
        Closure, edge counts, the signed volume [m³], the net area vector [m²],
        and the faces to reverse.  On a piece where exactly half the faces
        disagree, the orientation of its lowest-numbered face is kept.
    """
    net = surface.face_areas.sum(axis=0)
    n_faces = surface.n_faces
    vol_f = np.einsum("ij,ij->i", surface.face_centres, surface.face_areas)
    vol_f *= -1.0 / 3.0
    volume = float(vol_f.sum())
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
    edges = _match_edges(conn, offsets, n_faces)
    if edges.n_boundary:  # maybe separate blocks: merge coincident border points, redo
        conn = _merge_coincident(surface.points, edges.border)[conn]
        edges = _match_edges(conn, offsets, n_faces)
    n_inconsistent = int(edges.same_dir.sum())
    piece, flip, orientable = _pieces(edges, n_faces)
    msgs: list[str] = []
    if not orientable:
        msgs.append("the surface is not orientable (Möbius-like connectivity)")
    one_piece = n_faces == 0 or (piece == piece[0]).all()
    if one_piece:  # the usual case: scalar sums instead of bincounts
        piece = np.zeros(n_faces, dtype=np.intp)
    n_piece = int(piece.max()) + 1 if n_faces else 0
    size_per = np.bincount(piece, minlength=n_piece) if not one_piece else np.array([n_faces])
    if flip is not None:  # per piece, choose the sheet that flips fewer faces (majority)
        invert = np.bincount(piece, weights=flip, minlength=n_piece) > 0.5 * size_per
        flip = flip ^ invert[piece]
    # closed pieces must enclose a positive volume once consistent
    open_piece = np.bincount(piece[edges.open_faces], minlength=n_piece) > 0
    signed = vol_f if flip is None or not flip.any() else np.where(flip, -vol_f, vol_f)
    if one_piece:
        vol_per = np.array([signed.sum()]) if n_faces else np.zeros(0)
    else:
        vol_per = np.bincount(piece, weights=signed, minlength=n_piece)
    wrong = (~open_piece) & (vol_per < 0) & (size_per > 0)
    if flip is None:
        flip = np.zeros(n_faces, dtype=bool)
    if wrong.any():
        flip = flip ^ wrong[piece]
    closed = edges.n_boundary == 0
    if n_inconsistent:
        msgs.append(f"{n_inconsistent} edge(s) shared by faces of opposite orientation")
    if edges.n_nonmanifold:
        msgs.append(
            f"{edges.n_nonmanifold} non-manifold edge(s) (shared by more than two faces)"
        )
    if not closed:
        msgs.append(f"open surface: {edges.n_boundary} boundary edge(s)")
    if wrong.any():
        msgs.append("closed piece(s) with outward normals (negative enclosed volume)")
    return OrientationReport(
        closed, True, edges.n_boundary, edges.n_nonmanifold, n_inconsistent, orientable,
        volume, net, flip, _flipped_patches(surface, flip), tuple(msgs),
    )


def _flipped_patches(surface: Surface, flip: NDArray) -> tuple[str, ...]:
    if not flip.any():
        return ()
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
