"""The DMP library: one SQLite file holding DMPs, trajectories, corrections and sessions.

See the package docstring (:mod:`dmp_teach.storage`) for the API overview and
``docs/library.md`` for the file format, schema version and migrations.

Crash safety
------------
* WAL journal, ``synchronous=FULL``: a commit that returned is on disk; a process killed at any
  moment leaves a database that passes ``PRAGMA integrity_check`` and holds every committed
  record.
* Every public write method is one ``BEGIN IMMEDIATE`` … ``COMMIT`` transaction (several can be
  grouped with :meth:`Library.transaction`).
* A new library file is built completely in a temporary file next to it and then linked into
  place, so a half-created library never exists under the real name.
* An existing file is first opened **read-only** and checked (SQLite header,
  ``PRAGMA application_id``, ``PRAGMA user_version``, the ``meta`` table); a file that is not a
  dmp-teach library, or is from a newer schema, raises :class:`StorageError` and is never
  written. An older schema is backed up (``<file>.v<N>.bak``) and migrated in one transaction.
* Another process holding the write lock: we wait ``timeout`` seconds (SQLite
  ``busy_timeout``), then raise ``StorageError("library is busy ...")``; nothing is written.
"""

from __future__ import annotations

import io
import json
import os
import sqlite3
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any
from urllib.request import pathname2url

import numpy as np
import platformdirs

from dmp_teach.dmp.correction import CorrectionResult
from dmp_teach.dmp.trajectory import TRAJECTORY_KINDS, Trajectory
from dmp_teach.errors import InvalidParameters, InvalidRecord, RecordNotFound, StorageError
from dmp_teach.storage.models import (
    ORIGINS,
    CorrectionRecord,
    DmpContext,
    DmpParameters,
    DmpRecord,
    DmpSummary,
    LineageStep,
    PendingMark,
    SessionEvent,
    SessionRecord,
    TrajectoryRecord,
    TrajectorySummary,
    utcnow,
    validate_record,
)
from dmp_teach.storage.portable import export_document, parse_document

#: Environment variable overriding the default library path (same name as ``cli.common``).
DB_ENV_VAR = "DMP_TEACH_DB"
#: ``PRAGMA application_id`` of every dmp-teach library: ASCII "DMPT".
APPLICATION_ID = 0x444D5054
#: ``meta`` table entry ``application``.
APPLICATION_NAME = "dmp-teach-library"
#: The schema version this code writes (``PRAGMA user_version``).
SCHEMA_VERSION = 1
#: Default seconds to wait for another process's write lock.
DEFAULT_TIMEOUT = 5.0

_SQLITE_MAGIC = b"SQLite format 3\x00"

_SCHEMA_V1 = """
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

#: ``MIGRATIONS[v]`` upgrades a library from schema ``v`` to ``v + 1`` (run inside the
#: migration transaction). Version 1 is the first schema, so there is none yet.
MIGRATIONS: dict[int, Callable[[sqlite3.Connection], None]] = {}


# --------------------------------------------------------------------------------------------
# paths and array encoding
# --------------------------------------------------------------------------------------------


def default_library_path() -> Path:
    """``$DMP_TEACH_DB`` if set, else ``<user data dir>/dmp-teach/library.sqlite3``."""
    env = os.environ.get(DB_ENV_VAR)
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_data_dir("dmp-teach")) / "library.sqlite3"


def resolve_library_path(path: str | os.PathLike[str] | None = None) -> Path:
    """``path`` if given, else :func:`default_library_path`."""
    return Path(path).expanduser() if path is not None else default_library_path()


def is_library_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is an existing dmp-teach library or the name of one of its side files
    (``-wal``, ``-shm``, ``-journal``; existing or not).

    Reads only the SQLite header (never opens the database); used to refuse overwriting a
    library with an output file.
    """
    p = Path(path).expanduser()
    for suffix in ("-wal", "-shm", "-journal"):
        if p.name.endswith(suffix) and is_library_file(p.with_name(p.name[: -len(suffix)])):
            return True
    if not p.is_file():  # never open a pipe or a device (/dev/stdout) for reading
        return False
    try:
        with p.open("rb") as fh:
            head = fh.read(100)
    except OSError:
        return False
    return (
        len(head) == 100
        and head.startswith(_SQLITE_MAGIC)
        and int.from_bytes(head[68:72], "big", signed=True) == APPLICATION_ID
    )


def encode_arrays(arrays: Sequence[np.ndarray]) -> bytes:
    """Concatenated ``.npy`` documents (``np.save``), decoded by :func:`decode_arrays`."""
    buf = io.BytesIO()
    for arr in arrays:
        np.save(buf, np.asarray(arr, dtype=np.float64), allow_pickle=False)
    return buf.getvalue()


def decode_arrays(blob: bytes, count: int) -> list[np.ndarray]:
    """The ``count`` arrays of :func:`encode_arrays` (``allow_pickle=False``)."""
    buf = io.BytesIO(blob)
    out = []
    for _ in range(count):
        arr = np.load(buf, allow_pickle=False)
        arr.setflags(write=False)
        out.append(arr)
    return out


def _ts(value: datetime) -> str:
    return value.isoformat()


def _overflow_error(exc: OverflowError) -> RecordNotFound:
    return RecordNotFound(
        f"no such record: an id must be a whole number below 2**63 (SQLite integers) ({exc})"
    )


def _is_busy(exc: sqlite3.Error) -> bool:
    text = str(exc).lower()
    return "locked" in text or "busy" in text


def _dmp_document(dmp: Any) -> Any:
    if isinstance(dmp, DmpParameters):
        return dmp
    if hasattr(dmp, "to_dict"):
        return dmp.to_dict()
    return dmp


# --------------------------------------------------------------------------------------------
# the library
# --------------------------------------------------------------------------------------------


class Library:
    """A dmp-teach library file (see :mod:`dmp_teach.storage`).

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

    The object is thread-safe (one connection behind a lock) and a context manager.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        create: bool = True,
    ) -> None:
        self.path = resolve_library_path(path)
        self.timeout = float(timeout)
        self._lock = threading.RLock()
        self._depth = 0
        if not self.path.exists():
            if not create:
                raise StorageError(
                    f"no library at {self.path} (it is created by the first save, "
                    f"e.g. `dmp-teach fit ... --save`)"
                )
            self._create_file(explicit=path is not None)
        self._check_existing()
        self._conn = self._connect()
        self._check_identity()
        self._ensure_wal()
        version = self._user_version()
        if version < SCHEMA_VERSION:
            try:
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
    ) -> Library:
        """Open (or create) the library at ``path``; see :class:`Library`."""
        return cls(path, timeout=timeout, create=create)

    # -- lifecycle --------------------------------------------------------------------------

    def close(self) -> None:
        """Close the connection (idempotent)."""
        with self._lock:
            conn = getattr(self, "_conn", None)
            if conn is not None:
                conn.close()
                self._conn = None  # type: ignore[assignment]

    def __enter__(self) -> Library:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Library({str(self.path)!r})"

    # -- opening, checking, creating, migrating ---------------------------------------------

    def _create_file(self, *, explicit: bool) -> None:
        parent = self.path.parent
        if not parent.exists():
            if explicit:
                raise StorageError(
                    f"cannot create library {self.path}: directory {parent} does not exist"
                )
            parent.mkdir(parents=True, exist_ok=True)
        tmp = parent / f".{self.path.name}.{os.getpid()}.{threading.get_ident()}.tmp"
        try:
            conn = sqlite3.connect(tmp, isolation_level=None)
            try:
                conn.execute("PRAGMA journal_mode=WAL")
                conn.executescript("BEGIN;" + _SCHEMA_V1)
                conn.execute(f"PRAGMA application_id={APPLICATION_ID}")
                conn.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
                conn.executemany(
                    "INSERT INTO meta(key, value) VALUES (?, ?)",
                    [
                        ("application", APPLICATION_NAME),
                        ("created_at", _ts(utcnow())),
                        ("created_schema_version", str(SCHEMA_VERSION)),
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
                f"give another path with --db or ${DB_ENV_VAR})"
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
        if path.is_dir():
            raise StorageError(f"{path} is a directory, not a dmp-teach library file")
        try:
            with path.open("rb") as fh:
                head = fh.read(100)
        except OSError as exc:
            raise StorageError(f"cannot read library {path}: {exc}") from exc
        hint = f"give another path with --db or ${DB_ENV_VAR}"
        if not head.startswith(_SQLITE_MAGIC) or len(head) < 100:
            what = "an empty file" if not head else "not an SQLite database"
            raise StorageError(f"{path} is not a dmp-teach library ({what}); {hint}")
        version = int.from_bytes(head[60:64], "big", signed=True)
        app_id = int.from_bytes(head[68:72], "big", signed=True)
        if app_id != APPLICATION_ID:
            raise StorageError(
                f"{path} is an SQLite database but not a dmp-teach library "
                f"(application_id {app_id:#x}); {hint}"
            )
        self._check_version(version)
        wal = Path(f"{path}-wal")
        if wal.exists() and wal.stat().st_size > 0:
            uri = f"file:{pathname2url(str(path.resolve()))}?mode=ro"
            try:
                conn = sqlite3.connect(uri, uri=True, timeout=self.timeout)
                try:
                    self._check_version(int(conn.execute("PRAGMA user_version").fetchone()[0]))
                finally:
                    conn.close()
            except sqlite3.Error as exc:
                raise self._sql_error(exc) from exc

    def _check_version(self, version: int) -> None:
        if version > SCHEMA_VERSION:
            raise StorageError(
                f"library {self.path} has schema version {version}, newer than this dmp-teach "
                f"understands ({SCHEMA_VERSION}); upgrade dmp-teach to use it"
            )

    def _check_identity(self) -> None:
        """The same checks through the open connection (sees a hot WAL), before any write."""
        conn = self._conn
        try:
            app_id = int(conn.execute("PRAGMA application_id").fetchone()[0])
            version = int(conn.execute("PRAGMA user_version").fetchone()[0])
            row = conn.execute("SELECT value FROM meta WHERE key = 'application'").fetchone()
        except sqlite3.Error as exc:
            self.close()
            raise StorageError(f"{self.path} is not a usable dmp-teach library: {exc}") from exc
        if app_id != APPLICATION_ID or row is None or row[0] != APPLICATION_NAME:
            self.close()
            raise StorageError(f"{self.path} is not a dmp-teach library (no meta entry)")
        try:
            self._check_version(version)
        except StorageError:
            self.close()
            raise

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
        with self._write() as conn:
            current = int(conn.execute("PRAGMA user_version").fetchone()[0])
            while current < SCHEMA_VERSION:
                step = MIGRATIONS.get(current)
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
        with self._read():
            return self._user_version()

    def integrity_check(self) -> str:
        """``PRAGMA integrity_check`` (``"ok"`` for a sound file)."""
        with self._read() as conn:
            return str(conn.execute("PRAGMA integrity_check").fetchone()[0])

    # -- transactions -----------------------------------------------------------------------

    def _busy_error(self) -> StorageError:
        return StorageError(
            f"library is busy: {self.path} stayed locked by another program for "
            f"{self.timeout:g} s; close the other dmp-teach window or try again"
        )

    def _sql_error(self, exc: sqlite3.Error, what: str | None = None) -> StorageError:
        if _is_busy(exc):
            return self._busy_error()
        head = what or f"library {self.path}"
        if isinstance(exc, sqlite3.DatabaseError) and any(
            w in str(exc).lower() for w in ("malformed", "not a database", "corrupt")
        ):
            return StorageError(
                f"{head}: the file is damaged ({exc}); nothing was changed. Restore a backup, "
                f"or salvage it with `sqlite3 {self.path} .recover`, or give another path with "
                f"--db or ${DB_ENV_VAR}"
            )
        return StorageError(f"{head}: {exc}")

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """Group several writes into one transaction (all or nothing).

        Nested transactions (and the write methods called inside) are savepoints: an inner
        failure that the caller catches undoes only the inner part.
        """
        with self._write() as conn:
            yield conn

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            conn = self._conn
            if conn is None:
                raise StorageError(f"library {self.path} is closed")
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
                raise self._sql_error(exc) from exc
            self._depth = 1
            try:
                yield conn
                conn.execute("COMMIT")
            except BaseException as exc:
                if conn.in_transaction:
                    conn.execute("ROLLBACK")
                if isinstance(exc, sqlite3.Error):
                    raise self._sql_error(exc) from exc
                if isinstance(exc, OverflowError):
                    raise _overflow_error(exc) from exc
                raise
            finally:
                self._depth = 0

    @contextmanager
    def _read(self) -> Iterator[sqlite3.Connection]:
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

    # -- DMPs -------------------------------------------------------------------------------

    def add_dmp(
        self,
        dmp: Any,
        *,
        name: str,
        origin: str,
        parent_id: int | None = None,
        context: DmpContext | Mapping[str, Any] | None = None,
        created_at: datetime | None = None,
    ) -> DmpRecord:
        """Store a DMP; one transaction. Returns the stored record (with its new id).

        ``dmp`` is a :class:`dmp_teach.dmp.DMP`, its ``to_dict()`` document, or
        :class:`DmpParameters`. ``origin`` is one of :data:`ORIGINS`. ``context`` defaults to
        an empty context; its ``joint_names`` default to the DMP's.
        """
        params = validate_record(DmpParameters, _dmp_document(dmp), "DMP parameters")
        ctx = self._context(context, params)
        record = validate_record(
            DmpRecord,
            {
                "id": 0,
                "name": name,
                "created_at": created_at or utcnow(),
                "parent_id": parent_id,
                "origin": origin,
                "context": ctx,
                "parameters": params,
                "content_hash": params.content_hash(),
            },
            "DMP record",
        )
        with self._write() as conn:
            if parent_id is not None:
                self._require(conn, "dmps", parent_id, "parent DMP")
            new_id = self._insert_dmp(conn, record)
        return record.model_copy(update={"id": new_id})

    @staticmethod
    def _context(
        context: DmpContext | Mapping[str, Any] | None, params: DmpParameters
    ) -> DmpContext:
        if context is None:
            ctx = DmpContext()
        elif isinstance(context, DmpContext):
            ctx = context
        else:
            ctx = validate_record(DmpContext, dict(context), "DMP context")
        if not ctx.joint_names:
            ctx = ctx.model_copy(update={"joint_names": params.joint_names})
        elif tuple(ctx.joint_names) != tuple(params.joint_names):
            raise InvalidRecord(
                f"context.joint_names {list(ctx.joint_names)} differ from the DMP's joint names "
                f"{list(params.joint_names)}"
            )
        return ctx

    def _insert_dmp(self, conn: sqlite3.Connection, record: DmpRecord) -> int:
        params = record.parameters
        scalars = params.model_dump(mode="json", exclude=set(DmpParameters.ARRAY_FIELDS))
        blob = encode_arrays([getattr(params, k) for k in DmpParameters.ARRAY_FIELDS])
        ctx = record.context
        cur = conn.execute(
            "INSERT INTO dmps(name, created_at, parent_id, origin, context, "
            "n_dims, n_basis, tau, formulation, robot_model, scenario, operator_note, "
            "content_hash, deleted_at) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                record.name,
                _ts(record.created_at),
                record.parent_id,
                record.origin,
                ctx.model_dump_json(),
                params.n_dims,
                params.n_basis,
                params.tau,
                params.formulation,
                ctx.robot_model,
                ctx.scenario,
                ctx.operator_note,
                record.content_hash,
                None if record.deleted_at is None else _ts(record.deleted_at),
            ),
        )
        assert cur.lastrowid is not None
        conn.execute(
            "INSERT INTO dmp_data(dmp_id, params, arrays) VALUES (?,?,?)",
            (cur.lastrowid, json.dumps(scalars), blob),
        )
        return int(cur.lastrowid)

    @staticmethod
    def _require(
        conn: sqlite3.Connection, table: str, id_: int, what: str
    ) -> sqlite3.Row | tuple[Any, ...]:
        cols = "id, deleted_at" if table in ("dmps", "trajectories") else "id, NULL"
        row = conn.execute(f"SELECT {cols} FROM {table} WHERE id = ?", (id_,)).fetchone()
        if row is None:
            raise RecordNotFound(f"{what} {id_} does not exist in the library")
        return row

    _DMP_COLUMNS = (
        "id, name, created_at, parent_id, origin, context, params, arrays, content_hash, deleted_at"
    )
    _DMP_FROM = "dmps JOIN dmp_data ON dmp_data.dmp_id = dmps.id"

    def _dmp_from_row(self, row: tuple[Any, ...]) -> DmpRecord:
        id_, name, created_at, parent_id, origin, context, params, blob, chash, deleted = row
        what = f"DMP {id_} in {self.path}"
        try:
            doc = json.loads(params)
            arrays = decode_arrays(blob, len(DmpParameters.ARRAY_FIELDS))
            ctx = json.loads(context)
        except (ValueError, OSError) as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        doc.update(zip(DmpParameters.ARRAY_FIELDS, arrays, strict=True))
        return validate_record(
            DmpRecord,
            {
                "id": id_,
                "name": name,
                "created_at": created_at,
                "parent_id": parent_id,
                "origin": origin,
                "context": ctx,
                "parameters": doc,
                "content_hash": chash,
                "deleted_at": deleted,
            },
            what,
        )

    def get_dmp(self, dmp_id: int, *, include_deleted: bool = False) -> DmpRecord:
        """The DMP with id ``dmp_id`` (validated). A trashed one only with ``include_deleted``.

        Raises :class:`RecordNotFound` (a ``StorageError``) if there is none.
        """
        with self._read() as conn:
            row = conn.execute(
                f"SELECT {self._DMP_COLUMNS} FROM {self._DMP_FROM} WHERE id = ?", (int(dmp_id),)
            ).fetchone()
        if row is None:
            raise RecordNotFound(f"no DMP with id {dmp_id} in the library {self.path}")
        if row[-1] is not None and not include_deleted:
            raise RecordNotFound(
                f"DMP {dmp_id} is in the trash; restore it with `dmp-teach library restore "
                f"{dmp_id}`"
            )
        return self._dmp_from_row(row)

    _SUMMARY_SQL = (
        "SELECT id, name, origin, parent_id, created_at, n_dims, n_basis, tau, formulation, "
        "robot_model, scenario, operator_note, deleted_at FROM dmps"
    )
    _SUMMARY_KEYS = (
        "id",
        "name",
        "origin",
        "parent_id",
        "created_at",
        "n_dims",
        "n_basis",
        "tau",
        "formulation",
        "robot_model",
        "scenario",
        "operator_note",
        "deleted_at",
    )

    def _summaries(self, where: str = "", args: Sequence[Any] = ()) -> list[DmpSummary]:
        with self._read() as conn:
            rows = conn.execute(f"{self._SUMMARY_SQL} {where} ORDER BY id", args).fetchall()
        keys = self._SUMMARY_KEYS
        return [
            validate_record(DmpSummary, dict(zip(keys, r, strict=True)), f"DMP {r[0]}")
            for r in rows
        ]

    def list_dmps(self, *, include_deleted: bool = False, trash: bool = False) -> list[DmpSummary]:
        """Summaries (no arrays) of the DMPs, by id. ``trash=True``: only the trashed ones."""
        if trash:
            return self._summaries("WHERE deleted_at IS NOT NULL")
        if include_deleted:
            return self._summaries()
        return self._summaries("WHERE deleted_at IS NULL")

    def children(self, dmp_id: int) -> list[DmpSummary]:
        """DMPs (not trashed) whose parent is ``dmp_id``."""
        return self._summaries("WHERE parent_id = ? AND deleted_at IS NULL", (int(dmp_id),))

    def find_dmps_by_hash(self, content_hash: str) -> list[int]:
        """Ids of the (not trashed) DMPs whose parameters hash to ``content_hash``."""
        with self._read() as conn:
            rows = conn.execute(
                "SELECT id FROM dmps WHERE content_hash = ? AND deleted_at IS NULL ORDER BY id",
                (content_hash,),
            ).fetchall()
        return [int(r[0]) for r in rows]

    def lineage(self, dmp_id: int) -> list[LineageStep]:
        """The chain from the first ancestor (the original demonstration) to ``dmp_id``.

        Each step holds the DMP's summary and the correction that produced it from its parent
        (``None`` for the root and for manual edits / imports). Trashed ancestors are included
        (their ``deleted_at`` is set).
        """
        steps: list[LineageStep] = []
        seen: set[int] = set()
        with self._read() as conn:
            current: int | None = int(dmp_id)
            while current is not None:
                if current in seen:
                    raise InvalidRecord(f"DMP {current}: lineage contains a cycle")
                seen.add(current)
                row = conn.execute(f"{self._SUMMARY_SQL} WHERE id = ?", (current,)).fetchone()
                if row is None:
                    if not steps:
                        raise RecordNotFound(f"no DMP with id {dmp_id} in the library {self.path}")
                    break
                summary = validate_record(
                    DmpSummary, dict(zip(self._SUMMARY_KEYS, row, strict=True)), f"DMP {row[0]}"
                )
                crow = conn.execute(
                    "SELECT id, record FROM corrections WHERE result_dmp_id = ? ORDER BY id DESC",
                    (current,),
                ).fetchone()
                correction = self._correction_from_row(crow) if crow else None
                steps.append(LineageStep(dmp=summary, correction=correction))
                current = summary.parent_id
        steps.reverse()
        return steps

    def derive_dmp(
        self,
        dmp_id: int,
        *,
        goal: Sequence[float] | np.ndarray | None = None,
        tau: float | None = None,
        name: str | None = None,
        note: str | None = None,
        origin: str = "manual_edit",
    ) -> DmpRecord:
        """A new version of DMP ``dmp_id`` (its parent) with a new goal / tau / name / note.

        The goal and tau are changed through ``DMP.with_goal`` / ``DMP.with_tau`` (the DMP
        engine's own modification), so the new record rolls out exactly like the modified DMP.
        The old record stays.
        """
        base = self.get_dmp(dmp_id)
        dmp = base.to_dmp()
        if goal is not None:
            g = np.asarray(goal, dtype=float).reshape(-1)
            if g.shape != (base.parameters.n_dims,):
                raise InvalidParameters(
                    f"goal has {g.shape[0]} values but DMP {dmp_id} has "
                    f"{base.parameters.n_dims} joints ({', '.join(base.parameters.joint_names)})"
                )
            dmp = dmp.with_goal(g)
        if tau is not None:
            if not np.isfinite(tau) or tau <= 0:
                raise InvalidParameters(f"tau must be a positive number of seconds, got {tau}")
            dmp = dmp.with_tau(float(tau))
        if name is not None and not name.strip():
            raise InvalidParameters(
                f"a DMP name must not be empty; give a name or leave it out to keep {base.name!r}"
            )
        ctx = base.context
        if note is not None:
            ctx = ctx.model_copy(update={"operator_note": note})
        return self.add_dmp(
            dmp, name=name or base.name, origin=origin, parent_id=base.id, context=ctx
        )

    def dependents(self, dmp_id: int) -> dict[str, list[int]]:
        """Records (not trashed) that depend on DMP ``dmp_id``: child DMPs, its trajectories."""
        with self._read() as conn:
            kids = conn.execute(
                "SELECT id FROM dmps WHERE parent_id = ? AND deleted_at IS NULL ORDER BY id",
                (int(dmp_id),),
            ).fetchall()
            trajs = conn.execute(
                "SELECT id FROM trajectories WHERE dmp_id = ? AND deleted_at IS NULL ORDER BY id",
                (int(dmp_id),),
            ).fetchall()
        return {"dmps": [int(r[0]) for r in kids], "trajectories": [int(r[0]) for r in trajs]}

    def delete_dmp(self, dmp_id: int, *, force: bool = False) -> DmpSummary:
        """Move DMP ``dmp_id`` to the trash (recoverable with :meth:`restore_dmp`).

        Its own trajectories (``dmp_id`` links: its demonstration, evaluations, merged
        trajectory) go to the trash with it, stamped with the same time, and come back with it.
        Refuses (``StorageError``) while child DMPs (corrections, manual edits) depend on it,
        unless ``force``; forcing trashes only this DMP and its trajectories (children keep it as
        their parent, and :meth:`lineage` still shows it, marked deleted).
        """
        with self._write() as conn:
            row = self._require(conn, "dmps", int(dmp_id), "DMP")
            if row[1] is not None:
                raise StorageError(f"DMP {dmp_id} is already in the trash")
            kids = self.dependents(dmp_id)["dmps"]
            if kids and not force:
                head = "DMP" if len(kids) == 1 else "DMPs"
                raise StorageError(
                    f"DMP {dmp_id} cannot be deleted: {head} {', '.join(map(str, kids))} "
                    f"{'depends' if len(kids) == 1 else 'depend'} on it (derived from it); "
                    f"use --force (force=True) to move it to the trash anyway"
                )
            stamp = _ts(utcnow())
            conn.execute("UPDATE dmps SET deleted_at = ? WHERE id = ?", (stamp, int(dmp_id)))
            conn.execute(
                "UPDATE trajectories SET deleted_at = ? WHERE dmp_id = ? AND deleted_at IS NULL",
                (stamp, int(dmp_id)),
            )
        return self.get_dmp(dmp_id, include_deleted=True).summary()

    def restore_dmp(self, dmp_id: int) -> DmpSummary:
        """Take DMP ``dmp_id`` out of the trash, with the trajectories trashed together with it."""
        with self._write() as conn:
            row = self._require(conn, "dmps", int(dmp_id), "DMP")
            if row[1] is None:
                raise StorageError(f"DMP {dmp_id} is not in the trash")
            conn.execute(
                "UPDATE trajectories SET deleted_at = NULL WHERE dmp_id = ? AND deleted_at = "
                "(SELECT deleted_at FROM dmps WHERE id = ?)",
                (int(dmp_id), int(dmp_id)),
            )
            conn.execute("UPDATE dmps SET deleted_at = NULL WHERE id = ?", (int(dmp_id),))
        return self.get_dmp(dmp_id).summary()

    # -- portable documents -------------------------------------------------------------------

    def export_dmp(self, dmp_id: int) -> dict[str, Any]:
        """The portable JSON document of DMP ``dmp_id`` (:func:`.portable.export_document`)."""
        return export_document(self.get_dmp(dmp_id))

    def import_dmp(
        self,
        doc: Any,
        *,
        name: str | None = None,
        as_new: bool = False,
        what: str = "import document",
    ) -> ImportResult:
        """Store a portable document (an export, or a plain ``dmp-teach fit`` output).

        The record gets ``origin="import"``, no parent, and the exported name and context.
        If a (not trashed) DMP with the same parameters (content hash) exists, nothing is
        stored and that record is returned with ``created=False`` — unless ``as_new``.
        ``what`` names the source in error messages. Raises :class:`InvalidRecord`.
        """
        params, meta = parse_document(doc, what)
        if not as_new:
            existing = self.find_dmps_by_hash(params.content_hash())
            if existing:
                return ImportResult(record=self.get_dmp(existing[0]), created=False)
        final_name = name or (meta.name if meta else None) or "imported DMP"
        record = self.add_dmp(
            params,
            name=final_name,
            origin="import",
            context=meta.context if meta else None,
        )
        return ImportResult(record=record, created=True)

    # -- trajectories -----------------------------------------------------------------------

    def add_trajectory(
        self,
        trajectory: Trajectory,
        *,
        kind: str | None = None,
        dmp_id: int | None = None,
        source: str = "",
        note: str = "",
        created_at: datetime | None = None,
    ) -> TrajectoryRecord:
        """Store a trajectory in its own committed transaction (call it the moment a recording
        stops, before anything processes it). ``kind`` defaults to ``trajectory.kind``."""
        kind = kind or trajectory.kind
        if kind not in TRAJECTORY_KINDS:
            raise InvalidRecord(
                f"kind: unknown trajectory kind {kind!r}; use one of {', '.join(TRAJECTORY_KINDS)}"
            )
        record = validate_record(
            TrajectoryRecord,
            {
                "id": 0,
                "kind": kind,
                "joint_names": trajectory.joint_names,
                "t": trajectory.t,
                "y": trajectory.y,
                "yd": trajectory.yd,
                "ydd": trajectory.ydd,
                "created_at": created_at or utcnow(),
                "dmp_id": dmp_id,
                "source": source,
                "note": note,
            },
            "trajectory record",
        )
        with self._write() as conn:
            if dmp_id is not None:
                self._require(conn, "dmps", int(dmp_id), "DMP")
            new_id = self._insert_trajectory(conn, record)
        return record.model_copy(update={"id": new_id})

    def _insert_trajectory(self, conn: sqlite3.Connection, record: TrajectoryRecord) -> int:
        keys = [k for k in TrajectoryRecord.ARRAY_FIELDS if getattr(record, k) is not None]
        cur = conn.execute(
            "INSERT INTO trajectories(kind, created_at, dmp_id, joint_names, n_samples, n_dims, "
            "duration, source, note) VALUES (?,?,?,?,?,?,?,?,?)",
            (
                record.kind,
                _ts(record.created_at),
                record.dmp_id,
                json.dumps(list(record.joint_names)),
                record.n_samples,
                int(record.y.shape[1]),
                float(record.t[-1] - record.t[0]),
                record.source,
                record.note,
            ),
        )
        assert cur.lastrowid is not None
        conn.execute(
            "INSERT INTO trajectory_data(trajectory_id, array_keys, arrays) VALUES (?,?,?)",
            (cur.lastrowid, ",".join(keys), encode_arrays([getattr(record, k) for k in keys])),
        )
        return int(cur.lastrowid)

    def get_trajectory(self, trajectory_id: int) -> TrajectoryRecord:
        """The trajectory with id ``trajectory_id`` (validated); :class:`RecordNotFound` if none."""
        with self._read() as conn:
            row = conn.execute(
                "SELECT id, kind, created_at, dmp_id, joint_names, source, note, array_keys, "
                "arrays, deleted_at FROM trajectories JOIN trajectory_data "
                "ON trajectory_data.trajectory_id = trajectories.id WHERE id = ?",
                (int(trajectory_id),),
            ).fetchone()
        if row is None:
            raise RecordNotFound(
                f"no trajectory with id {trajectory_id} in the library {self.path}"
            )
        id_, kind, created_at, dmp_id, names, source, note, keys, blob, deleted = row
        what = f"trajectory {id_} in {self.path}"
        key_list = [k for k in keys.split(",") if k]
        try:
            arrays = decode_arrays(blob, len(key_list))
            joint_names = json.loads(names)
        except (ValueError, OSError) as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        doc: dict[str, Any] = {
            "id": id_,
            "kind": kind,
            "joint_names": joint_names,
            "created_at": created_at,
            "dmp_id": dmp_id,
            "source": source,
            "note": note,
            "deleted_at": deleted,
        }
        doc.update(zip(key_list, arrays, strict=True))
        return validate_record(TrajectoryRecord, doc, what)

    def list_trajectories(
        self, *, dmp_id: int | None = None, kind: str | None = None
    ) -> list[TrajectorySummary]:
        """Summaries (no arrays) of the trajectories, by id, optionally of one DMP / kind."""
        clauses: list[str] = ["deleted_at IS NULL"]
        args: list[Any] = []
        if dmp_id is not None:
            clauses.append("dmp_id = ?")
            args.append(int(dmp_id))
        if kind is not None:
            clauses.append("kind = ?")
            args.append(kind)
        with self._read() as conn:
            rows = conn.execute(
                "SELECT id, kind, n_samples, n_dims, duration, created_at, dmp_id, source, note, "
                f"deleted_at FROM trajectories WHERE {' AND '.join(clauses)} ORDER BY id",
                args,
            ).fetchall()
        keys = (
            "id",
            "kind",
            "n_samples",
            "n_dims",
            "duration",
            "created_at",
            "dmp_id",
            "source",
            "note",
            "deleted_at",
        )
        return [
            validate_record(
                TrajectorySummary, dict(zip(keys, r, strict=True)), f"trajectory {r[0]}"
            )
            for r in rows
        ]

    # -- corrections ------------------------------------------------------------------------

    def add_correction(
        self,
        *,
        parent_dmp_id: int | None,
        deficient_id: int,
        corrective_id: int,
        mark_time: float,
        mark_sample: int,
        auto_cut: int,
        final_cut: int,
        lam: float,
        cut_time: float | None = None,
        gap: float | None = None,
        suggested_mark: bool = False,
        limits: Mapping[str, Any] | None = None,
        result_dmp_id: int | None = None,
        result_dmp: Any = None,
        result_name: str | None = None,
        result_context: DmpContext | Mapping[str, Any] | None = None,
        merged: Trajectory | None = None,
        merged_id: int | None = None,
        note: str = "",
    ) -> CorrectionRecord:
        """Store a correction, in one transaction with its resulting DMP and merged trajectory.

        Give either ``result_dmp_id`` (an already stored DMP) or ``result_dmp`` (a DMP to store
        now with ``origin="correction"``, ``parent_id=parent_dmp_id``, name ``result_name``
        (default: the parent's name) and context ``result_context`` (default: the parent's)).
        ``merged`` (the merged trajectory y_m + y_cr[1:]) is stored with ``kind="merged"``
        linked to the resulting DMP, unless ``merged_id`` names a stored one.
        """
        if result_dmp is not None and result_dmp_id is not None:
            raise InvalidRecord("give result_dmp or result_dmp_id, not both")
        if merged is not None and merged_id is not None:
            raise InvalidRecord("give merged or merged_id, not both")
        draft = validate_record(
            CorrectionRecord,
            {
                "id": 0,
                "created_at": utcnow(),
                "parent_dmp_id": parent_dmp_id,
                "deficient_id": deficient_id,
                "corrective_id": corrective_id,
                "mark_time": mark_time,
                "mark_sample": mark_sample,
                "auto_cut": auto_cut,
                "final_cut": final_cut,
                "cut_time": cut_time,
                "gap": gap,
                "suggested_mark": suggested_mark,
                "lam": lam,
                "limits": None if limits is None else _jsonable(limits),
                "result_dmp_id": result_dmp_id,
                "merged_id": merged_id,
                "note": note,
            },
            "correction record",
        )
        with self._write() as conn:
            parent = None
            if parent_dmp_id is not None:
                self._require(conn, "dmps", parent_dmp_id, "parent DMP")
                parent = self.get_dmp(parent_dmp_id, include_deleted=True)
            self._require(conn, "trajectories", deficient_id, "deficient trajectory")
            self._require(conn, "trajectories", corrective_id, "corrective trajectory")
            if result_dmp_id is not None:
                self._require(conn, "dmps", result_dmp_id, "resulting DMP")
            if merged_id is not None:
                self._require(conn, "trajectories", merged_id, "merged trajectory")
            if result_dmp is not None:
                if result_context is None and parent is not None:
                    result_context = parent.context
                stored = self.add_dmp(
                    result_dmp,
                    name=result_name or (parent.name if parent else "corrected DMP"),
                    origin="correction",
                    parent_id=parent_dmp_id,
                    context=result_context,
                )
                draft = draft.model_copy(update={"result_dmp_id": stored.id})
            if merged is not None:
                mrec = self.add_trajectory(
                    merged, kind="merged", dmp_id=draft.result_dmp_id, source="correction"
                )
                draft = draft.model_copy(update={"merged_id": mrec.id})
            cur = conn.execute(
                "INSERT INTO corrections(created_at, parent_dmp_id, deficient_id, corrective_id, "
                "result_dmp_id, merged_id, record) VALUES (?,?,?,?,?,?,?)",
                (
                    _ts(draft.created_at),
                    draft.parent_dmp_id,
                    draft.deficient_id,
                    draft.corrective_id,
                    draft.result_dmp_id,
                    draft.merged_id,
                    draft.model_dump_json(exclude={"id"}),
                ),
            )
            assert cur.lastrowid is not None
            return draft.model_copy(update={"id": int(cur.lastrowid)})

    def add_correction_result(
        self,
        result: CorrectionResult,
        *,
        deficient_id: int,
        corrective_id: int,
        parent_dmp_id: int | None = None,
        name: str | None = None,
        context: DmpContext | Mapping[str, Any] | None = None,
        limits: Mapping[str, Any] | None = None,
        note: str = "",
    ) -> CorrectionRecord:
        """Store what :func:`dmp_teach.dmp.correct` produced, in one transaction: the modified
        DMP (``origin="correction"``, parent ``parent_dmp_id``), the merged trajectory and the
        correction record (mark, automatic and final cut, ``lam``, ``gap``, ``limits``)."""
        return self.add_correction(
            parent_dmp_id=parent_dmp_id,
            deficient_id=deficient_id,
            corrective_id=corrective_id,
            mark_time=float(result.mark_time),
            mark_sample=int(result.mark_index),
            suggested_mark=bool(result.suggested),
            auto_cut=int(result.auto_cut_index),
            final_cut=int(result.cut_index),
            cut_time=float(result.cut_time),
            gap=float(result.gap),
            lam=float(result.lam),
            limits=limits,
            result_dmp=result.dmp,
            result_name=name,
            result_context=context,
            merged=result.merged,
            note=note,
        )

    def _correction_from_row(self, row: tuple[Any, ...]) -> CorrectionRecord:
        id_, text = row
        what = f"correction {id_} in {self.path}"
        try:
            doc = json.loads(text)
        except ValueError as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        doc["id"] = id_
        return validate_record(CorrectionRecord, doc, what)

    def get_correction(self, correction_id: int) -> CorrectionRecord:
        """The correction with id ``correction_id``; :class:`RecordNotFound` if none."""
        with self._read() as conn:
            row = conn.execute(
                "SELECT id, record FROM corrections WHERE id = ?", (int(correction_id),)
            ).fetchone()
        if row is None:
            raise RecordNotFound(
                f"no correction with id {correction_id} in the library {self.path}"
            )
        return self._correction_from_row(row)

    def list_corrections(self, *, dmp_id: int | None = None) -> list[CorrectionRecord]:
        """Corrections, by id; with ``dmp_id`` those whose parent or result is that DMP."""
        with self._read() as conn:
            if dmp_id is None:
                rows = conn.execute("SELECT id, record FROM corrections ORDER BY id").fetchall()
            else:
                rows = conn.execute(
                    "SELECT id, record FROM corrections WHERE parent_dmp_id = ? "
                    "OR result_dmp_id = ? ORDER BY id",
                    (int(dmp_id), int(dmp_id)),
                ).fetchall()
        return [self._correction_from_row(r) for r in rows]

    # -- sessions ---------------------------------------------------------------------------

    def save_session(
        self,
        *,
        state: str,
        session_id: int | None = None,
        ids: Mapping[str, int | None] | None = None,
        pending_mark: PendingMark | float | None = None,
        data: Mapping[str, Any] | None = None,
        event: str | None = None,
        event_data: Mapping[str, Any] | None = None,
    ) -> SessionRecord:
        """Write the session's whole current state (and optionally append one history event),
        in one transaction. ``session_id=None`` creates a new session.

        ``ids``, ``pending_mark`` and ``data`` replace the stored values (``None`` = empty /
        no mark). ``event`` appends ``SessionEvent(name=event, from_state=<previous state>,
        to_state=state, data=event_data)``. Returns the stored session with its history.
        """
        if isinstance(pending_mark, int | float) and not isinstance(pending_mark, bool):
            pending_mark = PendingMark(time=float(pending_mark))
        now = utcnow()
        draft = validate_record(
            SessionRecord,
            {
                "id": session_id or 0,
                "state": state,
                "ids": dict(ids or {}),
                "pending_mark": pending_mark,
                "data": _jsonable(dict(data or {})),
                "created_at": now,
                "updated_at": now,
            },
            "session record",
        )
        mark = None if draft.pending_mark is None else draft.pending_mark.model_dump_json()
        with self._write() as conn:
            if session_id is None:
                cur = conn.execute(
                    "INSERT INTO sessions(created_at, updated_at, state, ids, pending_mark, data) "
                    "VALUES (?,?,?,?,?,?)",
                    (
                        _ts(now),
                        _ts(now),
                        draft.state,
                        json.dumps(draft.ids),
                        mark,
                        json.dumps(draft.data),
                    ),
                )
                assert cur.lastrowid is not None
                sid = int(cur.lastrowid)
                previous = None
            else:
                sid = int(session_id)
                row = conn.execute("SELECT state FROM sessions WHERE id = ?", (sid,)).fetchone()
                if row is None:
                    raise RecordNotFound(f"no session with id {sid} in the library {self.path}")
                previous = row[0]
                conn.execute(
                    "UPDATE sessions SET updated_at = ?, state = ?, ids = ?, pending_mark = ?, "
                    "data = ? WHERE id = ?",
                    (
                        _ts(now),
                        draft.state,
                        json.dumps(draft.ids),
                        mark,
                        json.dumps(draft.data),
                        sid,
                    ),
                )
            if event is not None:
                self.append_event(
                    sid, event, data=event_data, from_state=previous, to_state=draft.state
                )
            return self.load_session(sid)

    def append_event(
        self,
        session_id: int,
        name: str,
        *,
        data: Mapping[str, Any] | None = None,
        from_state: str | None = None,
        to_state: str | None = None,
    ) -> SessionEvent:
        """Append one event to a session's history (append-only); one transaction."""
        at = utcnow()
        with self._write() as conn:
            self._require(conn, "sessions", int(session_id), "session")
            seq = int(
                conn.execute(
                    "SELECT COALESCE(MAX(seq), 0) + 1 FROM session_events WHERE session_id = ?",
                    (int(session_id),),
                ).fetchone()[0]
            )
            ev = validate_record(
                SessionEvent,
                {
                    "seq": seq,
                    "at": at,
                    "name": name,
                    "from_state": from_state,
                    "to_state": to_state,
                    "data": _jsonable(dict(data or {})),
                },
                "session event",
            )
            conn.execute(
                "INSERT INTO session_events(session_id, seq, at, name, from_state, to_state, data) "
                "VALUES (?,?,?,?,?,?,?)",
                (
                    int(session_id),
                    seq,
                    _ts(at),
                    ev.name,
                    ev.from_state,
                    ev.to_state,
                    json.dumps(ev.data),
                ),
            )
        return ev

    def load_session(self, session_id: int, *, events: bool = True) -> SessionRecord:
        """The session with id ``session_id`` and (unless ``events=False``) its history."""
        with self._read() as conn:
            row = conn.execute(
                "SELECT id, created_at, updated_at, state, ids, pending_mark, data FROM sessions "
                "WHERE id = ?",
                (int(session_id),),
            ).fetchone()
            if row is None:
                raise RecordNotFound(f"no session with id {session_id} in the library {self.path}")
            ev_rows = (
                conn.execute(
                    "SELECT seq, at, name, from_state, to_state, data FROM session_events "
                    "WHERE session_id = ? ORDER BY seq",
                    (int(session_id),),
                ).fetchall()
                if events
                else []
            )
        id_, created_at, updated_at, state, ids, mark, data = row
        what = f"session {id_} in {self.path}"
        try:
            doc = {
                "id": id_,
                "created_at": created_at,
                "updated_at": updated_at,
                "state": state,
                "ids": json.loads(ids),
                "pending_mark": None if mark is None else json.loads(mark),
                "data": json.loads(data),
                "events": [
                    {
                        "seq": e[0],
                        "at": e[1],
                        "name": e[2],
                        "from_state": e[3],
                        "to_state": e[4],
                        "data": json.loads(e[5]),
                    }
                    for e in ev_rows
                ],
            }
        except ValueError as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        return validate_record(SessionRecord, doc, what)

    def latest_session(self) -> SessionRecord | None:
        """The most recently updated session (with its history), or ``None``."""
        with self._read() as conn:
            row = conn.execute(
                "SELECT id FROM sessions ORDER BY updated_at DESC, id DESC LIMIT 1"
            ).fetchone()
        return None if row is None else self.load_session(int(row[0]))

    def list_sessions(self) -> list[SessionRecord]:
        """All sessions, by id, without their histories."""
        with self._read() as conn:
            ids = [int(r[0]) for r in conn.execute("SELECT id FROM sessions ORDER BY id")]
        return [self.load_session(i, events=False) for i in ids]


@dataclass(frozen=True)
class ImportResult:
    """What :meth:`Library.import_dmp` did: the record, and whether it is new."""

    record: DmpRecord
    created: bool


def _jsonable(value: Any) -> Any:
    """``value`` with numpy arrays/scalars turned into lists/floats (for JSON columns)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


__all__ = [
    "APPLICATION_ID",
    "DB_ENV_VAR",
    "DEFAULT_TIMEOUT",
    "MIGRATIONS",
    "ORIGINS",
    "SCHEMA_VERSION",
    "ImportResult",
    "Library",
    "decode_arrays",
    "default_library_path",
    "encode_arrays",
    "resolve_library_path",
]
