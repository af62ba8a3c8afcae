"""The PostgreSQL backend on a real (throwaway) server, and ``library copy`` between backends.

The library's contract (records, lineage, undo, sessions, transactions, concurrent writers,
SIGKILL) runs on both backends in ``test_library.py``, ``test_reliability.py`` and
``test_cli.py``; here: what only a server has (its refusals, reaching it, the writers' lock,
migrations) and moving a library between backends.
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path
from typing import Any

import psycopg
import pytest

from dmp_teach.cli import main
from dmp_teach.errors import StorageError
from dmp_teach.storage import Library, open_library
from dmp_teach.storage import postgres as postgres_module
from dmp_teach.storage import schema as schema_module
from dmp_teach.storage.postgres import PostgresConnection
from dmp_teach.storage.schema import APPLICATION_ID
from dmp_teach.storage.transfer import _read_all

from .conftest import dmp_doc, trajectory
from .pgserver import PgServer


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _raw(url: str) -> psycopg.Connection[Any]:
    return psycopg.connect(url, autocommit=True)


def _tables(url: str) -> list[str]:
    with _raw(url) as conn:
        rows = conn.execute(
            "SELECT table_name FROM information_schema.tables "
            "WHERE table_schema = current_schema() ORDER BY 1"
        ).fetchall()
    return [r[0] for r in rows]


# -- installing and reaching the server ------------------------------------------------------


def test_psycopg_is_imported_only_when_a_server_library_is_opened() -> None:
    """The core install has no psycopg: the one ``import psycopg`` of the package is inside a
    function of the backend module (run when a ``postgresql://`` library is opened)."""
    found = []  # (test_backend.py: no other module of the package imports psycopg)
    tree = ast.parse(Path(postgres_module.__file__).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            for inner in ast.walk(node):
                if isinstance(inner, ast.Import) and any(a.name == "psycopg" for a in inner.names):
                    found.append(node.name)
    top = [
        n
        for n in tree.body
        if isinstance(n, ast.Import | ast.ImportFrom)
        and "psycopg" in ([a.name for a in n.names] + [getattr(n, "module", "") or ""])
    ]
    assert found == ["_psycopg"] and top == []


def test_without_psycopg_a_server_url_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "psycopg", None)  # import psycopg: ImportError
    code, _, err = run(capsys, "library", "list", "--db", "postgresql://cell@db.example/dmps")
    assert code == 2 and err.count("\n") == 1
    assert "needs the psycopg package" in err and "pip install 'dmp-teach[postgres]'" in err


def test_a_server_that_cannot_be_reached_is_one_line(
    capsys: pytest.CaptureFixture[str], pg_server: PgServer, tmp_path: Path
) -> None:
    nowhere = f"postgresql://dmp@/postgres?host={tmp_path}"  # no server on that socket
    code, _, err = run(capsys, "library", "list", "--db", nowhere)
    assert code == 2 and err.count("\n") == 1 and "cannot open the library" in err
    assert "is the server running" in err and "Traceback" not in err
    code, _, err = run(capsys, "library", "info", "--db", pg_server.url("no_such_db"))
    assert code == 2 and err.count("\n") == 1 and "createdb" in err
    secret = pg_server.url().replace("dmp@", "dmp:hunter2@")
    with pytest.raises(StorageError) as info:
        open_library(secret.replace(str(pg_server.base), str(tmp_path)))
    assert "hunter2" not in str(info.value) and "dmp:***@" in str(info.value)


def test_the_environment_variable_can_name_a_server_library(
    pg_server: PgServer, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    url = pg_server.new_schema()
    monkeypatch.setenv("DMP_TEACH_DB", url)
    code, out, _ = run(capsys, "library", "list")
    assert code == 0 and "the library is empty (no library in postgresql://dmp@/" in out
    assert _tables(url) == []  # listing made nothing
    code, out, _ = run(capsys, "library", "info", "--json")
    assert code == 0 and json.loads(out) == {"path": url, "exists": False, "backend": "postgresql"}
    with open_library() as lib:  # $DMP_TEACH_DB: the first save makes the library
        assert lib.location == url and lib.backend == "postgresql"
        lib.add_trajectory(trajectory())
    code, out, _ = run(capsys, "library", "info", "--json")
    assert json.loads(out)["trajectories"] == 1 and json.loads(out)["schema_version"] == 1
    with pytest.raises(StorageError, match="on a server; it has no file"):
        open_library().path  # noqa: B018


# -- refusals: never written -----------------------------------------------------------------


def _meta(url: str) -> list[tuple[str, str]]:
    with _raw(url) as conn:
        return [tuple(r) for r in conn.execute("SELECT key, value FROM meta ORDER BY key")]


def test_other_databases_and_newer_libraries_are_refused_and_never_written(
    pg_server: PgServer,
) -> None:
    foreign = pg_server.new_schema()
    with _raw(foreign) as conn:
        conn.execute("CREATE TABLE parts (x int)")
    other = pg_server.new_schema()
    with _raw(other) as conn:
        conn.execute("CREATE TABLE meta (key text, value text)")
        conn.execute("INSERT INTO meta VALUES ('application', 'inventory')")
    newer = pg_server.new_schema()
    with open_library(newer) as lib:
        lib.add_dmp(dmp_doc(), name="a", origin="demonstration")
    with _raw(newer) as conn:
        conn.execute(
            "UPDATE meta SET value = %s WHERE key = 'schema_version'",
            (str(schema_module.SCHEMA_VERSION + 1),),
        )
    cases = [
        (foreign, r"not a dmp-teach library \(schema t_\w+ holds tables parts but no dmp-teach"),
        (other, r"not a dmp-teach library \(its meta table has no dmp-teach entry"),
        (newer, "newer than this dmp-teach understands"),
    ]
    for url, message in cases:
        before = (_tables(url), _meta(url) if url != foreign else None)
        for options in ({}, {"readonly": True}, {"create": False}):
            with pytest.raises(StorageError, match=message):
                open_library(url, **options)  # type: ignore[arg-type]
        assert (_tables(url), _meta(url) if url != foreign else None) == before
    empty = pg_server.new_schema()
    for options in ({"readonly": True}, {"create": False}):
        with pytest.raises(StorageError, match=r"no library in .* created by the first save"):
            open_library(empty, **options)  # type: ignore[arg-type]
    assert _tables(empty) == []
    with pytest.raises(StorageError, match="no schema of its search_path exists"):
        open_library(pg_server.url(schema="never_made"))


def test_read_only_busy_and_the_writers_lock(pg_server: PgServer) -> None:
    url = pg_server.new_schema()
    with open_library(url, timeout=0.3) as lib:
        lib.add_dmp(dmp_doc(), name="a", origin="demonstration")
        with open_library(url, readonly=True) as ro:
            with pytest.raises(StorageError, match="open read-only"):
                ro.add_dmp(dmp_doc(seed=1), name="b", origin="demonstration")
            assert [d.name for d in ro.list_dmps()] == ["a"]
        schema = url.rsplit("%3D", 1)[1]
        with _raw(url) as other:  # another cell in the middle of a save
            other.execute("BEGIN")
            other.execute(
                "SELECT pg_advisory_xact_lock(%s, hashtext(%s))", (APPLICATION_ID, schema)
            )
            with pytest.raises(StorageError, match="library is busy"):
                lib.add_dmp(dmp_doc(seed=1), name="b", origin="demonstration")
            assert [d.name for d in lib.list_dmps()] == ["a"]  # readers are not blocked
            other.execute("ROLLBACK")
        lib.add_dmp(dmp_doc(seed=1), name="b", origin="demonstration")
        assert [d.id for d in lib.list_dmps()] == [1, 2]  # ids from the server, none lost


def test_migration_runs_in_one_transaction(
    pg_server: PgServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    url = pg_server.new_schema()
    with open_library(url) as lib:
        lib.add_dmp(dmp_doc(), name="old", origin="demonstration")

    def broken(conn: Any) -> None:
        conn.execute("ALTER TABLE dmps ADD COLUMN rating INTEGER")
        raise RuntimeError("migration bug")

    monkeypatch.setattr(schema_module, "SCHEMA_VERSION", 2)
    monkeypatch.setattr(schema_module, "MIGRATIONS", {1: broken})
    with pytest.raises(RuntimeError):
        open_library(url)
    assert dict(_meta(url))["schema_version"] == "1"
    with _raw(url) as conn:
        cols = [r[0] for r in conn.execute("SELECT * FROM dmps LIMIT 0").description or []]
    assert "rating" not in cols
    with pytest.raises(StorageError, match="older schema"):
        open_library(url, readonly=True)

    def add_rating(conn: Any) -> None:
        assert conn.dialect == "postgresql"
        conn.execute("ALTER TABLE dmps ADD COLUMN rating INTEGER NOT NULL DEFAULT 0")

    monkeypatch.setattr(schema_module, "MIGRATIONS", {1: add_rating})
    with open_library(url) as lib:
        assert lib.schema_version == 2 and lib.get_dmp(1).name == "old"
    monkeypatch.setattr(schema_module, "SCHEMA_VERSION", 1)
    with pytest.raises(StorageError, match="newer"):
        open_library(url)


# -- library copy ----------------------------------------------------------------------------


def _fill(lib: Library) -> None:
    """Lineage with a correction, a manual edit, a DMP in the trash, a session with history."""
    root = lib.add_dmp(dmp_doc(seed=1), name="teach", origin="demonstration")
    d = lib.add_trajectory(trajectory(kind="deficient"), dmp_id=root.id)
    c = lib.add_trajectory(trajectory(kind="corrective"))
    corr = lib.add_correction(
        parent_dmp_id=root.id,
        deficient_id=d.id,
        corrective_id=c.id,
        mark_time=0.1,
        mark_sample=25,
        auto_cut=30,
        final_cut=28,
        lam=10.0,
        result_dmp=dmp_doc(seed=2),
        merged=trajectory(kind="merged"),
    )
    assert corr.result_dmp_id is not None
    edit = lib.derive_dmp(corr.result_dmp_id, tau=3.0, note="slower")
    lib.delete_dmp(edit.id)
    s = lib.save_session(state="idle", ids={"current_dmp_id": root.id}, event="created")
    lib.save_session(session_id=s.id, state="correcting", pending_mark=0.5, event="reject")


def _snapshot(url: str) -> tuple[Any, ...]:
    with open_library(url, readonly=True) as lib:
        rows = _read_all(lib)
        hashes = [lib.get_dmp(d.id, include_deleted=True).content_hash for d in lib.list_dmps()]
        lineage = [
            [s.dmp.id for s in lib.lineage(d.id)] for d in lib.list_dmps(include_deleted=True)
        ]
    return rows, hashes, lineage


def test_copy_sqlite_to_postgresql_and_back_keeps_everything(
    pg_server: PgServer, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first = str(tmp_path / "cell.sqlite3")
    with open_library(first) as lib:
        _fill(lib)
    shared = pg_server.new_schema()
    code, out, _ = run(capsys, "library", "copy", "--from", first, "--to", shared)
    copied = "copied 3 DMPs, 3 trajectories, 1 correction and 1 session (2 events)"
    assert code == 0 and copied in out
    assert "a new library" in out
    back = str(tmp_path / "back.sqlite3")
    assert run(capsys, "library", "copy", "--from", shared, "--to", back, "--json")[0] == 0
    original = _snapshot(first)
    assert _snapshot(shared) == original == _snapshot(back)  # every row, hash and lineage
    assert len(original[0]["session_events"]) == 2 and original[2][2] == [1, 2, 3]

    code, _, err = run(capsys, "library", "copy", "--from", first, "--to", shared)
    assert code == 2 and err.count("\n") == 1 and "not empty (3 DMPs, 3 trajectories" in err
    assert "DMP ids 1-3; trajectory ids 1-3; correction ids 1; session ids 1" in err
    code, out, _ = run(capsys, "library", "copy", "--from", first, "--to", shared, "--merge")
    assert code == 0 and "copied 0 DMPs" in out and "rows were already there" in out
    with open_library(first) as lib:  # the cell went on teaching; merge brings the new one
        new = lib.add_dmp(dmp_doc(seed=7), name="next", origin="demonstration", parent_id=1)
    assert run(capsys, "library", "copy", "--from", first, "--to", shared, "--merge")[0] == 0
    with open_library(shared) as lib:
        assert [s.dmp.id for s in lib.lineage(new.id)] == [1, new.id]
        later = lib.add_dmp(dmp_doc(seed=8), name="on the server", origin="demonstration")
        assert later.id == new.id + 1  # the server's ids continue after the copied ones
    with open_library(first) as lib:  # now the two differ under the same id
        lib.add_dmp(dmp_doc(seed=9), name="elsewhere", origin="demonstration")
    before = _snapshot(shared)
    code, _, err = run(capsys, "library", "copy", "--from", first, "--to", shared, "--merge")
    assert code == 2 and f"records with the same id differ there (DMP {later.id}" in err
    assert _snapshot(shared) == before
    code, _, err = run(capsys, "library", "copy", "--from", first, "--to", f"sqlite:///{first}")
    assert code == 2 and "the same library" in err


def test_a_failed_copy_leaves_the_target_as_it_was(
    pg_server: PgServer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dmp_teach.storage.sqlite import SqliteConnection
    from dmp_teach.storage.transfer import copy_library

    source = str(tmp_path / "cell.sqlite3")
    with open_library(source) as lib:
        _fill(lib)
    existing = pg_server.new_schema()
    copy_library(source, existing)
    with open_library(source) as lib:
        lib.add_dmp(dmp_doc(seed=6), name="new", origin="demonstration")

    def fail(*_args: object) -> None:
        raise StorageError("the disk went away")  # after every row was inserted

    for backend in (PostgresConnection, SqliteConnection):
        monkeypatch.setattr(backend, "reset_ids", staticmethod(fail))
    new_schema, new_file = pg_server.new_schema(), tmp_path / "new.sqlite3"
    for target in (new_schema, str(new_file)):
        with pytest.raises(StorageError, match="the disk went away"):
            copy_library(source, target)
    assert _tables(new_schema) == [] and not new_file.exists()  # the new libraries are gone
    before = _snapshot(existing)
    with pytest.raises(StorageError, match="the disk went away"):
        copy_library(source, existing, merge=True)
    assert _snapshot(existing) == before and len(before[1]) == 2  # not the new DMP


# -- the teaching session on either backend -------------------------------------------------


def test_a_session_resumes_corrects_and_undoes_on_either_backend(library_url: str) -> None:
    """The workflow over ``open_library(url)``: a session demonstrated and evaluated by one
    connection (cell A) is resumed by another (a restarted process, or cell B), corrected
    there, and undone: the same states, ids and lineage on SQLite and PostgreSQL."""
    from dmp_teach.workflow import TeachingSession
    from tests.workflow.conftest import correct_once, demonstrate
    from tests.workflow.fakes import FakeRobot

    with open_library(library_url) as first:
        robot = FakeRobot()
        session = TeachingSession(robot, first)
        demonstrate(session, robot)
        session.evaluate()
        taught, sid = session.dmp_id, session.session_id
    with open_library(library_url) as second:
        again = TeachingSession.resume(FakeRobot(), second)
        assert (again.session_id, again.state, again.dmp_id) == (sid, "awaiting_verdict", taught)
        assert again.evaluation is not None
        robot2 = FakeRobot()
        robot2.q = again.evaluation.y[-1].copy()
        again.robot = robot2
        correct_once(again, robot2)
        corrected = again.dmp_id
        assert again.state == "ready" and again.dmp_parent_id == taught
        assert [s.dmp.id for s in second.lineage(corrected)] == [taught, corrected]
        assert second.lineage(corrected)[1].correction is not None
        again.undo()
        assert (again.state, again.dmp_id) == ("ready", taught)
    with open_library(library_url, readonly=True) as third:
        stored = third.load_session(sid)
        assert stored.state == "ready" and stored.ids["current_dmp_id"] == taught
        names = [e.name for e in stored.events]
        assert "resume" in names and names[-1] == "undo"
