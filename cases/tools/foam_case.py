"""Write an OpenFOAM v1912 ``rhoCentralFoam`` case for a finned body (inviscid, slip walls).

Numerics (measured stable on this machine, ``shared/notes/openfoam-on-this-machine.md``):
Kurganov central-upwind flux, first-order (upwind) reconstruction of ρ, U, T,
explicit Euler in time, ``maxCo 0.5`` (``RunControl.max_co``); perfect gas γ = 1.4,
R = 287.05 J/(kg K), μ = 0 (the solver then skips its viscous correctors: Euler
equations).

Boundary conditions: ``farfield`` (inflow face and lateral cylinder) fixed free
stream, exact as long as the nose shock leaves through the outlet; ``outlet``
zero gradient (``inletOutlet`` for U and T); walls slip (U), zero gradient (p, T).
The angle of attack tilts the free stream: U = V (cos α, 0, sin α).

Function objects (all in ``system/controlDict``):

* ``forces_<patch>`` per wall patch and ``forces`` over the model's patches (the
  sting excluded), CofR at the centre of rotation, ``pRef 0`` (absolute pressure;
  the model's wetted surface is closed, so its total does not depend on pRef);
* ``forceCoeffs`` over the model's patches with body axes dragDir (1 0 0) and
  liftDir (0 0 1); v1912 ignores a given ``pitchAxis`` and derives
  liftDir × dragDir = (0 1 0) (checked: its header shows (0 1 0) whatever is
  given), which is the project's pitch axis nose × up: Cd = CX (axial force, positive rearward),
  Cl = CN (normal force, positive +z), Cm = pitching moment about the CofR,
  positive nose up (the nose points to -x);
* ``surfaces`` (legacy ASCII VTK) and ``surfacesRaw`` (raw) of the wall pressure,
  one surface per wall patch (the writers store no patch ids), face values
  (``interpolate false``), untriangulated.  v1912's raw writer ignores
  ``normal yes`` (face centres only, no area vectors: not integrable); the VTK
  files store points and p in single precision;
* ``sets``: wall pressure along the upper (+z) and lower (-z) generators in the
  inclination plane y = 0 (which holds the vertical fins) from the tip to the
  fins' leading edge, across the base, and along the cavity walls and bottom;

The stop criterion is not a function object: v1912's ``runTimeControl``
``average`` condition compares each value with a running mean that starts at
``timeStart`` and does not wait for the window to fill, so it stops a slow drift
far too early (seen here).  ``run_case.py`` watches ``coefficient.dat`` instead
(``run_case.settled``), evaluates the criterion at fixed checkpoints (the write
times, ``RunControl.check_interval`` apart) and, at the first checkpoint where it
holds, moves ``endTime`` to the next checkpoint (``runTimeModifiable yes``): the
stop time then depends on the solution only, not on the machine's speed.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from finned_body import FinnedBody, nose_radius, wall_patches  # noqa: E402

from cfd_postproc.flow import FreeStream  # noqa: E402

__all__ = ["RunControl", "model_patches", "u_vector", "write_case", "write_controldict",
           "write_setfields"]

R_UNIVERSAL = 8314.46261815324
"""OpenFOAM's universal gas constant [J/(kmol K)] (NA k, v1912)."""


@dataclass(frozen=True)
class RunControl:
    """Length and stop criterion of one run.

    Attributes
    ----------
    start_time, end_time : float
        Flow time [s] the run starts from and its upper limit.
    min_time : float
        Flow time [s] before which the stop criterion is not checked
        (absolute, so a restart counts from its own start).
    window : float
        Length [s] of each of the two averaging windows of the stop criterion.
    tolerance : float
        Largest change of the time mean of each of Cd, Cl and CmPitch between
        the last ``window`` of flow time and the ``window`` before it.
    check_interval : float
        Flow time [s] between checkpoints: the fields are written (and the stop
        criterion evaluated) at start_time + k * check_interval exactly, and a
        run stops one checkpoint after the first one at which the criterion
        holds, so a rerun stops at the same time step whatever the machine's speed.
    max_co : float
        Courant number limit of the adjustable time step.
    """

    start_time: float
    end_time: float
    min_time: float
    window: float
    tolerance: float
    check_interval: float = 5.0e-5
    max_co: float = 0.5


def model_patches(body: FinnedBody) -> list[str]:
    """The model's wall patches (what the rig's balance would feel): all but the sting."""
    return [p for p in wall_patches(body) if p != "sting"]


def u_vector(speed: float, alpha_deg: float) -> tuple[float, float, float]:
    """Free-stream velocity V (cos α, 0, sin α) [m/s]."""
    a = math.radians(alpha_deg)
    return (speed * math.cos(a), 0.0, speed * math.sin(a))


_HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  Generated by cases/tools/foam_case.py for OpenFOAM v1912 (ESI)
\\*---------------------------------------------------------------------------*/
FoamFile
{{
    version     2.0;
    format      ascii;
    class       {cls};
    location    "{loc}";
    object      {obj};
}}
"""


def _write(path: Path, cls: str, obj: str, body: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    loc = path.parent.name
    path.write_text(_HEADER.format(cls=cls, loc=loc, obj=obj) + body)


def _vec(v: tuple[float, float, float]) -> str:
    return f"({v[0]:.10g} {v[1]:.10g} {v[2]:.10g})"


def _set_points(body: FinnedBody) -> dict[str, tuple[list[tuple[float, float, float]], list[str]]]:
    """Sampling points on the wall for the line sets: name -> (points, patches)."""
    sets: dict[str, tuple[list[tuple[float, float, float]], list[str]]] = {}
    x0 = body.x_tip + 1e-4
    x1 = body.length - body.fins.chord - 1e-4
    n = 240
    xs = [x0 + (x1 - x0) * i / (n - 1) for i in range(n)]
    for name, sign in (("upper", 1.0), ("lower", -1.0)):
        sets[name] = ([(x, 0.0, sign * nose_radius(body, x)) for x in xs], ["nose", "body"])
    r_b = body.radius
    cav = body.cavity
    r_in = 0.5 * cav.diameter if cav is not None else 0.0
    m = 41
    zs = [r_in + (r_b - r_in) * (i + 0.5) / m for i in range(m)]
    sets["base"] = (
        [(body.length, 0.0, -z) for z in reversed(zs)] + [(body.length, 0.0, z) for z in zs],
        ["base"],
    )
    if cav is not None:
        xs_c = [cav.x_bottom + (body.length - cav.x_bottom) * (i + 0.5) / 120 for i in range(120)]
        rc = 0.5 * cav.diameter
        sets["cavity_upper"] = ([(x, 0.0, rc) for x in xs_c], ["cavity"])
        sets["cavity_lower"] = ([(x, 0.0, -rc) for x in xs_c], ["cavity"])
        zb = [-rc + 2 * rc * (i + 0.5) / 57 for i in range(57)]
        sets["cavity_bottom"] = ([(cav.x_bottom, 0.0, z) for z in zb], ["cavity"])
    return sets


def _functions(body: FinnedBody, fs: FreeStream, cg_x: float, rc: RunControl,
               force_interval: int) -> str:
    walls = wall_patches(body)
    model = model_patches(body)
    d = body.diameter
    aref = math.pi * d * d / 4.0
    cofr = _vec((cg_x, 0.0, 0.0))
    out = ["functions\n{\n"]
    for name, patches, interval in [("forces", model, 1)] + [
        (f"forces_{p}", [p], force_interval) for p in walls
    ]:
        out.append(f"""    {name}
    {{
        type            forces;
        libs            ("libforces.so");
        patches         ({' '.join(patches)});
        CofR            {cofr};
        pRef            0;
        executeControl  timeStep;
        executeInterval {interval};
        writeControl    timeStep;
        writeInterval   {interval};
        log             false;
    }}
""")
    out.append(f"""    forceCoeffs
    {{
        type            forceCoeffs;
        libs            ("libforces.so");
        patches         ({' '.join(model)});
        rho             rho;
        rhoInf          {fs.rho:.10g};
        magUInf         {fs.velocity:.10g};
        lRef            {d:.10g};
        Aref            {aref:.10g};
        CofR            {cofr};
        dragDir         (1 0 0);
        liftDir         (0 0 1);
        pitchAxis       (0 1 0);    // ignored by v1912: it derives liftDir ^ dragDir = (0 1 0)
        pRef            0;
        executeControl  timeStep;
        executeInterval 1;
        writeControl    timeStep;
        writeInterval   1;
        log             false;
    }}
""")
    surf_entries = "".join(
        f"""            {name}
            {{
                type            patch;
                patches         ({' '.join(pp)});
                interpolate     false;
                triangulate     false;
            }}
"""
        for name, pp in [(p, [p]) for p in walls]
    )
    for name, fmt, opts in (
        ("surfaces", "vtk", "vtk { legacy true; format ascii; precision 10; }"),
        ("surfacesRaw", "raw", "raw { normal yes; }"),
    ):
        out.append(f"""    {name}
    {{
        type            surfaces;
        libs            ("libsampling.so");
        writeControl    writeTime;
        surfaceFormat   {fmt};
        formatOptions   {{ {opts} }}
        fields          (p);
        interpolationScheme cell;
        surfaces
        (
{surf_entries}        );
    }}
""")
    set_entries = []
    for name, (pts, patches) in _set_points(body).items():
        plist = "\n".join(f"                    {_vec(p)}" for p in pts)
        set_entries.append(f"""            {name}
            {{
                type            patchCloud;
                axis            xyz;
                patches         ({' '.join(patches)});
                maxDistance     0.002;
                points
                (
{plist}
                );
            }}
""")
    out.append(f"""    sets
    {{
        type            sets;
        libs            ("libsampling.so");
        writeControl    writeTime;
        setFormat       raw;
        interpolationScheme cellPatchConstrained;
        fields          (p);
        sets
        (
{''.join(set_entries)}        );
    }}
}}
""")
    return "".join(out)


def write_controldict(case: Path, body: FinnedBody, fs: FreeStream, cg_x: float,
                      rc: RunControl, *, force_interval: int = 10) -> None:
    """(Re)write ``system/controlDict`` for a run from ``rc.start_time``."""
    _write(case / "system" / "controlDict", "dictionary", "controlDict", f"""
application     rhoCentralFoam;
startFrom       latestTime;
startTime       {rc.start_time:.10g};
stopAt          endTime;
endTime         {rc.end_time:.10g};
deltaT          1e-08;
writeControl    adjustable;
writeInterval   {rc.check_interval:.10g};
purgeWrite      2;
writeFormat     ascii;
writePrecision  10;
writeCompression off;
timeFormat      general;
timePrecision   10;
runTimeModifiable true;
adjustTimeStep  yes;
maxCo           {rc.max_co:.10g};
maxDeltaT       1;

{_functions(body, fs, cg_x, rc, force_interval)}
""")


def write_setfields(case: Path, body: FinnedBody, x_out: float) -> None:
    """``system/setFieldsDict``: the gas behind the base starts at rest.

    With the whole field at U∞ at t = 0 the gas just behind a blunt base moves
    away from it at once; at M 2.375 the resulting expansion took the pressure
    there to zero and the solver stopped (floating-point exception in sqrt(T)).
    A cylinder of stagnant gas of the base's radius, from the base to the outlet,
    lets the stream turn round the base corner instead.
    """
    r = body.radius * 1.005
    _write(case / "system" / "setFieldsDict", "dictionary", "setFieldsDict", f"""
defaultFieldValues ( );
regions
(
    cylinderToCell
    {{
        p1 ({body.length:.10g} 0 0);
        p2 ({x_out + 0.01:.10g} 0 0);
        radius {r:.10g};
        fieldValues ( volVectorFieldValue U (0 0 0) );
    }}
);
""")


def write_case(case: Path, body: FinnedBody, fs: FreeStream, alpha_deg: float, cg_x: float,
               rc: RunControl, *, n_procs: int = 1) -> None:
    """Write ``0/``, ``constant/`` (except the mesh) and ``system/`` of a run.

    Parameters
    ----------
    case : Path
        Case directory (its ``constant/polyMesh`` comes from gmshToFoam).
    body : FinnedBody
        The model (defines the patches).
    fs : FreeStream
        Free stream.
    alpha_deg : float
        Angle of attack [deg].
    cg_x : float
        Axial position of the centre of rotation [m] (CofR of forces/forceCoeffs).
    rc : RunControl
        Run length and stop criterion.
    n_procs : int
        Subdomains for ``decomposePar`` (1 = serial).
    """
    mol_weight = R_UNIVERSAL / fs.gas_constant
    cp = fs.gamma / (fs.gamma - 1.0) * fs.gas_constant
    _write(case / "constant" / "thermophysicalProperties", "dictionary",
           "thermophysicalProperties", f"""
thermoType
{{
    type            hePsiThermo;
    mixture         pureMixture;
    transport       const;
    thermo          hConst;
    equationOfState perfectGas;
    specie          specie;
    energy          sensibleInternalEnergy;
}}

// air as a perfect gas: R = {fs.gas_constant} J/(kg K), gamma = {fs.gamma}; inviscid (mu = 0)
mixture
{{
    specie          {{ molWeight {mol_weight:.10g}; }}
    thermodynamics  {{ Cp {cp:.10g}; Hf 0; }}
    transport       {{ mu 0; Pr 0.72; }}
}}
""")
    _write(case / "constant" / "turbulenceProperties", "dictionary", "turbulenceProperties",
           "\nsimulationType  laminar;\n")
    _write(case / "system" / "fvSchemes", "dictionary", "fvSchemes", """
fluxScheme      Kurganov;
ddtSchemes      { default Euler; }
gradSchemes     { default Gauss linear; }
divSchemes      { default none; div(tauMC) Gauss linear; }
laplacianSchemes { default Gauss linear corrected; }
interpolationSchemes
{
    default         linear;
    reconstruct(rho) upwind;
    reconstruct(U)  upwind;
    reconstruct(T)  upwind;
}
snGradSchemes   { default corrected; }
""")
    _write(case / "system" / "fvSolution", "dictionary", "fvSolution", """
solvers
{
    "(rho|rhoU|rhoE)" { solver diagonal; }
    U { solver smoothSolver; smoother GaussSeidel; nSweeps 2; tolerance 1e-09; relTol 0.01; }
    e { $U; tolerance 1e-10; relTol 0; }
}
""")
    _write(case / "system" / "decomposeParDict", "dictionary", "decomposeParDict", f"""
numberOfSubdomains {max(n_procs, 1)};
// Debian's v1912 has no Scotch (dummyScotchDecomp): cut the domain into slabs along x
method          simple;
simpleCoeffs    {{ n ({max(n_procs, 1)} 1 1); delta 0.001; }}
""")
    write_controldict(case, body, fs, cg_x, rc)
    u = u_vector(fs.velocity, alpha_deg)
    walls = wall_patches(body)

    def bf(farfield: str, outlet: str, wall: str) -> str:
        lines = [f"    farfield {{ {farfield} }}", f"    outlet   {{ {outlet} }}"]
        lines += [f"    {w:<8} {{ {wall} }}" for w in walls]
        return "boundaryField\n{\n" + "\n".join(lines) + "\n}\n"

    zero = case / "0"
    _write(zero / "p", "volScalarField", "p", f"""
dimensions      [1 -1 -2 0 0 0 0];
internalField   uniform {fs.p:.10g};
{bf(f"type fixedValue; value uniform {fs.p:.10g};", "type zeroGradient;", "type zeroGradient;")}""")
    _write(zero / "T", "volScalarField", "T", f"""
dimensions      [0 0 0 1 0 0 0];
internalField   uniform {fs.t:.10g};
{bf(f"type fixedValue; value uniform {fs.t:.10g};",
    f"type inletOutlet; inletValue uniform {fs.t:.10g}; value uniform {fs.t:.10g};",
    "type zeroGradient;")}""")
    _write(zero / "U", "volVectorField", "U", f"""
dimensions      [0 1 -1 0 0 0 0];
internalField   uniform {_vec(u)};
{bf(f"type fixedValue; value uniform {_vec(u)};",
    f"type inletOutlet; inletValue uniform {_vec(u)}; value uniform {_vec(u)};",
    "type slip;")}""")
