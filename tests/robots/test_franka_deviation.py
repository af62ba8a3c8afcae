"""The Franka driver's deviation stop, with the stand-in franky (deterministic: every time here is
the stand-in's own clock).

The stop is for an arm that does not follow what it is told (blocked, or the controller losing
it): a joint more than ``MAX_DEVIATION`` from every reference the arm may still be tracking (those
the driver published in the last ``FOLLOW_WINDOW`` s of the arm's time). When the driver's own
thread is late (a loaded machine), the arm rightly keeps tracking the older reference and then
needs its time to reach the next, which jumps by the gap; that lag is the driver's, is reported
as ``reference_max_gap_s``, and is not a reason to stop.
"""

from __future__ import annotations

import time
from collections import deque
from types import SimpleNamespace

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted
from dmp_teach.robots.franka import MAX_DEVIATION, FrankaRobot
from dmp_teach.robots.franka import execution as franka_execution
from dmp_teach.robots.franka.execution import FOLLOW_WINDOW, _deviation, _tracked_range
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


@pytest.mark.parametrize("follow_tau", [0.0, 0.02], ids=["on its reference", "lagging 20 ms"])
def test_a_late_driver_thread_is_not_an_arm_that_does_not_follow(
    monkeypatch: pytest.MonkeyPatch, follow_tau: float
) -> None:
    """The driver's thread stops publishing for 0.5 s of the arm's time, 0.8 s into the motion
    (as a loaded machine starves it): the arm holds the last reference it got, so it is far
    from the plan (more than MAX_DEVIATION: a check against the plan would stop it) but on the
    reference it tracks; the motion completes and the gap is reported. The arm that lags its
    reference by 20 ms (an impedance controller) then needs a few cycles to reach the next
    reference, 0.13 rad further on (joint 1): on its way it is more than MAX_DEVIATION from
    the newest two references (the check before 2026-12-24 night stopped it so, as franky-sim
    was stopped at 0.106 rad), but inside the range the arm was given."""
    robot, franky = _robot(follow_tau=follow_tau)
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


def test_the_tracked_range_keeps_the_reference_in_force_for_the_follow_window() -> None:
    """After a stall the arm is between the reference it held and the new one, 0.135 rad on:
    no deviation while the old one is less than FOLLOW_WINDOW older than its successor's
    publish; once it is, only the newer ones count, and an arm left behind deviates."""
    old, new = np.zeros(7), np.r_[0.135, np.zeros(6)]
    published = deque([(0.0, old), (0.5, new), (0.5005, new + 1e-4)])
    halfway = old + 0.5 * (new - old)
    tracked = _tracked_range(published, 0.55)
    assert len(published) == 3
    for q in (old, halfway, new, new + 1e-4):
        assert np.max(_deviation(q, tracked)) == 0.0
    np.testing.assert_allclose(_deviation(new + 0.3, tracked), np.full(7, 0.3 - 1e-4))
    tracked = _tracked_range(published, 0.5 + FOLLOW_WINDOW + 1e-6)
    assert len(published) == 2  # the held reference dropped: the arm had its time
    np.testing.assert_array_equal(tracked[0], new)
    np.testing.assert_array_equal(tracked[1], new + 1e-4)
    np.testing.assert_allclose(_deviation(halfway, tracked), np.r_[0.0675, np.zeros(6)])
