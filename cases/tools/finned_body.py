"""Finned body of revolution in a cylindrical far field, meshed with gmsh for OpenFOAM.

One parametrisation serves both bundled cases (the DREV-ISL-like model and the
Basic Finner): a nose (tangent ogive or cone, blunted by a small flat tip), a
cylinder, four rectangular fins in the "+" configuration with a wedge leading
edge and a blunt trailing edge flush with the base, and optionally a cylindrical
cavity drilled into the base around the axis with a coaxial sting through it
(the MiRo rig's holding part).

Axes (the project's convention, README "Conventions"): the virtual sharp nose tip
is at the origin, the body lies along +x, the free stream is
U = V (cos α, 0, sin α); the vertical fins lie in the plane y = 0 (the
inclination plane), the horizontal fins in z = 0.  All lengths are metres.

Patches of the mesh (physical groups, names used by OpenFOAM and the bundled
data): ``nose`` (flat tip and ogive/cone), ``body`` (cylinder), ``fins`` (all
faces of the four fins), ``base`` (everything in the base plane facing aft: the base
disk, or the annulus around the cavity's aperture, and the fins' blunt trailing
edges, which OpenCASCADE merges into the same planar face), ``cavity`` (cavity
side wall and bottom), ``sting`` (sting cylinder and its end face; not part of the
model), ``farfield`` (inflow face and lateral cylinder, fixed free stream),
``outlet`` (the rear face).

The mesh is unstructured (tetrahedra), sized by distance to the walls; see
:class:`MeshSizes`.  gmsh's Python API from PyPI (OpenCASCADE kernel) is used;
the file written is msh 2.2 ASCII, which ``gmshToFoam`` (OpenFOAM v1912) reads.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Cavity",
    "Domain",
    "FinnedBody",
    "Fins",
    "MeshSizes",
    "build_and_mesh",
    "nose_radius",
    "wall_patches",
]

WALL_PATCHES = ("nose", "body", "fins", "base", "cavity", "sting")


@dataclass(frozen=True)
class Fins:
    """Four rectangular fins in "+" configuration, trailing edge flush with the base.

    Attributes
    ----------
    chord : float
        Root (= tip) chord [m].
    span : float
        Exposed span of one panel, from the body surface to the tip [m].
    thickness : float
        Panel thickness [m].
    le_wedge : float
        Axial length of the symmetric wedge forming the leading edge [m]
        (half-angle atan(thickness / 2 / le_wedge)); 0 gives a blunt leading edge.
    te_wedge : float
        The same for the trailing edge, which then ends in a line in the base plane;
        0 (default) gives a blunt trailing edge flush with the base.
    """

    chord: float
    span: float
    thickness: float
    le_wedge: float
    te_wedge: float = 0.0


@dataclass(frozen=True)
class Cavity:
    """Cylindrical cavity drilled into the base around the axis, with a coaxial sting.

    Attributes
    ----------
    diameter : float
        Cavity bore diameter [m].
    x_bottom : float
        Axial position of the cavity bottom [m] (the cavity runs from here to the base).
    sting_diameter : float
        Sting diameter [m]; 0 models no sting.
    x_sting_tip : float
        Axial position of the sting's end face inside the cavity [m]; the sting runs
        from there to the outlet.  It is not connected to the model, so the model's
        wetted surface stays closed (a pressure integral over it is independent of p_ref).
    """

    diameter: float
    x_bottom: float
    sting_diameter: float = 0.0
    x_sting_tip: float = 0.0


@dataclass(frozen=True)
class FinnedBody:
    """The model's outer shape.

    Attributes
    ----------
    name : str
        Label of the model/variant.
    diameter : float
        Calibre d [m].
    length : float
        Length from the virtual sharp nose tip (the origin) to the base [m].
    nose_length : float
        Nose length from the virtual tip [m].
    nose_shape : str
        ``"tangent_ogive"`` or ``"cone"``.
    tip_radius : float
        Radius of the flat face that truncates the sharp tip [m] (meshing a sharp
        tip fails; see the case README for the effect on the drag).
    fins : Fins
        The fin set.
    cavity : Cavity or None
        The base cavity (MiRo variant) or ``None`` for a solid base.
    """

    name: str
    diameter: float
    length: float
    nose_length: float
    nose_shape: str
    tip_radius: float
    fins: Fins
    cavity: Cavity | None = None

    @property
    def radius(self) -> float:
        """Body radius d/2 [m]."""
        return 0.5 * self.diameter

    @property
    def x_tip(self) -> float:
        """Axial position of the flat tip face [m]."""
        return nose_x_at_radius(self, self.tip_radius)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict view (for metadata files)."""
        return asdict(self)


@dataclass(frozen=True)
class Domain:
    """Cylindrical far field around the body (axis = x).

    ``x_in`` < 0 is the inflow face, ``x_out`` > length the outlet, ``radius``
    the lateral surface.  Choose them so that the nose shock leaves through the
    outlet: then the inflow face and the lateral surface see the undisturbed free
    stream and a fixed-value condition there is exact.
    """

    x_in: float
    x_out: float
    radius: float


@dataclass(frozen=True)
class MeshSizes:
    """Target element sizes [m] and their growth away from the walls.

    The size is the minimum of: per-wall-group sizes growing linearly from the
    wall value at distance 0 to ``far`` at distance ``grow_distance``; the tip
    size within ``tip_zone`` of the flat tip; ``wake`` in a box ``wake_length``
    long behind the base and ``wake_radius`` around the axis.
    """

    body: float
    fins: float
    tip: float
    base: float
    cavity: float
    wake: float
    far: float
    grow_distance: float
    tip_zone: float
    wake_length: float
    wake_radius: float
    extra: dict[str, float] = field(default_factory=dict)


def nose_radius(body: FinnedBody, x: float) -> float:
    """Radius of the (sharp, untruncated) nose at axial position ``x`` [m]."""
    r_b, ln = body.radius, body.nose_length
    if x <= 0.0:
        return 0.0
    if x >= ln:
        return r_b
    if body.nose_shape == "cone":
        return r_b * x / ln
    if body.nose_shape == "tangent_ogive":
        rho = (r_b * r_b + ln * ln) / (2.0 * r_b)
        return math.sqrt(rho * rho - (ln - x) ** 2) + r_b - rho
    msg = f"unknown nose_shape {body.nose_shape!r}: expected 'tangent_ogive' or 'cone'"
    raise ValueError(msg)


def nose_x_at_radius(body: FinnedBody, r: float) -> float:
    """Axial position where the sharp nose reaches radius ``r`` [m] (bisection)."""
    lo, hi = 0.0, body.nose_length
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if nose_radius(body, mid) < r:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def wall_patches(body: FinnedBody) -> list[str]:
    """Wall patch names present for this body (model walls first, then the sting)."""
    names = ["nose", "body", "fins", "base"]
    if body.cavity is not None:
        names.append("cavity")
        if body.cavity.sting_diameter > 0.0:
            names.append("sting")
    return names


def _profile_points(body: FinnedBody, n_nose: int) -> list[tuple[float, float]]:
    """(x, r) points of the nose contour from the flat tip to the shoulder."""
    x0 = body.x_tip
    xs = [x0 + (body.nose_length - x0) * (i / n_nose) ** 1.5 for i in range(n_nose + 1)]
    return [(x, nose_radius(body, x)) for x in xs]


def _build_solids(gmsh: Any, body: FinnedBody, domain: Domain) -> int:
    """Create the fluid volume in the OCC kernel; return its tag."""
    occ = gmsh.model.occ
    r_b, length = body.radius, body.length
    # Body of revolution: closed (x, z) outline in the plane y = 0, revolved about x.
    nose_pts = _profile_points(body, 40)
    p_axis_tip = occ.addPoint(nose_pts[0][0], 0.0, 0.0)
    p_tip = occ.addPoint(nose_pts[0][0], 0.0, nose_pts[0][1])
    if body.nose_shape == "cone":
        p_shoulder = occ.addPoint(body.nose_length, 0.0, r_b)
        nose_curve = occ.addLine(p_tip, p_shoulder)
    else:
        # interpolating spline through 41 points of the ogive arc
        spline_pts = [p_tip] + [occ.addPoint(x, 0.0, r) for x, r in nose_pts[1:]]
        p_shoulder = spline_pts[-1]
        nose_curve = occ.addSpline(spline_pts)
    p_base_edge = occ.addPoint(length, 0.0, r_b)
    p_axis_base = occ.addPoint(length, 0.0, 0.0)
    curves = [
        occ.addLine(p_axis_tip, p_tip),
        nose_curve,
        occ.addLine(p_shoulder, p_base_edge),
        occ.addLine(p_base_edge, p_axis_base),
        occ.addLine(p_axis_base, p_axis_tip),
    ]
    loop = occ.addCurveLoop(curves)
    face = occ.addPlaneSurface([loop])
    rev = occ.revolve([(2, face)], 0, 0, 0, 1, 0, 0, 2 * math.pi)
    body_vol = [d for d in rev if d[0] == 3]

    # Fins: a 2-D section (x along the chord, thickness) extruded radially.
    f = body.fins
    x_le = length - f.chord
    r_root = r_b - 0.25 * f.thickness  # buried slightly in the body for a clean fuse
    r_tip = r_b + f.span
    half_t = 0.5 * f.thickness
    fin_vols = []
    for k in range(4):
        ang = k * math.pi / 2.0  # 0: +z (upper vertical), pi/2: -y ... around x
        # section in the plane normal to the span direction, built for the +z fin
        # (the vertex order of the blunt-edged sections is kept as the bundled meshes had it)
        if f.te_wedge > 0.0:
            back = [(length - f.te_wedge, half_t), (length, 0.0), (length - f.te_wedge, -half_t)]
        else:
            back = [(length, half_t), (length, -half_t)]
        if f.le_wedge > 0.0:
            pts2d = [(x_le, 0.0), (x_le + f.le_wedge, half_t), *back,
                     (x_le + f.le_wedge, -half_t)]
        else:
            pts2d = [(x_le, half_t), *back, (x_le, -half_t)]
        ptags = [occ.addPoint(x, y, r_root) for x, y in pts2d]
        ltags = [occ.addLine(ptags[i], ptags[(i + 1) % len(ptags)]) for i in range(len(ptags))]
        sec = occ.addPlaneSurface([occ.addCurveLoop(ltags)])
        ext = occ.extrude([(2, sec)], 0.0, 0.0, r_tip - r_root)
        vol = [d for d in ext if d[0] == 3]
        if ang != 0.0:
            occ.rotate(vol, 0, 0, 0, 1, 0, 0, ang)
        fin_vols += vol
    model, _ = occ.fuse(body_vol, fin_vols)

    tools = list(model)
    cav = body.cavity
    if cav is not None:
        bore = occ.addCylinder(cav.x_bottom, 0, 0, length - cav.x_bottom + 1e-3, 0, 0,
                               0.5 * cav.diameter)
        model, _ = occ.cut(model, [(3, bore)])
        tools = list(model)
        if cav.sting_diameter > 0.0:
            sting = occ.addCylinder(cav.x_sting_tip, 0, 0, domain.x_out - cav.x_sting_tip + 0.02,
                                    0, 0, 0.5 * cav.sting_diameter)
            tools.append((3, sting))

    box = occ.addCylinder(domain.x_in, 0, 0, domain.x_out - domain.x_in, 0, 0, domain.radius)
    fluid, _ = occ.cut([(3, box)], tools)
    occ.synchronize()
    if len(fluid) != 1:
        msg = f"expected one fluid volume after the boolean cut, got {fluid}"
        raise RuntimeError(msg)
    return fluid[0][1]


def _classify(gmsh: Any, body: FinnedBody, domain: Domain, vol: int) -> dict[str, list[int]]:
    """Sort the fluid volume's boundary surfaces into patches by their bounding boxes."""
    r_b, length = body.radius, body.length
    groups: dict[str, list[int]] = {k: [] for k in (*WALL_PATCHES, "farfield", "outlet")}
    surfs = gmsh.model.getBoundary([(3, vol)], oriented=False)
    cav = body.cavity
    for _, tag in surfs:
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(2, abs(tag))
        ext = max(abs(y0), abs(y1), abs(z0), abs(z1))
        tag = abs(tag)
        tol = 1e-5  # OCC pads bounding boxes slightly
        if abs(x0 - domain.x_out) < tol and abs(x1 - domain.x_out) < tol:
            groups["outlet"].append(tag)
        elif abs(x0 - domain.x_in) < tol and abs(x1 - domain.x_in) < tol:
            groups["farfield"].append(tag)
        elif ext > domain.radius - tol:
            groups["farfield"].append(tag)
        elif (cav is not None and cav.sting_diameter > 0.0
              and ext < 0.5 * cav.sting_diameter + tol and x0 > cav.x_sting_tip - tol):
            groups["sting"].append(tag)
        elif abs(x0 - length) < tol and abs(x1 - length) < tol:
            # the base plane: OCC merges the fins' blunt trailing edges into this face
            groups["base"].append(tag)
        elif ext > r_b + 1e-4:
            groups["fins"].append(tag)
        elif x1 < body.nose_length + tol:
            groups["nose"].append(tag)
        elif cav is not None and ext < 0.5 * cav.diameter + tol and x0 > cav.x_bottom - tol:
            groups["cavity"].append(tag)
        elif abs(ext - r_b) < 1e-4 and x0 > body.nose_length - tol:
            groups["body"].append(tag)
        else:
            msg = (f"surface {tag} with bounding box {(x0, y0, z0, x1, y1, z1)} "
                   "fits no patch rule; check the geometry parameters")
            raise RuntimeError(msg)
    return {k: v for k, v in groups.items() if v}


def _size_fields(gmsh: Any, body: FinnedBody, sizes: MeshSizes,
                 groups: dict[str, list[int]]) -> None:
    """Distance-based size fields; the background field is their minimum."""
    fld = gmsh.model.mesh.field
    ids = []

    def grow(surfaces: list[int], h_wall: float) -> None:
        d = fld.add("Distance")
        fld.setNumbers(d, "SurfacesList", surfaces)
        fld.setNumber(d, "Sampling", 60)
        t = fld.add("Threshold")
        fld.setNumber(t, "InField", d)
        fld.setNumber(t, "SizeMin", h_wall)
        fld.setNumber(t, "SizeMax", sizes.far)
        fld.setNumber(t, "DistMin", 0.0)
        fld.setNumber(t, "DistMax", sizes.grow_distance * (sizes.far - h_wall) / sizes.far)
        ids.append(t)

    grow(groups["nose"] + groups["body"], sizes.body)
    grow(groups["fins"], sizes.fins)
    grow(groups["base"], sizes.base)
    if "cavity" in groups:
        grow(groups["cavity"], sizes.cavity)
    if "sting" in groups:
        grow(groups["sting"], sizes.cavity)
    # Tip: a ball around the flat tip.
    ball = fld.add("Ball")
    fld.setNumber(ball, "Radius", sizes.tip_zone)
    fld.setNumber(ball, "XCenter", body.x_tip)
    fld.setNumber(ball, "VIn", sizes.tip)
    fld.setNumber(ball, "VOut", sizes.far)
    fld.setNumber(ball, "Thickness", 2.0 * sizes.tip_zone)
    ids.append(ball)
    # Wake behind the base.
    box = fld.add("Box")
    fld.setNumber(box, "XMin", body.length)
    fld.setNumber(box, "XMax", body.length + sizes.wake_length)
    for ax in "YZ":
        fld.setNumber(box, f"{ax}Min", -sizes.wake_radius)
        fld.setNumber(box, f"{ax}Max", sizes.wake_radius)
    fld.setNumber(box, "VIn", sizes.wake)
    fld.setNumber(box, "VOut", sizes.far)
    fld.setNumber(box, "Thickness", sizes.wake_radius)
    ids.append(box)
    mn = fld.add("Min")
    fld.setNumbers(mn, "FieldsList", ids)
    fld.setAsBackgroundMesh(mn)


def build_and_mesh(body: FinnedBody, domain: Domain, sizes: MeshSizes, out: Path,
                   *, threads: int = 1, verbose: bool = False) -> dict[str, Any]:
    """Build the fluid volume, mesh it with tetrahedra and write msh 2.2 ASCII.

    Parameters
    ----------
    body, domain, sizes
        Geometry, far field and element sizes.
    out : Path
        The ``.msh`` file to write.
    threads : int
        gmsh threads.
    verbose : bool
        Print gmsh's log.

    Returns
    -------
    dict
        ``n_nodes``, ``n_tets``, ``patches`` (name -> number of triangles).
    """
    import gmsh

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 1 if verbose else 0)
        gmsh.option.setNumber("General.NumThreads", threads)
        gmsh.model.add(body.name)
        vol = _build_solids(gmsh, body, domain)
        groups = _classify(gmsh, body, domain, vol)
        for name, tags in groups.items():
            pg = gmsh.model.addPhysicalGroup(2, tags)
            gmsh.model.setPhysicalName(2, pg, name)
        pg = gmsh.model.addPhysicalGroup(3, [vol])
        gmsh.model.setPhysicalName(3, pg, "fluid")
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        gmsh.option.setNumber("Mesh.Algorithm3D", 1)
        gmsh.option.setNumber("Mesh.Optimize", 1)
        gmsh.option.setNumber("Mesh.OptimizeNetgen", 1)
        gmsh.option.setNumber("Mesh.MeshSizeMax", sizes.far)
        _size_fields(gmsh, body, sizes, groups)
        gmsh.model.mesh.generate(3)
        gmsh.option.setNumber("Mesh.MshFileVersion", 2.2)
        gmsh.option.setNumber("Mesh.Binary", 0)
        gmsh.option.setNumber("Mesh.SaveAll", 0)
        out.parent.mkdir(parents=True, exist_ok=True)
        gmsh.write(str(out))
        stats: dict[str, Any] = {"patches": {}}
        for name, tags in groups.items():
            n = 0
            for t in tags:
                types, elems, _ = gmsh.model.mesh.getElements(2, t)
                n += sum(len(e) for e in elems)
            stats["patches"][name] = n
        types, elems, _ = gmsh.model.mesh.getElements(3, vol)
        stats["n_tets"] = int(sum(len(e) for e in elems))
        stats["n_nodes"] = int(len(gmsh.model.mesh.getNodes()[0]))
        return stats
    finally:
        gmsh.finalize()
