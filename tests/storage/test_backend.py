"""The storage seam: the SQLite specifics are one backend module, and the library is plain parts
over its connection object (no mixins), whose public methods are the parts' own."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import dmp_teach.storage as storage
from dmp_teach.storage import Library, LibraryStore
from dmp_teach.storage.dmps import DmpTables
from dmp_teach.storage.records import RecordTables
from dmp_teach.storage.sessions import SessionTables
from dmp_teach.storage.sqlite import SqliteConnection

PACKAGE = Path(storage.__file__).parent.parent
BACKEND = Path(inspect.getfile(SqliteConnection))


def _sqlite_uses(path: Path) -> list[str]:
    """``import sqlite3`` and SQL statements that begin with ``PRAGMA``, by line."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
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


def test_the_parts_are_plain_classes_over_one_connection() -> None:
    for part in (DmpTables, RecordTables, SessionTables, Library, SqliteConnection):
        assert part.__bases__ == (object,), part
    names = {
        name
        for name, _ in inspect.getmembers(LibraryStore)
        if not name.startswith("_") and name in LibraryStore.__dict__
    }
    owners = {DmpTables, RecordTables, SessionTables, SqliteConnection}
    for name in sorted(names - {"path"}):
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
