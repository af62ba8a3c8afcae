"""The Franka driver's back-off (issue 27) against the stand-in franky: guiding mode locked,
the executed joints played backwards at the back-off's speed through the evaluation's
streaming, stopped smoothly on release, guiding mode unlocked again; the lead recording runs
throughout; refusals before anything moves."""

from __future__ import annotations

import time

import numpy as np
import pytest

from dmp_teach.dmp.retrace import CRUISE_RAD_S, RetracePath
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation, RobotError
from dmp_teach.robot import SupportsBackOff
from dmp_teach.robots.franka import MAX_DEVIATION, FrankaRobot
from dmp_teach.robots.franka.lead import GUIDING_OFF, GUIDING_ON
from dmp_teach.robots.franka.spec import MODELS
from tests.robots.fake_franky import FakeFranky


def _ramp(q0: np.ndarray, duration: float = 1.0, amp: float = 0.25) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, 0.004)
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = q0[None, :] + amp * shape[:, None] * np.linspace(1.0, 0.4, 7)[None, :]
    return Trajectory(t, y, MODELS["fr3"].joint_names, "rollout", np.gradient(y, t, axis=0))


def _until(cond: object, what: str) -> None:
    deadline = time.monotonic() + 30.0  # a guard against a hang, not a timing bound
    while not cond():  # type: ignore[operator]
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.005)


def test_franka_backs_off_along_the_executed_joints_then_guides_again() -> None:
    fake = FakeFranky()
    robot = FrankaRobot("10.0.0.2", franky_module=fake, clock=fake.clock, first_speed=None)
    assert isinstance(robot, SupportsBackOff)
    executed = robot.execute(_ramp(robot.read_state().q))
    path = RetracePath(executed)
    robot.start_lead_through()
    with pytest.raises(RobotError, match="from the executed motion") as far:
        away = executed.y + 0.1 * np.array([1, -1, 1, -1, 1, -1, 1])
        robot.start_back_off(Trajectory(executed.t, away, executed.joint_names))
    assert "\n" not in str(far.value) and fake.arms[0].guiding_calls == [GUIDING_ON]
    start = robot.start_back_off(executed)
    assert start.moving and start.direction == -1
    _until(lambda: robot.back_off_status().s < 0.6 * path.length, "half-way back")  # type: ignore[union-attr]
    robot.stop_back_off()
    done = robot.wait_back_off()
    assert done.reason == "released" and not done.moving
    assert done.stop_sample > done.start_sample and 0.05 < done.s < 0.6 * path.length
    # guiding mode: on for the lead, locked for the robot's motion, on again at rest
    assert fake.arms[0].guiding_calls == [GUIDING_ON, GUIDING_OFF, GUIDING_ON]
    rec = robot.stop_lead_through()
    back = rec.y[done.start_sample : done.stop_sample + 1]
    assert max(path.nearest(q)[1] for q in back[::5]) < 0.01  # along the executed joints
    # slowly: over every 0.5 s (the stand-in holds each published reference, so the arm
    # moves in the driver's publishing bursts; the recording interpolates its states)
    speed = np.abs(back[125:] - back[:-125]).max(axis=1) / 0.5
    assert speed.max() < 1.05 * CRUISE_RAD_S
    s_along = np.array([path.nearest(q)[0] for q in back[::25]])
    assert np.all(np.diff(s_along) <= 1e-3)  # backwards all the way


def test_franka_back_off_refusals_and_a_blocked_stop_say_why_and_nothing_moves_after() -> None:
    """A path leaving a joint's range is refused in one line before anything moves; a joint
    held while backing off (blocked: more than MAX_DEVIATION off its reference) stops it with
    the reason in one line, guiding stays locked and the arm does not move after the stop."""
    fake = FakeFranky()
    robot = FrankaRobot("10.0.0.2", franky_module=fake, clock=fake.clock, first_speed=None)
    executed = robot.execute(_ramp(robot.read_state().q))
    robot.start_lead_through()
    beyond = executed.y.copy()
    beyond[20, 2] = MODELS["fr3"].limits().upper[2] + 0.01
    with pytest.raises(LimitViolation, match="fr3_joint3's range") as limit:
        robot.start_back_off(Trajectory(executed.t, beyond, executed.joint_names))
    assert "\n" not in str(limit.value) and robot.back_off_status() is None
    assert fake.arms[0].guiding_calls == [GUIDING_ON]  # nothing was locked, nothing moved
    fake.config.block_at = (0.0, 0)  # joint 1 does not follow from the start
    robot.start_back_off(executed)
    _until(lambda: not robot.back_off_status().moving, "the stop")  # type: ignore[union-attr]
    done = robot.wait_back_off()
    assert done.reason is not None and done.reason.startswith("stopped: ")
    assert f"more than {MAX_DEVIATION:g} rad" in done.reason and "\n" not in done.reason
    assert fake.arms[0].guiding_calls == [GUIDING_ON, GUIDING_OFF]  # locked until recovery
    q, t = robot.read_state().q, robot.read_state().t
    _until(lambda: robot.read_state().t > t + 0.5, "0.5 s of the arm's clock")
    assert np.abs(robot.read_state().q - q).max() < 1e-9
    robot.stop_lead_through()
