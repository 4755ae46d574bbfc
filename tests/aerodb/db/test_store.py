"""Commits, references (commit, tag, time, HEAD~N), tags, revert, immutability, integrity."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta

import pytest

from aerodb.db import ingest_records
from aerodb.db.query import query
from aerodb.db.store import Commit, Database, open_db
from aerodb.errors import (
    DatabaseError,
    IntegrityCheckError,
    RevertConflictError,
    TagError,
    UnknownRefError,
)


def _values(db: Database, as_of=None) -> dict[tuple[str, str], float]:
    df = query(db, as_of=as_of)
    return {(r.coefficient, r.test_number): r.value for r in df.itertuples()}


@pytest.fixture
def three_commits(db, record):
    """c1: CNα=7.0, Cmα=-4.5; c2: CNα -> 7.1, CX0 added; c3: Cmα -> -4.6."""
    c1 = ingest_records(
        db, [record("CNα", 7.0), record("Cmα", -4.5)], message="one", author="a"
    ).commit
    time.sleep(0.01)
    c2 = ingest_records(
        db, [record("CNα", 7.1), record("CX0", 0.5)], message="two", author="b"
    ).commit
    time.sleep(0.01)
    c3 = ingest_records(db, [record("Cmα", -4.6)], message="three", author="c").commit
    return c1, c2, c3


def test_commits_form_a_linear_chain(db, three_commits):
    c1, c2, c3 = three_commits
    assert [c.seq for c in (c1, c2, c3)] == [1, 2, 3]
    assert c1.parent_id is None and c2.parent_id == c1.id and c3.parent_id == c2.id
    assert [c.message for c in db.log()] == ["three", "two", "one"]
    assert (c2.author, c2.n_added, c2.n_removed) == (
        "b",
        2,
        1,
    )  # CNα changed (close + add), CX0 added
    assert c1.time <= c2.time <= c3.time
    assert len(c1.id) == 40 and len({c1.id, c2.id, c3.id}) == 3


def test_as_of_commit_tag_head_and_time(db, three_commits):
    c1, c2, c3 = three_commits
    first = {("CNα", ""): 7.0, ("Cmα", ""): -4.5}
    second = {("CNα", ""): 7.1, ("Cmα", ""): -4.5, ("CX0", ""): 0.5}
    third = {("CNα", ""): 7.1, ("Cmα", ""): -4.6, ("CX0", ""): 0.5}
    assert _values(db) == third
    assert _values(db, c1.id) == first
    assert _values(db, c1.id[:6]) == first  # unique prefix
    assert _values(db, "HEAD~1") == second
    assert _values(db, "HEAD^^") == first
    db.tag("paper-v1", c2.id, message="published")
    assert _values(db, "paper-v1") == second
    # by time: a commit's own time, a time between commits, a datetime, an offset
    assert _values(db, c2.committed_at) == second
    between = c1.time + (c2.time - c1.time) / 2
    assert _values(db, between) == first
    assert _values(db, between.astimezone(UTC).isoformat()) == first
    cet = (c3.time + timedelta(hours=1)).astimezone().isoformat()  # local offset, converted to UTC
    assert _values(db, cet) == third


def test_unknown_references(db, three_commits):
    c1, _, _ = three_commits
    with pytest.raises(UnknownRefError, match="only 3 commit"):
        db.resolve("HEAD~3")
    with pytest.raises(UnknownRefError, match="no commit at or before"):
        db.resolve((c1.time - timedelta(days=1)).isoformat())
    with pytest.raises(UnknownRefError, match="unknown reference 'no-such-tag'"):
        db.resolve("no-such-tag")
    with pytest.raises(UnknownRefError, match="unknown reference 'ffff0000'"):
        db.resolve("ffff0000")


def test_empty_database(db):
    assert db.head() is None and db.log() == []
    assert query(db).empty
    with pytest.raises(UnknownRefError, match="no commits yet"):
        db.resolve("HEAD")


def test_ambiguous_prefix(db, record):
    c1 = ingest_records(db, [record()], message="one").commit
    # two commits whose ids share 6 leading digits (written directly: INSERT is allowed)
    for seq, cid, parent in (
        (2, "abcdef" + "1" * 34, c1.id),
        (3, "abcdef" + "2" * 34, "abcdef" + "1" * 34),
    ):
        db.execute(
            "INSERT INTO commits (seq, id, parent_id, message, author, committed_at, kind, "
            "reverts_id, "
            "n_added, n_removed) VALUES (?, ?, ?, 'm', 'a', ?, 'ingest', NULL, 0, 0)",
            (seq, cid, parent, c1.committed_at),
        )
    with pytest.raises(
        UnknownRefError, match="abcdef is ambiguous: it starts abcdef111111, abcdef222222"
    ):
        db.resolve("abcdef")
    assert db.resolve("abcdef2").seq == 3
    assert db.resolve("ABCDEF1").seq == 2  # hex is case-insensitive


def test_tags_never_move_and_names_are_checked(db, three_commits):
    c1, c2, _ = three_commits
    tag = db.tag("v1", c1.id, message="first", author="me")
    assert (tag.commit_id, tag.author, tag.message) == (c1.id, "me", "first")
    with pytest.raises(TagError, match="already exists.*never move"):
        db.tag("v1", c2.id)
    assert db.resolve("v1") == c1
    for bad in ("HEAD-release", "beef", "2026-01-01", "with space", "", "a~b"):
        with pytest.raises(TagError):
            db.tag(bad)
    assert [t.name for t in db.tags()] == ["v1"]
    with pytest.raises(UnknownRefError):
        db.tag("v2", "nothing-like-this")


def test_revert_undoes_one_commit_as_a_new_commit(db, three_commits):
    c1, c2, c3 = three_commits
    rev = db.revert(c2.id, "undo two", author="r")
    assert (rev.seq, rev.kind, rev.reverts_id, rev.parent_id) == (4, "revert", c2.id, c3.id)
    # c2's CNα change is undone, its CX0 removed; c3's Cmα change stays
    assert _values(db) == {("CNα", ""): 7.0, ("Cmα", ""): -4.6}
    # history is kept: every earlier state is still readable
    assert _values(db, c2.id) == {("CNα", ""): 7.1, ("Cmα", ""): -4.5, ("CX0", ""): 0.5}
    # reverting the revert restores c2's changes
    db.revert("HEAD", "redo two")
    assert _values(db) == {("CNα", ""): 7.1, ("Cmα", ""): -4.6, ("CX0", ""): 0.5}
    db.verify()


def test_revert_refuses_when_later_commits_changed_the_values(db, three_commits):
    c1, _, c3 = three_commits
    with pytest.raises(
        RevertConflictError,
        match=r"cannot revert .*Cmα of DREV-ISL/reference at M 2\) changed again by commit "
        + c3.short,
    ):
        db.revert(c1.id, "undo one")
    assert db.head() == c3  # nothing was written


def test_revert_of_a_revert_that_was_reverted_conflicts(db, three_commits):
    db.revert("HEAD", "undo three")
    with pytest.raises(RevertConflictError):
        db.revert("HEAD~1", "undo three again")


def test_history_tables_refuse_update_and_delete(db, three_commits):
    db.tag("v1")
    for sql in (
        "DELETE FROM commits",
        "UPDATE commits SET message = 'rewritten'",
        "DELETE FROM coefficient_values",
        "UPDATE coefficient_values SET value = 0",
        "UPDATE coefficient_values SET removed_seq = 3 WHERE removed_seq IS NOT NULL",
        "DELETE FROM tags",
        "DELETE FROM sources",
        "UPDATE configurations SET model = 'x'",
        "DELETE FROM schema_version",
    ):
        with pytest.raises(DatabaseError, match="aerodb: .*"):
            db.execute(sql)
    db.verify()


def test_verify_detects_tampering(db_url, record):
    with open_db(db_url, create=True) as db:
        ingest_records(db, [record("CNα", 7.0), record("Cmα", -4.5)], message="one")
        assert db.verify() == 1
        # a saboteur who drops the guards can rewrite a value; the digests catch it
        if db.dialect.name == "sqlite":
            db.execute("DROP TRIGGER coefficient_values_frozen")
        else:
            db.execute("DROP TRIGGER coefficient_values_frozen ON coefficient_values")
        db.execute("UPDATE coefficient_values SET value = 99.0 WHERE coefficient = ?", ("CNα",))
        with pytest.raises(IntegrityCheckError, match="does not match its digests"):
            db.verify()
        db.verify(deep=False)  # the structural checks alone do not see a rewritten number


def test_clock_stepping_back_keeps_times_monotonic(db, record, monkeypatch):
    c1 = ingest_records(db, [record("CNα", 7.0)], message="one").commit
    import aerodb.db.commits as store  # where the commit time is taken

    class Past(datetime):
        @classmethod
        def now(cls, tz=None):
            return datetime(2001, 1, 1, tzinfo=UTC)

    monkeypatch.setattr(store, "datetime", Past)
    c2 = ingest_records(db, [record("CNα", 7.1)], message="two").commit
    assert c2.committed_at == c1.committed_at
    assert db.resolve(c1.committed_at) == c2  # the last commit at that time


def test_commit_is_a_frozen_value(db, record):
    c = ingest_records(db, [record()], message="m").commit
    assert isinstance(c, Commit) and c.short == c.id[:12]
    with pytest.raises(AttributeError):
        c.message = "x"  # type: ignore[misc]
