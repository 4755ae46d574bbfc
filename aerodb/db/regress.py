"""Regression: compare database values with a reference table within per-coefficient tolerances.

The reference is a TOML reference table (:mod:`aerodb.db.io.toml_tables`) with a
``[regress]`` section::

    [regress]
    match = ["coefficient", "model", "variant", "moment_ref", "mach"]   # the default
    mach_tol = 1e-6          # |M_db - M_ref| allowed when matching (default 1e-6)
    missing = "fail"         # or "skip": a reference value with no database value
    [regress.select]         # filters on the database values compared (query filters)
    source_kind = "wind_tunnel"
    program = "aerodb.identify"
    [regress.tolerance]      # per coefficient: pass when |db - ref| <= abs + rel*|ref|
    "Cmα" = { abs = 0.005 }
    "Cmq+Cmα̇" = { rel = 0.05 }

and optionally per value ``regress = { abs = ..., rel = ..., skip = true,
note = "...", select = { test_number = "#2" } }``.  Tolerances are in the unit of
the reference value; values are compared in SI (per radian, ballistic rate
normalisation), so a database value per degree or in the aircraft normalisation
compares correctly.

``match`` may name: coefficient, model, variant, mach, alpha, moment_ref (label
*and* position), moment_ref_label (label only), test_number, method, source_kind,
program, facility.  ``select`` (and the ``filters`` of :func:`regress`, the
command line's ``--method``, ``--moment-ref``, ``--test``) may name
source_kind, program, facility, test_number (a comma list is a set of tests, as
in :func:`aerodb.db.query.query`), method, grade, rating, variant,
configuration, moment_ref.  A ``[regress.tolerance]`` entry ``default`` applies to coefficients
without their own.  Database values
from the reference's own source are never compared with it (a reference table
ingested into the same database does not pass itself).  Every database value
that matches a reference value is checked; a reference value with none is
``missing`` (a failure unless ``missing = "skip"``).  A regression in which no
value at all was compared fails: a CI job must not pass because nothing matched.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from aerodb.db import vocabulary as voc
from aerodb.db.io.toml_tables import ReferenceTable, read_toml
from aerodb.db.query import expand_test_numbers, query
from aerodb.db.records import CoefficientRecord
from aerodb.db.store import Commit, Database, open_db
from aerodb.errors import ConfigError, RegressionFailure

__all__ = ["DEFAULT_MATCH", "RegressionReport", "regress"]

DEFAULT_MATCH = ("coefficient", "model", "variant", "moment_ref", "mach")
_MATCHABLE = {
    "coefficient",
    "model",
    "variant",
    "mach",
    "alpha",
    "moment_ref",
    "moment_ref_label",
    "test_number",
    "method",
    "source_kind",
    "program",
    "facility",
}
_SELECTABLE = {
    "source_kind",
    "program",
    "facility",
    "test_number",
    "grade",
    "rating",
    "variant",
    "configuration",
    "moment_ref",
    "method",
}


@dataclass(frozen=True)
class RegressionReport:
    """The outcome of a regression.

    Attributes
    ----------
    reference : str
        The reference file.
    commit : Commit
        The database commit compared.
    table : pandas.DataFrame
        One row per comparison: ``status`` (``pass``, ``FAIL``, ``missing``,
        ``skipped``), the reference value's coefficient, model, variant, Mach,
        test, method and moment reference (label and position); ``reference``,
        ``value`` (database), ``unit`` (of the reference), ``delta`` (value −
        reference, in that unit), ``tolerance`` and the database value's source,
        method (``db_method``) and commit.
    """

    reference: str
    commit: Commit
    table: pd.DataFrame
    missing_fails: bool = True

    @property
    def n_failed(self) -> int:
        """Comparisons that failed (and missing values when they count)."""
        bad = self.table["status"] == "FAIL"
        if self.missing_fails:
            bad |= self.table["status"] == "missing"
        return int(bad.sum())

    @property
    def n_compared(self) -> int:
        """Comparisons actually made (pass or FAIL)."""
        return int(self.table["status"].isin(["pass", "FAIL"]).sum())

    @property
    def passed(self) -> bool:
        """True when something was compared and nothing failed."""
        return self.n_failed == 0 and self.n_compared > 0

    def raise_if_failed(self) -> None:
        """Raise :class:`~aerodb.errors.RegressionFailure` listing what failed."""
        if self.passed:
            return
        if self.n_failed == 0:
            raise RegressionFailure(
                f"nothing to compare: no database value matches the reference values of "
                f"{self.reference} "
                f"(as of {self.commit.short}); check [regress] match/select and the names used"
            )
        bad = self.table[
            self.table["status"].isin(["FAIL", "missing"] if self.missing_fails else ["FAIL"])
        ]
        lines = [
            f"{r.coefficient} {r.model}/{r.variant} M {r.mach:g}"
            + (f" test {r.test_number}" if r.test_number else "")
            + (
                f": {r.value:.6g} vs {r.reference:.6g} (|Δ| {abs(r.delta):.3g} > {r.tolerance:.3g})"
                if r.status == "FAIL"
                else ": no database value"
            )
            for r in bad.itertuples()
        ]
        raise RegressionFailure(
            f"{self.n_failed} of {len(self.table)} comparisons against {self.reference} failed "
            f"(as of {self.commit.short}): " + "; ".join(lines[:20])
        )


def _moment_ref_text(label: str | None, x: float | None, datum: str | None) -> str:
    if not label:
        return ""
    return label if x is None else f"{label} ({x:g} m from {datum})"


def _spec_error(ref: ReferenceTable, msg: str) -> ConfigError:
    return ConfigError(f"{ref.path}: [regress] {msg}")


def _tolerance(
    ref: ReferenceTable, rec: CoefficientRecord, check: Mapping[str, Any]
) -> tuple[float, float]:
    table = ref.regress.get("tolerance", {})
    if not isinstance(table, Mapping):
        raise _spec_error(
            ref, "tolerance must be a table of coefficient = { abs = ..., rel = ... }"
        )
    specific = default = None
    for name, tol in table.items():
        if name == "default":
            default = tol
        elif voc.canonical_coefficient(name, "regress.tolerance").name == rec.coefficient:
            specific = tol
    base = specific if specific is not None else (default or {})
    if not isinstance(base, Mapping):
        raise _spec_error(
            ref, f"tolerance of {rec.coefficient} must be a table {{ abs = ..., rel = ... }}"
        )
    merged = {**base, **{k: v for k, v in check.items() if k in ("abs", "rel")}}
    if not merged:
        raise _spec_error(
            ref, f"no tolerance for {rec.coefficient} ({rec.origin}); add it to [regress.tolerance]"
        )
    unknown = set(merged) - {"abs", "rel"}
    if unknown:
        raise _spec_error(ref, f"unknown tolerance key(s) {sorted(unknown)}; use abs and rel")
    try:
        atol, rtol = float(merged.get("abs", 0.0)), float(merged.get("rel", 0.0))
    except (TypeError, ValueError):
        raise _spec_error(ref, f"tolerance of {rec.coefficient} must be numbers") from None
    if atol < 0 or rtol < 0 or not (math.isfinite(atol) and math.isfinite(rtol)):
        raise _spec_error(ref, f"tolerance of {rec.coefficient} must be finite and non-negative")
    return atol, rtol


def _select(ref: ReferenceTable, raw: Any, where: str) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise _spec_error(ref, f"{where} select must be a table")
    unknown = set(raw) - _SELECTABLE
    if unknown:
        raise _spec_error(
            ref,
            f"{where} select: unknown filter(s) {sorted(unknown)}; accepted {sorted(_SELECTABLE)}",
        )
    return dict(raw)


def _candidates(
    df: pd.DataFrame,
    rec: CoefficientRecord,
    match: list[str],
    sel: Mapping[str, Any],
    mach_tol: float,
    alpha_tol: float,
) -> pd.DataFrame:
    m = np.ones(len(df), dtype=bool)
    ref_vals = {
        "coefficient": rec.coefficient,
        "model": rec.configuration.model,
        "variant": rec.configuration.variant,
        "test_number": rec.source.test_number,
        "method": rec.method,
        "source_kind": rec.source.kind,
        "program": rec.source.program,
        "facility": rec.source.facility,
    }
    for f in match:
        if f in ref_vals:
            m &= (df[f] == ref_vals[f]).to_numpy()
        elif f == "mach":
            m &= np.abs(df["mach"].to_numpy() - rec.condition.mach) <= mach_tol
        elif f == "alpha":
            a = df["alpha_rad"].to_numpy()
            if rec.condition.alpha_rad is None:
                m &= np.isnan(a)
            else:
                m &= np.abs(a - rec.condition.alpha_rad) <= alpha_tol
        elif f in ("moment_ref", "moment_ref_label"):
            m &= (
                (df["moment_ref"] == rec.moment_ref).to_numpy()
                if rec.moment_ref
                else df["moment_ref"].isna().to_numpy()
            )
            if f == "moment_ref_label":
                continue
            x = df["moment_ref_x_m"].to_numpy()
            if rec.moment_ref_x_m is None:
                m &= np.isnan(x)
            else:
                m &= (np.abs(x - rec.moment_ref_x_m) <= 1e-9) & (
                    df["moment_ref_datum"] == rec.moment_ref_datum
                ).to_numpy()
    col = {"configuration": "model", "source_kind": "source_kind"}
    for k, v in sel.items():
        name = col.get(k, k)
        values = v if isinstance(v, list) else [v]
        if k == "source_kind":
            values = [voc.canonical_source_kind(x) for x in values]
        elif k == "method":
            values = [voc.canonical_method(x) for x in values]
        elif k == "test_number":
            values = expand_test_numbers(values)
        m &= df[name].isin(values).to_numpy()
    s = rec.source
    own = (
        (df["source_kind"] == s.kind)
        & (df["program"] == s.program)
        & (df["facility"] == s.facility)
        & (df["test_number"] == s.test_number)
        & (df["citation"] == s.citation)
    )
    return df[m & ~own.to_numpy()]


def regress(
    db: Database | str,
    reference: ReferenceTable | str | Path,
    *,
    as_of: Any = None,
    **filters: Any,
) -> RegressionReport:
    """Compare the database (as of ``as_of``, default HEAD) with a reference table.

    ``filters`` (``method``, ``moment_ref``, ``test_number``, or any other
    ``select`` name) narrow the database values compared, on top of the table's
    ``[regress.select]``.

    Raises
    ------
    ConfigError
        A ``[regress]`` section that is missing a tolerance or holds an
        unknown key, or an unknown filter.
    """
    ref = reference if isinstance(reference, ReferenceTable) else read_toml(reference)
    spec = ref.regress
    unknown = set(spec) - {
        "match",
        "mach_tol",
        "alpha_tol_deg",
        "missing",
        "select",
        "tolerance",
        "description",
    }
    if unknown:
        raise _spec_error(ref, f"unknown key(s) {sorted(unknown)}")
    match = list(spec.get("match", DEFAULT_MATCH))
    bad = set(match) - _MATCHABLE
    if bad:
        raise _spec_error(
            ref, f"match: unknown field(s) {sorted(bad)}; accepted {sorted(_MATCHABLE)}"
        )
    missing = spec.get("missing", "fail")
    if missing not in ("fail", "skip"):
        raise _spec_error(ref, f'missing must be "fail" or "skip", not {missing!r}')
    mach_tol = float(spec.get("mach_tol", 1e-6))
    alpha_tol = math.radians(float(spec.get("alpha_tol_deg", 1e-6)))
    select = _select(ref, spec.get("select"), "[regress]")
    given = {k: v for k, v in filters.items() if v not in (None, (), [])}
    bad = set(given) - _SELECTABLE
    if bad:
        raise ConfigError(
            f"regress: unknown filter(s) {sorted(bad)}; accepted {sorted(_SELECTABLE)}"
        )
    select.update(given)
    database = db if isinstance(db, Database) else open_db(str(db))
    try:
        commit = database.resolve("HEAD" if as_of is None else as_of)
        # fetch only what can match: the reference's coefficients (and models), the global select
        narrow: dict[str, Any] = {"coefficient": sorted({r.coefficient for r in ref.records})}
        if "model" in match:
            narrow["configuration"] = sorted({r.configuration.model for r in ref.records})
        narrow.update(select)
        df = query(database, as_of=commit, **narrow)
    finally:
        if database is not db:
            database.close()
    rows = []
    for rec, check in zip(ref.records, ref.checks, strict=True):
        base = {
            "coefficient": rec.coefficient,
            "model": rec.configuration.model,
            "variant": rec.configuration.variant,
            "mach": rec.condition.mach,
            "test_number": rec.source.test_number,
            "method": rec.method,
            "moment_ref": _moment_ref_text(
                rec.moment_ref, rec.moment_ref_x_m, rec.moment_ref_datum
            ),
            "reference": rec.value,
            "unit": rec.unit,
            "value": np.nan,
            "delta": np.nan,
            "tolerance": np.nan,
            "db_source": "",
            "db_method": "",
            "db_commit": "",
            "note": str(check.get("note", "")),
        }
        unknown = set(check) - {"abs", "rel", "skip", "note", "select"}
        if unknown:
            raise _spec_error(ref, f"{rec.origin}: unknown regress key(s) {sorted(unknown)}")
        if check.get("skip"):
            rows.append({**base, "status": "skipped"})
            continue
        atol, rtol = _tolerance(ref, rec, check)
        tol = atol + rtol * abs(rec.value)
        sel = {**select, **_select(ref, check.get("select"), rec.origin)}
        cands = _candidates(df, rec, match, sel, mach_tol, alpha_tol)
        if cands.empty:
            rows.append({**base, "status": "missing", "tolerance": tol})
            continue
        to_ref_unit = 1.0 / voc.si_factor(rec.unit, rec.normalisation)
        for c in cands.itertuples():
            value = c.value_si * to_ref_unit
            delta = value - rec.value
            rows.append(
                {
                    **base,
                    "status": "pass" if abs(delta) <= tol else "FAIL",
                    "value": value,
                    "delta": delta,
                    "tolerance": tol,
                    "db_source": " ".join(
                        x for x in (c.source_kind, c.program, c.test_number) if x
                    ),
                    "db_method": c.method,
                    "db_commit": c.commit[:12],
                }
            )
    cols = [
        "status",
        "coefficient",
        "model",
        "variant",
        "mach",
        "test_number",
        "method",
        "moment_ref",
        "reference",
        "value",
        "unit",
        "delta",
        "tolerance",
        "db_source",
        "db_method",
        "db_commit",
        "note",
    ]
    return RegressionReport(
        ref.path, commit, pd.DataFrame(rows, columns=cols), missing_fails=missing == "fail"
    )
