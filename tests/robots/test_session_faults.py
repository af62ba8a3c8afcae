"""A fault during a motion or a recording: the session saves what was measured, then fails.

The robot is the workflow tests' fake (tests/workflow/fakes.py); a real driver (the Franka)
raises :class:`MotionInterrupted` with the recording so far, as tested in test_franka_driver.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted
from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from tests.workflow.conftest import demonstrate
from tests.workflow.fakes import NAMES, FakeRobot


def _partial(n: int = 40) -> Trajectory:
    t = np.arange(n) * 0.01
    return Trajectory(t, np.zeros((n, 3)) + t[:, None], NAMES, "evaluation")


def test_an_interrupted_evaluation_is_saved_before_the_session_fails(tmp_path: Path) -> None:
    robot = FakeRobot()
    with Library.open(tmp_path / "lib.sqlite") as library:
        session = TeachingSession(robot, library)
        demonstrate(session, robot)
        robot.fail_execute = MotionInterrupted(
            "the connection to the arm was lost", recording=_partial(), recoverable=True
        )
        session.evaluate()
        assert session.state == "error" and "connection to the arm was lost" in str(
            session.last_error
        )
        (saved,) = library.list_trajectories(kind="evaluation")
        record = library.get_trajectory(saved.id)
        assert record.dmp_id == session.dmp_id and record.note.startswith("partial: ")
        assert len(record.t) == 40


@pytest.mark.parametrize("step", ["finish_demonstration", "abort", "reset"])
def test_a_lead_through_cut_short_is_saved(tmp_path: Path, step: str) -> None:
    """A lost connection ends the lead-through: finishing saves what was recorded before the
    error; and since the Franka's arm panel then says "stop the recording: it is kept", esc
    (abort) or reset keep it too (they lost it: "could not stop the recording cleanly")."""
    robot = FakeRobot()

    def lost() -> Trajectory:
        raise MotionInterrupted("the connection to the arm was lost", recording=_partial(25))

    with Library.open(tmp_path / "lib.sqlite") as library:
        session = TeachingSession(robot, library)
        session.start_demonstration()
        robot.stop_lead_through = lost  # type: ignore[method-assign]
        if step == "finish_demonstration":
            with pytest.raises(MotionInterrupted):
                session.finish_demonstration()
        else:
            getattr(session, step)()
        (saved,) = library.list_trajectories(kind="demonstration")
        record = library.get_trajectory(saved.id)
        assert record.note.startswith("partial: ") and len(record.t) == 25
