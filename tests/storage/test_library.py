"""The library: records in and out, lineage, trash, sessions, imports, bad files.

The tests taking ``store`` are the library's contract: they run on every backend (SQLite and
PostgreSQL, ``conftest.BACKENDS``); those taking ``lib`` check the SQLite file itself."""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dmp_teach.errors import InvalidParameters, InvalidRecord, RecordNotFound, StorageError
from dmp_teach.storage import Library, default_library_path
from dmp_teach.storage import library as library_module
from dmp_teach.storage import schema as schema_module
from dmp_teach.storage.models import DmpContext, PendingMark

from .conftest import dmp_doc, trajectory


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# -- DMP records -----------------------------------------------------------------------------


def test_dmp_round_trip_is_exact_and_arrays_are_npy(store: Library) -> None:
    doc = dmp_doc(n_dims=7, n_basis=50, seed=3)
    rec = store.add_dmp(doc, name="insert", origin="demonstration", context={"scenario": "A"})
    assert rec.id >= 1 and rec.context.joint_names == tuple(doc["joint_names"])
    back = store.get_dmp(rec.id)
    assert back.parameters.to_dmp_dict() == doc
    assert back.parameters.weights.tobytes() == np.asarray(doc["weights"]).tobytes()
    assert back == rec and back.content_hash == back.parameters.content_hash()
    assert store.find_dmps_by_hash(rec.content_hash) == [rec.id]
    with store._db.read() as conn:  # the backend's own row: JSON scalars, .npy arrays
        params, blob = conn.execute(
            "SELECT params, arrays FROM dmp_data WHERE dmp_id = ?", (rec.id,)
        ).fetchone()
    assert "weights" not in json.loads(params)
    assert bytes(blob).startswith(b"\x93NUMPY")


def test_list_gives_summaries_in_id_order(store: Library) -> None:
    ids = [
        store.add_dmp(dmp_doc(seed=i), name=f"d{i}", origin="demonstration").id for i in range(5)
    ]
    rows = store.list_dmps()
    assert [r.id for r in rows] == ids
    assert rows[2].name == "d2" and rows[2].n_dims == 3 and rows[2].n_basis == 8
    assert rows[2].tau == pytest.approx(dmp_doc(seed=2)["tau"])


def test_bad_inputs_to_add_dmp(store: Library) -> None:
    with pytest.raises(RecordNotFound, match="parent DMP 99"):
        store.add_dmp(dmp_doc(), name="x", origin="demonstration", parent_id=99)
    with pytest.raises(InvalidRecord, match="origin"):
        store.add_dmp(dmp_doc(), name="x", origin="dream")
    with pytest.raises(InvalidRecord, match="name"):
        store.add_dmp(dmp_doc(), name="", origin="demonstration")
    with pytest.raises(InvalidRecord, match="joint_names"):
        store.add_dmp(dmp_doc(), name="x", origin="import", context=DmpContext(joint_names=("a",)))
    with pytest.raises(InvalidRecord, match="parameters is invalid: tau"):
        store.add_dmp({**dmp_doc(), "tau": 0.0}, name="x", origin="import")
    assert store.list_dmps() == []


def test_corrupt_stored_record_names_the_field(lib: Library) -> None:
    rec = lib.add_dmp(dmp_doc(), name="x", origin="demonstration")
    with sqlite3.connect(lib.path) as raw:
        params = json.loads(raw.execute("SELECT params FROM dmp_data").fetchone()[0])
        params["tau"] = -2.0
        raw.execute("UPDATE dmp_data SET params=?", (json.dumps(params),))
    with pytest.raises(InvalidRecord, match=r"DMP 1 .* parameters\.tau"):
        lib.get_dmp(rec.id)
    with sqlite3.connect(lib.path) as raw:
        raw.execute("UPDATE dmp_data SET arrays=?", (b"garbage",))
    with pytest.raises(InvalidRecord, match="unreadable"):
        lib.get_dmp(rec.id)


def test_lineage_walks_back_with_corrections(store: Library) -> None:
    root = store.add_dmp(dmp_doc(seed=1), name="teach", origin="demonstration")
    d = store.add_trajectory(trajectory(kind="deficient"), dmp_id=root.id)
    c = store.add_trajectory(trajectory(kind="corrective"))
    corr = store.add_correction(
        parent_dmp_id=root.id,
        deficient_id=d.id,
        corrective_id=c.id,
        mark_time=0.1,
        mark_sample=25,
        auto_cut=30,
        final_cut=28,
        cut_time=0.11,
        lam=10.0,
        limits={"velocity": np.array([1.0, 2.0, 3.0])},
        result_dmp=dmp_doc(seed=2),
        merged=trajectory(kind="merged"),
    )
    assert corr.result_dmp_id is not None and corr.merged_id is not None
    assert corr.cut_overridden and corr.limits == {"velocity": [1.0, 2.0, 3.0]}
    fixed = store.get_dmp(corr.result_dmp_id)
    assert fixed.origin == "correction" and fixed.parent_id == root.id and fixed.name == "teach"
    assert store.get_trajectory(corr.merged_id).dmp_id == fixed.id
    edit = store.add_dmp(dmp_doc(seed=3), name="e", origin="manual_edit", parent_id=fixed.id)
    steps = store.lineage(edit.id)
    assert [s.dmp.id for s in steps] == [root.id, fixed.id, edit.id]
    assert steps[0].correction is None and steps[2].correction is None
    assert steps[1].correction == store.get_correction(corr.id)
    assert store.list_corrections(dmp_id=root.id) == [corr]
    assert [k.id for k in store.children(root.id)] == [fixed.id]
    with pytest.raises(RecordNotFound):
        store.lineage(1234)


def test_failed_correction_stores_nothing(store: Library) -> None:
    root = store.add_dmp(dmp_doc(), name="teach", origin="demonstration")
    d = store.add_trajectory(trajectory(kind="deficient"))
    with pytest.raises(RecordNotFound, match="corrective trajectory 77"):
        store.add_correction(
            parent_dmp_id=root.id,
            deficient_id=d.id,
            corrective_id=77,
            mark_time=0.0,
            mark_sample=0,
            auto_cut=1,
            final_cut=1,
            lam=1.0,
            result_dmp=dmp_doc(seed=5),
        )
    assert len(store.list_dmps()) == 1 and store.list_corrections() == []


def test_transaction_is_all_or_nothing(store: Library) -> None:
    with pytest.raises(RuntimeError), store.transaction():
        store.add_dmp(dmp_doc(seed=1), name="a", origin="demonstration")
        store.add_trajectory(trajectory())
        raise RuntimeError("boom")
    assert store.list_dmps() == [] and store.list_trajectories() == []
    with store.transaction():
        store.add_dmp(dmp_doc(seed=1), name="a", origin="demonstration")
        store.add_dmp(dmp_doc(seed=2), name="b", origin="demonstration")
    assert len(store.list_dmps()) == 2
    with store.transaction():
        store.add_dmp(dmp_doc(seed=3), name="c", origin="demonstration")
        with pytest.raises(RuntimeError), store.transaction():  # inner part undone alone
            store.add_dmp(dmp_doc(seed=4), name="d", origin="demonstration")
            raise RuntimeError("inner")
    assert [d.name for d in store.list_dmps()] == ["a", "b", "c"]


def test_delete_refuses_dependents_then_trash_and_restore(store: Library) -> None:
    root = store.add_dmp(dmp_doc(seed=1), name="a", origin="demonstration")
    child = store.add_dmp(dmp_doc(seed=2), name="b", origin="manual_edit", parent_id=root.id)
    traj = store.add_trajectory(trajectory(), dmp_id=root.id)
    message = rf"DMP {child.id} depends on it"
    with pytest.raises(StorageError, match=message):
        store.delete_dmp(root.id)
    assert [t.id for t in store.list_trajectories()] == [traj.id]  # a refusal changes nothing
    store.delete_dmp(child.id)
    assert [d.id for d in store.list_dmps(trash=True)] == [child.id]
    assert [d.id for d in store.list_dmps()] == [root.id]
    with pytest.raises(RecordNotFound, match="restore"):
        store.get_dmp(child.id)
    assert store.get_dmp(child.id, include_deleted=True).deleted
    gone = store.delete_dmp(root.id, force=True)
    assert gone.deleted_at is not None
    assert store.list_trajectories() == []  # its own trajectory went to the trash with it
    with pytest.raises(StorageError, match="already in the trash"):
        store.delete_dmp(root.id)
    store.restore_dmp(child.id)
    assert [s.dmp.id for s in store.lineage(child.id)] == [root.id, child.id]
    assert store.lineage(child.id)[0].dmp.deleted_at is not None
    with pytest.raises(StorageError, match="not in the trash"):
        store.restore_dmp(child.id)


def test_add_dmp_links_its_demonstration_in_the_same_transaction(store: Library) -> None:
    demo = store.add_trajectory(trajectory())
    rec = store.add_dmp(dmp_doc(), name="fitted", origin="demonstration", trajectory_ids=[demo.id])
    assert store.get_trajectory(demo.id).dmp_id == rec.id
    with pytest.raises(InvalidRecord, match=f"already belongs to DMP {rec.id}") as info:
        store.add_dmp(
            dmp_doc(seed=1), name="again", origin="demonstration", trajectory_ids=[demo.id]
        )
    assert info.value.param == "trajectory_ids"
    with pytest.raises(RecordNotFound):
        store.add_dmp(dmp_doc(seed=2), name="x", origin="demonstration", trajectory_ids=[999])
    assert [d.id for d in store.list_dmps()] == [rec.id]  # the refused ones stored nothing


def test_a_dmp_with_only_its_own_trajectories_deletes_and_restores_with_them(
    store: Library,
) -> None:
    rec = store.add_dmp(dmp_doc(seed=1), name="a", origin="demonstration")
    own = [store.add_trajectory(trajectory(), dmp_id=rec.id).id for _ in range(2)]
    other = store.add_trajectory(trajectory()).id
    store.delete_dmp(rec.id)  # no child DMP: no --force needed
    assert [t.id for t in store.list_trajectories()] == [other]
    store.restore_dmp(rec.id)
    assert [t.id for t in store.list_trajectories()] == [*own, other]


def test_derive_requires_matching_goal(store: Library) -> None:
    rec = store.add_dmp(dmp_doc(), name="a", origin="demonstration")
    with pytest.raises(Exception, match="goal has 2 values but DMP 1 has 3 joints"):
        store.derive_dmp(rec.id, goal=[1.0, 2.0])


# -- trajectories ----------------------------------------------------------------------------


def test_trajectory_round_trip(store: Library) -> None:
    tr = trajectory(n=400, n_dims=7)
    rec = store.add_trajectory(tr, source="lead-through", note="first")
    back = store.get_trajectory(rec.id)
    assert back.kind == "demonstration" and back.yd is None
    assert back.t.tobytes() == tr.t.tobytes() and back.y.tobytes() == tr.y.tobytes()
    assert back.sample_rate == pytest.approx(250.0)
    got = back.to_trajectory()
    assert got.joint_names == tr.joint_names and got.y.flags.writeable
    from dmp_teach.dmp.trajectory import Trajectory

    full = Trajectory(tr.t, tr.y, tr.joint_names, "rollout", tr.y * 2, tr.y * 3)
    rec2 = store.add_trajectory(full, kind="evaluation", dmp_id=None)
    back2 = store.get_trajectory(rec2.id)
    assert back2.kind == "evaluation" and np.array_equal(back2.ydd, tr.y * 3)
    summaries = store.list_trajectories(kind="evaluation")
    assert [s.id for s in summaries] == [rec2.id] and summaries[0].n_samples == 400
    with pytest.raises(RecordNotFound):
        store.get_trajectory(99)
    with pytest.raises(InvalidRecord, match="kind"):
        store.add_trajectory(tr, kind="nonsense")


# -- sessions --------------------------------------------------------------------------------


def test_sessions_state_ids_mark_and_history(store: Library) -> None:
    assert store.latest_session() is None
    s = store.save_session(state="idle", ids={"current_dmp_id": None}, event="created")
    s = store.save_session(
        session_id=s.id,
        state="correcting",
        ids={"current_dmp_id": 4, "deficient_id": 7},
        pending_mark=PendingMark(time=1.25, sample=312),
        data={"scenario": "A", "gain": np.float64(2.0)},
        event="reject",
        event_data={"why": "missed the hole"},
    )
    assert s.state == "correcting" and s.ids == {"current_dmp_id": 4, "deficient_id": 7}
    assert s.pending_mark == PendingMark(time=1.25, sample=312)
    assert [e.name for e in s.events] == ["created", "reject"]
    assert s.events[1].from_state == "idle" and s.events[1].to_state == "correcting"
    assert s.events[1].data == {"why": "missed the hole"} and s.data["gain"] == 2.0
    store.append_event(s.id, "note", data={"text": "hi"})
    other = store.save_session(state="idle")
    assert store.latest_session() == store.load_session(other.id)
    again = store.load_session(s.id)
    assert [e.seq for e in again.events] == [1, 2, 3]
    assert again.created_at <= again.updated_at
    assert [x.id for x in store.list_sessions()] == [s.id, other.id]
    for change in ("UPDATE session_events SET name = 'x'", "DELETE FROM session_events"):
        with pytest.raises(StorageError, match="append-only"), store._db.write() as conn:
            conn.execute(change)  # the history is append-only in the database itself
    assert [e.name for e in store.load_session(s.id).events] == ["created", "reject", "note"]
    with pytest.raises(RecordNotFound):
        store.save_session(session_id=999, state="idle")


# -- portable documents ----------------------------------------------------------------------


def test_export_import_round_trip_and_no_silent_duplicates(tmp_path: Path, store: Library) -> None:
    rec = store.add_dmp(
        dmp_doc(), name="insert", origin="correction", context={"robot_model": "arm7"}
    )
    doc = json.loads(json.dumps(store.export_dmp(rec.id)))
    assert doc["format"] == "dmp-teach/dmp" and doc["library"]["name"] == "insert"
    with Library.open(tmp_path / "other.sqlite3") as other:
        first = other.import_dmp(doc)
        assert first.created and first.record.origin == "import"
        assert first.record.name == "insert" and first.record.context.robot_model == "arm7"
        assert first.record.parameters.to_dmp_dict() == rec.parameters.to_dmp_dict()
        second = other.import_dmp(doc)
        assert not second.created and second.record.id == first.record.id
        third = other.import_dmp(doc, as_new=True, name="copy")
        assert third.created and third.record.id != first.record.id
        plain = other.import_dmp(dmp_doc(seed=9), name="from fit")
        assert plain.created and plain.record.name == "from fit"


def test_invalid_import_names_the_fields(store: Library) -> None:
    doc = dmp_doc()
    doc["tau"] = -1
    del doc["goal"]
    with pytest.raises(InvalidRecord, match=r"^x\.json is invalid: ") as info:
        store.import_dmp(doc, what="x.json")
    assert "goal: Field required" in str(info.value)
    assert "tau: Input should be greater than 0" in str(info.value)
    with pytest.raises(InvalidRecord, match="not a dmp-teach DMP document"):
        store.import_dmp({"format": "csv"})
    with pytest.raises(InvalidRecord, match=r"library\.origin"):
        store.import_dmp({**dmp_doc(), "library": {"name": "x", "origin": "?", "created_at": "no"}})


# -- files that are not ours, newer schemas, migrations, busy --------------------------------


def _bad_files(tmp_path: Path) -> list[Path]:
    text = tmp_path / "notes.sqlite3"
    text.write_text("just some notes\n")
    empty = tmp_path / "empty.sqlite3"
    empty.write_bytes(b"")
    foreign = tmp_path / "foreign.sqlite3"
    with sqlite3.connect(foreign) as conn:
        conn.execute("CREATE TABLE t(x)")
    conn.close()
    newer = tmp_path / "newer.sqlite3"
    Library.open(newer).close()
    with sqlite3.connect(newer) as conn:
        conn.execute(f"PRAGMA user_version={library_module.SCHEMA_VERSION + 1}")
    conn.close()
    return [text, empty, foreign, newer]


def test_foreign_and_newer_files_are_refused_and_never_modified(tmp_path: Path) -> None:
    for path in _bad_files(tmp_path):
        before = _sha(path)
        with pytest.raises(StorageError) as info:
            Library.open(path)
        message = str(info.value)
        if path.name.startswith("newer"):
            assert "newer than this dmp-teach" in message
        else:
            assert "not a dmp-teach library" in message
        assert _sha(path) == before
        assert not Path(f"{path}-wal").exists() and not Path(f"{path}-shm").exists()


def test_missing_file_without_create(tmp_path: Path) -> None:
    with pytest.raises(StorageError, match="no library at"):
        Library.open(tmp_path / "nope.sqlite3", create=False)
    with pytest.raises(StorageError, match="does not exist"):
        Library.open(tmp_path / "no" / "dir" / "lib.sqlite3")
    assert not (tmp_path / "nope.sqlite3").exists()


def test_file_identity_and_pragmas(lib: Library) -> None:
    with sqlite3.connect(lib.path) as raw:
        assert raw.execute("PRAGMA application_id").fetchone()[0] == library_module.APPLICATION_ID
        assert raw.execute("PRAGMA user_version").fetchone()[0] == library_module.SCHEMA_VERSION
        assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert lib.integrity_check() == "ok" and lib.schema_version == 1
    assert not list(lib.path.parent.glob("*.tmp"))


def test_migration_runs_in_one_transaction_with_backup(
    db_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with Library.open(db_path) as lib:
        lib.add_dmp(dmp_doc(), name="old", origin="demonstration")

    def broken(conn: sqlite3.Connection) -> None:
        conn.execute("ALTER TABLE dmps ADD COLUMN rating INTEGER")
        raise RuntimeError("migration bug")

    monkeypatch.setattr(schema_module, "SCHEMA_VERSION", 2)
    monkeypatch.setattr(schema_module, "MIGRATIONS", {1: broken})
    with pytest.raises(RuntimeError):
        Library.open(db_path)
    with sqlite3.connect(db_path) as raw:
        assert raw.execute("PRAGMA user_version").fetchone()[0] == 1
        cols = [r[1] for r in raw.execute("PRAGMA table_info(dmps)")]
    assert "rating" not in cols

    def add_rating(conn: sqlite3.Connection) -> None:
        conn.execute("ALTER TABLE dmps ADD COLUMN rating INTEGER NOT NULL DEFAULT 0")

    monkeypatch.setattr(schema_module, "MIGRATIONS", {1: add_rating})
    with Library.open(db_path) as lib:
        assert lib.schema_version == 2
        assert lib.get_dmp(1).name == "old"
    assert Path(f"{db_path}.v1.bak").exists()
    monkeypatch.setattr(schema_module, "SCHEMA_VERSION", 1)
    with pytest.raises(StorageError, match="newer"):
        Library.open(db_path)


def test_busy_library_waits_then_fails_clearly(db_path: Path) -> None:
    with Library.open(db_path, timeout=0.3) as lib:
        lib.add_dmp(dmp_doc(), name="a", origin="demonstration")
        blocker = sqlite3.connect(db_path, isolation_level=None)
        blocker.execute("BEGIN IMMEDIATE")
        try:
            t0 = time.perf_counter()
            with pytest.raises(StorageError, match="library is busy"):
                lib.add_dmp(dmp_doc(seed=1), name="b", origin="demonstration")
            assert time.perf_counter() - t0 >= 0.25
            assert [d.name for d in lib.list_dmps()] == ["a"]  # readers are not blocked
        finally:
            blocker.execute("ROLLBACK")
            blocker.close()
        lib.add_dmp(dmp_doc(seed=1), name="b", origin="demonstration")
        assert len(lib.list_dmps()) == 2


def test_threads_share_one_library(store: Library) -> None:
    errors: list[BaseException] = []

    def work(k: int) -> None:
        try:
            for i in range(20):
                store.add_dmp(dmp_doc(seed=k * 100 + i), name=f"{k}-{i}", origin="demonstration")
                store.list_dmps()
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == [] and len(store.list_dmps()) == 80


def test_default_path_and_env_var(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from dmp_teach.cli import common

    assert library_module.DB_ENV_VAR == common.DB_ENV_VAR
    monkeypatch.delenv(common.DB_ENV_VAR, raising=False)
    assert default_library_path().name == "library.sqlite3"
    assert "dmp-teach" in str(default_library_path())
    monkeypatch.setenv(common.DB_ENV_VAR, str(tmp_path / "env.sqlite3"))
    assert default_library_path() == tmp_path / "env.sqlite3"
    with Library.open() as lib:
        assert lib.path == tmp_path / "env.sqlite3"


def test_the_default_library_is_made_with_its_directory_on_a_fresh_machine(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A fresh machine has no ``~/.local/share/dmp-teach`` (nor ``~/.local``): the first
    opening of the default library (the TUI's, ``open_library()``) makes the directory with
    the library; a directory given explicitly must exist (a typo is not created)."""
    from dmp_teach.storage import DB_ENV_VAR, open_library

    monkeypatch.delenv(DB_ENV_VAR, raising=False)
    data = tmp_path / "home" / ".local" / "share"  # none of it exists yet
    monkeypatch.setenv("XDG_DATA_HOME", str(data))
    assert default_library_path() == data / "dmp-teach" / "library.sqlite3"
    with open_library() as lib:
        assert lib.path == data / "dmp-teach" / "library.sqlite3"
        assert lib.list_dmps() == []
    assert (data / "dmp-teach" / "library.sqlite3").is_file()
    with open_library() as again:  # and it is the same library the next time
        assert again.path == data / "dmp-teach" / "library.sqlite3"
    missing = tmp_path / "nowhere" / "lib.sqlite3"
    with pytest.raises(StorageError, match=r"directory .*nowhere does not exist"):
        open_library(missing)
    with pytest.raises(StorageError, match="does not exist"):
        open_library(f"sqlite:///{missing}")
    assert not missing.parent.exists()


# within the DMP's parameter bounds (dmp_teach.dmp.parameters: |w| <= 1e100, tau 0.01 … 3600 s)
_finite = st.floats(-1e100, 1e100, allow_nan=False, allow_infinity=False, width=64)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    n_dims=st.integers(1, 8),
    n_basis=st.integers(1, 60),
    special=st.lists(
        st.sampled_from([0.0, -0.0, 5e-324, -1e100, 1e100, 1 / 3, np.nextafter(1.0, 2.0)]),
        min_size=1,
        max_size=5,
    ),
    tau=st.floats(0.01, 3600.0),
    data=st.data(),
)
def test_any_parameters_round_trip_bit_exactly(
    store: Library,
    n_dims: int,
    n_basis: int,
    special: list[float],
    tau: float,
    data: st.DataObject,
) -> None:
    doc = dmp_doc(n_dims=n_dims, n_basis=n_basis)
    weights = np.array(
        data.draw(st.lists(_finite, min_size=n_dims * n_basis, max_size=n_dims * n_basis))
    ).reshape(n_dims, n_basis)
    weights.flat[: len(special)] = special[: weights.size]
    doc["weights"] = weights.tolist()
    doc["tau"] = tau
    rec = store.add_dmp(doc, name="p", origin="import")
    back = store.get_dmp(rec.id).parameters
    assert back.weights.tobytes() == weights.tobytes()  # incl. -0.0 and subnormals
    assert back.tau == tau and back.to_dmp_dict() == rec.parameters.to_dmp_dict()


def test_ids_beyond_sqlite_integers_are_not_found(store: Library) -> None:
    where = "below 2\\*\\*63" if store.backend == "sqlite" else "no DMP with id"
    with pytest.raises(RecordNotFound, match=where):
        store.get_dmp(10**30)  # was an OverflowError from sqlite3
    with pytest.raises(RecordNotFound):
        store.get_trajectory(2**63)


def test_uncreatable_library_is_a_storage_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(*args: object, **kwargs: object) -> sqlite3.Connection:
        raise sqlite3.OperationalError("unable to open database file")

    monkeypatch.setattr(sqlite3, "connect", refuse)
    with pytest.raises(StorageError, match=r"cannot create library .* writable"):
        Library.open(tmp_path / "x.sqlite3")  # was a raw sqlite3.OperationalError
    assert list(tmp_path.iterdir()) == []


def test_is_library_file(tmp_path: Path, lib: Library) -> None:
    from dmp_teach.storage import is_library_file

    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.close()
    (tmp_path / "text.json").write_text("{}")
    assert is_library_file(lib.path)
    assert is_library_file(f"{lib.path}-wal") and is_library_file(f"{lib.path}-journal")
    assert not is_library_file(other) and not is_library_file(tmp_path / "text.json")
    assert not is_library_file(tmp_path / "missing.db") and not is_library_file(tmp_path)


def test_newer_document_version_and_blank_names_are_refused_clearly(store: Library) -> None:
    with pytest.raises(InvalidRecord, match=r"version 2, newer .* upgrade dmp-teach"):
        store.import_dmp({**dmp_doc(), "version": 2}, name="x")  # was "Input should be 1"
    rec = store.add_dmp(dmp_doc(), name="peg", origin="demonstration")
    with pytest.raises(InvalidParameters, match="name must not be empty"):
        store.derive_dmp(rec.id, name="  ")  # was stored with a blank name
    assert len(store.list_dmps()) == 1


def test_is_library_file_never_opens_a_pipe(tmp_path: Path) -> None:
    import os

    from dmp_teach.storage import is_library_file

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert not is_library_file(fifo)  # used to block forever opening it for reading


def test_fit_save_on_a_fresh_machine_makes_the_default_library(tmp_path: Path) -> None:
    """``dmp-teach fit ... --save`` with no ``--db`` on a machine where ``~/.local`` does not
    exist: saved into the default library, its directory made (a subprocess: the real
    environment, HOME a new empty directory)."""
    from dmp_teach.dmp import Trajectory, write_csv

    home = tmp_path / "home"
    home.mkdir()
    t = np.arange(0, 500) * 0.004
    demo = tmp_path / "demo.csv"
    write_csv(demo, Trajectory(t, np.c_[np.sin(t), 0.3 * t]))
    env = {k: v for k, v in os.environ.items() if k not in ("XDG_DATA_HOME", "DMP_TEACH_DB")}
    env["HOME"] = str(home)
    out = tmp_path / "d.json"
    done = subprocess.run(
        [sys.executable, "-m", "dmp_teach", "fit", str(demo), "--save", "-o", str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    library = home / ".local" / "share" / "dmp-teach" / "library.sqlite3"
    assert library.is_file(), list(home.rglob("*"))
    with Library.open(library) as lib:
        assert len(lib.list_dmps()) == 1
