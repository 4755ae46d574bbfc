"""Schema v2 → v3: a database written before methods were part of the key is carried over.

The old database is made with the v2 DDL from git history and the v2 way of
writing (:mod:`.legacy`), holding what ``aerodb run`` stored then: the sweep
adapter's CFD values and the MiRo tests with a ``pooled`` value, labelled
SYNTHETIC in their facility but of kind ``wind_tunnel``.  The legacy records are
today's adapter output with the three things v2 did not know taken away
(method, synthetic kind, the set of tests), so after ``aerodb init`` the
database must equal what today's ``aerodb run`` would store: re-ingesting
today's records changes nothing.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from aerodb.db.carry_over import MESSAGE
from aerodb.db.ingest import ingest_records
from aerodb.db.io import records_from_identify, records_from_sweep
from aerodb.db.query import query
from aerodb.db.records import Configuration, Provenance
from aerodb.db.store import open_db
from aerodb.errors import SchemaError

from .identity_data import SYNTHETIC_FACILITY, X_CG, identify_document, sweep_document
from .legacy.writer import legacy_database, legacy_ingest

MIRO = {"configuration": Configuration("DREV-ISL", "cavity", X_CG, "base"),
        "moment_ref_x_m": X_CG, "moment_ref_datum": "base", "facility": SYNTHETIC_FACILITY}


def _as_v2_wrote_it(rec):
    """The record as v2 stored it: kind wind_tunnel, test number "pooled"/"joint"."""
    s = rec.source
    test = s.test_number.split("{", 1)[0] if "{" in s.test_number else s.test_number
    kind = "wind_tunnel" if s.kind == "synthetic" else s.kind
    return replace(rec, source=replace(s, kind=kind, test_number=test))


@pytest.fixture
def today(record):
    """Today's records of the study, a transcribed value and one whose method cannot be told."""
    recs = records_from_sweep(sweep_document(2.0))
    recs += records_from_identify(identify_document(), **MIRO)
    printed = record("Cmα", -4.52, kind="wind_tunnel", test_number="#1", grade="printed",
                     source=None)
    mystery = record("CX0", 0.31, provenance=Provenance("a spreadsheet", {"by": "hand"}))
    return recs, printed, mystery


def test_a_v2_database_is_carried_over(db_url, today, record):
    recs, printed, mystery = today
    legacy = [_as_v2_wrote_it(r) for r in recs] + [printed, mystery]
    dialect, conn = legacy_database(db_url, version=2)
    try:
        first = legacy_ingest(dialect, conn, legacy, message="aerodb run at v2")
        # a second commit: a changed value, so the history has an old version
        changed = [replace(legacy[0], value=legacy[0].value + 0.01)]
        legacy_ingest(dialect, conn, changed, message="rerun at v2")
        dialect.execute(conn, "INSERT INTO tags (name, commit_id, created_at, author, message) "
                        "VALUES (?, ?, ?, ?, ?)", ("at-v2", first, "2026-01-01", "x", ""))
    finally:
        conn.close()
    old_rows = len(legacy)
    with pytest.raises(
        SchemaError, match="has schema v2; this aerodb needs v4: run `aerodb init`"
    ):
        open_db(db_url)

    with open_db(db_url, create=True) as db:  # `aerodb init`
        assert db.schema_version == 4  # v2 -> v3 (methods) -> v4 (the view)
        assert db.verify() == 3  # every digest and commit id still checks
        head = db.head()
        assert (head.kind, head.message, head.author) == ("migrate", MESSAGE, "aerodb init")
        # every value is re-keyed but the mystery one, whose method stays unknown
        assert head.n_added == head.n_removed == old_rows - 1
        now = query(db)
        assert len(now) == old_rows
        # values preserved: today's value (the first record carries the v2 rerun)
        def ident(variant, coef, test, ref, method, alpha):
            return (variant, coef, test, ref, method, None if alpha != alpha else alpha)

        want = {ident(r.configuration.variant, r.coefficient, r.source.test_number, r.moment_ref,
                      r.method, r.condition.alpha_rad): r.value for r in recs}
        want[next(iter(want))] += 0.01
        assert len(want) == len(recs)
        got = {ident(r.variant, r.coefficient, r.test_number, r.moment_ref, r.method,
                     r.alpha_rad): r.value
               for r in now.itertuples() if r.model == "DREV-ISL" and r.grade == "computed"
               and r.software != "a spreadsheet"}
        assert got == want
        by_test = now.set_index("test_number")
        assert by_test.loc["pooled{#1,#2,#3}", "method"].tolist() == ["pooled_mean"] * 2
        assert by_test.loc["joint{#1,#2,#3}", "method"].tolist() == ["joint_fit"] * 2
        miro = now[now["facility"] == SYNTHETIC_FACILITY]
        assert set(miro["source_kind"]) == {"synthetic"} and len(miro) == 10
        assert set(now[now["grade"] == "printed"]["method"]) == {"as_published"}
        assert now[now["software"] == "a spreadsheet"]["method"].tolist() == ["unknown"]
        cfd = now[now["source_kind"] == "cfd"]
        profile = cfd["program"].str.endswith("+ profile method")
        assert set(cfd[profile]["method"]) == {"profile_method"}
        assert set(cfd[~profile & (cfd["software"] != "a spreadsheet")]["method"]) == {
            "surface_integration"}
        # history as committed: at the v2 tag no value had a method
        then = query(db, as_of="at-v2")
        assert len(then) == old_rows and set(then["method"]) == {"unknown"}
        assert "pooled" in set(then["test_number"])
        assert sorted(then["value"]) == sorted(r.value for r in legacy)
        # what today's adapters make is what the migration stored
        again = ingest_records(db, [*recs, printed, mystery], message="today")
        assert again.n_added == 0 and again.n_changed == 1  # only the v2 rerun differs
    with open_db(db_url, create=True) as db:  # init again: nothing more to do
        assert db.head().message == "today" and db.verify() == 4


def test_an_unknown_pool_keeps_its_name(db_url, today):
    """A pooled value whose tests are not stored (no files in common) stays "pooled"."""
    recs, _, _ = today
    pooled = [_as_v2_wrote_it(r) for r in recs if r.method == "pooled_mean"]
    bare = [replace(r, provenance=None) for r in pooled]
    dialect, conn = legacy_database(db_url)
    try:
        legacy_ingest(dialect, conn, bare, message="only the pool")
    finally:
        conn.close()
    with open_db(db_url, create=True) as db:
        df = query(db)
        assert set(df["test_number"]) == {"pooled"} and set(df["method"]) == {"pooled_mean"}
        assert db.verify() == 2
