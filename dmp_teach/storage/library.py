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

import functools
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Concatenate, ParamSpec, Self, TypeVar

from dmp_teach.storage.dmps import DmpTables, ImportResult
from dmp_teach.storage.models import ORIGINS
from dmp_teach.storage.records import RecordTables
from dmp_teach.storage.schema import (
    APPLICATION_ID,
    DB_ENV_VAR,
    DEFAULT_TIMEOUT,
    MIGRATIONS,
    SCHEMA_VERSION,
    decode_arrays,
    default_library_path,
    encode_arrays,
    is_library_file,
    library_url_path,
    resolve_library_path,
)
from dmp_teach.storage.sessions import SessionTables
from dmp_teach.storage.sqlite import SqliteConnection

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _part(
    part: str, method: Callable[Concatenate[Any, _P], _R]
) -> Callable[Concatenate[Library, _P], _R]:
    """``Library.<name>`` calling ``method`` of the library's part ``part`` (``"_dmps"`` ...)."""
    name = method.__name__

    @functools.wraps(method)
    def call(self: Library, /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        bound: Callable[_P, _R] = getattr(getattr(self, part), name)
        return bound(*args, **kwargs)

    return call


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
    readonly : bool
        Open an existing library for reading only (see
        :class:`~dmp_teach.storage.sqlite.SqliteConnection`).

    Plain parts over one connection object: the backend
    (:class:`~dmp_teach.storage.sqlite.SqliteConnection`, every SQLite specific), the DMPs
    (:class:`~dmp_teach.storage.dmps.DmpTables`), the trajectories, corrections and lineage
    (:class:`~dmp_teach.storage.records.RecordTables`) and the sessions
    (:class:`~dmp_teach.storage.sessions.SessionTables`); each public method is its part's.
    The object is thread-safe (one connection behind a lock) and a context manager.
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        timeout: float = DEFAULT_TIMEOUT,
        create: bool = True,
        readonly: bool = False,
    ) -> None:
        self._db = SqliteConnection(path, timeout=timeout, create=create, readonly=readonly)
        self._dmps = DmpTables(self._db)
        self._records = RecordTables(self._db, self._dmps)
        self._sessions = SessionTables(self._db)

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

    # -- the connection ---------------------------------------------------------------------

    @property
    def path(self) -> Path:
        """The library file."""
        return self._db.path

    @property
    def timeout(self) -> float:
        """Seconds to wait for another process's lock."""
        return self._db.timeout

    @property
    def readonly(self) -> bool:
        """Whether every write is refused."""
        return self._db.readonly

    @property
    def _conn(self) -> Any:
        # the backend's raw connection (the storage tests inject faults through it)
        return self._db._conn

    @_conn.setter
    def _conn(self, value: Any) -> None:
        self._db._conn = value

    @property
    def schema_version(self) -> int:
        """The file's schema version."""
        return self._db.schema_version

    close = _part("_db", SqliteConnection.close)
    integrity_check = _part("_db", SqliteConnection.integrity_check)
    transaction = _part("_db", SqliteConnection.transaction)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return repr(self._db).replace(type(self._db).__name__, type(self).__name__, 1)

    # -- DMPs -------------------------------------------------------------------------------

    add_dmp = _part("_dmps", DmpTables.add_dmp)
    get_dmp = _part("_dmps", DmpTables.get_dmp)
    list_dmps = _part("_dmps", DmpTables.list_dmps)
    unreadable_dmps = _part("_dmps", DmpTables.unreadable_dmps)
    children = _part("_dmps", DmpTables.children)
    find_dmps_by_hash = _part("_dmps", DmpTables.find_dmps_by_hash)
    derive_dmp = _part("_dmps", DmpTables.derive_dmp)
    dependents = _part("_dmps", DmpTables.dependents)
    delete_dmp = _part("_dmps", DmpTables.delete_dmp)
    restore_dmp = _part("_dmps", DmpTables.restore_dmp)
    export_dmp = _part("_dmps", DmpTables.export_dmp)
    import_dmp = _part("_dmps", DmpTables.import_dmp)

    # -- trajectories, corrections, lineage -------------------------------------------------

    add_trajectory = _part("_records", RecordTables.add_trajectory)
    get_trajectory = _part("_records", RecordTables.get_trajectory)
    list_trajectories = _part("_records", RecordTables.list_trajectories)
    unreadable_trajectories = _part("_records", RecordTables.unreadable_trajectories)
    add_correction = _part("_records", RecordTables.add_correction)
    add_correction_result = _part("_records", RecordTables.add_correction_result)
    get_correction = _part("_records", RecordTables.get_correction)
    list_corrections = _part("_records", RecordTables.list_corrections)
    correction_of = _part("_records", RecordTables.correction_of)
    lineage = _part("_records", RecordTables.lineage)

    # -- sessions ---------------------------------------------------------------------------

    save_session = _part("_sessions", SessionTables.save_session)
    append_event = _part("_sessions", SessionTables.append_event)
    load_session = _part("_sessions", SessionTables.load_session)
    latest_session = _part("_sessions", SessionTables.latest_session)
    list_sessions = _part("_sessions", SessionTables.list_sessions)


def open_library(
    url: str | os.PathLike[str] | None = None,
    *,
    create: bool = True,
    readonly: bool = False,
    timeout: float = DEFAULT_TIMEOUT,
) -> Library:
    """The library at ``url``: a file path or a ``sqlite:///FILE`` URL (the same file), ``None``
    for :func:`default_library_path`; the one way every front end opens one (``--db``).

    The URL's scheme picks the backend (:data:`~dmp_teach.storage.schema.LIBRARY_SCHEMES`;
    SQLite is the only one today, so the result is a :class:`Library`, which satisfies
    :class:`~dmp_teach.storage.protocol.LibraryStore`). ``create``, ``readonly`` and
    ``timeout`` as for :class:`Library`.

    Raises
    ------
    StorageError
        A URL of another backend, a missing library with ``create=False``, a file that is not
        a dmp-teach library, a busy or newer one.
    """
    if isinstance(url, str):
        library_url_path(url)  # an unknown backend fails here, naming the known ones
    return Library.open(url, create=create, readonly=readonly, timeout=timeout)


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
    "is_library_file",
    "open_library",
    "resolve_library_path",
]
