"""The storage seam: each dialect's specifics are in one backend module (SQLite's in
``sqlite.py``, PostgreSQL's in ``postgres.py``), and the library is plain parts over its
connection object (no mixins), whose public methods are the parts' own."""

from __future__ import annotations

import ast
import functools
import inspect
from pathlib import Path

import dmp_teach.storage as storage
from dmp_teach.storage import Library, LibraryStore
from dmp_teach.storage.connection import BackendConnection
from dmp_teach.storage.dmps import DmpTables
from dmp_teach.storage.postgres import PostgresConnection
from dmp_teach.storage.protocol import Backend
from dmp_teach.storage.records import RecordTables
from dmp_teach.storage.sessions import SessionTables
from dmp_teach.storage.sqlite import SqliteConnection

PACKAGE = Path(storage.__file__).parent.parent
BACKEND = Path(inspect.getfile(SqliteConnection))
PG_BACKEND = Path(inspect.getfile(PostgresConnection))
#: Words of PostgreSQL's dialect that portable SQL never needs.
PG_WORDS = ("RETURNING", "BYTEA", "IDENTITY", "pg_", "%s", "plpgsql", "ON CONFLICT")


@functools.cache
def _tree(path: Path) -> ast.Module:
    """The parsed module (each file parsed once for every scan of this file)."""
    return ast.parse(path.read_text(), str(path))


def _sqlite_uses(path: Path) -> list[str]:
    """``import sqlite3`` and SQL statements that begin with ``PRAGMA``, by line."""
    found = []
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import) and any(a.name == "sqlite3" for a in node.names):
            found.append(f"{node.lineno}: import sqlite3")
        elif isinstance(node, ast.ImportFrom) and node.module == "sqlite3":
            found.append(f"{node.lineno}: from sqlite3")
        elif isinstance(node, ast.Constant) and str(node.value).upper().startswith("PRAGMA "):
            found.append(f"{node.lineno}: PRAGMA")
    return found


def test_the_scan_sees_sqlite_code() -> None:
    assert _sqlite_uses(BACKEND)  # the backend has them: the scan can fail


def test_only_the_backend_module_speaks_sqlite() -> None:
    hits = [
        f"{path.relative_to(PACKAGE)}:{hit}"
        for path in sorted(PACKAGE.rglob("*.py"))
        if path != BACKEND
        for hit in _sqlite_uses(path)
    ]
    assert hits == []


def _postgres_uses(path: Path) -> list[str]:
    """``import psycopg`` and (in the storage package) string constants with a word of
    PostgreSQL's dialect, by line."""
    words = PG_WORDS if path.is_relative_to(PACKAGE / "storage") else ()
    found = []
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            if any(n.split(".")[0] == "psycopg" for n in names):
                found.append(f"{node.lineno}: import psycopg")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            found += [f"{node.lineno}: {w}" for w in words if w in node.value]
    return found


def test_only_the_postgres_module_speaks_postgresql() -> None:
    assert _postgres_uses(PG_BACKEND)  # the scan can fail
    hits = [
        f"{path.relative_to(PACKAGE)}:{hit}"
        for path in sorted(PACKAGE.rglob("*.py"))
        if path != PG_BACKEND
        for hit in _postgres_uses(path)
    ]
    assert hits == []


def test_both_backends_are_backends() -> None:
    for backend in (SqliteConnection, PostgresConnection):
        for name in ("read", "write", "transaction", "require", "insert", "reset_ids"):
            assert callable(getattr(backend, name)), (backend, name)
        assert backend.dialect in ("sqlite", "postgresql")
    assert {"location", "read", "write", "insert", "require"} <= set(dir(Backend))


def test_the_parts_are_plain_classes_over_one_connection() -> None:
    for part in (DmpTables, RecordTables, SessionTables, Library, BackendConnection):
        assert part.__bases__ == (object,), part
    for backend in (SqliteConnection, PostgresConnection):  # one shared half, no mixins
        assert backend.__bases__ == (BackendConnection,), backend
    names = {
        name
        for name, _ in inspect.getmembers(LibraryStore)
        if not name.startswith("_") and name in LibraryStore.__dict__
    }
    owners = {DmpTables, RecordTables, SessionTables, SqliteConnection, BackendConnection}
    for name in sorted(names - {"location"}):
        wrapped = getattr(getattr(Library, name), "__wrapped__", None)
        assert wrapped is not None and any(vars(o).get(name) is wrapped for o in owners), name


def test_a_library_is_its_parts_on_one_connection(tmp_path: Path) -> None:
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        assert isinstance(lib, LibraryStore)
        db = lib._db
        assert lib._dmps._db is db and lib._records._db is db and lib._sessions._db is db
        assert lib._records._dmps is lib._dmps
        assert lib.path == db.path and lib.schema_version == db.schema_version
    assert db._conn is None  # closing the library closed its connection
