"""Ingest: records in, at most one commit out.

:func:`ingest_records` is the one way values enter the database; the readers of
:mod:`aerodb.db.io` and the adapters (identification results, CFD sweeps) all
produce :class:`~aerodb.db.records.CoefficientRecord` lists for it.

Semantics
---------
* **Upsert, never delete**: a record whose key is new is *added*; one whose
  key exists with another payload *changes* it (the old version is closed, a new
  one added); one identical to the stored version is *unchanged*.  Values not in
  the input are left alone (use :func:`retract_records` to remove values).
* **Idempotent**: when nothing is added or changed, no commit is made and the
  result says so (``created`` is False).  Ingesting the same files twice, or an
  export of the database back into it, adds nothing.
* **Conflicts**: two records with the same key but different payloads in one
  ingest are an :class:`~aerodb.errors.IngestError` naming both (and where they
  came from); identical duplicates are merged.
* **Atomic**: everything is written in one transaction (see :mod:`aerodb.db.store`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from aerodb.db.records import (
    KEY_COLUMNS,
    PAYLOAD_COLUMNS,
    CoefficientRecord,
    condition_id,
    configuration_id,
    digest,
    key_digest,
    provenance_id,
    source_id,
)
from aerodb.db.store import DIMENSION_COLUMNS, Commit, Database, open_db
from aerodb.errors import IngestError

__all__ = ["IngestResult", "ingest_records", "retract_records", "stage"]

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class IngestResult:
    """What an ingest did.

    Attributes
    ----------
    commit : Commit or None
        The new commit, ``None`` when nothing changed.
    head : Commit or None
        The head after the ingest.
    n_records : int
        Distinct records given (identical duplicates counted once).
    n_added, n_changed, n_unchanged : int
        New keys, keys with a new payload, records already stored as given.
    n_removed : int
        Values retracted (:func:`retract_records` only).
    """

    commit: Commit | None
    head: Commit | None
    n_records: int
    n_added: int
    n_changed: int
    n_unchanged: int
    n_removed: int = 0

    @property
    def created(self) -> bool:
        """True when a commit was made."""
        return self.commit is not None

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON output)."""
        return {
            "commit": None if self.commit is None else self.commit.as_dict(),
            "head": None if self.head is None else self.head.id,
            "n_records": self.n_records,
            "n_added": self.n_added,
            "n_changed": self.n_changed,
            "n_unchanged": self.n_unchanged,
            "n_removed": self.n_removed,
        }


@dataclass
class _Staged:
    rows: dict[str, dict[str, Any]]  # key -> stored row
    origins: dict[str, str]
    dims: dict[str, dict[Any, tuple[Any, ...]]]


def _label(row: dict[str, Any], rec: CoefficientRecord) -> str:
    s = rec.source
    test = f" test {s.test_number}" if s.test_number else ""
    ref = f", about {rec.moment_ref}" if rec.moment_ref else ""
    return (
        f"{rec.coefficient} of {rec.configuration.model}/{rec.configuration.variant} at "
        f"M {rec.condition.mach:g} ({s.kind}{test}{ref}, {rec.method})"
    )


def stage(records: Iterable[CoefficientRecord]) -> _Staged:
    """Turn records into stored rows and dimension rows; detect conflicts.

    Raises
    ------
    IngestError
        For an object that is not a record, or two records with one key and
        different payloads.
    """
    cfg_ids: dict[Any, str] = {}
    cond_ids: dict[Any, str] = {}
    src_ids: dict[Any, str] = {}
    prov_ids: dict[Any, str | None] = {}
    dims: dict[str, dict[Any, tuple[Any, ...]]] = {t: {} for t in DIMENSION_COLUMNS}
    rows: dict[str, dict[str, Any]] = {}
    origins: dict[str, str] = {}
    conflicts: list[str] = []
    for i, rec in enumerate(records):
        if not isinstance(rec, CoefficientRecord):
            raise IngestError(f"record {i}: expected a CoefficientRecord, got {type(rec).__name__}")
        cfg, cond, src, prov = rec.configuration, rec.condition, rec.source, rec.provenance
        for obj, ids, table, make_id in (
            (cfg, cfg_ids, "configurations", configuration_id),
            (cond, cond_ids, "conditions", condition_id),
            (src, src_ids, "sources", source_id),
        ):
            if obj not in ids:
                ids[obj] = oid = make_id(obj)
                dims[table][oid] = (oid, *(getattr(obj, c) for c in DIMENSION_COLUMNS[table][1:]))
        if prov not in prov_ids:
            prov_ids[prov] = pid = provenance_id(prov)
            if prov is not None and pid is not None:
                dims["provenance"][pid] = (pid, prov.software, prov.parameters)
                for pos, f in enumerate(prov.inputs):
                    dims["provenance_inputs"][(pid, pos)] = (pid, pos, f.path, f.sha256)
        key_values = (
            cfg_ids[cfg],
            cond_ids[cond],
            src_ids[src],
            rec.coefficient,
            rec.moment_ref,
            rec.moment_ref_x_m,
            rec.moment_ref_datum,
            rec.method,
        )  # KEY_COLUMNS
        payload_values = (*(getattr(rec, c) for c in PAYLOAD_COLUMNS[:-1]), prov_ids[prov])
        row = dict(zip(KEY_COLUMNS, key_values, strict=True))
        row.update(zip(PAYLOAD_COLUMNS, payload_values, strict=True))
        # the digests of record_key/record_payload, taken straight from the tuples
        key = row["key_digest"] = key_digest(key_values)
        row["payload_digest"] = digest("payload", *payload_values)
        where = rec.origin or f"record {i}"
        old = rows.get(key)
        if old is None:
            rows[key] = row
            origins[key] = where
        elif old["payload_digest"] != row["payload_digest"]:
            differ = [c for c in PAYLOAD_COLUMNS if old[c] != row[c]]
            conflicts.append(
                f"{_label(row, rec)}: {origins[key]} gives "
                + ", ".join(f"{c}={old[c]!r}" for c in differ)
                + f" but {where} gives "
                + ", ".join(f"{c}={row[c]!r}" for c in differ)
            )
    if conflicts:
        raise IngestError(
            f"{len(conflicts)} conflicting value(s) for the same key in one ingest: "
            + "; ".join(conflicts[:10])
            + ("; ..." if len(conflicts) > 10 else "")
            + ". Keep one of each, or make them differ in source/test number or condition."
        )
    return _Staged(rows, origins, dims)


def _with_db(db: Database | str, func: Callable[[Database], IngestResult]) -> IngestResult:
    if isinstance(db, Database):
        return func(db)
    with open_db(str(db)) as opened:
        return func(opened)


def ingest_records(
    db: Database | str,
    records: Iterable[CoefficientRecord],
    *,
    message: str,
    author: str | None = None,
    progress: Progress | None = None,
) -> IngestResult:
    """Add or update values in one commit (see the module docstring).

    Parameters
    ----------
    db : Database or str
        An open database or its URL.
    records : iterable of CoefficientRecord
        The values; e.g. from :func:`aerodb.db.io.read_records`.
    message : str
        The commit message (required).
    author : str, optional
        Default ``$AERODB_AUTHOR`` or the login name.
    progress : callable, optional
        ``progress(done, total)`` while value versions are written.

    Returns
    -------
    IngestResult

    Raises
    ------
    IngestError
        Conflicting records, a missing message.
    ConcurrentWriteError
        When another writer held the lock past the timeout; retry.
    """
    if not isinstance(message, str) or not message.strip():
        raise IngestError("a commit needs a message (-m MESSAGE)")
    staged = stage(records)

    def run(database: Database) -> IngestResult:
        added = changed = 0
        with database.write(progress) as tx:
            current = tx.current(staged.rows)
            needed: set[Any] = set()
            for key, row in staged.rows.items():
                have = current.get(key)
                if have is not None and have[1] == row["payload_digest"]:
                    continue
                if have is None:
                    added += 1
                else:
                    changed += 1
                    tx.close(have[0], key, have[1])
                tx.insert(row)
                needed.update(
                    row[c]
                    for c in ("configuration_id", "condition_id", "source_id", "provenance_id")
                )
            for table, dim_rows in staged.dims.items():
                for dim_key, dim in dim_rows.items():
                    if (dim_key[0] if table == "provenance_inputs" else dim_key) in needed:
                        tx.add_dimension(table, dim)
            commit = tx.finish(message, author, kind="ingest")
            head = commit or tx.head
        n = len(staged.rows)
        return IngestResult(commit, head, n, added, changed, n - added - changed)

    return _with_db(db, run)


def retract_records(
    db: Database | str,
    records: Iterable[CoefficientRecord],
    *,
    message: str,
    author: str | None = None,
) -> IngestResult:
    """Remove the values with the keys of ``records`` (a new commit; history keeps them).

    Only the key of each record matters (configuration, condition, source,
    coefficient, moment reference, method); keys not stored are counted as unchanged.
    """
    if not isinstance(message, str) or not message.strip():
        raise IngestError("a commit needs a message (-m MESSAGE)")
    staged = stage(records)

    def run(database: Database) -> IngestResult:
        with database.write() as tx:
            current = tx.current(staged.rows)
            for key, (vid, payload) in current.items():
                tx.close(vid, key, payload)
            commit = tx.finish(message, author, kind="retract")
            head = commit or tx.head
        n = len(staged.rows)
        return IngestResult(commit, head, n, 0, 0, n - len(current), len(current))

    return _with_db(db, run)
