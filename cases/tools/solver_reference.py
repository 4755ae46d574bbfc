"""Write a case's regression table of the solver's own coefficients.

Reads ``cfd/solver_coefficients.toml`` (the solver's forceCoeffs reduced by
``solver_coefficients.py``, numpy only, never cfd_postproc) and the case's
``case.toml``, and writes ``reference/solver_forcecoeffs.toml``: CX0, CNα, Cmα
about the CG and about the base per variant, with a ``[regress]`` section that
compares the database's surface-integration values (matched by program: the
configuration's ``solver`` text) within 1e-4 relative, which is how closely
``cfd-postproc`` reproduces the solver's forces (tests/cases).

    python cases/tools/solver_reference.py cases/drev_isl_m2
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path


def _q(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def build(case_dir: Path) -> str:
    """The reference-table TOML text of a case folder."""
    case = tomllib.loads((case_dir / "case.toml").read_text())
    solver = tomllib.loads((case_dir / "cfd" / "solver_coefficients.toml").read_text())
    model, flow = case["model"], case["flow"]
    d = model["d_m"]
    x_cg = model["base_m"][0] - model["cg_m"][0]  # ahead of the base (nose towards -x)
    lines = [
        f"# The solver's own coefficients of {case['name']}: OpenFOAM forceCoeffs at the final",
        "# time of each run, reduced by cases/tools/solver_coefficients.py (numpy only).",
        "# Written by cases/tools/solver_reference.py; do not edit by hand.",
        "",
        "[table]",
        f"title = {_q(case['name'] + ': coefficients from the solver forceCoeffs output')}",
        "citation = " + _q(f"cases/{case['name']}/cfd/solver_coefficients.toml (OpenFOAM "
                           "forceCoeffs, reduced by cases/tools/solver_coefficients.py)"),
        "",
        "[defaults]",
        f"model = {_q(model['name'])}",
        f"mach = {flow['mach']!r}",
        f"ref_length_m = {d!r}",
        f"ref_area_m2 = {model.get('area_m2', 3.141592653589793 * d * d / 4)!r}",
        'source_kind = "cfd"',
        'grade = "computed"',
        "",
    ]
    rows = (("CX0", "cx0", "1", None), ("CNα", "cn_alpha_per_rad", "1/rad", None),
            ("Cmα", "cm_alpha_cg_per_rad", "1/rad", ("cg", x_cg)),
            ("Cmα", "cm_alpha_base_per_rad", "1/rad", ("base", 0.0)))
    for cfd in case["cfd"]:
        variant = cfd["variant"]
        vals = solver[variant]
        for coef, key, unit, mref in rows:
            lines += ["[[value]]", f"variant = {_q(variant)}",
                      f"program = {_q(cfd.get('solver', ''))}",
                      f"coefficient = {_q(coef)}", f"value = {vals[key]!r}", f"unit = {_q(unit)}"]
            if mref is not None:
                lines += [f"moment_ref = {_q(mref[0])}", f"moment_ref_x_m = {mref[1]!r}",
                          'moment_ref_datum = "base"']
            lines.append("")
    lines += [
        "[regress]",
        'description = "cfd_postproc surface integration against the solver\'s forceCoeffs"',
        'match = ["coefficient", "model", "variant", "moment_ref_label", "mach", "program"]',
        "[regress.select]",
        'source_kind = "cfd"',
        "[regress.tolerance]",
        'default = { rel = 1e-4 }',
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    """Command line: write ``reference/solver_forcecoeffs.toml`` of the given case."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case_dir", type=Path)
    args = ap.parse_args()
    out = args.case_dir / "reference" / "solver_forcecoeffs.toml"
    out.parent.mkdir(exist_ok=True)
    out.write_text(build(args.case_dir))
    print(out)


if __name__ == "__main__":
    main()
