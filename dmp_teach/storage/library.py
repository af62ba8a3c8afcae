"""The DMP library: DMPs, trajectories, corrections and sessions in one SQLite file (the
embedded default) or one PostgreSQL database shared by several cells
(:mod:`dmp_teach.storage.postgres`, the same guarantees in its words).

See the package docstring (:mod:`dmp_teach.storage`) for the API overview and
``docs/library.md`` for the file format, schema version and migrations.

Crash safety (SQLite)
---------------------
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Concatenate, ParamSpec, Self, TypeVar

from dmp_teach.storage.dmps import DmpTables, ImportResult
from dmp_teach.storage.models import ORIGINS
from dmp_teach.storage.protocol import Backend
from dmp_teach.storage.records import RecordTables
from dmp_teach.storage.schema import (
    APPLICATION_ID,
    DB_ENV_VAR,
    DEFAULT_TIMEOUT,
    MIGRATIONS,
    SCHEMA_VERSION,
    decode_arrays,
    default_library_path,
    default_library_url,
    encode_arrays,
    is_library_file,
    library_backend,
    redact_url,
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
    """A dmp-teach library (see :mod:`dmp_teach.storage`): an SQLite file, or over any
    backend connection (``backend``; :func:`open_library` gives the one of a URL).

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
    backend : Backend, optional
        An open backend connection to use instead of the file ``path`` (the other parameters
        are then ignored), e.g. a :class:`~dmp_teach.storage.postgres.PostgresConnection`.

    Plain parts over one connection object: the backend
    (:class:`~dmp_teach.storage.sqlite.SqliteConnection`, every SQLite specific, or
    :class:`~dmp_teach.storage.postgres.PostgresConnection`, every PostgreSQL one), the DMPs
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
        backend: Backend | None = None,
    ) -> None:
        self._db: Backend
        if backend is not None:
            self._db = backend
        else:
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
        """The library file (a server library has none: :class:`StorageError`)."""
        path: Path = getattr(self._db, "path")  # noqa: B009  (a server backend raises)
        return path

    @property
    def location(self) -> str:
        """Where the library is: its file, or its server URL without a password."""
        return self._db.location

    @property
    def backend(self) -> str:
        """The backend's dialect: ``"sqlite"`` or ``"postgresql"``."""
        return str(getattr(self._db, "dialect", "sqlite"))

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
        return getattr(self._db, "_conn")  # noqa: B009

    @_conn.setter
    def _conn(self, value: Any) -> None:
        setattr(self._db, "_conn", value)  # noqa: B010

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
    """The library at ``url``; the one way every front end opens one (``--db``).

    ``url`` is a file path or a ``sqlite:///FILE`` URL (the same file), a
    ``postgresql://USER@HOST/DBNAME`` URL (a library on a PostgreSQL server, shared by several
    cells; needs ``pip install 'dmp-teach[postgres]'``), or ``None`` for
    :func:`default_library_url` (``$DMP_TEACH_DB``, which may be either, else the user data
    directory). The URL's scheme picks the backend
    (:data:`~dmp_teach.storage.schema.LIBRARY_SCHEMES`); the result satisfies
    :class:`~dmp_teach.storage.protocol.LibraryStore` whichever it is. ``create``,
    ``readonly`` and ``timeout`` as for :class:`Library`.

    Raises
    ------
    StorageError
        A URL of another backend, a missing library with ``create=False``, a file or database
        that is not a dmp-teach library, a busy or newer one, a server that cannot be reached,
        psycopg not installed.
    """
    target = default_library_url() if url is None else url
    if library_backend(target) == "postgresql":
        from dmp_teach.storage.postgres import PostgresConnection

        assert isinstance(target, str)
        db = PostgresConnection(target, create=create, readonly=readonly, timeout=timeout)
        return Library(backend=db)
    # the default (url None) is opened as the default: its directory is made with the library
    # on a fresh machine, where a directory given explicitly must exist
    return Library.open(url, create=create, readonly=readonly, timeout=timeout)


@dataclass(frozen=True)
class LibraryLocation:
    """Where a library URL or path points, without opening it (:func:`locate_library`).

    ``url`` as given (``None``: the default); ``file`` the SQLite file, ``None`` for a library
    on a server; ``display`` for messages (the file, or the URL without its password).
    """

    url: str | os.PathLike[str] | None
    file: Path | None
    display: str
    timeout: float = DEFAULT_TIMEOUT

    def exists(self) -> bool:
        """Whether the library exists: its file, or its tables in the server's database
        (asks the server; refuses what :func:`open_library` refuses). Writes nothing."""
        if self.file is not None:
            return self.file.exists()
        from dmp_teach.storage.postgres import library_exists

        assert isinstance(self.url, str)
        return library_exists(self.url, timeout=self.timeout)


def locate_library(url: str | os.PathLike[str] | None = None) -> LibraryLocation:
    """The :class:`LibraryLocation` of ``url`` (as :func:`open_library` reads it)."""
    target = default_library_url() if url is None else url
    if library_backend(target) == "postgresql":
        return LibraryLocation(url=target, file=None, display=redact_url(str(target)))
    file = resolve_library_path(target)
    return LibraryLocation(url=target, file=file, display=str(file))


__all__ = [
    "APPLICATION_ID",
    "DB_ENV_VAR",
    "DEFAULT_TIMEOUT",
    "MIGRATIONS",
    "ORIGINS",
    "SCHEMA_VERSION",
    "ImportResult",
    "Library",
    "LibraryLocation",
    "decode_arrays",
    "default_library_path",
    "encode_arrays",
    "is_library_file",
    "locate_library",
    "open_library",
    "resolve_library_path",
]
