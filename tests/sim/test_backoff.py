"""The simulation's robot-led back-off (issue 27): along the executed joints, reversed, slow,
checked before it moves, a smooth stop, a slow start out of a contact, recorded into the
lead-through recording; refusals with one line and nothing moved."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp.retrace import CRUISE_RAD_S, RetracePath
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation, RobotError
from dmp_teach.robot import SupportsBackOff
from dmp_teach.sim import SimRobot
from dmp_teach.sim.backoff import OFF_PATH_RAD, TRACK_RAD

RATE = 250.0


def _min_jerk(q0: np.ndarray, q1: np.ndarray, duration: float) -> Trajectory:
    t = np.arange(round(duration * RATE) + 1) / RATE
    u = t / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    return Trajectory(t, q0 + s[:, None] * (q1 - q0), SimRobot("A").joint_names)


@pytest.fixture(scope="module")
def executed() -> Trajectory:
    """An evaluation that ends pressed on the case top 40 mm beside the hole (stuck there):
    the reference goes 4 mm below the top, the measured joints stop on it."""
    robot = SimRobot("A")
    q0 = robot.start_configuration()
    q1 = robot.ik_tip(robot.hole_entry + np.array([0.0, -0.04, -0.004]))
    ref = _min_jerk(q0, q1, 2.5)
    robot.reset(q0)
    run = robot.execute(ref)
    assert robot.task_result().stuck or robot.task_result().collision
    return run


def _robot_at_end(executed: Trajectory) -> SimRobot:
    robot = SimRobot("A")
    robot.reset(executed.y[-1])
    robot.start_lead_through()
    return robot


def test_it_retraces_the_executed_joints_slowly_and_stops_smoothly(executed: Trajectory) -> None:
    robot = _robot_at_end(executed)
    assert isinstance(robot, SupportsBackOff)
    robot.advance(0.2)
    start = robot.start_back_off(executed)
    assert start.moving and start.direction == -1 and start.start_sample == 50
    tip0 = robot.site_position("peg_tip").copy()
    robot.advance(3.0)
    robot.stop_back_off()
    status = robot.wait_back_off()
    assert not status.moving and status.reason == "released"
    assert 0.0 < status.t_path < executed.duration
    q_stop, tip_stop = robot.read_state().q.copy(), robot.site_position("peg_tip").copy()
    robot.advance(1.0)  # nothing moves after the stop: the compliant arm holds the tool
    assert np.linalg.norm(robot.site_position("peg_tip") - tip_stop) < 1e-4
    rec = robot.stop_lead_through()
    back = rec.y[status.start_sample : status.stop_sample + 1]
    # along the executed joints (reversed): every sample near the path, every joint slow
    path = RetracePath(executed)
    assert max(path.nearest(q)[1] for q in back[::10]) < 0.01
    speed = np.abs(np.diff(back, axis=0)) * RATE
    assert speed.max() < 1.05 * CRUISE_RAD_S
    # it went back: the tip rose off the case top, and the stop is an earlier point of the path
    assert robot.site_positions(back[-1:])[0][2] > tip0[2] + 0.01
    assert path.nearest(q_stop)[0] < path.length - 0.1
    # the first millimetres out of the contact: slowly (creep 0.02 rad/s ~ 6 mm/s at the tip)
    tips = robot.site_positions(back)
    out = np.linalg.norm(tips - tips[0], axis=1)
    first = np.flatnonzero(out > 0.004)[0]
    tip_speed = np.linalg.norm(np.diff(tips[: first + 1], axis=0), axis=1) * RATE
    assert tip_speed.max() < 0.012
    # the release: a smooth deceleration (no joint faster at the end than before, no jump)
    tail = speed[-100:].max(axis=1)
    assert tail[-1] < 0.002 and np.all(np.diff(tail[-60:]) < 0.004)


def test_pressing_again_goes_on_and_forward_goes_back_along_it(executed: Trajectory) -> None:
    robot = _robot_at_end(executed)
    robot.start_back_off(executed)
    robot.advance(2.5)
    robot.stop_back_off()
    first = robot.wait_back_off()
    robot.start_back_off(executed)  # again: on from where it stopped
    robot.advance(1.5)
    robot.stop_back_off()
    second = robot.wait_back_off()
    assert second.s < first.s - 0.02
    robot.start_back_off(executed, direction=1)
    robot.advance(1.5)
    robot.stop_back_off()
    ahead = robot.wait_back_off()
    assert second.s + 0.02 < ahead.s
    assert ahead.stop_sample > second.stop_sample > first.stop_sample
    robot.stop_lead_through()


def test_refusals_say_why_in_one_line_and_nothing_moves(executed: Trajectory) -> None:
    robot = _robot_at_end(executed)
    q = robot.read_state().q.copy()
    # too far from the path
    away = executed.y + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, OFF_PATH_RAD + 0.03])
    with pytest.raises(RobotError, match="from the executed motion") as far:
        robot.start_back_off(Trajectory(executed.t, away, executed.joint_names))
    # a limit on the way back
    bad = executed.y.copy()
    bad[10, 1] = robot.limits.lower[1] - 0.01
    bad_traj = Trajectory(executed.t, bad, executed.joint_names)
    with pytest.raises(LimitViolation, match="range") as limit:
        robot.start_back_off(bad_traj)
    for exc in (far.value, limit.value):
        assert "\n" not in str(exc)
    assert robot.back_off_status() is None
    robot.advance(0.3)
    assert np.abs(robot.read_state().q - q).max() < 1e-3
    robot.stop_lead_through()
    with pytest.raises(RobotError, match="lead-through"):
        robot.start_back_off(executed)


def test_a_blocked_back_off_stops_at_once_with_the_reason(executed: Trajectory) -> None:
    """A path into the case top: the arm lags the commanded point by more than TRACK_RAD."""
    robot = _robot_at_end(executed)
    q0 = robot.read_state().q.copy()
    q1 = robot.ik_tip(robot.site_position("peg_tip") + np.array([0.0, 0.0, -0.06]))
    into = _min_jerk(q0, q1, 3.0)
    robot.start_back_off(into, direction=1)
    robot.advance(8.0)
    status = robot.back_off_status()
    assert status is not None and not status.moving
    assert status.reason is not None and status.reason.startswith("stopped:")
    assert f"more than {TRACK_RAD} rad" in status.reason and "\n" not in status.reason
    assert status.s > 0.01  # it moved, then stopped where it was blocked
    tip = robot.site_position("peg_tip").copy()
    robot.advance(0.5)
    assert np.linalg.norm(robot.site_position("peg_tip") - tip) < 0.002
    robot.stop_lead_through()
