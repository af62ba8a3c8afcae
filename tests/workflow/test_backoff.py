"""The session's robot-led back-off (issue 27): ``back_off`` → ``backing_off`` →
``release_back_off`` places the mark where the arm stopped; the back-off is the first part of
the corrective recording and the same correction engine runs; resumable; refused on a robot
that cannot back off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp.retrace import RetracePath, Retracer
from dmp_teach.errors import InvalidTransition, RobotError
from dmp_teach.sim import SimRobot
from dmp_teach.sim.backoff import OFF_PATH_RAD
from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow import events as ev
from dmp_teach.workflow.operator import OperatorDriver
from tests.workflow.fakes import FakeRobot


def test_back_off_release_marks_there_and_the_correction_runs(tmp_path: Path) -> None:
    robot = SimRobot("A")
    op = robot.virtual_operator(seed=4)
    library = Library(tmp_path / "lib.db")
    session = TeachingSession(robot, library, scenario="A")
    seen: list[ev.Event] = []
    session.add_listener(seen.append)
    driver = OperatorDriver(session, op)
    driver.demonstrate()
    session.finish_demonstration()
    session.evaluate()
    assert session.state == "awaiting_verdict"
    # the virtual operator holds the key (back_off) and lets go where it sees the motion was
    # still good (release_back_off); then it demonstrates the right ending by hand
    mark = driver.correct(back_off=True)
    changes = [(e.old, e.new) for e in seen if isinstance(e, ev.StateChanged)]
    assert ("correcting", "backing_off") in changes and ("backing_off", "correcting") in changes
    assert session.state == "correcting" and session.mark_sample == mark
    status = robot.back_off_status()
    assert status is not None and status.stop_sample == mark and status.reason == "released"
    moved = [e for e in seen if isinstance(e, ev.BackOffMoved)]
    assert moved[0].status.moving and moved[-1].mark == mark
    assert any(isinstance(e, ev.MarkPlaced) and e.sample == mark for e in seen)
    # the paper's engine on it
    session.finish_correction()
    assert session.state == "ready" and session.correction is not None
    corrective = session.corrective
    assert corrective is not None and session.deficient is not None
    back = corrective.y[status.start_sample : mark + 1]
    assert status.start_sample > 0 and mark - status.start_sample > 250
    path = RetracePath(session.deficient)
    assert max(path.nearest(q)[1] for q in back[::25]) < 0.01  # recorded: the executed path
    # the cut M is where y_cr[0] (the mark) is nearest on y_d: the back-off's stop point
    gaps = np.linalg.norm(session.deficient.y - corrective.y[mark], axis=1)
    assert abs(session.correction.cut_index - int(np.argmin(gaps))) <= 2
    library.close()


def test_a_session_that_died_backing_off_resumes_before_the_correction(tmp_path: Path) -> None:
    robot = SimRobot("A")
    op = robot.virtual_operator(seed=4)
    library = Library(tmp_path / "lib.db")
    session = TeachingSession(robot, library, scenario="A")
    OperatorDriver(session, op).demonstrate()
    session.finish_demonstration()
    session.evaluate()
    session.reject()
    session.back_off()
    robot.advance(0.5)
    assert session.state == "backing_off"
    robot.stop_lead_through()  # the process died here: a new one resumes
    again = TeachingSession.resume(SimRobot("A"), library, scenario="A")
    assert again.state == "awaiting_verdict" and again.resume_note is not None
    assert "lost" in again.resume_note
    library.close()


def test_a_back_off_from_off_the_path_is_refused_in_one_line_and_nothing_moves(
    tmp_path: Path,
) -> None:
    """The arm led away from the executed motion (by the hand, sideways) is refused in one line,
    logged as the warning the front ends show; the session stays in ``correcting`` and the arm
    where the hand holds it."""
    robot = SimRobot("A")
    library = Library(tmp_path / "lib.db")
    session = TeachingSession(robot, library, scenario="A")
    OperatorDriver(session, robot.virtual_operator(seed=4)).demonstrate()
    session.finish_demonstration()
    session.evaluate()
    session.reject()
    for _ in range(2):  # the hand leads it 100 mm sideways, off the plane of the motion
        robot.jog(0.05, 0.0, 0.0)
        robot.advance(1.5)
    assert session.deficient is not None
    assert RetracePath(session.deficient).nearest(robot.read_state().q)[1] > OFF_PATH_RAD
    seen: list[ev.Event] = []
    session.add_listener(seen.append)
    tip = robot.site_position("peg_tip").copy()
    with pytest.raises(RobotError, match="from the executed motion") as refused:
        session.back_off()
    (line,) = str(refused.value).splitlines()
    assert session.state == "correcting" and robot.back_off_status() is None
    warnings = [e.text for e in seen if isinstance(e, ev.LogLine) and e.level == "warning"]
    assert warnings == [f"back-off refused: {line}"]
    robot.advance(0.5)
    assert np.linalg.norm(robot.site_position("peg_tip") - tip) < 1e-3
    robot.stop_lead_through()
    library.close()


def test_a_robot_that_cannot_back_off_refuses_with_the_way_by_hand(tmp_path: Path) -> None:
    robot = FakeRobot()
    library = Library(tmp_path / "lib.db")
    session = TeachingSession(robot, library)
    assert not session.can_back_off()
    with pytest.raises(InvalidTransition, match="No correction is being recorded"):
        session.back_off()
    library.close()


def test_the_speed_profile_is_smooth_and_never_reverses() -> None:
    """Against the profile's own bounds, on a stop mid-way and at the path's end."""
    dt = 0.004
    for stop_at in (300, None):
        tracer = Retracer(1.0, 0.9, -1)
        s, v, a = [], [], []
        k = 0
        while not tracer.done:
            if k == stop_at:
                tracer.stop()
            tracer.step(dt)
            s.append(tracer.s)
            v.append(tracer.v)
            a.append(tracer.a)
            k += 1
        vv, aa = np.array(v), np.array(a)
        assert np.all(vv <= 0.0) and np.abs(vv).max() <= tracer.cruise + 1e-12
        assert np.abs(aa).max() <= tracer.accel + 1e-12
        assert np.abs(np.diff(aa)).max() <= tracer.jerk * dt + 1e-3
        assert np.all(np.diff(s) <= 1e-15)  # monotone: back only
        if stop_at is None:
            assert s[-1] == 0.0
        else:  # the stop: from cruise to rest within 0.7 s and 0.04 rad
            assert (k - stop_at) * dt < 0.7 and s[stop_at] - s[-1] < 0.04
