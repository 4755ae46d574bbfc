"""The report's answer first: what does the cavity change, and does it agree with the paper?

For CX0, CNα and Cmα about the centre of gravity (surface integration): the
value without and with the cavity, the change with its uncertainty, and a
one-line verdict against the paper's conclusion (Table 1: CX0 falls by about
13 % with the cavity and sting, "decreases from 10 %"; CNα and Cmα barely
change).  The uncertainty of a change is that of the two sweep fits (their
standard errors, combined in quadrature, k = 2); where none is estimated (CX0
of an α = 0 solution; no discretisation error is estimated for the bundled
runs) the line says so rather than inventing one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from aerodb.report.document import Report

__all__ = ["PAPER_CAVITY_EFFECT", "add_summary", "cavity_effect"]

PAPER_CAVITY_EFFECT = {  # Table 1, CFD: without → with the cavity and sting
    "CX0": (0.511, 0.445),
    "CNα": (7.06, 6.95),
    "Cmα (CG)": (None, None),  # Table 1 gives Cmα about the base only
}
"""The paper's Table 1 CFD values, reference → cavity, for the verdict."""


def cavity_effect(analysis, baseline: str, other: str) -> list[dict]:
    """Per coefficient: values, change, its expanded uncertainty (k = 2) or None."""
    a = analysis.configurations[baseline].sweep
    b = analysis.configurations[other].sweep
    cg = a.reference.point_m
    rows = []

    def u2(x: float | None, y: float | None) -> float | None:
        return None if x is None or y is None else 2.0 * math.hypot(x, y)

    items = (
        ("CX0", a.cx0, b.cx0, None),
        ("CNα", a.cn_alpha, b.cn_alpha, u2(a.cn_fit.slope_stderr, b.cn_fit.slope_stderr)),
        ("Cmα (CG)", a.cm_alpha_about(cg), b.cm_alpha_about(cg),
         u2(a.cm_alpha_stderr_about(cg), b.cm_alpha_stderr_about(cg))),
    )
    for name, va, vb, u in items:
        rows.append({"coefficient": name, "without": va, "with": vb, "change": vb - va,
                     "change_pct": 100.0 * (vb - va) / abs(va) if va else math.nan,
                     "U_change": u})
    return rows


def _verdict(row: Mapping, paper: tuple[float | None, float | None]) -> str:
    pa, pb = paper
    if pa is None:
        return "no published value to compare"
    p_pct = 100.0 * (pb - pa) / abs(pa)
    ours = row["change_pct"]
    if abs(p_pct) >= 5.0:  # the paper reports an effect
        same = math.copysign(1, ours) == math.copysign(1, p_pct) and abs(ours) >= 0.5 * abs(p_pct)
        return (f"paper {p_pct:+.1f} %: {'reproduced' if same else 'NOT reproduced'}"
                + ("" if same else " (inviscid Euler runs carry no base-flow physics: "
                   "a viscous computation of the base flow is needed)"))
    return (f"paper {p_pct:+.1f} % (barely changes): "
            + ("agrees" if abs(ours) < 2.0 else "differs"))


def add_summary(report: Report, analysis, baseline: str | None) -> None:
    """Append the summary (the first section of the report) when the case has a cavity."""
    confs = analysis.configurations
    with_cavity = [n for n, ca in confs.items() if ca.configuration.cavity_patches]
    base = baseline or next(iter(confs))
    if not with_cavity or base not in confs or with_cavity[0] == base:
        return
    other = with_cavity[0]
    report.heading("Summary: what does the cavity change?")
    lines = []
    for row in cavity_effect(analysis, base, other):
        u = row["U_change"]
        unc = (f" ± {u:.2g} (k = 2, sweep fits only)" if u is not None
               else " (no uncertainty estimated)")
        lines.append(f"{row['coefficient']}: {row['without']:.4g} → {row['with']:.4g}, change "
                     f"{row['change']:+.3g}{unc}, {row['change_pct']:+.2f} %; "
                     + _verdict(row, PAPER_CAVITY_EFFECT.get(row["coefficient"], (None, None))))
    for line in lines:
        report.paragraph(line)
    report.paragraph(f"Configurations: {base} (without) and {other} (with the cavity); "
                     "surface integration; Cmα about the case's centre of gravity.", note=True)
