"""The real ``dmp-teach`` command in a real terminal (tmux), driven with send-keys.

Needs tmux: when it is missing this test FAILS (it is not skipped) -- the setup installs it.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp.retrace import RetracePath
from dmp_teach.storage import Library
from dmp_teach.workflow.advice import motion_seconds

TMUX = shutil.which("tmux") or ("/usr/bin/tmux" if Path("/usr/bin/tmux").exists() else None)
#: seconds between a held key's repeats (the usual auto-repeat rates: 30-90 ms)
REPEAT_S = 0.05


class Terminal:
    """One detached tmux session on its own server, whose socket is ``socket`` (a file in the
    test's temporary directory, removed by :meth:`close`: tmux's ``kill-server`` leaves the
    socket file behind, and ``-L NAME`` would leave it in the system's /tmp/tmux-UID)."""

    def __init__(
        self, command: str, name: str, socket: Path, size: tuple[int, int] = (80, 24)
    ) -> None:
        if TMUX is None:
            pytest.fail(
                "tmux is not installed; the TUI's terminal test needs it (apt-get install tmux)"
            )
        self.socket = socket
        self.base = [TMUX, "-S", str(socket)]
        self.name = name
        subprocess.run(
            [
                *self.base,
                "new-session",
                "-d",
                "-s",
                name,
                "-x",
                str(size[0]),
                "-y",
                str(size[1]),
                command,
            ],
            check=True,
        )

    def screen(self) -> str:
        out = subprocess.run(
            [*self.base, "capture-pane", "-p", "-t", self.name],
            check=True,
            capture_output=True,
            text=True,
        )
        return out.stdout

    def send(self, *keys: str) -> None:
        subprocess.run([*self.base, "send-keys", "-t", self.name, *keys], check=True)

    def wait_for(self, pattern: str, timeout: float = 60.0) -> re.Match[str]:
        end = time.monotonic() + timeout
        while True:
            text = self.screen()
            match = re.search(pattern, text)
            if match:
                return match
            if time.monotonic() > end:
                raise AssertionError(f"{pattern!r} never appeared; the screen:\n{text}")
            time.sleep(0.1)

    def hold(self, key: str, until: str, *, then: int = 0, timeout: float = 60.0) -> re.Match[str]:
        """Hold ``key`` down: send it again every :data:`REPEAT_S` (a keyboard's auto-repeat)
        until ``until`` appears on the screen, then ``then`` repeats more; letting go is the
        end of the repeats (a terminal sends no key-release)."""
        end = time.monotonic() + timeout
        while True:
            self.send(key)
            match = re.search(until, self.screen())
            if match:
                break
            if time.monotonic() > end:
                raise AssertionError(f"{until!r} never appeared; the screen:\n{self.screen()}")
            time.sleep(REPEAT_S)
        for _ in range(then):
            time.sleep(REPEAT_S)
            self.send(key)
        return match

    def close(self) -> None:
        subprocess.run([*self.base, "kill-server"], check=False, capture_output=True)
        self.socket.unlink(missing_ok=True)


def tui_command(tmp_path: Path, options: str = "--speed 1000") -> str:
    """``dmp-teach`` (the TUI on scenario A, seed 2) with ``options``, its library in
    ``tmp_path``; then its exit status on the screen."""
    db = tmp_path / "lib.db"
    env = (
        f"-u COLUMNS -u LINES DMP_TEACH_DB={shlex.quote(str(db))} MUJOCO_GL=egl TERM=xterm-256color"
    )
    run = f"{shlex.quote(sys.executable)} -m dmp_teach --scenario A --seed 2 {options}"
    return f"env {env} {run}; echo EXIT-STATUS $?; sleep 30"


@pytest.fixture
def command(tmp_path: Path) -> str:
    return tui_command(tmp_path)


def test_teach_and_correct_in_a_real_terminal(command: str, tmp_path: Path) -> None:
    """The whole loop in the smallest terminal the TUI supports (80 x 24)."""
    term = Terminal(command, "dmpteach", tmp_path / "tmux.sock")
    try:
        term.wait_for(r"IDLE")
        term.wait_for(r"No DMP yet: press d to")
        term.wait_for(r"d Demonstrate  l Library")  # narrow: only the keys valid now
        term.send("d")
        term.wait_for(r"DEMONSTRATING")
        term.wait_for(r"d Finish demo")
        term.wait_for(r"virtual operator: demonstration done")
        term.send("d")
        term.wait_for(r"DMP 1 is ready: press e to")
        term.send("e")
        term.wait_for(r"YOUR VERDICT")
        term.wait_for(r"task failed")
        term.send("r")
        term.wait_for(r"CORRECTING")
        # the virtual operator leads back along the faulty path and waits for the mark
        term.wait_for(r"the operator is waiting: press space to mark")
        term.send("Space")
        # the arm panel: seconds of the corrective motion (not of the wait for the key)
        marked = term.wait_for(r"mark after (\d+\.\d\d) s")
        mark = marked.group(1)
        term.wait_for(r"virtual operator: correction done")
        term.send("f")
        term.wait_for(r"DMP 2 is ready: press e to")
        term.wait_for(r"DMP 2  \(parent: DMP 1\)")
        term.wait_for(rf"mark after {mark} s")  # the plot's legend: where the mark landed
        term.send("q")
        term.wait_for(r"EXIT-STATUS 0")
    finally:
        term.close()

    library = Library(tmp_path / "lib.db")
    try:
        (correction,) = library.list_corrections()
        corrective = library.get_trajectory(correction.corrective_id)
        k = correction.mark_sample
        moved = motion_seconds(corrective.to_trajectory(), k)
        assert moved is not None and f"{moved:.2f}" == mark  # what the screen said
        assert [d.origin for d in library.list_dmps()] == ["demonstration", "correction"]
        assert library.latest_session().state == "ready"
    finally:
        library.close()

    # reopening continues the session from the library
    term = Terminal(command, "dmpteach2", tmp_path / "tmux.sock")
    try:
        term.wait_for(r"resumed session \d+ where it stopped: the DMP")
        term.wait_for(r"DMP 2 is ready: press e to")
        term.send("q")
        term.wait_for(r"EXIT-STATUS 0")
    finally:
        term.close()


def test_the_robot_backs_off_while_b_is_held_in_a_real_terminal(tmp_path: Path) -> None:
    """Issue 27 at 80 x 24: after a failed evaluation the virtual operator waits with its hands
    off the arm (``--back-off robot``); holding ``b`` (its auto-repeats) backs the robot off
    along the executed motion, letting go stops it and marks there, and the operator's hand
    leads the right ending from there; ``f`` refits. At 5x real time: slow enough to hold."""
    term = Terminal(tui_command(tmp_path, "--speed 5 --back-off robot"), "backoff", tmp_path / "t")
    try:
        term.wait_for(r"No DMP yet: press d to")
        term.send("d")
        term.wait_for(r"virtual operator: demonstration done")
        term.send("d")
        term.wait_for(r"DMP 1 is ready: press e to")
        term.send("e")
        term.wait_for(r"task failed")
        term.send("r")
        term.wait_for(r"operator WAITS: hold b")  # the arm panel; the footer has the key
        term.wait_for(r"space Mark  b Back off  g Forward")
        progress = term.hold("b", r"robot back: (\d+\.\d) of (\d+\.\d) s", then=6)
        # let go: what the release did, in the log; the mark in the arm panel
        stopped = term.wait_for(r"back-off stopped at (\d+\.\d) s of the (\d+\.\d) s")
        term.wait_for(r"\(\d+ %\); separation marked")  # released: no "reached the start"
        mark = term.wait_for(r"mark after (\d+\.\d\d) s").group(1)
        term.wait_for(r"virtual operator: correction done")
        term.wait_for(r"space Mark  f Finish corr\.")  # b is off once the hand leads again
        term.send("f")
        term.wait_for(r"DMP 2 is ready: press e to")
        term.wait_for(r"DMP 2  \(parent: DMP 1\)")
        term.send("q")
        term.wait_for(r"EXIT-STATUS 0")
    finally:
        term.close()

    library = Library(tmp_path / "lib.db")
    try:
        (correction,) = library.list_corrections()
        deficient = library.get_trajectory(correction.deficient_id).to_trajectory()
        corrective = library.get_trajectory(correction.corrective_id).to_trajectory()
        k = correction.mark_sample
        assert f"{motion_seconds(corrective, k):.2f}" == mark  # what the screen said
        # the progress was along the executed motion, and the release stopped it part-way
        duration = f"{deficient.duration:.1f}"
        assert progress.group(2) == stopped.group(2) == duration
        assert 0.0 < float(stopped.group(1)) < float(progress.group(1)) <= float(duration)
        # the hand was off the arm: the corrective recording up to the mark is the executed
        # motion backwards (the robot's back-off), and it came to rest where the log said
        path = RetracePath(deficient)
        assert max(path.nearest(q)[1] for q in corrective.y[: k + 1 : 10]) < 0.01
        t_rest = path.time_at(path.nearest(corrective.y[k])[0])
        assert abs(t_rest - float(stopped.group(1))) < 0.1
        gaps = np.linalg.norm(deficient.y - corrective.y[k], axis=1)
        assert abs(correction.auto_cut - int(np.argmin(gaps))) <= 2  # the paper's cut there
        assert [d.origin for d in library.list_dmps()] == ["demonstration", "correction"]
        assert library.latest_session().state == "ready"
    finally:
        library.close()
