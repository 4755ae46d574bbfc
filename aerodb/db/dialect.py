"""The thin layer between the one code path of the store and its two back ends.

Everything that differs between SQLite (stdlib :mod:`sqlite3`) and PostgreSQL
(psycopg 3) lives here, and nothing else does: opening a connection, the
parameter marker, column types, how a writer takes the write lock, bulk
inserts, the integrity check, and how driver errors become the errors of
:mod:`aerodb.errors`.  All SQL of the store is written once with ``?`` markers
and always parameterised; :meth:`Dialect.sql` rewrites the markers for psycopg.

Write locking (one writer at a time, readers never blocked):

* SQLite: ``BEGIN IMMEDIATE`` in WAL mode; a second writer waits up to the busy
  timeout and then gets :class:`~aerodb.errors.ConcurrentWriteError`.
* PostgreSQL: ``LOCK TABLE commits IN EXCLUSIVE MODE`` (plain ``SELECT`` s are not
  blocked) under ``lock_timeout``; the same error when it expires.

Bulk commits: a commit that adds many value versions (at least
:data:`aerodb.db.commits.BULK_MIN_ROWS`, and at least as many as are stored) drops the
secondary indexes of ``coefficient_values`` inside its transaction and builds them
again after its rows are written (:meth:`Dialect.deferred_indexes`): one sort instead
of a B-tree insert per row and index.  On PostgreSQL it also drops the foreign keys of
the table and adds them back, which checks every row in one join instead of a trigger
call per row and key.  The catalog gives the definitions, so what is built again is
what was there; a crash or an error rolls all of it back with the rest of the commit.

* SQLite: readers go on reading their snapshot (WAL), as for any write.
* PostgreSQL: dropping them takes ``ACCESS EXCLUSIVE`` locks on the value table and the
  tables its keys refer to, so readers that start during a bulk commit wait for it to
  end (seconds per 100,000 values).  The locks are taken with ``NOWAIT``: when a reader
  holds one of the tables, or the role may not alter them (not their owner), the
  commit writes row by row as any other, and so never waits for a reader.

Durability: SQLite runs with ``journal_mode=WAL``, ``synchronous=FULL`` (a commit
survives a power cut, not only a killed process) and ``foreign_keys=ON``.
"""

from __future__ import annotations

import re
import sqlite3
import urllib.parse
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from aerodb.errors import ConcurrentWriteError, DatabaseConnectionError, DatabaseError

__all__ = ["Dialect", "PostgresDialect", "SQLiteDialect", "parse_url", "redact"]

Progress = Callable[[int], None]


def redact(url: str) -> str:
    """Return the URL with any password replaced by ``***``."""
    parts = urllib.parse.urlsplit(url)
    if parts.password is None:
        return url
    netloc = parts.netloc.replace(":" + parts.password + "@", ":***@")
    return urllib.parse.urlunsplit(parts._replace(netloc=netloc))


def parse_url(url: str) -> tuple[Dialect, str]:
    """Pick the back end of a database URL.

    ``postgresql://...`` or ``postgres://...`` is PostgreSQL (any libpq URL:
    ``postgresql://user@/name?host=/socket/dir`` works); ``sqlite:///relative.db``,
    ``sqlite:////absolute.db`` or a plain path is an SQLite file.

    Raises
    ------
    DatabaseConnectionError
        For another scheme.
    """
    if url.startswith(("postgresql://", "postgres://")):
        return PostgresDialect(), url
    if url.startswith("sqlite:///"):
        return SQLiteDialect(), url[len("sqlite:///") :]
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*://", url):
        raise DatabaseConnectionError(
            f"unsupported database URL {redact(url)!r}: use a file path, sqlite:///PATH "
            "or postgresql://user@host/name"
        )
    return SQLiteDialect(), url


class Dialect(ABC):
    """What differs between back ends (see the module docstring)."""

    name: str
    types: dict[str, str]

    @abstractmethod
    def connect(self, target: str, *, create: bool, timeout_s: float) -> Any:
        """Open a connection in autocommit mode (transactions are explicit)."""

    def sql(self, text: str) -> str:
        """Rewrite ``?`` markers for the driver (no-op for SQLite)."""
        return text

    def ddl(self, text: str) -> str:
        """Fill the ``{REAL}``-style type slots of a DDL statement."""
        return text.format(**self.types)

    def execute(self, conn: Any, text: str, params: Sequence[Any] = ()) -> Any:
        """Run one parameterised statement; driver errors become :mod:`aerodb.errors`."""
        try:
            return conn.execute(self.sql(text), tuple(params))
        except Exception as exc:
            self.reraise(exc)
            raise

    def execute_script(self, conn: Any, statements: Iterable[str]) -> None:
        """Run DDL statements (no parameters)."""
        try:
            for stmt in statements:
                conn.execute(stmt)
        except Exception as exc:
            self.reraise(exc)
            raise

    def executemany(self, conn: Any, text: str, rows: Sequence[Sequence[Any]]) -> None:
        """Run one statement for many parameter rows."""
        if not rows:
            return
        try:
            self._executemany(conn, self.sql(text), rows)
        except Exception as exc:
            self.reraise(exc)
            raise

    @abstractmethod
    def _executemany(self, conn: Any, text: str, rows: Sequence[Sequence[Any]]) -> None: ...

    def bulk_insert(
        self,
        conn: Any,
        table: str,
        columns: Sequence[str],
        rows: Sequence[Sequence[Any]],
        *,
        chunk: int = 5000,
        progress: Progress | None = None,
    ) -> None:
        """Insert many rows into ``table`` (names are trusted constants), in chunks."""
        marks = ", ".join("?" * len(columns))
        stmt = f"INSERT INTO {table} ({', '.join(columns)}) VALUES ({marks})"
        for start in range(0, len(rows), chunk):
            part = rows[start : start + chunk]
            self.executemany(conn, stmt, part)
            if progress is not None:
                progress(len(part))

    in_chunk = 5000
    """How many values one :meth:`select_in` statement matches at most."""

    def select_in(
        self, conn: Any, select: str, column: str, values: Sequence[Any]
    ) -> list[tuple[Any, ...]]:
        """Rows of ``select`` (a query ending in ``WHERE`` or ``AND``) whose ``column`` is
        one of ``values``, in statements of :attr:`in_chunk` values.
        """
        out: list[tuple[Any, ...]] = []
        for start in range(0, len(values), self.in_chunk):
            part = values[start : start + self.in_chunk]
            out += self.execute(
                conn, f"{select} {column} IN ({', '.join('?' * len(part))})", part
            ).fetchall()
        return out

    @contextmanager
    def deferred_indexes(self, conn: Any, table: str, *, enabled: bool) -> Iterator[None]:
        """Inside an open write transaction, drop ``table``'s secondary indexes (and, where
        that pays, its foreign keys) for the block, and build them again after it.

        A no-op when not ``enabled`` or when the back end cannot drop them now (see the
        module docstring).  When the block raises, nothing is rebuilt: the caller rolls
        the transaction back, and with it the drop.
        """
        rebuild = self._drop_indexes(conn, table) if enabled else None
        if rebuild is None:
            yield
            return
        statements, restore = rebuild
        try:
            yield
            self.execute_script(conn, statements)
        finally:
            restore()

    def _drop_indexes(self, conn: Any, table: str) -> tuple[list[str], Callable[[], None]] | None:
        """Drop what :meth:`deferred_indexes` defers; return the statements that build it
        again and a callable restoring connection settings, or ``None`` when not done.
        """
        return None

    @abstractmethod
    def begin_write(self, conn: Any, timeout_s: float) -> None:
        """Start a transaction holding the database's single write lock."""

    @abstractmethod
    def begin_migration(self, conn: Any, timeout_s: float) -> None:
        """Start a transaction that serialises schema migrations."""

    def lock_writes(self, conn: Any) -> None:
        """Inside an open migration transaction, also take the write lock of commits.

        SQLite's ``BEGIN IMMEDIATE`` already holds it; PostgreSQL locks ``commits``.
        """
        return None

    def commit(self, conn: Any) -> None:
        """Commit the open transaction."""
        self.execute(conn, "COMMIT")

    def rollback(self, conn: Any) -> None:
        """Roll the open transaction back (quietly when there is none)."""
        try:
            conn.execute("ROLLBACK")
        except Exception:  # noqa: BLE001 - nothing to roll back, or the connection is gone
            pass

    @abstractmethod
    def table_exists(self, conn: Any, name: str) -> bool:
        """Tell whether ``name`` is a table of this database (or PostgreSQL schema)."""

    @abstractmethod
    def user_tables(self, conn: Any) -> list[str]:
        """Names of the tables in this database (or PostgreSQL schema)."""

    @abstractmethod
    def integrity_problems(self, conn: Any) -> list[str]:
        """Run the back end's own consistency check; an empty list when all is well."""

    @abstractmethod
    def reraise(self, exc: BaseException) -> None:
        """Raise the :mod:`aerodb.errors` equivalent of a driver error, if there is one."""


class SQLiteDialect(Dialect):
    """SQLite through the standard library (WAL, foreign keys, busy timeout)."""

    name = "sqlite"
    types = {"REAL": "REAL", "BIGINT": "INTEGER", "ROWID": "INTEGER PRIMARY KEY"}

    def connect(self, target: str, *, create: bool, timeout_s: float) -> sqlite3.Connection:
        """Open (or with ``create`` make) the SQLite file ``target``."""
        path = Path(target)
        if target in ("", ":memory:"):
            raise DatabaseConnectionError(
                "an in-memory SQLite database cannot be shared between connections; give a file"
            )
        if not create and not path.exists():
            raise DatabaseConnectionError(
                f"no database at {path}: create it with `aerodb --db {target} init`"
            )
        if create and not path.parent.exists():
            raise DatabaseConnectionError(
                f"cannot create {path}: folder {path.parent} does not exist"
            )
        uri = f"file:{urllib.parse.quote(str(path.resolve()))}?mode={'rwc' if create else 'rw'}"
        try:
            conn = sqlite3.connect(uri, uri=True, timeout=timeout_s, isolation_level=None)
            conn.execute(f"PRAGMA busy_timeout = {int(timeout_s * 1000)}")
            mode = conn.execute("PRAGMA journal_mode = WAL").fetchone()[0]
            conn.execute("PRAGMA foreign_keys = ON")
            conn.execute("PRAGMA synchronous = FULL")
        except sqlite3.DatabaseError as exc:
            raise DatabaseConnectionError(
                f"cannot open {path} as an SQLite database: {exc}"
            ) from None
        if str(mode).lower() != "wal":
            conn.close()
            raise DatabaseConnectionError(f"{path}: could not switch to WAL mode (got {mode!r})")
        return conn

    def _executemany(self, conn: Any, text: str, rows: Sequence[Sequence[Any]]) -> None:
        conn.executemany(text, rows)

    bulk_cache_kib = 65536
    """Page cache of a bulk commit (KiB): the index builds sort in memory."""

    def _drop_indexes(self, conn: Any, table: str) -> tuple[list[str], Callable[[], None]] | None:
        """``DROP INDEX`` each index of ``table`` that has SQL (not the automatic ones)."""
        rows = self.execute(
            conn,
            "SELECT name, sql FROM sqlite_master WHERE type = 'index' AND tbl_name = ? "
            "AND sql IS NOT NULL ORDER BY rowid",  # built again in the order they were made
            (table,),
        ).fetchall()
        if not rows:
            return None
        cache = int(self.execute(conn, "PRAGMA cache_size").fetchone()[0])
        self.execute_script(conn, [f"DROP INDEX {_quote(name)}" for name, _ in rows])
        self.execute(conn, f"PRAGMA cache_size = {-int(self.bulk_cache_kib)}")

        def restore() -> None:
            self.execute(conn, f"PRAGMA cache_size = {cache}")

        return [sql for _, sql in rows], restore

    def begin_write(self, conn: Any, timeout_s: float) -> None:
        """``BEGIN IMMEDIATE``: take the write lock now, waiting up to the busy timeout."""
        try:
            conn.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            self.reraise(exc)
            raise

    begin_migration = begin_write

    def table_exists(self, conn: Any, name: str) -> bool:
        """Look the table up in ``sqlite_master``."""
        row = self.execute(
            conn, "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?", (name,)
        ).fetchone()
        return row is not None

    def user_tables(self, conn: Any) -> list[str]:
        """Tables other than SQLite's own."""
        rows = self.execute(
            conn,
            "SELECT name FROM sqlite_master WHERE type = 'table' "
            "AND name NOT LIKE 'sqlite\\_%' ESCAPE '\\'",
        ).fetchall()
        return [r[0] for r in rows]

    def integrity_problems(self, conn: Any) -> list[str]:
        """``PRAGMA integrity_check`` and ``PRAGMA foreign_key_check``."""
        problems = [r[0] for r in conn.execute("PRAGMA integrity_check").fetchall() if r[0] != "ok"]
        for table, rowid, parent, _ in conn.execute("PRAGMA foreign_key_check").fetchall():
            problems.append(f"foreign key: {table} row {rowid} refers to a missing {parent} row")
        return problems

    def reraise(self, exc: BaseException) -> None:
        """Map :mod:`sqlite3` errors."""
        if not isinstance(exc, sqlite3.Error):
            return
        msg = str(exc)
        if isinstance(exc, sqlite3.OperationalError) and ("locked" in msg or "busy" in msg):
            raise ConcurrentWriteError(
                "another writer holds the database (the busy timeout expired); retry the write"
            ) from exc
        if isinstance(exc, sqlite3.IntegrityError) and "commits.parent_id" in msg:
            raise ConcurrentWriteError(
                "another writer committed on the same parent; retry the write"
            ) from exc
        if "not a database" in msg or "malformed" in msg:
            raise DatabaseConnectionError(f"not a usable SQLite database: {msg}") from exc
        raise DatabaseError(f"SQLite: {msg}") from exc


class PostgresDialect(Dialect):
    """PostgreSQL through psycopg 3 (install ``aerodb[postgres]``)."""

    name = "postgresql"
    types = {"REAL": "DOUBLE PRECISION", "BIGINT": "BIGINT", "ROWID": "BIGINT PRIMARY KEY"}

    @staticmethod
    def _psycopg() -> Any:
        try:
            import psycopg
        except ImportError:
            raise DatabaseConnectionError(
                "PostgreSQL needs the psycopg driver: pip install 'aerodb[postgres]'"
            ) from None
        return psycopg

    def connect(self, target: str, *, create: bool, timeout_s: float) -> Any:
        """Connect in autocommit mode; transactions are opened explicitly."""
        psycopg = self._psycopg()
        try:
            conn = psycopg.connect(target, autocommit=True, connect_timeout=max(1, int(timeout_s)))
        except psycopg.Error as exc:
            raise DatabaseConnectionError(
                f"cannot connect to {redact(target)}: {str(exc).strip()}"
            ) from None
        return conn

    def sql(self, text: str) -> str:
        """``?`` → ``%s`` (the store's SQL never holds a literal ``?`` or ``%``)."""
        return text.replace("?", "%s")

    def _executemany(self, conn: Any, text: str, rows: Sequence[Sequence[Any]]) -> None:
        with conn.cursor() as cur:
            cur.executemany(text, rows)

    def bulk_insert(
        self,
        conn: Any,
        table: str,
        columns: Sequence[str],
        rows: Sequence[Sequence[Any]],
        *,
        chunk: int = 5000,
        progress: Progress | None = None,
    ) -> None:
        """``COPY ... FROM STDIN (FORMAT BINARY)``: an order of magnitude faster than
        INSERTs; binary, with the column types of the catalog, so nothing is parsed.
        """
        if not rows:
            return
        stmt = f"COPY {table} ({', '.join(columns)}) FROM STDIN (FORMAT BINARY)"
        try:
            types = self._column_types(conn, table, columns)
            with conn.cursor() as cur, cur.copy(stmt) as copy:
                copy.set_types(types)
                write_row = copy.write_row
                for start in range(0, len(rows), chunk):
                    part = rows[start : start + chunk]
                    for row in part:
                        write_row(row)
                    if progress is not None:
                        progress(len(part))
        except Exception as exc:
            self.reraise(exc)
            raise

    def _column_types(self, conn: Any, table: str, columns: Sequence[str]) -> list[str]:
        """The catalog's type of each column (for binary ``COPY``)."""
        rows = self.execute(
            conn,
            "SELECT attname, format_type(atttypid, atttypmod) FROM pg_attribute "
            "WHERE attrelid = to_regclass(?) AND attnum > 0 AND NOT attisdropped",
            (table,),
        ).fetchall()
        types = dict(rows)
        missing = [c for c in columns if c not in types]
        if missing:
            raise DatabaseError(f"PostgreSQL: table {table} has no column(s) {missing}")
        return [types[c] for c in columns]

    in_chunk = 50_000

    def select_in(
        self, conn: Any, select: str, column: str, values: Sequence[Any]
    ) -> list[tuple[Any, ...]]:
        """As the base class, with one array parameter (``= ANY(?)``) per statement."""
        out: list[tuple[Any, ...]] = []
        for start in range(0, len(values), self.in_chunk):
            part = list(values[start : start + self.in_chunk])
            out += self.execute(conn, f"{select} {column} = ANY(?)", (part,)).fetchall()
        return out

    def _drop_indexes(self, conn: Any, table: str) -> tuple[list[str], Callable[[], None]] | None:
        """Drop the foreign keys and the indexes that back no constraint, if the locks
        can be had at once (``NOWAIT``) and the role may; else ``None``, nothing done.
        """
        psycopg = self._psycopg()
        self.execute(conn, "SAVEPOINT aerodb_deferred_indexes")
        try:
            fks = self.execute(
                conn,
                "SELECT conname, pg_get_constraintdef(oid), confrelid::regclass::text "
                "FROM pg_constraint WHERE conrelid = to_regclass(?) AND contype = 'f' "
                "ORDER BY oid",
                (table,),
            ).fetchall()
            indexes = self.execute(
                conn,
                "SELECT c.relname, pg_get_indexdef(i.indexrelid) FROM pg_index i "
                "JOIN pg_class c ON c.oid = i.indexrelid WHERE i.indrelid = to_regclass(?) "
                "AND NOT EXISTS (SELECT 1 FROM pg_constraint k WHERE k.conindid = i.indexrelid) "
                "ORDER BY i.indexrelid",  # built again in the order they were made
                (table,),
            ).fetchall()
            if not fks and not indexes:
                self.execute(conn, "RELEASE SAVEPOINT aerodb_deferred_indexes")
                return None
            locked = [table, *sorted({ref for _, _, ref in fks} - {table})]
            statements = [f"LOCK TABLE {', '.join(locked)} IN ACCESS EXCLUSIVE MODE NOWAIT"]
            if fks:
                drops = ", ".join(f"DROP CONSTRAINT {_quote(name)}" for name, _, _ in fks)
                statements.append(f"ALTER TABLE {table} {drops}")
            if indexes:
                statements.append(f"DROP INDEX {', '.join(_quote(n) for n, _ in indexes)}")
            conn.execute(";\n".join(statements))
        except psycopg.Error as exc:
            if getattr(exc, "sqlstate", None) not in ("55P03", "42501"):  # locked; not owner
                self.reraise(exc)
                raise
            self.execute(conn, "ROLLBACK TO SAVEPOINT aerodb_deferred_indexes")
            self.execute(conn, "RELEASE SAVEPOINT aerodb_deferred_indexes")
            return None
        self.execute(conn, "RELEASE SAVEPOINT aerodb_deferred_indexes")
        rebuild = [sql for _, sql in indexes]
        if fks:
            adds = ", ".join(f"ADD CONSTRAINT {_quote(name)} {d}" for name, d, _ in fks)
            rebuild.append(f"ALTER TABLE {table} {adds}")
        return rebuild, lambda: None

    def begin_write(self, conn: Any, timeout_s: float) -> None:
        """``BEGIN`` + ``LOCK TABLE commits IN EXCLUSIVE MODE`` under ``lock_timeout``."""
        self.execute(conn, "BEGIN")
        try:
            self.execute(
                conn, "SELECT set_config('lock_timeout', ?, true)", (f"{int(timeout_s * 1000)}ms",)
            )
            self.execute(conn, "LOCK TABLE commits IN EXCLUSIVE MODE")
        except BaseException:
            self.rollback(conn)
            raise

    def begin_migration(self, conn: Any, timeout_s: float) -> None:
        """``BEGIN`` + a transaction-level advisory lock (the tables may not exist yet)."""
        self.execute(conn, "BEGIN")
        try:
            self.execute(
                conn, "SELECT set_config('lock_timeout', ?, true)", (f"{int(timeout_s * 1000)}ms",)
            )
            self.execute(conn, "SELECT pg_advisory_xact_lock(?)", (0xAE_0D_B0,))
        except BaseException:
            self.rollback(conn)
            raise

    def lock_writes(self, conn: Any) -> None:
        """``LOCK TABLE commits IN EXCLUSIVE MODE`` (what a writer takes)."""
        self.execute(conn, "LOCK TABLE commits IN EXCLUSIVE MODE")

    def table_exists(self, conn: Any, name: str) -> bool:
        """``to_regclass`` honours the search path, so each schema is its own database."""
        return self.execute(conn, "SELECT to_regclass(?)", (name,)).fetchone()[0] is not None

    def user_tables(self, conn: Any) -> list[str]:
        """Tables of the first schema of the search path."""
        rows = self.execute(
            conn,
            "SELECT table_name FROM information_schema.tables "
            "WHERE table_schema = current_schema() AND table_type = 'BASE TABLE'",
        ).fetchall()
        return [r[0] for r in rows]

    def integrity_problems(self, conn: Any) -> list[str]:
        """Every foreign key and check constraint must be validated (PostgreSQL enforces them)."""
        rows = self.execute(
            conn,
            "SELECT conrelid::regclass::text, conname FROM pg_constraint "
            "WHERE connamespace = current_schema()::regnamespace AND NOT convalidated",
        ).fetchall()
        return [f"constraint {name} on {table} is not validated" for table, name in rows]

    def execute_script(self, conn: Any, statements: Iterable[str]) -> None:
        """Send all DDL statements in one round trip (they run in the open transaction)."""
        try:
            conn.execute(";\n".join(statements))
        except Exception as exc:
            self.reraise(exc)
            raise

    def reraise(self, exc: BaseException) -> None:
        """Map psycopg errors by SQLSTATE."""
        psycopg = self._psycopg()
        if not isinstance(exc, psycopg.Error):
            return
        state = getattr(exc, "sqlstate", None) or ""
        msg = str(exc).strip()
        if state in ("55P03", "40001", "40P01"):  # lock timeout, serialisation, deadlock
            raise ConcurrentWriteError(
                f"another writer holds the database ({msg}); retry the write"
            ) from exc
        if state == "23505" and "parent_id" in msg:
            raise ConcurrentWriteError(
                "another writer committed on the same parent; retry the write"
            ) from exc
        if isinstance(exc, psycopg.OperationalError):
            raise DatabaseConnectionError(f"PostgreSQL: {msg}") from exc
        raise DatabaseError(f"PostgreSQL: {msg}") from exc


def _quote(name: str) -> str:
    """Quote an identifier read from the catalog (SQL standard: double the quotes)."""
    return '"' + name.replace('"', '""') + '"'
