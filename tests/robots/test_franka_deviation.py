"""The Franka driver's deviation stop, with the stand-in franky (deterministic: every time here is
the stand-in's own clock).

The stop is for an arm that does not follow what it is told (blocked, or the controller losing
it): a joint more than ``MAX_DEVIATION`` from the reference the arm tracks, which is the last one
the driver published. When the driver's own thread is late (a loaded machine), the arm rightly
keeps tracking the older reference; that lag is the driver's, is reported as
``reference_max_gap_s``, and is not a reason to stop.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted
from dmp_teach.robots.franka import MAX_DEVIATION, FrankaRobot
from dmp_teach.robots.franka import execution as franka_execution
from dmp_teach.robots.franka.spec import MODELS
from tests.robots.fake_franky import FakeFranky


def _robot(**fake: object) -> tuple[FrankaRobot, FakeFranky]:
    franky = FakeFranky(**fake)
    robot = FrankaRobot(
        "10.0.0.2", franky_module=franky, speed=1.0, first_speed=None, clock=franky.clock
    )
    return robot, franky


def _rise(q0: np.ndarray, duration: float = 2.0, amp: float = 0.3) -> Trajectory:
    """A minimum-jerk rise of every joint by ``amp`` (joint 1) to ``0.4 amp`` (joint 7), 250 Hz."""
    t = np.arange(0.0, duration + 1e-9, 0.004)
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    gain = amp * np.linspace(1.0, 0.4, 7)[None, :]
    y = q0[None, :] + shape[:, None] * gain
    return Trajectory(t, y, MODELS["fr3"].joint_names, "rollout", dshape[:, None] * gain)


def test_a_blocked_joint_stops_the_motion_naming_it() -> None:
    """Joint 4 stays put from 0.3 s on while its reference rises by 0.21 rad: the motion stops
    when it is 0.1 rad behind, and the motion measured up to there is kept."""
    robot, _ = _robot(block_at=(0.3, 3))
    reference = _rise(robot.read_state().q)
    with pytest.raises(MotionInterrupted) as caught:
        robot.execute(reference)
    message = str(caught.value)
    assert "joint fr3_joint4 was 0.10" in message and "from the reference it tracks" in message
    recording = caught.value.recording
    assert recording is not None and 0.3 < recording.t[-1] < reference.t[-1]
    assert robot.last_execution is not None and robot.last_execution.notes


def test_a_late_driver_thread_is_not_an_arm_that_does_not_follow(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The driver's thread stops publishing for 0.5 s of the arm's time, 0.8 s into the motion
    (as a loaded machine starves it): the arm holds the last reference it got, so it is far
    from the plan (more than MAX_DEVIATION: a check against the plan would stop it) but on the
    reference it tracks; the motion completes and the gap is reported."""
    robot, franky = _robot()
    stalled = {"done": False}

    def sleep(seconds: float) -> None:
        arm_time = franky.clock() - start
        if not stalled["done"] and arm_time >= 0.8:
            stalled["done"] = True
            until = franky.clock() + 0.5
            while franky.clock() < until:  # waits on the arm's clock, not on the wall
                time.sleep(0.001)
        time.sleep(seconds)

    monkeypatch.setattr(
        franka_execution, "time", SimpleNamespace(sleep=sleep, monotonic=time.monotonic)
    )
    reference = _rise(robot.read_state().q)
    start = franky.clock()
    executed = robot.execute(reference)
    report = robot.last_execution
    assert stalled["done"] and report is not None and not report.notes
    assert executed.t[-1] >= reference.t[-1]
    assert report.reference_max_gap_s >= 0.5
    assert report.max_tracking_error_rad > MAX_DEVIATION  # behind the plan, by our lag
    np.testing.assert_allclose(executed.y[-1], reference.y[-1], atol=1e-9)


def test_a_state_still_on_the_reference_before_the_last_publish_is_not_a_deviation() -> None:
    """The arm's cycle may read its reference just before the driver's newest publish reaches
    it: after a stall of the driver the newest state is on the older reference, 0.135 rad from
    the newest (the series run of 2026-12-24 22:05 stopped a good motion so). Far from both is
    still a stop (the blocked-arm tests above)."""
    robot, _ = _robot()
    q_before = np.zeros(7)
    q_sent = q_before + np.r_[0.135, np.zeros(6)]
    # on the older reference, or on the newer: no stop (the plan, recorder and report are used
    # only by a stop: None here would fail it)
    for q in (q_before, q_sent, q_before + 0.099):
        robot._check_deviation(q, (q_before, q_sent), None, None, None)  # type: ignore[arg-type]
