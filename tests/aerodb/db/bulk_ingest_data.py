"""A fixed history whose commit ids were recorded by the ingest code before the bulk path.

The commit ids are part of the history (each one is a digest of its parent and its
changes), so a faster ingest must give the same ids for the same records.
:func:`make_history` writes a history of six commits (ingests, a change, a retraction,
a revert, and an idempotent re-ingest that makes none) with a fixed clock and author;
``bulk_ingest_ids.json`` beside this file holds what the code at commit 24d7810 (before
the bulk ingest) made of it: the commit ids, their counts and the content digest of
every dimension row and value version.  Regenerate it only if the history's rules
change on purpose::

    python -m tests.aerodb.db.bulk_ingest_data --write
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from aerodb.db.ingest import ingest_records, retract_records
from aerodb.db.records import (
    CoefficientRecord,
    Condition,
    Configuration,
    InputFile,
    Provenance,
    Source,
)
from aerodb.db.store import Database, open_db

FIXTURE = Path(__file__).with_name("bulk_ingest_ids.json")
AUTHOR = "bulk-ingest fixture"
T0 = datetime(2026, 5, 9, 12, 0, 0, 123456, tzinfo=UTC)
COEFS = ("CX", "CN", "Cm", "CL", "CD")
AREA, D = math.pi * 0.04**2 / 4, 0.04


@contextmanager
def fixed_clock(monkeypatch: Any) -> Iterator[None]:
    """Make the commit clock tick one second per commit from :data:`T0`."""
    import aerodb.db.commits as commits  # where the commit time is taken

    ticks = iter(range(10_000))

    class Clock(datetime):
        @classmethod
        def now(cls, tz: Any = None) -> datetime:
            return T0 + timedelta(seconds=next(ticks))

    monkeypatch.setattr(commits, "datetime", Clock)
    yield


def bulk_records(version: int, n_cfg: int = 2, n_mach: int = 30, n_alpha: int = 20) -> list:
    """The benchmark's kind of records: n_cfg x 5 coefficients x n_mach x n_alpha values.

    A frozen copy of ``bench/bench_db.py``'s ``make_records``, not an import of it: the
    recorded ids must not move when the benchmark changes.
    """
    src = Source("cfd", program="bench", program_version="1")
    out = []
    for c in range(n_cfg):
        cfg = Configuration(f"M{c:02d}", "reference", 0.105, "base")
        for m in range(n_mach):
            for a in range(n_alpha):
                cond = Condition(0.5 + 0.1 * m, alpha_rad=math.radians(0.25 * a))
                for k, coef in enumerate(COEFS):
                    extra = (
                        {"moment_ref": "cg", "moment_ref_x_m": 0.105, "moment_ref_datum": "base"}
                        if coef == "Cm"
                        else {}
                    )
                    out.append(
                        CoefficientRecord(
                            cfg, cond, src, coef, 0.01 * (k + 1) * a + 0.001 * version, "1",
                            AREA, "computed", ref_length_m=D, **extra,
                        )  # fmt: skip
                    )
    return out


def varied_records(shift: float = 0.0) -> list[CoefficientRecord]:
    """Records using every kind of field: provenance with and without inputs, methods,
    uncertainties, ratings, notes, rate derivatives, angle ranges, awkward floats."""
    prov_a = Provenance(
        "aerodb 0.1.0",
        {"window_s": [0.02, 0.4], "name": "é ✓"},
        (InputFile("runs/a.csv", "ab" * 32), InputFile("runs/b.csv", "cd" * 32)),
    )
    prov_b = Provenance("cfd_postproc 1.2", {"k": 1})
    lit = Source("literature", citation="Smith 1999, Table 4", facility="BRL range")
    tunnel = Source("wind_tunnel", program="miro", facility="MiRo rig", test_number="#2")
    pooled = Source("wind_tunnel", program="miro", facility="MiRo rig", test_number="pooled{#2,#3}")
    cav = Configuration("DREV-ISL", "cavity", 0.105, "base", geometry="base cavity 8 mm")
    ref = Configuration("DREV-ISL", "reference")
    out = []
    for i, mach in enumerate((0.3, 1.0 / 3.0, 2.0, 2.5000000000000004)):
        rng = Condition(
            mach, reynolds=1.2e6, p_pa=101325.0, t_k=288.15, alpha_min_rad=-0.0,
            alpha_max_rad=math.radians(4.0), roll_rad=0.1 + 0.2,
        )  # fmt: skip
        out += [
            CoefficientRecord(
                cav, rng, tunnel, "Cmα", -4.3 + i * 1e-3 + shift, "1/rad", AREA, "computed",
                ref_length_m=D, moment_ref="cg", moment_ref_x_m=0.105, moment_ref_datum="base",
                uncertainty=0.05, uncertainty_kind="sigma", ci95_low=-4.4, ci95_high=-4.2,
                provenance=prov_a, method="planar_fit", note=f"run {i} ✓",
            ),
            CoefficientRecord(
                cav, rng, pooled, "Cmq+Cmα̇", -120.0 - i + shift, "1/rad", AREA, "computed",
                ref_length_m=D, moment_ref="cg", moment_ref_x_m=0.105, moment_ref_datum="base",
                normalisation="qd/2V", uncertainty=3.0, uncertainty_kind="ci95",
                provenance=prov_a, method="pooled_mean",
            ),
            CoefficientRecord(
                ref, Condition(mach, p0_pa=4.1e5, t0_k=298.0), lit, "CD0", 0.3 + 1e-300 + shift,
                "1", AREA, "printed", rating="A-", note="read off Fig. 7",
            ),
            CoefficientRecord(
                ref, Condition(mach, alpha_rad=math.radians(2.0)), Source("cfd", program="fluent"),
                "CNα", 12.0 + i / 7.0 + shift, "1/deg", AREA, "computed", ref_length_m=D,
                provenance=prov_b, method="surface_integration",
            ),
        ]  # fmt: skip
    return out


def _content(db: Database) -> dict[str, str]:
    """A digest of each table's rows (vid left out: it is a row number, not content)."""
    out = {}
    for table, order in (
        ("configurations", "id"),
        ("conditions", "id"),
        ("sources", "id"),
        ("provenance", "id"),
        ("provenance_inputs", "provenance_id, position"),
    ):
        rows = db.execute(f"SELECT * FROM {table} ORDER BY {order}").fetchall()
        out[table] = hashlib.sha256(repr([tuple(r) for r in rows]).encode()).hexdigest()
    rows = db.execute(
        "SELECT key_digest, payload_digest, added_seq, removed_seq FROM coefficient_values "
        "ORDER BY added_seq, key_digest"
    ).fetchall()
    out["coefficient_values"] = hashlib.sha256(repr([tuple(r) for r in rows]).encode()).hexdigest()
    out["n_values"] = str(len(rows))
    return out


def make_history(url: str) -> dict[str, Any]:
    """Write the fixed history into an empty database at ``url``; return what it holds.

    The caller fixes the clock (:func:`fixed_clock`).
    """
    made = []
    with open_db(url, create=True) as db:
        steps = [
            ("ingest", bulk_records(1) + varied_records(), "first"),
            ("ingest", bulk_records(2)[:3500] + varied_records(0.5), "changed"),
            ("retract", bulk_records(2)[1000:1600], "retracted"),
            ("revert", None, "reverted"),
            ("ingest", bulk_records(3, n_cfg=1, n_mach=60), "more"),
            ("ingest", bulk_records(3, n_cfg=1, n_mach=60), "again"),  # no commit
        ]
        for kind, recs, message in steps:
            if kind == "ingest":
                commit = ingest_records(db, recs, message=message, author=AUTHOR).commit
            elif kind == "retract":
                commit = retract_records(db, recs, message=message, author=AUTHOR).commit
            else:
                commit = db.revert("HEAD", message, author=AUTHOR)
            made.append(None if commit is None else commit.as_dict())
        db.verify()
        return {"commits": made, "content": _content(db)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--write", action="store_true", help=f"write {FIXTURE.name}")
    args = ap.parse_args()

    class _Patch:  # the monkeypatch interface fixed_clock needs, outside pytest
        def setattr(self, obj: Any, name: str, value: Any) -> None:
            setattr(obj, name, value)

    with tempfile.TemporaryDirectory() as tmp, fixed_clock(_Patch()):
        got = make_history(str(Path(tmp) / "fixture.sqlite"))
    text = json.dumps(got, indent=1, sort_keys=True) + "\n"
    if args.write:
        FIXTURE.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
