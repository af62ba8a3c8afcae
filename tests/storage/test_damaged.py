"""Damaged, foreign and altered library files (issue 25 items 4, 6, 7 and 11).

* A command refused on a damaged or foreign file leaves it byte-identical, with no side file
  created (``-wal``, ``-shm``) and none deleted: the ``-wal`` of a damaged file is what a
  recovery starts from.
* Reading commands work in a read-only directory whose library file is writable (an
  unprivileged user: a user namespace maps this user to one without root's rights).
* A stored DMP whose parameters no longer match their content hash is refused on read.
* One unreadable row does not hide the rest of ``library list``: the rest is listed and the bad
  one named.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import Trajectory, write_csv
from dmp_teach.errors import InvalidRecord
from dmp_teach.storage import Library
from dmp_teach.storage.schema import APPLICATION_ID

from .conftest import dmp_doc

ROOT = Path(__file__).resolve().parents[2]

# a writer killed before its close: three DMPs committed in the -wal file, none in the main file
KILLED_WRITER = textwrap.dedent(
    """
    import os, sys
    from dmp_teach.storage import Library
    from tests.storage.conftest import dmp_doc
    lib = Library.open(sys.argv[1])
    lib._conn.execute("PRAGMA wal_autocheckpoint=0")
    for i in range(3):
        lib.add_dmp(dmp_doc(seed=i), name=f"in-wal-{i}", origin="demonstration")
    os._exit(0)
    """
)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _cut_library(folder: Path, *, keep_shm: bool) -> Path:
    """A library whose main file was cut to its first page, its DMPs in the ``-wal``."""
    db = folder / "lib.sqlite3"
    with Library.open(db):
        pass
    done = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, str(db)], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert Path(f"{db}-wal").stat().st_size > 0
    with db.open("r+b") as fh:
        fh.truncate(4096)
    if not keep_shm:
        Path(f"{db}-shm").unlink()
    return db


def _foreign_library(folder: Path) -> Path:
    """An SQLite file in WAL mode with the dmp-teach application id but not a library."""
    db = folder / "lib.sqlite3"
    conn = sqlite3.connect(db)
    conn.execute(f"PRAGMA application_id={APPLICATION_ID}")
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("CREATE TABLE other(a)")
    conn.commit()
    conn.close()
    assert not Path(f"{db}-wal").exists()
    return db


def _garbled_library(folder: Path) -> Path:
    """A library whose pages after the header were overwritten."""
    db = folder / "lib.sqlite3"
    with Library.open(db) as lib:
        lib.add_dmp(dmp_doc(), name="peg", origin="demonstration")
    data = bytearray(db.read_bytes())
    data[100:] = bytes(range(256)) * ((len(data) - 100) // 256) + bytes((len(data) - 100) % 256)
    db.write_bytes(bytes(data))
    return db


def _commands(tmp: Path, db: Path) -> list[list[str]]:
    t = np.arange(0, 500) * 0.004
    csv = tmp / "demo.csv"
    write_csv(csv, Trajectory(t, np.c_[np.sin(t), 0.3 * t, np.cos(t)], ("j1", "j2", "j3")))
    doc = tmp / "doc.json"
    doc.write_text(json.dumps(dmp_doc()))
    d = ["--db", str(db)]
    return [
        ["fit", str(csv), "-o", str(tmp / "out.json"), "--save", *d],
        ["library", "set", "1", "--tau", "2", *d],
        ["library", "import", str(doc), *d],
        ["library", "list", *d],
        ["library", "show", "1", *d],
        ["library", "export", "1", "-o", str(tmp / "export.json"), *d],
        ["library", "info", *d],
    ]


@pytest.mark.parametrize(
    "make",
    ["cut-with-shm", "cut-without-shm", "foreign", "garbled"],
)
def test_a_refused_command_leaves_a_damaged_or_foreign_file_as_it_was(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, make: str
) -> None:
    folder = tmp_path / "lib"
    folder.mkdir()
    if make.startswith("cut"):
        db = _cut_library(folder, keep_shm=make == "cut-with-shm")
    elif make == "foreign":
        db = _foreign_library(folder)
    else:
        db = _garbled_library(folder)
    before = _files(folder)
    for argv in _commands(tmp_path, db):
        code = main(argv)
        _, err = capsys.readouterr()
        assert code == 2, (argv, err)
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert "library" in err
        after = _files(folder)
        assert sorted(after) == sorted(before), (argv, sorted(after))  # no side file, none gone
        for name, data in before.items():
            assert after[name] == data, (argv, name, len(data), len(after[name]))


# -- a read-only directory, the file writable (item 6) --------------------------------------------


def _without_root_powers() -> list[str]:
    """The command prefix that makes a process obey file permissions: nothing for a user; for
    root (CI runs as root), util-linux's ``setpriv`` dropping the capabilities that override
    them (root still owns the files, so the directory's 0555 binds it as it binds a user)."""
    if os.geteuid() != 0:
        return []
    return ["setpriv", "--bounding-set=-dac_override,-dac_read_search,-fowner", "--"]


def test_reading_commands_work_in_a_read_only_directory(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    db = folder / "lib.sqlite3"
    with Library.open(db) as lib:
        lib.add_dmp(dmp_doc(), name="peg", origin="demonstration")
    out = tmp_path / "out"
    out.mkdir()
    folder.chmod(0o555)  # the file itself stays writable (0644, its owner is the user)
    try:
        cli = [*_without_root_powers(), sys.executable, "-m"]
        cli += ["dmp_teach", "library"]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}

        def run(*argv: str) -> subprocess.CompletedProcess[str]:
            return subprocess.run(
                [*cli, *argv, "--db", str(db)], capture_output=True, text=True, env=env, cwd=ROOT
            )

        listed = run("list")
        assert listed.returncode == 0 and "peg" in listed.stdout, listed.stderr
        shown = run("show", "1")
        assert shown.returncode == 0 and "DMP 1: peg" in shown.stdout, shown.stderr
        exported = run("export", "1", "-o", str(out / "e.json"))
        assert exported.returncode == 0, exported.stderr
        assert json.loads((out / "e.json").read_text())["tau"] > 0
        changed = run("set", "1", "--tau", "2")  # a write is refused in one line
        assert changed.returncode == 2 and changed.stderr.count("\n") == 1, changed.stderr
        assert sorted(p.name for p in folder.iterdir()) == ["lib.sqlite3"]
    finally:
        folder.chmod(0o755)


# -- content hashes (item 7) ----------------------------------------------------------------------


def _flip_a_bit_of_the_goal(db: Path) -> None:
    conn = sqlite3.connect(db)
    (blob,) = conn.execute("SELECT arrays FROM dmp_data WHERE dmp_id = 1").fetchone()
    data = bytearray(blob)
    # the goal is the first array after y0? find the goal's first float by its value
    with Library.open(db, readonly=True) as lib:
        goal0 = float(lib.get_dmp(1).parameters.goal[0])
    at = bytes(data).index(np.float64(goal0).tobytes())
    data[at + 6] ^= 0x01  # a bit of the exponent's neighbourhood: the value moves visibly
    conn.execute("UPDATE dmp_data SET arrays = ? WHERE dmp_id = 1", (bytes(data),))
    conn.commit()
    conn.close()


def test_a_dmp_whose_content_no_longer_matches_its_hash_is_refused(
    capsys: pytest.CaptureFixture[str], db_path: Path, tmp_path: Path
) -> None:
    with Library.open(db_path) as lib:
        lib.add_dmp(dmp_doc(), name="peg", origin="demonstration")
        good = lib.get_dmp(1).parameters.goal[0]
    _flip_a_bit_of_the_goal(db_path)
    with Library.open(db_path) as lib:
        with pytest.raises(InvalidRecord, match="content hash") as info:
            lib.get_dmp(1)
        assert "DMP 1" in str(info.value)
        # the refusal is specific: the unchecked read shows what changed
        changed = lib.get_dmp(1, verify=False).parameters.goal[0]
    assert changed != good
    out = tmp_path / "e.json"
    code = main(["library", "export", "1", "-o", str(out), "--db", str(db_path)])
    _, err = capsys.readouterr()
    assert code == 2 and "content hash" in err and err.count("\n") == 1, err
    assert not out.exists()
    code = main(["library", "show", "1", "--unverified", "--db", str(db_path)])
    out_text, err = capsys.readouterr()
    assert code == 0 and "DMP 1: peg" in out_text and "content hash" in err, err


# -- one bad row (item 11) ------------------------------------------------------------------------


def test_one_unreadable_row_does_not_hide_the_rest_of_the_list(
    capsys: pytest.CaptureFixture[str], db_path: Path
) -> None:
    with Library.open(db_path) as lib:
        for i in range(3):
            lib.add_dmp(dmp_doc(seed=i), name=f"d{i}", origin="demonstration")
    conn = sqlite3.connect(db_path)
    conn.execute("UPDATE dmps SET origin = 'from-nowhere', created_at = 'yesterday' WHERE id = 2")
    conn.commit()
    conn.close()
    code = main(["library", "list", "--db", str(db_path)])
    out, err = capsys.readouterr()
    assert "d0" in out and "d2" in out and "d1" not in out
    assert "DMP 2" in err and "not listed" in err and err.count("\n") == 1, err
    assert code == 1
    with Library.open(db_path, readonly=True) as lib:
        assert [d.id for d in lib.list_dmps()] == [1, 3]
        assert [bad.id for bad in lib.unreadable_dmps()] == [2]


def test_damage_found_while_writing_leaves_the_main_file_and_the_wal_as_they_were(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The identity checks pass (the damage is in a DMP's arrays, not in the header or the
    meta table): the write connection meets it, and on close it would have checkpointed the
    crash's ``-wal`` into the damaged file and deleted it."""
    folder = tmp_path / "lib"
    folder.mkdir()
    db = folder / "lib.sqlite3"
    with Library.open(db) as lib:
        lib.add_dmp(dmp_doc(n_dims=7, n_basis=400), name="big", origin="demonstration")
    conn = sqlite3.connect(db)
    pages = [
        p
        for (p,) in conn.execute(
            "SELECT pageno FROM dbstat WHERE name = 'dmp_data' AND pagetype = 'overflow'"
        )
    ]
    (page_size,) = conn.execute("PRAGMA page_size").fetchone()
    conn.close()
    done = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, str(db)], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    page = pages[len(pages) // 2]  # one of DMP 1's array pages, in the main file only
    data = bytearray(db.read_bytes())
    data[(page - 1) * page_size : page * page_size] = b"\xff" * page_size
    db.write_bytes(bytes(data))
    before = _files(folder)
    code = main(["library", "set", "1", "--tau", "2", "--db", str(db)])
    err = capsys.readouterr().err
    assert code == 2 and "damaged" in err and err.count("\n") == 1, err
    after = _files(folder)
    assert sorted(after) == sorted(before)  # the -wal and the -shm are still there
    assert after["lib.sqlite3"] == before["lib.sqlite3"]
    assert after["lib.sqlite3-wal"] == before["lib.sqlite3-wal"]  # not checkpointed


def test_one_unreadable_trajectory_row_does_not_hide_the_rest(
    capsys: pytest.CaptureFixture[str], db_path: Path
) -> None:
    from .conftest import trajectory

    with Library.open(db_path) as lib:
        for _ in range(3):
            lib.add_trajectory(trajectory())
    conn = sqlite3.connect(db_path)
    conn.execute("UPDATE trajectories SET kind = 'nonsense', n_samples = -4 WHERE id = 2")
    conn.commit()
    conn.close()
    code = main(["library", "trajectories", "--db", str(db_path)])
    out, err = capsys.readouterr()
    rows = [line.split()[0] for line in out.splitlines()[1:] if line.strip()]
    assert "1" in rows and "3" in rows and "2" not in rows, out
    assert "trajectory 2" in err and "not listed" in err and err.count("\n") == 1, err
    assert code == 1
    with Library.open(db_path, readonly=True) as lib:
        assert [t.id for t in lib.list_trajectories()] == [1, 3]
        assert [bad.id for bad in lib.unreadable_trajectories()] == [2]
