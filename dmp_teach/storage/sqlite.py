"""The SQLite backend of the library: every ``sqlite3`` call, pragma, WAL and locking rule and
SQLite error code of :mod:`dmp_teach.storage` is here.

:class:`SqliteConnection` opens, checks, creates and migrates a library file and runs its
transactions; :class:`dmp_teach.storage.Library` is plain parts (DMPs, records, sessions) over
one of these. The parts use only :meth:`SqliteConnection.read`, :meth:`~SqliteConnection.write`,
:meth:`~SqliteConnection.transaction`, :meth:`~SqliteConnection.require` and
:meth:`~SqliteConnection.insert`, and run portable SQL (``?`` parameters) on the connection
those give. The crash-safety rules are in :mod:`dmp_teach.storage.library`.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any, Self
from urllib.request import pathname2url

from dmp_teach.errors import RecordNotFound, StorageError
from dmp_teach.storage import schema as _schema
from dmp_teach.storage.connection import BackendConnection
from dmp_teach.storage.held import HeldFile
from dmp_teach.storage.models import (
    utcnow,
)
from dmp_teach.storage.schema import (
    _SQLITE_MAGIC,
    APPLICATION_ID,
    APPLICATION_NAME,
    DB_ENV_VAR,
    DEFAULT_TIMEOUT,
    _ts,
    resolve_library_path,
)

#: The tables of schema version 1 in SQLite's dialect (``INTEGER PRIMARY KEY AUTOINCREMENT``
#: ids that are never reused, ``BLOB`` arrays, ``WITHOUT ROWID`` history); the same tables in
#: PostgreSQL's: :data:`dmp_teach.storage.postgres.SCHEMA_V1`.
SCHEMA_V1 = """
CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE dmps (
    id            INTEGER PRIMARY KEY AUTOINCREMENT,
    name          TEXT NOT NULL,
    created_at    TEXT NOT NULL,
    parent_id     INTEGER REFERENCES dmps(id),
    origin        TEXT NOT NULL,
    context       TEXT NOT NULL,
    n_dims        INTEGER NOT NULL,
    n_basis       INTEGER NOT NULL,
    tau           REAL NOT NULL,
    formulation   TEXT NOT NULL,
    robot_model   TEXT,
    scenario      TEXT,
    operator_note TEXT NOT NULL DEFAULT '',
    content_hash  TEXT NOT NULL,
    deleted_at    TEXT
);
CREATE INDEX dmps_parent ON dmps(parent_id);
CREATE INDEX dmps_hash ON dmps(content_hash);
CREATE TABLE dmp_data (
    dmp_id INTEGER PRIMARY KEY REFERENCES dmps(id),
    params TEXT NOT NULL,
    arrays BLOB NOT NULL
);
CREATE TABLE trajectories (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    kind        TEXT NOT NULL,
    created_at  TEXT NOT NULL,
    dmp_id      INTEGER REFERENCES dmps(id),
    joint_names TEXT NOT NULL,
    n_samples   INTEGER NOT NULL,
    n_dims      INTEGER NOT NULL,
    duration    REAL NOT NULL,
    source      TEXT NOT NULL DEFAULT '',
    note        TEXT NOT NULL DEFAULT '',
    deleted_at  TEXT
);
CREATE INDEX trajectories_dmp ON trajectories(dmp_id);
CREATE TABLE trajectory_data (
    trajectory_id INTEGER PRIMARY KEY REFERENCES trajectories(id),
    array_keys    TEXT NOT NULL,
    arrays        BLOB NOT NULL
);
CREATE TABLE corrections (
    id            INTEGER PRIMARY KEY AUTOINCREMENT,
    created_at    TEXT NOT NULL,
    parent_dmp_id INTEGER REFERENCES dmps(id),
    deficient_id  INTEGER NOT NULL REFERENCES trajectories(id),
    corrective_id INTEGER NOT NULL REFERENCES trajectories(id),
    result_dmp_id INTEGER REFERENCES dmps(id),
    merged_id     INTEGER REFERENCES trajectories(id),
    record        TEXT NOT NULL
);
CREATE INDEX corrections_parent ON corrections(parent_dmp_id);
CREATE INDEX corrections_result ON corrections(result_dmp_id);
CREATE TABLE sessions (
    id           INTEGER PRIMARY KEY AUTOINCREMENT,
    created_at   TEXT NOT NULL,
    updated_at   TEXT NOT NULL,
    state        TEXT NOT NULL,
    ids          TEXT NOT NULL,
    pending_mark TEXT,
    data         TEXT NOT NULL
);
CREATE INDEX sessions_updated ON sessions(updated_at);
CREATE TABLE session_events (
    session_id INTEGER NOT NULL REFERENCES sessions(id),
    seq        INTEGER NOT NULL,
    at         TEXT NOT NULL,
    name       TEXT NOT NULL,
    from_state TEXT,
    to_state   TEXT,
    data       TEXT NOT NULL,
    PRIMARY KEY (session_id, seq)
) WITHOUT ROWID;
CREATE TRIGGER session_events_no_update BEFORE UPDATE ON session_events
BEGIN SELECT RAISE(ABORT, 'session history is append-only'); END;
CREATE TRIGGER session_events_no_delete BEFORE DELETE ON session_events
BEGIN SELECT RAISE(ABORT, 'session history is append-only'); END;
"""


class SqliteConnection(BackendConnection):
    """The connection to a dmp-teach library file (see :mod:`dmp_teach.storage`).

    Parameters
    ----------
    path : path-like, optional
        The SQLite file; default :func:`default_library_path` (``$DMP_TEACH_DB`` or the user
        data directory).
    timeout : float
        Seconds to wait for another process's lock before ``StorageError("library is busy")``.
    create : bool
        Create the file (and, for the default path, its directory) when missing; otherwise a
        missing file raises :class:`StorageError`.
    readonly : bool
        Open an existing library for reading only (``create`` is then ignored): works in a
        read-only directory or on a read-only file system, and every write raises
        :class:`StorageError`. Reading commands use it.

    The object is thread-safe (one connection behind a lock) and a context manager.
    """

    _conn: sqlite3.Connection

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        create: bool = True,
        readonly: bool = False,
    ) -> None:
        self.path = resolve_library_path(path)
        self.timeout = float(timeout)
        self.readonly = bool(readonly)
        self._lock = threading.RLock()
        self._depth = 0
        self._held: HeldFile | None = None
        self._damaged = False
        wal = Path(f"{self.path}-wal")
        self._wal_was_hot = wal.exists() and wal.stat().st_size > 0
        self._conn = None  # type: ignore[assignment]  # set once the file is checked
        if not self.path.exists():
            if not create or readonly:
                raise StorageError(
                    f"no library at {self.path} (a library is created by the first save into it)",
                    param="path",
                )
            self._create_file(explicit=path is not None)
        try:
            # held until after the connection is closed: see dmp_teach.storage.held
            self._held = self._hold()
            self._check_existing()
            self._conn = self._connect_readonly() if readonly else self._connect()
            self._check_identity()
            if readonly:
                return
            self._ensure_wal()
            version = self._user_version()
            if version < _schema.SCHEMA_VERSION:
                self._migrate(version)
        except BaseException:
            self.close()
            raise

    @classmethod
    def open(
        cls,
        path: str | os.PathLike[str] | None = None,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        create: bool = True,
        readonly: bool = False,
    ) -> Self:
        """Open (or create) the library at ``path``; see :class:`Library`."""
        return cls(path, timeout=timeout, create=create, readonly=readonly)

    # -- lifecycle --------------------------------------------------------------------------

    def close(self) -> None:
        """Close the connection (idempotent)."""
        with self._lock:
            conn = getattr(self, "_conn", None)
            if conn is not None:
                guard = self._checkpoint_guard()
                try:
                    conn.close()
                finally:
                    if guard is not None:
                        guard.close()  # read-only: it cannot checkpoint either
                self._conn = None  # type: ignore[assignment]
            held = getattr(self, "_held", None)
            if held is not None:  # after the connection: its locks are gone with it
                held.release()
                self._held = None

    def _checkpoint_guard(self) -> sqlite3.Connection | None:
        """A read-only connection in a read transaction while a write connection that met a
        damaged file closes, when the file came with a ``-wal`` of commits (a crash's): the
        closing connection is then not the last one, so it neither checkpoints that ``-wal``
        into the damaged main file nor deletes it ("nothing was changed"; a recovery starts
        from the ``-wal``). ``None`` otherwise (the usual close)."""
        if self.readonly or not getattr(self, "_damaged", False):
            return None
        if not getattr(self, "_wal_was_hot", False):
            return None
        try:
            guard = sqlite3.connect(
                f"file:{pathname2url(str(self.path.resolve()))}?mode=ro", uri=True, timeout=0
            )
            guard.execute("BEGIN")
            guard.execute("SELECT * FROM sqlite_master LIMIT 1").fetchall()
        except sqlite3.Error:
            return None
        return guard

    #: The SQL dialect (migrations that differ between the backends ask it).
    dialect = "sqlite"

    @property
    def location(self) -> str:
        """The library file, for messages."""
        return str(self.path)

    # -- opening, checking, creating, migrating ---------------------------------------------

    def _create_file(self, *, explicit: bool) -> None:
        parent = self.path.parent
        if not parent.exists():
            if explicit:
                raise StorageError(
                    f"cannot create library {self.path}: directory {parent} does not exist",
                    param="path",
                )
            parent.mkdir(parents=True, exist_ok=True)
        tmp = parent / f".{self.path.name}.{os.getpid()}.{threading.get_ident()}.tmp"
        try:
            conn = sqlite3.connect(tmp, isolation_level=None)
            try:
                conn.execute("PRAGMA journal_mode=WAL")
                conn.executescript("BEGIN;" + SCHEMA_V1)
                conn.execute(f"PRAGMA application_id={APPLICATION_ID}")
                conn.execute(f"PRAGMA user_version={_schema.SCHEMA_VERSION}")
                conn.executemany(
                    "INSERT INTO meta(key, value) VALUES (?, ?)",
                    [
                        ("application", APPLICATION_NAME),
                        ("created_at", _ts(utcnow())),
                        ("created_schema_version", str(_schema.SCHEMA_VERSION)),
                    ],
                )
                conn.execute("COMMIT")
            finally:
                conn.close()
            with suppress(FileExistsError):  # atomic; never overwrites a concurrent creator's file
                os.link(tmp, self.path)
        except (OSError, sqlite3.Error) as exc:
            raise StorageError(
                f"cannot create library {self.path}: {exc} (is {parent} writable? "
                f"give another library path, or set ${DB_ENV_VAR})",
                param="path",
            ) from exc
        finally:
            for suffix in ("", "-wal", "-shm"):
                Path(f"{tmp}{suffix}").unlink(missing_ok=True)

    def _check_existing(self) -> None:
        """Read-only checks; never writes to the file (nor creates -wal/-shm files for a
        file that is not ours).

        The SQLite header (first 100 bytes) holds ``user_version`` at offset 60 and
        ``application_id`` at offset 68 (big-endian). Our files always have the application id
        in the main file (they are created complete, then linked into place). When a ``-wal``
        file exists the version may have changed in it, so the file is then also opened
        read-only through SQLite.
        """
        path = self.path
        assert self._held is not None
        try:
            head = self._held.read(100)
        except OSError as exc:
            raise StorageError(f"cannot read library {path}: {exc}", param="path") from exc
        hint = f"give another library path, or set ${DB_ENV_VAR}"
        if not head.startswith(_SQLITE_MAGIC) or len(head) < 100:
            what = "an empty file" if not head else "not an SQLite database"
            raise StorageError(f"{path} is not a dmp-teach library ({what}); {hint}", param="path")
        version = int.from_bytes(head[60:64], "big", signed=True)
        app_id = int.from_bytes(head[68:72], "big", signed=True)
        if app_id != APPLICATION_ID:
            raise StorageError(
                f"{path} is an SQLite database but not a dmp-teach library "
                f"(application_id {app_id:#x}); {hint}",
                param="path",
            )
        self._check_version(version)
        self._probe_identity()

    def _probe_identity(self) -> None:
        """The identity checks through SQLite, creating, changing and deleting no file (issue
        25 item 4): a damaged or foreign file is refused before any connection that could add
        a ``-wal``/``-shm`` file or checkpoint (and delete) an existing ``-wal``.

        Without a ``-wal`` (or with an empty one) every commit is in the main file, which is
        read as immutable (no lock, no side file). A ``-wal`` with content is read by a
        read-only connection (it cannot checkpoint) that only reads the ``-shm``
        (``readonly_shm``); when there is no ``-shm`` (a killed writer's files copied
        elsewhere: rare) the main file and the ``-wal`` are probed as a copy.
        """
        wal, shm = Path(f"{self.path}-wal"), Path(f"{self.path}-shm")
        for _attempt in range(2):
            hot = wal.exists() and wal.stat().st_size > 0
            try:
                if not hot:
                    self._probe_file(self.path, "immutable=1")
                elif shm.exists():
                    self._probe_file(self.path, "readonly_shm=1")
                else:
                    with tempfile.TemporaryDirectory(prefix="dmp-teach-probe-") as tmp:
                        copy = Path(tmp) / self.path.name
                        shutil.copyfile(self.path, copy)
                        shutil.copyfile(wal, f"{copy}-wal")
                        self._probe_file(copy, "")
                return
            except OSError:
                return  # cannot be probed from here; the connection's own error follows
            except sqlite3.Error as exc:
                if not hot and wal.exists() and wal.stat().st_size > 0:
                    continue  # another process began writing while the file was read: again
                if _is_busy(exc):
                    raise self._busy_error() from exc
                if "unable to open" in str(exc) or "readonly" in str(exc):
                    return  # cannot be probed from here; the connection's own error follows
                if _is_damage(exc):
                    raise self._sql_error(exc) from exc
                raise StorageError(
                    f"{self.path} is not a usable dmp-teach library: {exc}; nothing was "
                    f"changed; give another library path, or set ${DB_ENV_VAR}",
                    param="path",
                ) from exc

    def _probe_file(self, path: Path, option: str) -> None:
        uri = f"file:{pathname2url(str(path.resolve()))}?mode=ro"
        conn = sqlite3.connect(f"{uri}&{option}" if option else uri, uri=True, timeout=self.timeout)
        try:
            self._identity(conn)
        finally:
            conn.close()

    def _identity(self, conn: sqlite3.Connection) -> None:
        """Refuse a file whose application id, version or meta entry is not a library's."""
        app_id = int(conn.execute("PRAGMA application_id").fetchone()[0])
        version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        row = conn.execute("SELECT value FROM meta WHERE key = 'application'").fetchone()
        if app_id != APPLICATION_ID or row is None or row[0] != APPLICATION_NAME:
            raise StorageError(f"{self.path} is not a dmp-teach library (no meta entry)")
        self._check_version(version)

    def _hold(self) -> HeldFile:
        path = self.path
        if path.is_dir():
            raise StorageError(f"{path} is a directory, not a dmp-teach library file", param="path")
        try:
            return HeldFile(path)
        except OSError as exc:
            raise StorageError(f"cannot read library {path}: {exc}", param="path") from exc

    def _check_version(self, version: int) -> None:
        if version > _schema.SCHEMA_VERSION:
            raise StorageError(
                f"library {self.path} has schema version {version}, newer than this dmp-teach "
                f"understands ({_schema.SCHEMA_VERSION}); upgrade dmp-teach to use it"
            )

    def _check_identity(self) -> None:
        """The same checks through the open connection (sees a hot WAL), before any write."""
        try:
            self._identity(self._conn)
        except sqlite3.Error as exc:
            raise StorageError(f"{self.path} is not a usable dmp-teach library: {exc}") from exc

    def _connect(self) -> sqlite3.Connection:
        try:
            conn = sqlite3.connect(
                self.path, timeout=self.timeout, isolation_level=None, check_same_thread=False
            )
            conn.execute(f"PRAGMA busy_timeout={int(self.timeout * 1000)}")
            conn.execute("PRAGMA synchronous=FULL")
            conn.execute("PRAGMA cache_size=-16000")  # 16 MB: 10,000 summaries stay cached
            conn.execute("PRAGMA foreign_keys=ON")
        except sqlite3.Error as exc:
            if _is_busy(exc):
                raise self._busy_error() from exc
            raise self._sql_error(exc, f"cannot open library {self.path}") from exc
        return conn

    def _probe(self, uri: str) -> sqlite3.Connection:
        """A connection to ``uri`` that has read the schema (SQLite opens files lazily)."""
        conn = sqlite3.connect(uri, uri=True, timeout=self.timeout, check_same_thread=False)
        try:
            conn.execute("PRAGMA busy_timeout=0")
            conn.execute("SELECT count(*) FROM sqlite_master").fetchone()
        except sqlite3.Error:
            conn.close()
            raise
        return conn

    def _connect_readonly(self) -> sqlite3.Connection:
        """A read-only connection. SQLite reads a WAL library only where it can create the
        ``-shm`` file; in a read-only directory without a ``-wal`` file (every commit is in
        the main file) the file is opened as immutable instead."""
        uri = f"file:{pathname2url(str(self.path.resolve()))}?mode=ro"
        wal = Path(f"{self.path}-wal")
        try:
            conn = self._probe(uri)
        except sqlite3.OperationalError as exc:
            # a directory where the -shm file cannot be made: "unable to open" (read-only file
            # system) or SQLITE_READONLY_DIRECTORY (no write permission, issue 25 item 6)
            if not (
                "unable to open" in str(exc)
                or str(getattr(exc, "sqlite_errorname", "")) == "SQLITE_READONLY_DIRECTORY"
            ):
                raise self._sql_error(exc, f"cannot open library {self.path}") from exc
            if wal.exists() and wal.stat().st_size > 0:
                raise StorageError(
                    f"cannot read library {self.path}: its last changes are still in "
                    f"{wal.name}, which cannot be read from this directory ({exc}); open it "
                    f"once where the directory is writable",
                    param="path",
                ) from exc
            try:
                conn = self._probe(f"{uri}&immutable=1")
            except sqlite3.Error as exc2:
                raise self._sql_error(exc2, f"cannot open library {self.path}") from exc2
        except sqlite3.Error as exc:
            raise self._sql_error(exc, f"cannot open library {self.path}") from exc
        conn.isolation_level = None
        conn.execute(f"PRAGMA busy_timeout={int(self.timeout * 1000)}")
        if int(conn.execute("PRAGMA user_version").fetchone()[0]) < _schema.SCHEMA_VERSION:
            conn.close()
            raise StorageError(
                f"library {self.path} has an older schema; open it once for writing (any save) "
                f"to upgrade it",
                param="path",
            )
        return conn

    def _ensure_wal(self) -> None:
        try:
            mode = self._conn.execute("PRAGMA journal_mode").fetchone()[0]
            if str(mode).lower() != "wal":
                mode = self._conn.execute("PRAGMA journal_mode=WAL").fetchone()[0]
        except sqlite3.Error as exc:
            self.close()
            raise self._sql_error(exc) from exc
        if str(mode).lower() != "wal":
            self.close()
            raise StorageError(f"library {self.path}: cannot use WAL journal mode ({mode})")

    def _user_version(self) -> int:
        return int(self._conn.execute("PRAGMA user_version").fetchone()[0])

    def _migrate(self, version: int) -> None:
        backup = Path(f"{self.path}.v{version}.bak")
        try:
            dest = sqlite3.connect(backup)
            try:
                self._conn.backup(dest)
            finally:
                dest.close()
        except sqlite3.Error as exc:
            raise StorageError(f"cannot back up {self.path} before migrating: {exc}") from exc
        with self.write(f"the migration of {self.path.name}") as conn:
            current = int(conn.execute("PRAGMA user_version").fetchone()[0])
            while current < _schema.SCHEMA_VERSION:
                step = _schema.MIGRATIONS.get(current)
                if step is None:
                    raise StorageError(
                        f"library {self.path} has schema version {current} and no migration "
                        f"to {current + 1} exists"
                    )
                step(conn)
                current += 1
                conn.execute(f"PRAGMA user_version={current}")
            conn.execute(
                "INSERT OR REPLACE INTO meta(key, value) VALUES ('migrated_at', ?)",
                (_ts(utcnow()),),
            )

    @property
    def schema_version(self) -> int:
        """The file's schema version (``PRAGMA user_version``)."""
        with self.read():
            return self._user_version()

    def integrity_check(self) -> str:
        """``PRAGMA integrity_check`` (``"ok"`` for a sound file)."""
        with self.read() as conn:
            return str(conn.execute("PRAGMA integrity_check").fetchone()[0])

    # -- transactions -----------------------------------------------------------------------

    def _sql_error(
        self, exc: sqlite3.Error, what: str | None = None, unsaved: str | None = None
    ) -> StorageError:
        """One clear line for an SQLite error; ``unsaved`` names what a failed write was
        saving (said when the disk is full)."""
        if _is_busy(exc):
            return self._busy_error()
        if _is_disk_full(exc, self.path):
            return StorageError(
                f"disk full: {unsaved or 'the change'} was not saved in the library {self.path} "
                f"(nothing was changed; {_free_space(self.path)} free). Free some space and try "
                f"again",
                param="path",
            )
        head = what or f"library {self.path}"
        if _is_damage(exc):
            self._damaged = True  # closed without a checkpoint of a crash's -wal (close)
            return StorageError(
                f"{head}: the file is damaged ({exc}); nothing was changed. Restore a backup, "
                f"or salvage it with `sqlite3 {self.path} .recover`, or give another library "
                f"path, or set ${DB_ENV_VAR}",
                param="path",
            )
        return StorageError(f"{head}: {exc}")

    @contextmanager
    def write(self, what: str = "the change") -> Iterator[sqlite3.Connection]:
        """One write transaction (``BEGIN IMMEDIATE`` … ``COMMIT``; a savepoint when nested);
        ``what`` names the change in its errors (busy, disk full, read-only, damaged)."""
        with self._lock:
            conn = self._conn
            if conn is None:
                raise StorageError(f"library {self.path} is closed")
            if self.readonly:
                raise StorageError(
                    f"{what} cannot be saved: the library {self.path} is open read-only",
                    param="path",
                )
            if self._depth:  # nested: a savepoint, so a failed inner write undoes only itself
                self._depth += 1
                name = f"sp{self._depth}"
                conn.execute(f"SAVEPOINT {name}")
                try:
                    yield conn
                    conn.execute(f"RELEASE {name}")
                except BaseException:
                    conn.execute(f"ROLLBACK TO {name}")
                    conn.execute(f"RELEASE {name}")
                    raise
                finally:
                    self._depth -= 1
                return
            try:
                conn.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as exc:
                raise self._sql_error(exc, unsaved=what) from exc
            self._depth = 1
            try:
                yield conn
                conn.execute("COMMIT")
            except BaseException as exc:
                if conn.in_transaction:
                    conn.execute("ROLLBACK")
                if isinstance(exc, sqlite3.Error):
                    raise self._sql_error(exc, unsaved=what) from exc
                if isinstance(exc, OverflowError):
                    raise _overflow_error(exc) from exc
                raise
            finally:
                self._depth = 0

    @contextmanager
    def read(self) -> Iterator[sqlite3.Connection]:
        """The connection for reads (one snapshot outside a write transaction)."""
        with self._lock:
            conn = self._conn
            if conn is None:
                raise StorageError(f"library {self.path} is closed")
            if self._depth:
                yield conn
                return
            done = False
            try:
                conn.execute("BEGIN")
                yield conn
                done = True
            except sqlite3.Error as exc:
                raise self._sql_error(exc) from exc
            except OverflowError as exc:  # an id beyond SQLite's 64-bit integers
                raise _overflow_error(exc) from exc
            finally:
                if conn.in_transaction:
                    try:
                        conn.execute("COMMIT")
                    except sqlite3.Error as exc:  # a read-only transaction: nothing to lose
                        with suppress(sqlite3.Error):
                            conn.execute("ROLLBACK")
                        if done:  # otherwise the first error is the one to report
                            raise self._sql_error(exc) from exc

    @staticmethod
    def reset_ids(conn: sqlite3.Connection, tables: Any) -> None:
        """Nothing to do: an ``AUTOINCREMENT`` table's counter (``sqlite_sequence``) already
        follows rows inserted with explicit ids larger than it."""

    @staticmethod
    def insert(conn: sqlite3.Connection, sql: str, args: tuple[Any, ...]) -> int:
        """Run the ``INSERT`` statement ``sql`` (``?`` parameters) on ``conn``; the new row's
        id (SQLite: ``lastrowid`` of the ``INTEGER PRIMARY KEY``)."""
        new_id = conn.execute(sql, args).lastrowid
        assert new_id is not None
        return int(new_id)


def _is_damage(exc: sqlite3.Error) -> bool:
    """SQLite's words for a damaged file."""
    return isinstance(exc, sqlite3.DatabaseError) and any(
        w in str(exc).lower() for w in ("malformed", "not a database", "corrupt")
    )


def _is_disk_full(exc: sqlite3.Error, path: Path) -> bool:
    """SQLite's "database or disk is full", or an I/O error on a file system with (almost) no
    space left (SQLite reports a failed write of the ``-shm``/``-wal`` file as "disk I/O
    error"); "almost": less than 64 KiB, the size by which SQLite grows its ``-shm`` file."""
    name = str(getattr(exc, "sqlite_errorname", ""))
    if name.startswith("SQLITE_FULL") or "disk is full" in str(exc).lower():
        return True
    if name.startswith("SQLITE_IOERR") or "disk i/o error" in str(exc).lower():
        try:
            return shutil.disk_usage(path.parent).free < 64 * 1024
        except OSError:
            return False
    return False


def _free_space(path: Path) -> str:
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return "unknown space"
    return f"{free / 1024:.0f} KiB" if free < 1024**2 else f"{free / 1024**2:.0f} MiB"


def _overflow_error(exc: OverflowError) -> RecordNotFound:
    return RecordNotFound(
        f"no such record: an id must be a whole number below 2**63 (SQLite integers) ({exc})"
    )


def _is_busy(exc: sqlite3.Error) -> bool:
    text = str(exc).lower()
    return "locked" in text or "busy" in text
