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
import random
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow import machine as m
from tests.workflow.fakes import FakeRobot

ROOT = Path(__file__).resolve().parents[2]

CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    from dmp_teach.storage import Library
    from dmp_teach.workflow import LogLine, TeachingSession
    from dmp_teach.workflow.store import SessionStore
    from tests.workflow.fakes import FakeRobot, corrective_path, deficient_demo

    path, mode = sys.argv[1], sys.argv[2]

    def die():
        os.kill(os.getpid(), signal.SIGKILL)

    def after(cls, name):  # SIGKILL the process as soon as cls.name has returned (committed)
        original = getattr(cls, name)
        def wrapper(*args, **kwargs):
            result = original(*args, **kwargs)
            die()
        setattr(cls, name, wrapper)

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
        print("FINISHING fit", flush=True)
        session.finish_demonstration()
    if session.state in ("ready", "successful"):
        session.evaluate()
    assert session.state == "awaiting_verdict", session.state
    session.reject()
    path_, mark = corrective_path(session.evaluation, 0.5)
    robot.lead(path_[: mark + 1])
    session.mark_separation()
    robot.lead(path_[mark + 1 :])
    print("FINISHING correction", flush=True)
    t0 = time.perf_counter()
    session.finish_correction()
    print(f"DONE {time.perf_counter() - t0:.4f} {session.state}", flush=True)
    """
)


def _run(script: Path, db: Path, mode: str, kill_after: float | None = None) -> str:
    """Run the child; with ``kill_after``, SIGKILL it that many seconds after it printed
    FINISHING for the correction. Returns its stdout."""
    proc = subprocess.Popen(
        [sys.executable, str(script), str(db), mode],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    lines = []
    try:
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("FINISHING correction") and kill_after is not None:
                try:
                    proc.wait(timeout=kill_after)
                except subprocess.TimeoutExpired:
                    proc.send_signal(signal.SIGKILL)
                break
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines.append(out)
    if proc.returncode not in (0, -signal.SIGKILL):
        raise AssertionError(f"child failed ({proc.returncode}):\n{err}")
    return "".join(lines)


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


@pytest.fixture
def script(tmp_path: Path) -> Path:
    path = tmp_path / "child.py"
    path.write_text(CHILD)
    return path


def test_sigkill_at_20_random_moments_of_finish_correction(script: Path, tmp_path: Path) -> None:
    db = tmp_path / "lib.sqlite3"
    first = _run(script, db, "plain")
    done = [line for line in first.splitlines() if line.startswith("DONE")]
    assert done and done[0].endswith("ready"), first
    duration = float(done[0].split()[1])  # finish_correction on this machine, seconds
    counts = _check(db)
    assert counts == {"dmps": 2, "corrections": 1}
    rng = random.Random(20261216)
    states, killed_in = [], []
    for _ in range(20):
        _run(script, db, "plain", kill_after=rng.uniform(0.0, 1.2 * duration))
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
    script: Path, tmp_path: Path, mode: str
) -> None:
    db = tmp_path / "lib.sqlite3"
    out = _run(script, db, mode)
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
