"""The sorted, contracted orientation check against a straightforward reference.

The reference below walks the faces one by one: a dictionary from undirected
edge to the faces using it, a breadth-first search of each piece that carries
the parity of every face relative to the piece's first (lowest-numbered) face
(none on a non-orientable piece, which has a single side), then the same rules as :mod:`cfd_postproc.orientation` states them (majority
per piece, the first face kept on a tie, closed pieces with a negative volume
reversed).  It shares no code with the module; the verdicts must be equal.
"""

from __future__ import annotations

from collections import defaultdict, deque

import numpy as np
import pytest

from cfd_postproc import orientation
from cfd_postproc.orientation import check_orientation
from cfd_postproc.surface import Surface

from .bodies import cone_cylinder_meridian, cylinder_meridian, revolved_surface, sphere_meridian


def _faces(s: Surface) -> list[list[int]]:
    return [s.connectivity[a:b].tolist() for a, b in zip(s.offsets[:-1], s.offsets[1:],
                                                        strict=True)]


def _reference(s: Surface) -> dict:
    """Verdicts of the orientation check, computed face by face."""
    faces = _faces(s)
    # points at the same place are the same point (separately exported blocks)
    span = float(np.ptp(s.points, axis=0).max())
    where: dict[tuple, int] = {}
    same = [where.setdefault(tuple(np.round(p / (span * 1e-9)).astype(np.int64)), i)
            for i, p in enumerate(s.points)]
    faces = [[same[v] for v in f] for f in faces]
    users = defaultdict(list)  # undirected edge -> [(face, a < b)]
    for fi, f in enumerate(faces):
        for a, b in zip(f, f[1:] + f[:1], strict=True):
            if a != b:
                users[(min(a, b), max(a, b))].append((fi, a < b))
    n_boundary = sum(len(u) == 1 for u in users.values())
    n_nonmanifold = sum(len(u) > 2 for u in users.values())
    neighbours = defaultdict(list)
    n_inconsistent = 0
    on_odd_edge = set()
    for u in users.values():
        if len(u) == 2:
            (f1, d1), (f2, d2) = u
            neighbours[f1].append((f2, d1 == d2))
            neighbours[f2].append((f1, d1 == d2))
            n_inconsistent += d1 == d2
        else:
            on_odd_edge.update(f for f, _ in u)
    n = len(faces)
    parity, piece = [None] * n, [None] * n
    orientable = True
    pieces, twisted = [], []
    for seed in range(n):  # seeds in increasing order: each piece starts at its lowest face
        if piece[seed] is not None:
            continue
        members = [seed]
        piece[seed], parity[seed] = len(pieces), False
        todo = deque([seed])
        while todo:
            f = todo.popleft()
            for g, twist in neighbours[f]:
                want = parity[f] ^ twist
                if piece[g] is None:
                    piece[g], parity[g] = len(pieces), want
                    members.append(g)
                    todo.append(g)
                elif parity[g] != want:
                    orientable = False
                    twisted.append(len(pieces))
        pieces.append(members)
    vol = -np.einsum("ij,ij->i", s.face_centres, s.face_areas) / 3
    flip = np.zeros(n, dtype=bool)
    any_wrong = False
    for k, members in enumerate(pieces):
        # a non-orientable piece has no "other side": no face is off
        off = np.array([parity[f] and k not in twisted for f in members])
        if off.sum() > 0.5 * len(members):
            off = ~off
        closed_piece = not any(f in on_odd_edge for f in members)
        if closed_piece and np.where(off, -vol[members], vol[members]).sum() < 0:
            off = ~off
            any_wrong = True
        flip[members] = off
    flipped_patches = tuple(
        name for k, name in enumerate(s.patch_names)
        if (s.patch_ids == k).any() and flip[s.patch_ids == k].sum() > 0.5 * (s.patch_ids == k).sum()
    )
    return {
        "closed": n_boundary == 0,
        "n_boundary_edges": n_boundary,
        "n_nonmanifold_edges": n_nonmanifold,
        "n_inconsistent_edges": n_inconsistent,
        "orientable": orientable,
        "signed_volume": float(vol.sum()),
        "faces_to_flip": flip,
        "flipped_patches": flipped_patches,
        "outward_piece": any_wrong,
    }


def _assert_same(s: Surface) -> None:
    ref = _reference(s)
    rep = check_orientation(s)
    for name in ("closed", "n_boundary_edges", "n_nonmanifold_edges", "n_inconsistent_edges",
                 "orientable", "flipped_patches"):
        assert getattr(rep, name) == ref[name], name
    np.testing.assert_allclose(rep.signed_volume, ref["signed_volume"], rtol=1e-12, atol=1e-18)
    np.testing.assert_array_equal(rep.faces_to_flip, ref["faces_to_flip"])
    assert any("outward normals" in m for m in rep.messages) == ref["outward_piece"]
    assert any("not orientable" in m for m in rep.messages) == (not ref["orientable"])


def _renumbered(s: Surface, order: np.ndarray) -> Surface:
    """The same surface with its faces listed in ``order``."""
    faces = _faces(s)
    return Surface.from_polygons(s.points, [faces[i] for i in order], s.pressure[order],
                                 patch_ids=s.patch_ids[order], patch_names=s.patch_names)


def _joined(a: Surface, b: Surface) -> Surface:
    """Two bodies as one surface (separate points), patches of ``b`` renamed."""
    faces = _faces(a) + [[v + a.n_points for v in f] for f in _faces(b)]
    names = a.patch_names + tuple(f"{n}_2" for n in b.patch_names)
    pid = np.concatenate([a.patch_ids, b.patch_ids + len(a.patch_names)])
    return Surface.from_polygons(np.vstack([a.points, b.points]), faces,
                                 np.zeros(len(faces)), patch_ids=pid, patch_names=names)


def _cylinder(n_theta=12, **kw):
    x, r = cylinder_meridian(0.02, 0.1, 6)
    return revolved_surface(x, r, n_theta, patch_of_segment=[0] + [1] * 6 + [2],
                            patch_names=("front", "side", "back"), **kw)


def _moebius(n=24, w=0.01):
    t = 2 * np.pi * np.arange(n) / n
    centre = np.column_stack([np.cos(t), np.sin(t), 0 * t]) * 0.1
    across = np.column_stack([np.cos(t / 2) * np.cos(t), np.cos(t / 2) * np.sin(t),
                              np.sin(t / 2)]) * w
    pts = np.vstack([centre - across, centre + across])
    faces = [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n - 1)]
    faces.append([n - 1, n, 0, 2 * n - 1])  # the half twist: the strip's sides swap
    return Surface.from_polygons(pts, faces, np.zeros(len(faces)))


def _box_with_fin():
    pts = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    pts = np.vstack([pts, [[2.0, 0, 1], [2.0, 0, 0]]])
    quads.append([1, 5, 8, 9])  # a fin on the edge 1-5: three faces share it
    s = Surface.from_polygons(pts, quads, np.zeros(len(quads)))
    vol = -np.einsum("ij,ij->", s.face_centres[:6], s.face_areas[:6]) / 3
    return s if vol > 0 else s.flipped()


RNG = np.random.default_rng(20)


def _cases():
    x, r = sphere_meridian(0.03, 8)
    sphere = revolved_surface(x, r, 12)
    cyl = _cylinder()
    x2, r2 = cone_cylinder_meridian(0.02, 0.057, 0.2, 6, 12, 3)
    cone = revolved_surface(x2, r2, 16, quads=True)  # quads and triangles
    yield "sphere", sphere
    yield "sphere outward", sphere.flipped()
    yield "cylinder, side patch flipped", cyl.flipped(cyl.patch_mask("side"))
    yield "cylinder, random faces flipped", cyl.flipped(RNG.random(cyl.n_faces) < 0.3)
    half = np.zeros(sphere.n_faces, dtype=bool)
    half[RNG.permutation(sphere.n_faces)[: sphere.n_faces // 2]] = True
    yield "sphere, exactly half flipped (tie)", sphere.flipped(half)
    first_too = half.copy()
    if not first_too[0]:  # the lowest face among the flipped half, still exactly half
        first_too[0], first_too[np.flatnonzero(first_too)[0]] = True, False
    yield "sphere, exactly half flipped, the first face among them", sphere.flipped(first_too)
    yield "cone-cylinder with quads, renumbered", _renumbered(cone, RNG.permutation(cone.n_faces))
    yield "two bodies, one outward", _joined(sphere, cone.flipped())
    both = _joined(cone, sphere.flipped())
    yield "two bodies, renumbered, faces flipped", _renumbered(
        both.flipped(RNG.random(both.n_faces) < 0.1), RNG.permutation(both.n_faces))
    yield "open: cylinder without its front", cyl.select_patches(["side", "back"])
    open_cyl = cyl.select_patches(["side", "back"])
    yield "open, faces flipped", open_cyl.flipped(RNG.random(open_cyl.n_faces) < 0.2)
    yield "Möbius strip", _moebius()
    yield "box with a fin (non-manifold edge)", _box_with_fin()
    box = _box_with_fin()
    yield "box with a fin, box outward", box.flipped(np.arange(box.n_faces) < 6)
    pts, faces = sphere.points, _faces(sphere)
    faces[5] = [faces[5][0], faces[5][1], faces[5][1], faces[5][2]]  # a collapsed edge
    yield "sphere with a degenerate edge", Surface.from_polygons(pts, faces, np.zeros(len(faces)))


CASES = dict(_cases())


@pytest.mark.parametrize("name", list(CASES))
def test_verdicts_equal_the_reference(name):
    _assert_same(CASES[name])


@pytest.mark.parametrize("name", ["cylinder, random faces flipped", "two bodies, one outward",
                                  "open, faces flipped", "box with a fin (non-manifold edge)",
                                  "sphere with a degenerate edge"])
@pytest.mark.parametrize("mode", ["ranges", "argsort"])
def test_key_ranges_and_argsort_fallback_give_the_same_verdicts(monkeypatch, name, mode):
    # keys two bits too wide for the word: sorted in a few ranges; or in none (argsort)
    s = CASES[name]
    face_bits = int(s.n_faces - 1).bit_length() + 1
    n_vert = int(s.connectivity.max()) + 1
    edge_bits = int(n_vert * (n_vert - 1) // 2).bit_length()
    monkeypatch.setattr(orientation, "_KEY_BITS", face_bits + edge_bits - 2)
    monkeypatch.setattr(orientation, "_MAX_KEY_CHUNKS", 16 if mode == "ranges" else 1)
    _assert_same(s)


def test_exploded_patches_are_merged_before_matching():
    cyl = _cylinder()
    faces = _faces(cyl)
    pts, new_faces = [], []
    for f in faces:  # every face with its own points: all edges are geometric only
        new_faces.append(list(range(len(pts), len(pts) + len(f))))
        pts.extend(cyl.points[f])
    s = Surface.from_polygons(np.array(pts), new_faces, np.zeros(len(faces)),
                              patch_ids=cyl.patch_ids, patch_names=cyl.patch_names)
    s = s.flipped(s.patch_mask("back"))
    rep = check_orientation(s)
    assert rep.closed and rep.n_boundary_edges == 0
    assert rep.flipped_patches == ("back",)
    _assert_same(s)


def test_pair_index_inverts():
    a = np.array([0, 5, 1, 2**20 + 3, 7, 2**31 - 1])
    b = np.array([1, 2, 9, 4, 2**31 - 2, 0])
    tri, forward = orientation._pair_index(a, b)
    lo, hi = orientation._pair_vertices(tri)
    np.testing.assert_array_equal(lo, np.minimum(a, b))
    np.testing.assert_array_equal(hi, np.maximum(a, b))
    np.testing.assert_array_equal(forward, a < b)
