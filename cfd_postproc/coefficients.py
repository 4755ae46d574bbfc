"""Body-axis force and moment coefficients, α-sweep derivatives, reference transfer.

**The project's axis and sign conventions live here** (the README repeats them).

Body axes (:class:`BodyAxes`)
    ``nose``: unit vector along the body axis from the base to the nose.
    ``up``: unit vector, normal to the axis, in the direction the normal force
    takes at positive angle of attack (the "upper", leeward side is on +up).
    Pitch axis ``nose × up``; side axis the same vector (starboard, as for an
    aircraft with x forward, z down: y = nose × up).
    Defaults: nose = −x, up = +z, for CFD cases with the nose at the origin,
    the body along +x and the free stream U = V (cos α, 0, sin α).

Coefficients (:func:`body_coefficients`), with q∞ the dynamic pressure, S the
reference area and d the reference length (calibre)
    CX = −F·nose / (q S)          axial force, positive rearward (drag-like)
    CN =  F·up / (q S)            normal force, positive towards positive α
    CY =  F·(nose × up) / (q S)   side force
    Cm =  M·(nose × up) / (q S d) pitching moment, positive nose up
    Cl =  M·nose / (q S d)        rolling moment
    Cn = −M·up / (q S d)          yawing moment, positive nose to starboard
    all about the reference point ``ReferenceValues.point_m``.
    Wind axes at angle of attack α: CD = CX cos α + CN sin α, CL = CN cos α − CX sin α.

Slopes are **per radian**: CNα = dCN/dα, Cmα = dCm/dα.

Moment reference transfer (:func:`transfer_cm`), x measured forward along the
axis (towards the nose): Cm_B = Cm_A − CN (x_B − x_A) / d.  The same holds for
the slopes: Cmα_B = Cmα_A − CNα (x_B − x_A) / d (Table 1, about the base, vs
Table 2, about the centre of gravity).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InsufficientDataError, InvalidArgumentError, ReferenceValueError
from .integrate import Loads

__all__ = [
    "BodyAxes",
    "BodyCoefficients",
    "LinearFit",
    "ReferenceValues",
    "SweepResult",
    "axial_station",
    "body_coefficients",
    "fit_sweep",
    "transfer_cm",
]


def _unit(value: ArrayLike, name: str) -> NDArray:
    v = np.asarray(value, dtype=float).reshape(-1)
    n = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if v.shape != (3,) or not np.isfinite(v).all() or n == 0.0:
        msg = f"{name} must be a non-zero 3-vector, got {value!r}"
        raise ReferenceValueError(msg)
    return v / n


@dataclass(frozen=True, eq=False)
class BodyAxes:
    """Body axis directions (see the module docstring).

    Parameters
    ----------
    nose : (3,) array_like
        Base → nose direction (normalised).
    up : (3,) array_like
        Normal-force direction at positive α (normalised; must be
        perpendicular to ``nose``).
    """

    nose: NDArray = field(default_factory=lambda: np.array([-1.0, 0.0, 0.0]))
    up: NDArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        nose, up = _unit(self.nose, "nose axis"), _unit(self.up, "up axis")
        if abs(float(nose @ up)) > 1e-9:
            msg = f"up axis {up.tolist()} is not perpendicular to the nose axis {nose.tolist()}"
            raise ReferenceValueError(msg)
        object.__setattr__(self, "nose", nose)
        object.__setattr__(self, "up", up)

    @property
    def pitch(self) -> NDArray:
        """Pitch (and side-force) axis, nose × up."""
        return np.cross(self.nose, self.up)

    def rolled(self, roll_rad: float) -> BodyAxes:
        """Axes rolled by ``roll_rad`` about the nose axis (right-hand rule)."""
        c, s = math.cos(roll_rad), math.sin(roll_rad)
        up = c * self.up + s * np.cross(self.nose, self.up)
        return BodyAxes(self.nose, up)

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"nose": self.nose.tolist(), "up": self.up.tolist()}


@dataclass(frozen=True, eq=False)
class ReferenceValues:
    """Reference area, length and moment reference point.

    Parameters
    ----------
    length_m : float
        Reference length d [m] (the calibre).
    area_m2 : float, optional
        Reference area S [m²]; default π d² / 4.
    point_m : (3,) array_like
        Moment reference point [m].
    """

    length_m: float
    area_m2: float | None = None
    point_m: NDArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        d = float(self.length_m)
        if not math.isfinite(d) or d <= 0:
            msg = f"reference length must be positive, got {self.length_m!r}"
            raise ReferenceValueError(msg)
        s = math.pi * d * d / 4.0 if self.area_m2 is None else float(self.area_m2)
        if not math.isfinite(s) or s <= 0:
            msg = f"reference area must be positive, got {self.area_m2!r}"
            raise ReferenceValueError(msg)
        p = np.asarray(self.point_m, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.isfinite(p).all():
            msg = f"moment reference point must be three finite numbers, got {self.point_m!r}"
            raise ReferenceValueError(msg)
        object.__setattr__(self, "length_m", d)
        object.__setattr__(self, "area_m2", s)
        object.__setattr__(self, "point_m", p)

    def with_point(self, point_m: ArrayLike) -> ReferenceValues:
        """The same reference area and length about another point."""
        return ReferenceValues(self.length_m, self.area_m2, np.asarray(point_m, float))

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "length_m": self.length_m,
            "area_m2": self.area_m2,
            "point_m": self.point_m.tolist(),
        }


@dataclass(frozen=True)
class BodyCoefficients:
    """Body-axis coefficients of one solution (conventions: module docstring).

    Attributes
    ----------
    cx, cy, cn : float
        Axial, side and normal force coefficients [-].
    cl, cm, cn_yaw : float
        Rolling, pitching and yawing moment coefficients [-], about
        ``point_m``.
    alpha_rad : float or None
        Angle of attack [rad] if known.
    q_pa : float
        Dynamic pressure used [Pa].
    point_m : tuple of float
        Moment reference point [m].
    """

    cx: float
    cy: float
    cn: float
    cl: float
    cm: float
    cn_yaw: float
    alpha_rad: float | None
    q_pa: float
    point_m: tuple[float, float, float]

    @property
    def cd(self) -> float:
        """Drag coefficient CX cos α + CN sin α (needs α)."""
        a = self._alpha()
        return self.cx * math.cos(a) + self.cn * math.sin(a)

    @property
    def cl_lift(self) -> float:
        """Lift coefficient CN cos α − CX sin α (needs α)."""
        a = self._alpha()
        return self.cn * math.cos(a) - self.cx * math.sin(a)

    def _alpha(self) -> float:
        if self.alpha_rad is None:
            msg = "the angle of attack is not known: wind-axis coefficients need alpha"
            raise ReferenceValueError(msg)
        return self.alpha_rad

    def to_dict(self) -> dict:
        """JSON-ready form, keys ``CX``, ``CN``, ``Cm`` etc."""
        out = {
            "CX": self.cx,
            "CY": self.cy,
            "CN": self.cn,
            "Cl": self.cl,
            "Cm": self.cm,
            "Cn": self.cn_yaw,
            "q_pa": self.q_pa,
            "ref_point_m": list(self.point_m),
        }
        if self.alpha_rad is not None:
            out["alpha_deg"] = math.degrees(self.alpha_rad)
            out["CD"], out["CL"] = self.cd, self.cl_lift
        return out


def body_coefficients(
    loads: Loads,
    *,
    q_pa: float,
    reference: ReferenceValues,
    axes: BodyAxes | None = None,
    alpha_rad: float | None = None,
) -> BodyCoefficients:
    """Body-axis coefficients of integrated loads.

    The moment is transferred to ``reference.point_m`` first.

    Parameters
    ----------
    loads : Loads
        Force [N] and moment [N m] (about any point it states).
    q_pa : float
        Free-stream dynamic pressure [Pa] (e.g. ``FreeStream.q``).
    reference : ReferenceValues
        S, d and the moment reference point.
    axes : BodyAxes, optional
        Body axis directions; default nose −x, up +z.
    alpha_rad : float, optional
        Angle of attack [rad], kept for wind-axis coefficients and sweeps.

    Returns
    -------
    BodyCoefficients
    """
    axes = axes or BodyAxes()
    q = float(q_pa)
    if not math.isfinite(q) or q <= 0:
        msg = f"dynamic pressure must be positive, got {q_pa!r}"
        raise ReferenceValueError(msg)
    ld = loads.about(reference.point_m)
    qs = q * reference.area_m2
    qsd = qs * reference.length_m
    pitch = axes.pitch
    return BodyCoefficients(
        cx=float(-ld.force @ axes.nose / qs),
        cy=float(ld.force @ pitch / qs),
        cn=float(ld.force @ axes.up / qs),
        cl=float(ld.moment @ axes.nose / qsd),
        cm=float(ld.moment @ pitch / qsd),
        cn_yaw=float(-ld.moment @ axes.up / qsd),
        alpha_rad=None if alpha_rad is None else float(alpha_rad),
        q_pa=q,
        point_m=tuple(float(v) for v in reference.point_m),
    )


def axial_station(point_m: ArrayLike, axes: BodyAxes, origin_m: ArrayLike = (0, 0, 0)) -> float:
    """Axial coordinate x [m] of a point, measured forward (along ``nose``) from ``origin_m``."""
    return float((np.asarray(point_m, float) - np.asarray(origin_m, float)) @ axes.nose)


def transfer_cm(cm: ArrayLike, cn: ArrayLike, x_from: float, x_to: float, d: float) -> NDArray:
    """Transfer pitching-moment coefficients (or their slopes) between reference points.

    Cm_B = Cm_A − CN (x_B − x_A) / d, with x measured forward along the axis.

    Parameters
    ----------
    cm, cn : array_like
        Cm about A and CN (or Cmα and CNα).
    x_from, x_to : float
        Axial stations of A and B [m], forward positive.
    d : float
        Reference length [m].
    """
    return np.asarray(cm, float) - np.asarray(cn, float) * (x_to - x_from) / d


@dataclass(frozen=True, eq=False)
class LinearFit:
    """Least-squares straight line y = intercept + slope·x.

    Attributes
    ----------
    slope, intercept : float
        Fitted coefficients.
    slope_stderr, intercept_stderr : float or None
        Standard errors from the residual variance (None without residual
        degrees of freedom).
    residuals : (n,) ndarray of float
        y − fit.
    n : int
        Number of points.
    dof : int
        Residual degrees of freedom.
    through_origin : bool
        Whether the intercept was held at 0.
    """

    slope: float
    intercept: float
    slope_stderr: float | None
    intercept_stderr: float | None
    residuals: NDArray
    n: int
    dof: int
    through_origin: bool

    @property
    def rms(self) -> float:
        """Root-mean-square residual."""
        return float(np.sqrt(np.mean(self.residuals**2)))

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "slope": self.slope,
            "intercept": self.intercept,
            "slope_stderr": self.slope_stderr,
            "intercept_stderr": self.intercept_stderr,
            "residuals": self.residuals.tolist(),
            "rms": self.rms,
            "n": self.n,
            "dof": self.dof,
            "through_origin": self.through_origin,
        }


def _linear_fit(x: NDArray, y: NDArray, through_origin: bool) -> LinearFit:
    n = x.size
    if through_origin:
        a = x[:, None]
    else:
        a = np.column_stack([np.ones(n), x])
    p = a.shape[1]
    if n < p or np.linalg.matrix_rank(a) < p:
        msg = (
            f"a straight-line fit needs at least {p} distinct angle(s) of attack, "
            f"got {np.unique(x).size}"
        )
        raise InsufficientDataError(msg)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    res = y - a @ coef
    dof = n - p
    if dof > 0:
        s2 = float(res @ res) / dof
        cov = s2 * np.linalg.inv(a.T @ a)
        se = np.sqrt(np.diag(cov))
    else:
        se = [None] * p
    if through_origin:
        return LinearFit(float(coef[0]), 0.0, None if se[0] is None else float(se[0]), None,
                         res, n, dof, True)
    return LinearFit(
        float(coef[1]),
        float(coef[0]),
        None if se[1] is None else float(se[1]),
        None if se[0] is None else float(se[0]),
        res,
        n,
        dof,
        False,
    )


@dataclass(frozen=True, eq=False)
class SweepResult:
    """CX0, CNα and Cmα of one configuration from solutions at several α.

    Attributes
    ----------
    alpha_rad, cx, cn, cm : (n,) ndarray of float
        The solutions, sorted by α (Cm about ``reference.point_m``).
    cx0 : float
        Axial force coefficient at α = 0.
    cx0_method : str
        ``"alpha=0 solution"`` or ``"fit CX = CX0 + k·α²"``.
    cn_fit, cm_fit : LinearFit
        CN(α) and Cm(α) straight lines (slopes per radian).
    reference : ReferenceValues
        Reference values; Cm about its point.
    axes : BodyAxes
        Body axes used.
    """

    alpha_rad: NDArray
    cx: NDArray
    cn: NDArray
    cm: NDArray
    cx0: float
    cx0_method: str
    cn_fit: LinearFit
    cm_fit: LinearFit
    reference: ReferenceValues
    axes: BodyAxes

    @property
    def cn_alpha(self) -> float:
        """CNα [1/rad]."""
        return self.cn_fit.slope

    @property
    def cm_alpha(self) -> float:
        """Cmα [1/rad] about ``reference.point_m``."""
        return self.cm_fit.slope

    def cm_alpha_about(self, point_m: ArrayLike) -> float:
        """Cmα [1/rad] about another point (Cmα_B = Cmα_A − CNα (x_B − x_A)/d)."""
        x_a = axial_station(self.reference.point_m, self.axes)
        x_b = axial_station(point_m, self.axes)
        return float(transfer_cm(self.cm_alpha, self.cn_alpha, x_a, x_b, self.reference.length_m))

    def cm_alpha_stderr_about(self, point_m: ArrayLike) -> float | None:
        """Standard error of Cmα about another point, refitting Cm there (exact, not propagated)."""
        x_a = axial_station(self.reference.point_m, self.axes)
        x_b = axial_station(point_m, self.axes)
        cm_b = transfer_cm(self.cm, self.cn, x_a, x_b, self.reference.length_m)
        return _linear_fit(self.alpha_rad, cm_b, self.cm_fit.through_origin).slope_stderr

    def to_frame(self):
        """The solutions as a :class:`pandas.DataFrame`: ``alpha_deg``, ``alpha_rad``,
        ``CX``, ``CN``, ``Cm`` (about ``reference.point_m``) and the fitted lines
        ``CN_fit``, ``Cm_fit`` at each α; the derivatives stay in :meth:`to_dict`.
        """
        import pandas as pd

        a = np.asarray(self.alpha_rad, float)
        return pd.DataFrame({
            "alpha_deg": np.degrees(a), "alpha_rad": a, "CX": self.cx, "CN": self.cn,
            "Cm": self.cm,
            "CN_fit": self.cn_fit.intercept + self.cn_fit.slope * a,
            "Cm_fit": self.cm_fit.intercept + self.cm_fit.slope * a,
        })

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "alpha_deg": np.degrees(self.alpha_rad).tolist(),
            "alpha_rad": self.alpha_rad.tolist(),
            "CX": self.cx.tolist(),
            "CN": self.cn.tolist(),
            "Cm": self.cm.tolist(),
            "cx0": self.cx0,
            "cx0_method": self.cx0_method,
            "cn_alpha": self.cn_alpha,
            "cn_alpha_stderr": self.cn_fit.slope_stderr,
            "cm_alpha": self.cm_alpha,
            "cm_alpha_stderr": self.cm_fit.slope_stderr,
            "cn_fit": self.cn_fit.to_dict(),
            "cm_fit": self.cm_fit.to_dict(),
            "reference": self.reference.to_dict(),
            "axes": self.axes.to_dict(),
            "slope_unit": "1/rad",
        }


def fit_sweep(
    alpha_rad: Sequence[float] | NDArray,
    coefficients: Sequence[BodyCoefficients],
    *,
    reference: ReferenceValues,
    axes: BodyAxes | None = None,
    through_origin: bool = False,
) -> SweepResult:
    """Fit CX0, CNα and Cmα over an α sweep (least squares, per radian).

    Parameters
    ----------
    alpha_rad : sequence of float
        Angles of attack [rad].
    coefficients : sequence of BodyCoefficients
        One per angle, about ``reference.point_m``.
    reference : ReferenceValues
        Reference values (Cm must be about its point).
    axes : BodyAxes, optional
        Body axes used for the coefficients.
    through_origin : bool
        Force CN(0) = Cm(0) = 0 (symmetric body); default fits an intercept
        too, which exposes any asymmetry.

    Returns
    -------
    SweepResult
    """
    axes = axes or BodyAxes()
    a = np.asarray(alpha_rad, dtype=float).reshape(-1)
    if a.size != len(coefficients):
        msg = f"{a.size} angles but {len(coefficients)} sets of coefficients"
        raise InvalidArgumentError(msg)
    if a.size < 2:
        msg = f"an alpha sweep needs at least 2 angles, got {a.size}"
        raise InsufficientDataError(msg)
    if not np.isfinite(a).all():
        msg = "angles of attack must be finite"
        raise ReferenceValueError(msg)
    for c in coefficients:
        if not np.allclose(c.point_m, reference.point_m, rtol=0, atol=1e-12):
            msg = (
                f"coefficients about {c.point_m} but the sweep reference point is "
                f"{reference.point_m.tolist()}: compute them about the same point"
            )
            raise ReferenceValueError(msg)
    order = np.argsort(a, kind="stable")
    a = a[order]
    cx = np.array([coefficients[i].cx for i in order])
    cn = np.array([coefficients[i].cn for i in order])
    cm = np.array([coefficients[i].cm for i in order])
    zero = np.flatnonzero(np.abs(a) < 1e-12)
    if zero.size:
        cx0, method = float(cx[zero].mean()), "alpha=0 solution"
    else:
        fit = _linear_fit(a**2, cx, False)
        cx0, method = fit.intercept, "fit CX = CX0 + k·α²"
    return SweepResult(
        alpha_rad=a,
        cx=cx,
        cn=cn,
        cm=cm,
        cx0=cx0,
        cx0_method=method,
        cn_fit=_linear_fit(a, cn, through_origin),
        cm_fit=_linear_fit(a, cm, through_origin),
        reference=reference,
        axes=axes,
    )
