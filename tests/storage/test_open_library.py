"""One way to open a library for every front end: ``open_library(url)`` with a file path or a
``sqlite:///FILE`` URL (the same file); ``--db`` takes both."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest

import dmp_teach
from dmp_teach.cli import main
from dmp_teach.dmp import Trajectory, write_csv
from dmp_teach.errors import StorageError
from dmp_teach.storage import LibraryStore, open_library, resolve_library_path

ROOT = Path(dmp_teach.__file__).resolve().parent


def test_a_sqlite_url_is_the_same_file_as_its_path(tmp_path: Path) -> None:
    path = tmp_path / "lib.sqlite3"
    assert resolve_library_path(f"sqlite:///{path}") == path  # sqlite:////abs/...
    assert resolve_library_path("sqlite:///rel/lib.db") == Path("rel/lib.db")
    with open_library(f"sqlite:///{path}") as lib:
        assert isinstance(lib, LibraryStore) and lib.path == path
        lib.add_trajectory(Trajectory(np.linspace(0, 1, 11), np.zeros((11, 2)), ("a", "b")))
    with open_library(path, readonly=True) as lib:
        assert len(lib.list_trajectories()) == 1


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("mysql://host/dmps", "no library backend for 'mysql'"),
        ("sqlite://", "names its file as sqlite:///FILE"),
        ("sqlite:///:memory:", "names its file as sqlite:///FILE"),
    ],
)
def test_an_unknown_backend_or_a_url_without_a_file_is_refused(url: str, message: str) -> None:
    with pytest.raises(StorageError, match=message):
        open_library(url)


def test_db_takes_a_url_on_every_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo = tmp_path / "demo.csv"
    t = np.linspace(0.0, 2.0, 501)
    write_csv(demo, Trajectory(t, np.c_[np.sin(t), 0.3 * t], ("a", "b")))
    db = tmp_path / "lib.sqlite3"
    url = f"sqlite:///{db}"
    out = str(tmp_path / "d.json")
    assert main(["fit", str(demo), "-o", out, "--save", "--db", url]) == 0
    capsys.readouterr()
    assert main(["library", "list", "--json", "--db", str(db)]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert main(["library", "show", str(row["id"]), "--json", "--db", url]) == 0
    assert json.loads(capsys.readouterr().out)["id"] == row["id"]
    assert main(["library", "recompute", str(row["id"]), "--json", "--db", url]) == 0
    assert json.loads(capsys.readouterr().out)["same"] is True
    assert main(["library", "list", "--db", "mysql://host/dmps"]) == 2
    err = capsys.readouterr().err
    assert "no library backend for 'mysql'" in err and err.count("\n") == 1


def test_every_front_end_opens_a_library_through_open_library() -> None:
    """Only the storage package constructs a :class:`Library` itself (``Library(...)``,
    ``Library.open(...)``); every command, the TUI and the workflow call ``open_library``."""
    bad = []
    for path in sorted(ROOT.rglob("*.py")):
        if path.is_relative_to(ROOT / "storage"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if (isinstance(f, ast.Name) and f.id == "Library") or (
                isinstance(f, ast.Attribute)
                and f.attr == "open"
                and isinstance(f.value, ast.Name)
                and f.value.id == "Library"
            ):
                bad.append(f"{path.relative_to(ROOT.parent)}:{node.lineno}")
    assert bad == []
