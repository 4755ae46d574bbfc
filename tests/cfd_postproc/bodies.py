"""Closed polyhedral bodies of revolution with closed-form volume and centroid.

A body is given by a meridian polyline (x_k, r_k) starting and ending on the
axis (r = 0).  Revolving it with ``n_theta`` straight segments gives a closed
polyhedron whose rings are frusta of regular n-gon pyramids, so its volume and
centroid are known exactly, independently of the code under test:

    V_ring = h/3 (A1 + A2 + √(A1 A2)),   A = (n/2) r² sin(2π/n)
    centroid of a ring along the axis = h (r1² + 2 r1 r2 + 3 r2²) / (4 (r1² + r1 r2 + r2²))

The body axis is x; faces are oriented out of the fluid into the body
(OpenFOAM's convention).
"""

from __future__ import annotations

import numpy as np

from cfd_postproc.surface import Surface


def polyhedron_volume_centroid(x, r, n_theta):
    """Exact volume and axial centroid of the revolved polyhedron."""
    x = np.asarray(x, float)
    r = np.asarray(r, float)
    k = 0.5 * n_theta * np.sin(2 * np.pi / n_theta)
    vol = 0.0
    moment = 0.0
    for i in range(len(x) - 1):
        h = x[i + 1] - x[i]
        r1, r2 = r[i], r[i + 1]
        if r1 == 0 and r2 == 0:
            continue
        a1, a2 = k * r1**2, k * r2**2
        v = abs(h) / 3 * (a1 + a2 + np.sqrt(a1 * a2))
        s = (r1**2 + 2 * r1 * r2 + 3 * r2**2) / (4 * (r1**2 + r1 * r2 + r2**2))
        xc = x[i] + h * s
        sign = np.sign(h) if h != 0 else 0.0
        vol += sign * v
        moment += sign * v * xc
    return vol, moment / vol


def revolved_surface(
    x,
    r,
    n_theta,
    *,
    pressure=None,
    location="cell",
    quads=False,
    patch_of_segment=None,
    patch_names=("wall",),
):
    """Closed surface of revolution about the x axis.

    Parameters
    ----------
    x, r : sequences
        Meridian from one axis point to the other (r[0] = r[-1] = 0).
    n_theta : int
        Segments around the axis.
    pressure : callable (N, 3) -> (N,), optional
        Pressure evaluated at face centres (cell) or points (point).
    quads : bool
        Keep the ring faces as quadrilaterals instead of splitting them.
    patch_of_segment : sequence of int, optional
        Patch index for each meridian segment.
    """
    x = np.asarray(x, float)
    r = np.asarray(r, float)
    assert r[0] == 0 and r[-1] == 0
    th = 2 * np.pi * np.arange(n_theta) / n_theta
    pts = [np.array([[x[0], 0.0, 0.0]])]
    ring_start = {}
    n = 1
    for i in range(1, len(x) - 1):
        ring_start[i] = n
        pts.append(np.column_stack([np.full(n_theta, x[i]), r[i] * np.cos(th), r[i] * np.sin(th)]))
        n += n_theta
    last = n
    pts.append(np.array([[x[-1], 0.0, 0.0]]))
    points = np.vstack(pts)
    faces, pids = [], []
    seg_patch = patch_of_segment or [0] * (len(x) - 1)
    j = np.arange(n_theta)
    jn = (j + 1) % n_theta
    # A face listed (a, b, c) with points ordered along +theta then +x has its
    # right-hand normal pointing outward when x increases along the meridian;
    # we want normals INTO the body, so we reverse.
    for i in range(len(x) - 1):
        pid = seg_patch[i]
        if i == 0:
            b = ring_start[1]
            tri = np.column_stack([np.zeros(n_theta, int), b + j, b + jn])
            faces += [list(t) for t in tri]
            pids += [pid] * n_theta
        elif i == len(x) - 2:
            a = ring_start[i]
            tri = np.column_stack([a + j, np.full(n_theta, last), a + jn])
            faces += [list(t) for t in tri]
            pids += [pid] * n_theta
        else:
            a, b = ring_start[i], ring_start[i + 1]
            if quads:
                q = np.column_stack([a + j, b + j, b + jn, a + jn])
                faces += [list(t) for t in q]
                pids += [pid] * n_theta
            else:
                t1 = np.column_stack([a + j, b + j, b + jn])
                t2 = np.column_stack([a + j, b + jn, a + jn])
                faces += [list(t) for t in t1] + [list(t) for t in t2]
                pids += [pid] * (2 * n_theta)
    surf = Surface.from_polygons(points, faces, np.zeros(len(faces)), patch_ids=pids,
                                 patch_names=patch_names)
    # orient into the body: check with the signed volume and flip if needed
    vol = -np.einsum("ij,ij->", surf.face_centres, surf.face_areas) / 3
    if vol < 0:
        faces = [f[::-1] for f in faces]
    if pressure is None:
        p = np.zeros(len(faces)) if location == "cell" else np.zeros(len(points))
        tmp = None
    else:
        tmp = Surface.from_polygons(points, faces, np.zeros(len(faces)), patch_ids=pids,
                                    patch_names=patch_names)
        p = pressure(tmp.face_centres) if location == "cell" else pressure(points)
    return Surface.from_polygons(points, faces, p, pressure_location=location, patch_ids=pids,
                                 patch_names=patch_names)


def sphere_meridian(radius, n):
    phi = np.linspace(0, np.pi, n + 1)
    x = -radius * np.cos(phi)
    r = radius * np.sin(phi)
    r[0] = r[-1] = 0.0
    return x, r


def cylinder_meridian(radius, length, n_len):
    x = np.concatenate([[0.0], np.linspace(0, length, n_len + 1), [length]])
    r = np.concatenate([[0.0], np.full(n_len + 1, radius), [0.0]])
    return x, r


def cone_cylinder_meridian(radius, cone_length, length, n_cone, n_cyl, n_base=1):
    xc = np.linspace(0, cone_length, n_cone + 1)
    rc = radius * xc / cone_length
    xs = np.linspace(cone_length, length, n_cyl + 1)[1:]
    rs = np.full(n_cyl, radius)
    xb = np.full(n_base, length)
    rb = radius * (1 - np.arange(1, n_base + 1) / n_base)
    x = np.concatenate([xc, xs, xb])
    r = np.concatenate([rc, rs, rb])
    r[0] = 0.0
    return x, r
