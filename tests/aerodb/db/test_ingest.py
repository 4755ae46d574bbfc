"""Ingest: upsert semantics, idempotence, conflicts, retraction, names stored literally."""

from __future__ import annotations

from dataclasses import replace

import pytest

from aerodb.db import Configuration, Source, ingest_records, retract_records
from aerodb.db.query import query
from aerodb.errors import IngestError


def test_ingest_adds_changes_and_leaves_the_rest(db, record):
    r1 = ingest_records(db, [record("CNα", 7.0), record("CX0", 0.5)], message="first", author="me")
    assert (r1.n_added, r1.n_changed, r1.n_unchanged, r1.created) == (2, 0, 0, True)
    r2 = ingest_records(db, [record("CNα", 7.1), record("Cmα", -4.5)], message="second")
    assert (r2.n_added, r2.n_changed, r2.n_unchanged) == (1, 1, 0)
    df = query(db)
    assert dict(zip(df["coefficient"], df["value"], strict=True)) == {
        "CNα": 7.1,
        "CX0": 0.5,
        "Cmα": -4.5,
    }
    assert r2.commit is not None and r2.head == r2.commit and r2.commit.parent_id == r1.commit.id


def test_same_inputs_twice_add_nothing_and_make_no_commit(db, record, provenance):
    recs = [record("CNα", 7.0, provenance=provenance), record("Cmq+Cmα̇", -37.1, test_number="#2")]
    first = ingest_records(db, recs, message="first")
    again = ingest_records(db, list(reversed(recs)), message="again")
    assert not again.created and again.commit is None
    assert (again.n_added, again.n_changed, again.n_unchanged) == (0, 0, 2)
    assert again.head == first.commit
    assert len(db.log()) == 1
    # identical duplicates inside one ingest are merged, not a conflict
    dup = ingest_records(db, recs + recs, message="dup")
    assert (dup.n_records, dup.created) == (2, False)


def test_any_payload_field_is_a_change(db, record):
    ingest_records(db, [record("CNα", 7.0)], message="first")
    for change in (
        {"uncertainty": 0.1, "uncertainty_kind": "sigma"},
        # a transcribed value's default method is as_published (another value): say it
        {"grade": "printed", "method": "unknown"},
        {"note": "re-run"},
        {"rating": "B"},
        {"unit": "1/deg"},
    ):
        res = ingest_records(db, [record("CNα", 7.0, **change)], message=f"change {change}")
        assert res.n_changed == 1, change
    assert len(query(db)) == 1  # still one value, now in its sixth version


def test_conflicting_values_for_one_key_are_an_error(db, record):
    a = record("Cmα", -4.52, test_number="#1", origin="table2.toml, line 40")
    b = record("Cmα", -4.50, test_number="#1", origin="mine.csv, line 3")
    c = record("Cmα", -4.55, test_number="#2")  # another test: another key
    with pytest.raises(
        IngestError,
        match=r"1 conflicting value.*Cmα of DREV-ISL/reference at M 2 \(cfd test #1, about cg, unknown\): "
        r"table2.toml, line 40 gives value=-4.52 but mine.csv, line 3 gives value=-4.5",
    ):
        ingest_records(db, [a, c, b], message="conflict")
    assert db.head() is None  # nothing was written


def test_message_is_required_and_records_are_checked(db, record):
    with pytest.raises(IngestError, match="needs a message"):
        ingest_records(db, [record()], message=" ")
    with pytest.raises(IngestError, match="record 1: expected a CoefficientRecord, got dict"):
        ingest_records(db, [record(), {"coefficient": "CNα"}], message="m")


def test_retract_removes_values_in_a_new_commit(db, record):
    c1 = ingest_records(db, [record("CNα", 7.0), record("CX0", 0.5)], message="first").commit
    res = retract_records(
        db, [record("CX0", 123.0)], message="CX0 was wrong"
    )  # only the key matters
    assert (res.n_removed, res.commit.kind) == (1, "retract")
    assert list(query(db)["coefficient"]) == ["CNα"]
    assert sorted(query(db, as_of=c1.id)["coefficient"]) == ["CNα", "CX0"]
    again = retract_records(db, [record("CX0", 0.5)], message="again")
    assert not again.created and again.n_unchanged == 1


def test_names_containing_sql_are_stored_literally(db, record):
    evil = "DREV'); DROP TABLE commits; --"
    quote = 'model "quoted" ? %s %(x)s'
    recs = [
        record("CNα", 7.0, configuration=Configuration(evil, "cavity'; DELETE FROM tags; --")),
        record(
            "CNα",
            7.1,
            configuration=Configuration(quote),
            source=Source("cfd", program="Robert'); --"),
        ),
    ]
    ingest_records(db, recs, message="'; DROP TABLE coefficient_values; --", author="x' OR '1'='1")
    df = query(db, configuration=evil)
    assert list(df["variant"]) == ["cavity'; DELETE FROM tags; --"] and list(df["value"]) == [7.0]
    assert list(query(db, configuration=quote, program="Robert'); --")["value"]) == [7.1]
    assert db.head().message == "'; DROP TABLE coefficient_values; --"
    assert db.head().author == "x' OR '1'='1"
    db.tag("t';--", message="%s ? '); --")
    assert db.resolve("t';--") == db.head()
    db.verify()


def test_progress_reports_the_values_written(db, record):
    calls = []
    recs = [record("CNα", 7.0, mach=1.0 + i / 1000) for i in range(5001)]
    ingest_records(
        db, recs, message="many", progress=lambda done, total: calls.append((done, total))
    )
    assert calls == [(5000, 5001), (5001, 5001)]  # value versions are written 5000 at a time
    calls.clear()
    ingest_records(db, [replace(r, value=7.5) for r in recs[:600]],
                   message="change 600", progress=lambda d, t: calls.append((d, t)))  # fmt: skip
    assert calls == [(600, 1200), (1100, 1200), (1200, 1200)]  # 600 added, then 600 closed
