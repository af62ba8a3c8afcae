"""The command line as a new user meets it (issue 26, item 8 and the README's lines): an import
into a library that does not exist asks for ``--create``; ``execute`` on the simulation says
how the task went; the TUI with its stderr redirected warns on the terminal; the shell
completion's install lines work on a fresh machine."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import DMP, Trajectory, write_csv
from dmp_teach.storage import Library

ROOT = Path(__file__).resolve().parents[1]


def _motion(q0: np.ndarray, names: tuple[str, ...]) -> Trajectory:
    """1 s, rest to rest, joint 1 by 0.05 rad from ``q0``."""
    t = np.linspace(0.0, 1.0, 251)
    s = t[:, None]
    goal = q0.copy()
    goal[0] += 0.05
    return Trajectory(t, q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * (goal - q0), names)


@pytest.mark.parametrize("what", ["DMP", "recording"])
def test_an_import_into_a_missing_library_asks_for_create(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], what: str
) -> None:
    traj = _motion(np.zeros(3), ("a", "b", "c"))
    if what == "DMP":
        source = tmp_path / "d.json"
        source.write_text(json.dumps(DMP.fit_trajectory(traj).to_dict()))
    else:
        source = tmp_path / "demo.csv"
        write_csv(source, traj)
    typo = tmp_path / "libary.sqlite3"  # the real one is library.sqlite3
    assert main(["library", "import", str(source), "--db", str(typo)]) == 2
    err = capsys.readouterr().err
    assert "no library at" in err and "add --create" in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not typo.exists()  # nothing made
    assert main(["library", "import", str(source), "--db", str(typo), "--create"]) == 0
    capsys.readouterr()
    with Library.open(typo, readonly=True) as lib:
        assert len(lib.list_dmps() if what == "DMP" else lib.list_trajectories()) == 1
    # into the now existing library no flag is needed
    assert main(["library", "import", str(source), "--db", str(typo), "--as-new"]) == 0


def test_execute_on_the_simulation_prints_the_task_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dmp_teach.sim.robot import SimRobot

    robot = SimRobot("A", seed=0)
    try:
        dmp = DMP.fit_trajectory(_motion(robot.read_state().q, tuple(robot.joint_names)))
    finally:
        robot.close()
    db = tmp_path / "lib.sqlite3"
    with Library.open(db, create=True) as lib:
        dmp_id = lib.add_dmp(dmp, name="nudge", origin="demonstration").id
    assert main(["execute", str(dmp_id), "--yes", "--db", str(db)]) == 0
    result = json.loads(capsys.readouterr().out)
    task = result["task"]
    assert set(task) == {"success", "collision", "stuck", "summary"}
    assert task["success"] is False and "not inserted" in task["summary"], task  # a nudge


def test_the_tui_warns_on_the_terminal_when_stderr_is_redirected(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from dmp_teach.cli import tui

    class Tty:
        def __init__(self, tty: bool, name: str = "") -> None:
            self.tty, self.name = tty, name

        def isatty(self) -> bool:
            return self.tty

    ran: list[str] = []

    class App:
        def run(self) -> int:
            ran.append("run")
            return 0

        def shutdown(self) -> None:
            pass

        class bridge:
            @staticmethod
            def wait_stopped(_: float) -> None:
                pass

    monkeypatch.setattr(tui, "build_app", lambda **_: (App(), lambda: None))
    monkeypatch.setattr(sys, "stdin", Tty(True))
    monkeypatch.setattr(tui, "_is_terminal", lambda: True)
    monkeypatch.setattr(sys, "stderr", Tty(True))
    assert tui.stderr_warning() is None
    monkeypatch.setattr(sys, "stderr", Tty(False, "<stderr>"))  # what Python names a file
    monkeypatch.setattr(tui.os, "readlink", lambda _: "/tmp/err.txt")  # the file of fd 2
    warning = tui.stderr_warning()
    assert warning is not None and "err.txt" in warning
    assert all(len(line) < 80 for line in warning.splitlines())  # wrapped, not cut mid-word
    args: Any = type("Args", (), {"tui_db": str(tmp_path / "lib.db")})()
    monkeypatch.setattr(tui, "robot_from_args", lambda *_a, **_k: ("sim", {}))
    assert tui.run(args) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "the TUI draws on stderr" in out and "Press q to quit" in out, out
    assert ran == ["run"]  # it still runs: q quits it


def _install_lines(shell: str) -> list[str]:
    """The completion install commands the README and docs/cli.md give for ``shell`` (with
    the ``mkdir -p … &&`` before it, when there is one)."""
    pattern = rf"(?:mkdir -p [^\s`&]+ && )?dmp-teach completion {shell} > [^\s`]+"
    return [
        found
        for doc in (ROOT / "README.md", ROOT / "docs" / "cli.md")
        for found in re.findall(pattern, doc.read_text())
    ]


@pytest.mark.parametrize("shell", ["bash", "zsh"])
def test_the_completion_install_lines_work_on_a_fresh_machine(tmp_path: Path, shell: str) -> None:
    lines = _install_lines(shell)
    assert lines, f"no install line for {shell} in the README or docs/cli.md"
    exe = Path(sys.executable).parent / "dmp-teach"
    assert exe.exists()
    bash = shutil.which("bash")
    assert bash is not None
    for n, line in enumerate(lines):
        home = tmp_path / f"home{n}"  # a fresh machine: the folders do not exist yet
        home.mkdir()
        env = {**os.environ, "HOME": str(home), "PATH": f"{exe.parent}:{os.environ['PATH']}"}
        env.pop("XDG_DATA_HOME", None)
        done = subprocess.run(
            [bash, "-c", line], env=env, capture_output=True, text=True, timeout=60
        )
        assert done.returncode == 0, f"{line!r}: {done.stderr}"
        written = [p for p in home.rglob("*") if p.is_file()]
        assert len(written) == 1 and "dmp-teach" in written[0].read_text(), (line, written)


def test_execute_without_a_library_says_so_and_makes_none(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Running a stored DMP on a machine with no library: one line, and no empty library made
    in the user data directory (it used to create one as a side effect of the lookup)."""
    data = tmp_path / "data"
    monkeypatch.setenv("XDG_DATA_HOME", str(data))
    monkeypatch.delenv("DMP_TEACH_DB", raising=False)
    assert main(["execute", "1", "--yes"]) == 2
    err = capsys.readouterr().err
    assert "no library at" in err and err.count("\n") == 1, err
    assert "(option --db chooses another)" in err, err  # --db was not given
    assert not data.exists()
