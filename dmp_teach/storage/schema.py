"""The library file's schema, its identity constants, paths and array encoding.

See ``docs/library.md`` for the format; :mod:`dmp_teach.storage.library` for the API.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import platformdirs

from dmp_teach.dmp.parameters import jsonable
from dmp_teach.errors import StorageError
from dmp_teach.storage.held import read_head
from dmp_teach.storage.models import PrimitiveDocument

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


#: ``MIGRATIONS[v]`` upgrades a library from schema ``v`` to ``v + 1`` (run inside the
#: migration transaction, on the backend's connection: portable SQL with ``?`` parameters,
#: :class:`~dmp_teach.storage.protocol.SqlConnection`; a step whose DDL differs between the
#: dialects asks ``conn.dialect``). Version 1 is the first schema, so there is none yet. The
#: tables of each version are written out per dialect in the backend modules
#: (:data:`dmp_teach.storage.sqlite.SCHEMA_V1`, :data:`dmp_teach.storage.postgres.SCHEMA_V1`).
MIGRATIONS: dict[int, Callable[[Any], None]] = {}


# --------------------------------------------------------------------------------------------
# paths and array encoding
# --------------------------------------------------------------------------------------------


def default_library_url() -> str | Path:
    """``$DMP_TEACH_DB`` if set (a path or a URL), else
    ``<user data dir>/dmp-teach/library.sqlite3``."""
    env = os.environ.get(DB_ENV_VAR)
    if env:
        return env if library_backend(env) != "sqlite" else _file_of(env)
    return Path(platformdirs.user_data_dir("dmp-teach")) / "library.sqlite3"


def default_library_path() -> Path:
    """The file of :func:`default_library_url` (a ``StorageError`` when ``$DMP_TEACH_DB``
    names a server library)."""
    url = default_library_url()
    if isinstance(url, str):
        raise StorageError(
            f"${DB_ENV_VAR} names a library on a server ({redact_url(url)}), not a file",
            param="db",
        )
    return url


def _file_of(path: str) -> Path:
    from_url = library_url_path(path)
    return from_url if from_url is not None else Path(path).expanduser()


#: The URL schemes of the library backends this dmp-teach has: ``sqlite:///FILE`` and
#: ``postgresql://[user[:password]@][host][:port]/dbname[?param=value...]`` (libpq's URL;
#: ``postgres://`` is the same).
LIBRARY_SCHEMES = ("sqlite", "postgresql")
_SCHEME_ALIASES = {"postgres": "postgresql"}


def library_backend(url: str | os.PathLike[str] | None) -> str:
    """The backend (one of :data:`LIBRARY_SCHEMES`) of a library URL or path: ``"sqlite"``
    for a plain path, ``None`` (the default library) and ``sqlite:`` URLs.

    Raises
    ------
    StorageError
        A URL of a backend this dmp-teach does not have.
    """
    if url is None or not isinstance(url, str):
        return "sqlite"
    scheme, sep, _rest = url.partition("://")
    if not sep or re.fullmatch(r"[A-Za-z][A-Za-z0-9+.-]+", scheme) is None:  # a plain path
        return "sqlite"
    backend = scheme.lower().split("+")[0]
    backend = _SCHEME_ALIASES.get(backend, backend)
    if backend not in LIBRARY_SCHEMES:
        raise StorageError(
            f"no library backend for {scheme!r} URLs in this dmp-teach (it has sqlite:///FILE, "
            "postgresql://USER@HOST/DBNAME, or a plain file path)",
            param="db",
        )
    return backend


def library_url_path(url: str) -> Path | None:
    """The file of a ``sqlite:///FILE`` URL (``sqlite:///lib.db`` relative,
    ``sqlite:////abs/lib.db`` absolute, as SQLAlchemy writes them); ``None`` for a plain path.

    Raises
    ------
    StorageError
        A URL of a backend this dmp-teach does not have, a server URL (``postgresql://``: no
        file), or a ``sqlite:`` URL without a file.
    """
    backend = library_backend(url)
    scheme, sep, rest = url.partition("://")
    if backend == "sqlite" and (
        not sep or re.fullmatch(r"[A-Za-z][A-Za-z0-9+.-]+", scheme) is None
    ):
        return None  # a plain path
    if backend != "sqlite":
        raise StorageError(f"{redact_url(url)} is a library on a server, not a file", param="db")
    if not rest.startswith("/") or rest in ("/", "/:memory:"):
        raise StorageError(
            f"{url!r}: a library URL names its file as sqlite:///FILE (three slashes, then the "
            "path: sqlite:////abs/lib.sqlite3 for an absolute one)",
            param="db",
        )
    return Path(rest[1:]).expanduser()


def redact_url(url: str) -> str:
    """``url`` without its password (``postgresql://user:***@host/db``), for messages."""
    return re.sub(r"^([A-Za-z][A-Za-z0-9+.-]*://[^:/@?#]*):[^@/?#]*@", r"\1:***@", url)


def resolve_library_path(path: str | os.PathLike[str] | None = None) -> Path:
    """``path`` (a file path or a ``sqlite:///FILE`` URL) if given, else
    :func:`default_library_path` (a ``StorageError`` for a server URL: it has no file)."""
    if path is None:
        return default_library_path()
    return _file_of(path) if isinstance(path, str) else Path(path).expanduser()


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
        head = read_head(p)  # never drops this process's SQLite locks on a library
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


def _dmp_document(dmp: Any) -> Any:
    if isinstance(dmp, PrimitiveDocument):
        return dmp
    if hasattr(dmp, "to_dict"):
        return dmp.to_dict()
    return dmp


_jsonable = jsonable  # one converter for JSON columns and DMP documents (dmp.parameters)
