"""A session killed right after its demonstration's commit, resumed (issue 25 item 12).

The recording is in the library (its commit returned) but the session's state was still
``demonstrating``: resume said it "was never saved". It now says where it is and fits it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow import machine as m
from tests.workflow.fakes import FakeRobot

ROOT = Path(__file__).resolve().parents[2]

CHILD = textwrap.dedent(
    """
    import os, signal, sys
    from dmp_teach.storage import Library
    from dmp_teach.workflow import TeachingSession
    from dmp_teach.workflow.store import SessionStore
    from tests.workflow.fakes import FakeRobot, deficient_demo

    original = SessionStore.add_trajectory
    def add_then_die(*args, **kwargs):
        original(*args, **kwargs)  # committed
        os.kill(os.getpid(), signal.SIGKILL)
    SessionStore.add_trajectory = add_then_die

    robot = FakeRobot()
    session = TeachingSession(robot, Library.open(sys.argv[1]))
    session.start_demonstration()
    robot.lead(deficient_demo())
    session.finish_demonstration()
    """
)


def test_a_recording_committed_before_the_kill_is_found_and_fitted_on_resume(
    tmp_path: Path,
) -> None:
    db = tmp_path / "lib.sqlite3"
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(db)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == -signal.SIGKILL, done.stderr
    with Library.open(db) as lib:
        (demo,) = lib.list_trajectories(kind="demonstration")
        assert demo.dmp_id is None and lib.list_dmps() == []
        saved = lib.latest_session()
        assert saved is not None and saved.state == m.DEMONSTRATING
        session = TeachingSession.resume(FakeRobot(), lib)
        note = session.resume_note
        assert "never saved" not in note and f"trajectory {demo.id}" in note, note
        assert session.state == m.READY
        (dmp,) = lib.list_dmps()
        assert lib.get_trajectory(demo.id).dmp_id == dmp.id  # the saved recording, fitted
        assert len(lib.list_trajectories(kind="demonstration")) == 1


CORRECTION_CHILD = textwrap.dedent(
    """
    import os, signal, sys
    from dmp_teach.storage import Library
    from dmp_teach.workflow import TeachingSession
    from dmp_teach.workflow.store import SessionStore
    from tests.workflow.fakes import FakeRobot, marked_correction

    robot = FakeRobot()
    session = TeachingSession(robot, Library.open(sys.argv[1]))
    path_, mark = marked_correction(session, robot)
    robot.lead(path_[mark + 1 :])
    original = SessionStore.add_trajectory
    def add_then_die(*args, **kwargs):
        original(*args, **kwargs)  # the corrective recording is committed
        os.kill(os.getpid(), signal.SIGKILL)
    SessionStore.add_trajectory = add_then_die
    session.finish_correction()
    """
)


def test_a_corrective_recording_committed_before_the_kill_is_applied_on_resume(
    tmp_path: Path,
) -> None:
    db = tmp_path / "lib.sqlite3"
    done = subprocess.run(
        [sys.executable, "-c", CORRECTION_CHILD, str(db)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == -signal.SIGKILL, done.stderr
    with Library.open(db) as lib:
        (corrective,) = lib.list_trajectories(kind="corrective")
        saved = lib.latest_session()
        assert saved is not None and saved.state == m.CORRECTING
        assert lib.list_corrections() == []
        session = TeachingSession.resume(FakeRobot(), lib)
        note = session.resume_note
        assert "lost" not in note and f"trajectory {corrective.id}" in note, note
        assert session.state == m.READY
        (correction,) = lib.list_corrections()
        assert correction.corrective_id == corrective.id  # the saved recording, used
        assert len(lib.list_trajectories(kind="corrective")) == 1
