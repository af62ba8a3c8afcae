"""A teaching session killed (SIGKILL) in the middle of an automatic step, then resumed.

A child process runs the session on the fake robot up to a marked corrective demonstration and
calls ``finish_correction`` (or ``finish_demonstration``); the test kills it at random moments
of that call, or exactly after the commit, or exactly at the log line that reports the save,
and resumes the session from the library each time. After every kill and every resume: the
library is sound, no corrected DMP exists without its correction record (no orphan), no
correction or demonstration was stored twice (no duplicate), every correction record is
complete (gap, cut time, suggested mark, merged trajectory, limits), and the session resumes in
a stable state.
"""

from __future__ import annotations

import os
import queue
import random
import signal
import subprocess
import sys
import textwrap
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow import machine as m
from tests.workflow.fakes import FakeRobot

ROOT = Path(__file__).resolve().parents[2]

CHILD = textwrap.dedent(
    """
    import faulthandler, os, signal, sys, time
    from dmp_teach.storage import Library
    from dmp_teach.workflow import LogLine, TeachingSession
    from dmp_teach.workflow.store import SessionStore
    from tests.workflow.fakes import FakeRobot, corrective_path, deficient_demo

    def die():
        os.kill(os.getpid(), signal.SIGKILL)

    def say(text):  # one write of the whole line: a SIGKILL cannot split it (print made two
        # writes with PYTHONUNBUFFERED, and a kill between them glued "DONE ... ready" to the
        # server's "EXIT -9": the test waited 120 s for an EXIT line, 2 of 26 hunt runs)
        os.write(1, (text + "\\n").encode())

    def after(cls, name):  # SIGKILL the process as soon as cls.name has returned (committed)
        original = getattr(cls, name)
        def wrapper(*args, **kwargs):
            result = original(*args, **kwargs)
            die()
        setattr(cls, name, wrapper)

    def run(path, mode):
        if mode == "after-fit-commit":
            after(SessionStore, "add_dmp")
        if mode == "after-correction-commit":
            after(SessionStore, "add_correction_result")

        def on_event(event):  # SIGKILL at the log line that reports the save
            if isinstance(event, LogLine):
                if mode == "at-fit-report" and " created from the demonstration " in event.text:
                    die()
                if mode == "at-correction-report" and " made from DMP " in event.text:
                    die()

        lib = Library.open(path)
        robot = FakeRobot()
        session = TeachingSession.resume(robot, lib, listener=on_event)
        if session.state == "error":
            session.abort()
        if session.state == "idle":
            session.start_demonstration()
            robot.lead(deficient_demo())
            say("FINISHING fit")
            session.finish_demonstration()
        if session.state in ("ready", "successful"):
            session.evaluate()
        assert session.state == "awaiting_verdict", session.state
        session.reject()
        path_, mark = corrective_path(session.evaluation, 0.5)
        robot.lead(path_[: mark + 1])
        session.mark_separation()
        robot.lead(path_[mark + 1 :])
        say("FINISHING correction")
        t0 = time.perf_counter()
        session.finish_correction()
        say(f"DONE {time.perf_counter() - t0:.4f} {session.state}")

    # A fork server: everything above is imported once; each "RUN DB MODE" line forks a
    # process that runs the session on DB (and may be SIGKILLed by the test, or kill itself);
    # its pid comes first ("PID n"), its output next, its exit code last ("EXIT rc").
    for line in sys.stdin:
        _, path, mode = line.split()
        go_r, go_w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(go_w)
            os.read(go_r, 1)  # wait until the server has told the test our pid
            # a child that hangs prints where (every thread's stack, into the server's
            # stderr log that a failure shows) and exits, before the test's 120 s wait ends
            faulthandler.dump_traceback_later(90, exit=True)
            try:
                run(path, mode)
            except BaseException:
                import traceback
                traceback.print_exc()
                sys.stderr.flush()
                os._exit(1)
            sys.stdout.flush()
            os._exit(0)
        os.close(go_r)
        say(f"PID {pid}")
        os.write(go_w, b"x")
        os.close(go_w)
        _, status = os.waitpid(pid, 0)
        say(f"EXIT {os.waitstatus_to_exitcode(status)}")
    """
)


class Children:
    """The fork server of :data:`CHILD`: one Python with dmp-teach imported (0.8 s saved on
    each of the module's 25 runs), forking a child process per run."""

    def __init__(self, script: Path, log: Path) -> None:
        self.log = log
        self.server = subprocess.Popen(
            [sys.executable, str(script)],
            cwd=ROOT,
            # one thread: numpy's OpenBLAS would start a pool of threads at import, and a
            # process that forks should have none (a child inherits their locks, not them)
            env={**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1"},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=log.open("w"),
            text=True,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.child_pid: int | None = None
        self.received: list[str] = []  # this run's lines, for a failure's report
        self._reader = threading.Thread(target=self._read, name="fork-server-output", daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.server.stdout is not None
        for line in self.server.stdout:
            self.lines.put(line)
        self.lines.put("")  # the server is gone

    def _next(self, timeout: float) -> str:
        try:
            line = self.lines.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError(self._stuck(timeout)) from None
        if not line:
            raise AssertionError("the fork server exited:\n" + self.log.read_text())
        self.received.append(line)
        return line

    def _stuck(self, timeout: float) -> str:
        """What each party was doing when no line came for ``timeout`` s (a rare hang, twice in
        about 30 suite runs on 2026-12-24/25: a child's line cut by its SIGKILL; ``say``)."""
        parts = [f"no line from the fork server in {timeout:g} s"]
        parts.append(f"server: {_process_state(self.server.pid)} (poll {self.server.poll()})")
        if self.child_pid is not None:
            parts.append(f"child {self.child_pid}: {_process_state(self.child_pid)}")
        parts.append(f"reader thread alive: {self._reader.is_alive()}")
        parts.append("this run's lines: " + repr(self.received))
        parts.append("server's log:\n" + self.log.read_text())
        return "\n".join(parts)

    def run(self, db: Path, mode: str, kill_after: float | None = None) -> str:
        """Run the session on ``db`` in a new child; with ``kill_after``, SIGKILL it that many
        seconds after it printed FINISHING for the correction. Returns its output."""
        assert self.server.stdin is not None
        self.received = []
        self.server.stdin.write(f"RUN {db} {mode}\n")
        self.server.stdin.flush()
        pid = self.child_pid = int(self._next(60).split()[1])
        lines: list[str] = []
        pending: str | None = None  # a line read while waiting to kill
        while True:
            line, pending = (pending, None) if pending is not None else (self._next(120), None)
            if not line:
                raise AssertionError("the fork server exited:\n" + self.log.read_text())
            if line.startswith("EXIT "):
                break
            lines.append(line)
            if line.startswith("FINISHING correction") and kill_after is not None:
                try:
                    pending = self.lines.get(timeout=kill_after)  # it ended (or spoke) in time
                    self.received.append(pending)
                except queue.Empty:
                    os.kill(pid, signal.SIGKILL)
                    self.received.append(f"(SIGKILL after {kill_after:.3f} s)\n")
        code = int(line.split()[1])
        if code not in (0, -signal.SIGKILL):
            raise AssertionError(f"child failed ({code}):\n{self.log.read_text()}")
        return "".join(lines)

    def close(self) -> None:
        assert self.server.stdin is not None
        self.server.stdin.close()
        try:
            self.server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.server.kill()
            self.server.wait()


def _process_state(pid: int) -> str:
    """``pid``'s state and where each of its threads waits (Linux /proc), or "gone"."""
    proc = Path(f"/proc/{pid}")
    if not proc.exists():
        return "gone"
    try:
        threads = []
        for task in sorted(proc.glob("task/*")):
            state = task.joinpath("stat").read_text().rsplit(")", 1)[1].split()[0]
            threads.append(f"{task.name} {state} {task.joinpath('wchan').read_text() or '-'}")
        return "; ".join(threads) or "no threads"
    except OSError:
        return "gone"


def _check(db: Path) -> dict[str, int]:
    """The library's invariants; returns counts."""
    with Library.open(db) as lib:
        assert lib.integrity_check() == "ok"
        dmps = lib.list_dmps(include_deleted=True)
        corrections = lib.list_corrections()
        by_result: dict[int, int] = {}
        for c in corrections:
            assert c.result_dmp_id is not None and c.merged_id is not None
            assert c.gap is not None and c.cut_time is not None and c.limits is not None
            assert isinstance(c.suggested_mark, bool) and c.final_cut >= 0
            assert lib.get_trajectory(c.merged_id).dmp_id == c.result_dmp_id
            by_result[c.result_dmp_id] = by_result.get(c.result_dmp_id, 0) + 1
        assert all(n == 1 for n in by_result.values()), "a DMP made by two corrections"
        correctives = [c.corrective_id for c in corrections]
        assert len(correctives) == len(set(correctives)), "one recording corrected twice"
        corrected = [d.id for d in dmps if d.origin == "correction"]
        assert sorted(corrected) == sorted(by_result), "a corrected DMP without its record"
        demos = [d for d in dmps if d.origin == "demonstration"]
        assert len(demos) <= 1, "the demonstration was fitted and stored twice"
        for d in demos:
            assert len(lib.list_trajectories(dmp_id=d.id, kind="demonstration")) == 1
        return {"dmps": len(dmps), "corrections": len(corrections)}


def _resume(db: Path) -> str:
    with Library.open(db) as lib:
        session = TeachingSession.resume(FakeRobot(), lib)
        assert session.state not in m.TRANSIENT_STATES and session.state != m.ERROR, (
            session.state,
            session.last_error,
        )
        if session.state == m.READY and session.correction_id is not None:
            record = lib.get_correction(session.correction_id)
            assert record.result_dmp_id == session.dmp_id
        return session.state


@pytest.fixture(scope="module")
def children(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Children]:
    folder = tmp_path_factory.mktemp("children")
    script = folder / "child.py"
    script.write_text(CHILD)
    server = Children(script, folder / "stderr.log")
    yield server
    server.close()


def test_sigkill_at_20_random_moments_of_finish_correction(
    children: Children, tmp_path: Path
) -> None:
    db = tmp_path / "lib.sqlite3"
    first = children.run(db, "plain")
    done = [line for line in first.splitlines() if line.startswith("DONE")]
    assert done and done[0].endswith("ready"), first
    duration = float(done[0].split()[1])  # finish_correction on this machine, seconds
    counts = _check(db)
    assert counts == {"dmps": 2, "corrections": 1}
    rng = random.Random(20261216)
    states, killed_in = [], []
    for _ in range(20):
        children.run(db, "plain", kill_after=rng.uniform(0.0, 1.2 * duration))
        before = _check(db)
        with Library.open(db) as lib:
            latest = lib.latest_session()
            assert latest is not None
            killed_in.append(latest.state)
        states.append(_resume(db))
        after = _check(db)
        assert after["corrections"] >= before["corrections"]
        assert after["dmps"] - before["dmps"] == after["corrections"] - before["corrections"]
    assert set(states) <= {m.READY, m.AWAITING_VERDICT}
    # the kills did land inside the step (the QP and the refit take most of it)
    assert killed_in.count(m.MODIFYING) >= 5, killed_in
    final = _check(db)
    assert final["dmps"] == 1 + final["corrections"]  # one demonstration, one DMP per correction


@pytest.mark.parametrize(
    "mode", ["after-correction-commit", "at-correction-report", "after-fit-commit", "at-fit-report"]
)
def test_a_kill_right_after_the_commit_or_at_the_report_loses_and_repeats_nothing(
    children: Children, tmp_path: Path, mode: str
) -> None:
    db = tmp_path / "lib.sqlite3"
    out = children.run(db, mode)
    assert "DONE" not in out  # killed in the step
    correction = "correction" in mode
    with Library.open(db) as lib:
        saved = lib.list_corrections() if correction else lib.list_dmps()
        assert len(saved) == 1  # what was committed (and reported) is there
        session = lib.latest_session()
        assert session is not None
        # killed after the commit but before the session moved on, or at the report line
        # (written after the session moved on)
        expected = (
            m.READY if mode.startswith("at-") else (m.MODIFYING if correction else m.CREATING_DMP)
        )
        assert session.state == expected
    assert _resume(db) == m.READY
    assert _check(db) == (
        {"dmps": 2, "corrections": 1} if correction else {"dmps": 1, "corrections": 0}
    )
    with Library.open(db) as lib:
        latest = lib.latest_session()
        assert latest is not None
        events = [e.name for e in latest.events]
    if mode.startswith("after-"):
        assert events[-2:] == ["resume", "modified" if correction else "fitted"]
    else:
        assert events[-1] == "resume" and events.count("modified" if correction else "fitted") == 1


def test_a_fork_server_that_goes_quiet_is_reported_with_what_each_party_was_doing(
    children: Children,
) -> None:
    """The rare hang of this module (no line for 120 s, nothing in the log) names the server's
    and the child's thread states, the reader thread and the lines so far, not `queue.Empty`."""
    with pytest.raises(AssertionError) as caught:
        children._next(0.05)  # between runs the server waits for a command: nothing comes
    report = str(caught.value)
    assert "no line from the fork server in 0.05 s" in report
    assert f"server: {children.server.pid}" in report and "(poll None)" in report
    assert "reader thread alive: True" in report and "server's log:" in report
