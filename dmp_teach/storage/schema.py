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
MIGRATIONS: dict[int, Callable[[Any], None]] = {}  # each takes the backend's connection


# --------------------------------------------------------------------------------------------
# paths and array encoding
# --------------------------------------------------------------------------------------------


def default_library_path() -> Path:
    """``$DMP_TEACH_DB`` if set, else ``<user data dir>/dmp-teach/library.sqlite3``."""
    env = os.environ.get(DB_ENV_VAR)
    if env:
        return Path(env).expanduser()
    return Path(platformdirs.user_data_dir("dmp-teach")) / "library.sqlite3"


#: The URL schemes of the library backends this dmp-teach has (``sqlite:///FILE``).
LIBRARY_SCHEMES = ("sqlite",)


def library_url_path(url: str) -> Path | None:
    """The file of a ``sqlite:///FILE`` URL (``sqlite:///lib.db`` relative,
    ``sqlite:////abs/lib.db`` absolute, as SQLAlchemy writes them); ``None`` for a plain path.

    Raises
    ------
    StorageError
        A URL of a backend this dmp-teach does not have, or a ``sqlite:`` URL without a file.
    """
    scheme, sep, rest = url.partition("://")
    if not sep or re.fullmatch(r"[A-Za-z][A-Za-z0-9+.-]+", scheme) is None:  # a plain path
        return None
    backend = scheme.lower().split("+")[0]
    if backend not in LIBRARY_SCHEMES:
        raise StorageError(
            f"no library backend for {scheme!r} URLs in this dmp-teach (it has "
            f"{', '.join(f'{k}:///FILE' for k in LIBRARY_SCHEMES)}, or a plain file path)",
            param="db",
        )
    if not rest.startswith("/") or rest in ("/", "/:memory:"):
        raise StorageError(
            f"{url!r}: a library URL names its file as sqlite:///FILE (three slashes, then the "
            "path: sqlite:////abs/lib.sqlite3 for an absolute one)",
            param="db",
        )
    return Path(rest[1:]).expanduser()


def resolve_library_path(path: str | os.PathLike[str] | None = None) -> Path:
    """``path`` (a file path or a ``sqlite:///FILE`` URL) if given, else
    :func:`default_library_path`."""
    if path is None:
        return default_library_path()
    from_url = library_url_path(path) if isinstance(path, str) else None
    return from_url if from_url is not None else Path(path).expanduser()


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
