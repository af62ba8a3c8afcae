"""A failed command writes nothing: every writing command under injected faults, in-process.

The faults are the errors a read-only file system (``EROFS``) and a full disk (``ENOSPC``;
SQLite's "database or disk is full", or its "disk I/O error" with no space left) raise, injected
where dmp-teach meets them (``os.replace``, ``os.fsync`` and ``tempfile.mkstemp`` in
:mod:`dmp_teach.fsutil`; the library's SQLite connection). No privileges are needed, so these
run everywhere, also as root (where ``chmod`` does not stop writes) and where ``unshare`` is not
allowed; ``tests/storage/test_hostile.py`` keeps the real read-only mount and full tmpfs where
the machine allows them.

Each case asserts: exit status 2 (130 for Ctrl-C), one line on stderr that says what went wrong
and no traceback, every file in the working directory byte for byte as before (old outputs,
inputs), no temporary file left, and the library's records unchanged.
"""

from __future__ import annotations

import errno
import shutil
import sqlite3
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach import fsutil
from dmp_teach.cli import main
from dmp_teach.dmp import Trajectory, write_csv
from dmp_teach.storage import Library
from dmp_teach.storage.sqlite import SqliteConnection as LibraryConnection

LIB = "lib.sqlite3"


def _recordings(folder: Path) -> None:
    """demo.csv and a corrective cor.csv that reverses to sample 400 and goes elsewhere."""
    t = np.arange(0, 750) * 0.004
    y = np.c_[np.sin(t), 0.3 * t, np.cos(t)]
    write_csv(folder / "demo.csv", Trajectory(t, y, ("a", "b", "c")))
    back = y[::-1][: 750 - 400]
    fwd = y[400] + np.linspace(0, 1, 250)[:, None] * np.array([0.05, -0.04, 0.03])
    y_c = np.vstack([back, fwd[1:]])
    write_csv(folder / "cor.csv", Trajectory(np.arange(len(y_c)) * 0.004, y_c, ("a", "b", "c")))


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Inputs, a library with DMP 1 and its demonstration, and an old version of every output."""
    w = tmp_path_factory.mktemp("world")
    _recordings(w)
    db = ["--db", str(w / LIB)]
    assert main(["fit", str(w / "demo.csv"), "-o", str(w / "d.json"), "--save", *db]) == 0
    # DMP 2 and 3: taught on the simulated arm, for `execute`; the demo's figures (5 of its
    # 7 s) are no input of any command here
    from dmp_teach.study import scripted

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(scripted, "write_figures", lambda *_a, **_k: [])
        assert main(["demo", "--out", str(w / "demo-figures"), *db]) == 0
    for name in ("old.json", "old.csv", "old_merged.csv", "old.png"):
        (w / name).write_bytes(f"the old {name}\n".encode())
    return w


@pytest.fixture
def here(world: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "w"
    shutil.copytree(world, folder)
    return folder


def _files(folder: Path) -> dict[str, bytes]:
    """Every file but the library (compared by its records: SQLite may rewrite its header)."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not p.name.startswith(LIB)
    }


def _records(db: Path) -> list[str]:
    with sqlite3.connect(db) as conn:
        dump = list(conn.iterdump())
    conn.close()
    return dump


# -- the faults --------------------------------------------------------------------------------


def _raiser(exc: BaseException) -> Callable[..., Any]:
    def fail(*_a: object, **_k: object) -> Any:
        raise exc

    return fail


class _FailingWrites:
    """A library connection whose writes fail with ``message``, as SQLite's do."""

    def __init__(self, conn: sqlite3.Connection, message: str) -> None:
        self._conn, self._message = conn, message

    def execute(self, sql: str, *args: Any) -> Any:
        if sql.lstrip().split(None, 1)[0].upper() in ("INSERT", "UPDATE", "DELETE", "REPLACE"):
            raise sqlite3.OperationalError(self._message)
        return self._conn.execute(sql, *args)

    def executemany(self, sql: str, *args: Any) -> Any:
        raise sqlite3.OperationalError(self._message)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._conn, name)


def _library_fault(monkeypatch: pytest.MonkeyPatch, message: str) -> None:
    real = LibraryConnection._connect

    def connect(self: LibraryConnection) -> Any:
        return _FailingWrites(real(self), message)

    monkeypatch.setattr(LibraryConnection, "_connect", connect)


def _no_space_left(monkeypatch: pytest.MonkeyPatch) -> None:
    """SQLite's "disk I/O error" for a -wal/-shm write on a file system with no space left."""
    _library_fault(monkeypatch, "disk I/O error")
    from dmp_teach.storage import sqlite as connection

    monkeypatch.setattr(
        connection.shutil, "disk_usage", lambda _p: shutil._ntuple_diskusage(1, 1, 0)
    )


FAULTS: dict[str, tuple[Callable[[pytest.MonkeyPatch], None], str]] = {
    # name: (inject, what the one line must say)
    "rename on a read-only fs": (
        lambda mp: mp.setattr(
            fsutil.os, "replace", _raiser(OSError(errno.EROFS, "Read-only file system"))
        ),
        "Read-only file system",
    ),
    "fsync on a full disk": (
        lambda mp: mp.setattr(fsutil.os, "fsync", _raiser(OSError(errno.ENOSPC, "No space left"))),
        "the disk is full",
    ),
    "temporary file on a full disk": (
        lambda mp: mp.setattr(
            fsutil.tempfile, "mkstemp", _raiser(OSError(errno.ENOSPC, "No space left"))
        ),
        "the disk is full",
    ),
    "library full": (lambda mp: _library_fault(mp, "database or disk is full"), "disk full:"),
    "library on a full tmpfs": (_no_space_left, "disk full:"),
    "library read-only": (
        lambda mp: _library_fault(mp, "attempt to write a readonly database"),
        "readonly database",
    ),
    "Ctrl-C while writing": (
        lambda mp: mp.setattr(fsutil.os, "fsync", _raiser(KeyboardInterrupt())),
        "interrupted",
    ),
}
FILE_FAULTS = (
    "rename on a read-only fs",
    "fsync on a full disk",
    "temporary file on a full disk",
    "Ctrl-C while writing",
)
LIBRARY_FAULTS = ("library full", "library on a full tmpfs", "library read-only")

MODIFY = ["modify", "--deficient", "demo.csv", "--corrective", "cor.csv", "--mark-time", "1.396"]
COMMANDS: dict[str, tuple[list[str], tuple[str, ...]]] = {
    # name: (argv with {w} for the folder, the faults it meets)
    "fit -o": (["fit", "demo.csv", "-o", "old.json"], FILE_FAULTS),
    "fit -o --save": (
        ["fit", "demo.csv", "-o", "old.json", "--save"],
        FILE_FAULTS + LIBRARY_FAULTS,
    ),
    "rollout -o": (["rollout", "d.json", "-o", "old.csv"], FILE_FAULTS),
    "modify -o --merged-out --plot": (
        [*MODIFY, "-o", "old.json", "--merged-out", "old_merged.csv", "--plot", "old.png"],
        FILE_FAULTS,
    ),
    "modify --save --parent": (
        [*MODIFY, "-o", "old.json", "--merged-out", "old_merged.csv", "--save", "--parent", "1"],
        FILE_FAULTS + LIBRARY_FAULTS,
    ),
    "library export -o": (["library", "export", "1", "-o", "old.json"], FILE_FAULTS),
    "library trajectory -o": (["library", "trajectory", "1", "-o", "old.csv"], FILE_FAULTS),
    "library set": (["library", "set", "1", "--tau", "2.5", "--name", "new"], LIBRARY_FAULTS),
    "library import a DMP": (["library", "import", "d.json", "--as-new"], LIBRARY_FAULTS),
    "library import a recording": (["library", "import", "demo.csv"], LIBRARY_FAULTS),
    "library delete": (["library", "delete", "1"], LIBRARY_FAULTS),
    # small pictures: the faults meet the same writes, in a tenth of the rendering time
    "sim render -o": (["sim", "render", "--size", "200x150", "-o", "old.png"], FILE_FAULTS),
    "sim storyboard -o": (
        ["sim", "storyboard", "--size", "200x150", "-o", "old.png"],
        ("rename on a read-only fs", "temporary file on a full disk"),
    ),
    "execute --json": (
        ["execute", "2", "--yes", "--json", "old.json"],
        ("rename on a read-only fs", "fsync on a full disk", "library full", "library read-only"),
    ),
}
CASES = [(c, f) for c, (_, faults) in COMMANDS.items() for f in faults]


@pytest.mark.parametrize(("command", "fault"), CASES, ids=[f"{c}: {f}" for c, f in CASES])
def test_a_failed_command_writes_nothing(
    here: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    command: str,
    fault: str,
) -> None:
    argv, _ = COMMANDS[command]
    inject, says = FAULTS[fault]
    monkeypatch.chdir(here)
    files, records = _files(here), _records(here / LIB)
    inject(monkeypatch)
    uses_library = argv[0] in ("library", "execute") or "--save" in argv
    status = main([*argv, "--db", LIB] if uses_library else argv)
    err = capsys.readouterr().err
    assert status == (130 if fault.startswith("Ctrl-C") else 2), err
    assert says in err and "Traceback" not in err, err
    if not fault.startswith("Ctrl-C"):
        lines = [line for line in err.splitlines() if not line.startswith("saved ")]
        assert len(lines) == 1 and lines[0].startswith("dmp-teach: error: "), err
    assert _files(here) == files  # old outputs byte for byte; no temporary file left
    monkeypatch.undo()
    if "--save" in argv and fault == "rename on a read-only fs":
        # the only order with a gap: outputs are staged (written, fsynced) before the save,
        # renamed after it; a rename that fails then leaves the save, and the line says so
        assert "the library save before it succeeded (DMP 4 is stored)" in err
        with Library.open(here / LIB, readonly=True) as lib:
            assert [d.id for d in lib.list_dmps()] == [1, 2, 3, 4]
    elif command.startswith("execute") and fault in FILE_FAULTS:
        # the arm moved: its recording is saved before the JSON report, and the line says so
        assert "; the execution is saved as trajectory 7" in err
        with Library.open(here / LIB, readonly=True) as lib:
            assert [t.id for t in lib.list_trajectories()][-1] == 7
    else:
        assert _records(here / LIB) == records


def test_a_full_tmpfs_says_disk_full_and_what_was_not_saved(
    here: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The in-process twin of the tmpfs test in tests/storage/test_hostile.py."""
    _no_space_left(monkeypatch)
    status = main(["library", "import", str(here / "demo.csv"), "--db", str(here / LIB)])
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith("dmp-teach: error: disk full: ") and "was not saved" in err
    assert "Free some space" in err and "disk I/O" not in err


def test_a_read_only_directory_can_still_be_listed(
    here: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The in-process twin of the read-only mount test: SQLite cannot create the ``-shm`` file
    of a WAL library in a read-only directory ("unable to open database file"); reading
    commands then open it immutable."""
    real = LibraryConnection._probe
    immutable: list[str] = []

    def no_shm_here(self: LibraryConnection, uri: str) -> sqlite3.Connection:
        if "immutable=1" not in uri:
            raise sqlite3.OperationalError("unable to open database file")
        immutable.append(uri)
        return real(self, uri)

    monkeypatch.setattr(LibraryConnection, "_probe", no_shm_here)
    db = ["--db", str(here / LIB)]
    for argv in (["list"], ["show", "1"], ["info"]):
        assert main(["library", *argv, *db]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "DMP 1" in out and "3 DMPs (0 in the trash)" in out
    before = (here / LIB).read_bytes()
    with Library.open(here / LIB, readonly=True) as lib:
        assert len(lib.list_dmps()) == 3
    assert (here / LIB).read_bytes() == before
    assert len(immutable) == 4  # every open took the read-only directory's way
