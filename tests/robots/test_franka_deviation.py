"""The Franka driver's deviation stop, with the stand-in franky (deterministic: every time here is
the stand-in's own clock).

The stop is for an arm that does not follow what it is told (blocked, or the controller losing
it): a joint more than ``MAX_DEVIATION`` from every reference the arm may still be tracking (those
the driver published in the last ``FOLLOW_WINDOW`` s of the arm's time). When the driver's own
thread is late (a loaded machine), the arm rightly keeps holding the older reference and the
plan is held with it (the reference clock, ``MAX_REFERENCE_STEP``); that lag is the driver's,
is reported as ``reference_max_gap_s`` and ``reference_held_s``, and is not a reason to stop.
"""

from __future__ import annotations

import time
from collections import deque
from types import SimpleNamespace

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted
from dmp_teach.robots.franka import FrankaRobot
from dmp_teach.robots.franka import execution as franka_execution
from dmp_teach.robots.franka.execution import (
    FOLLOW_WINDOW,
    MAX_REFERENCE_STEP,
    SETTLE_TIME,
    _deviation,
    _tracked_range,
)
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


@pytest.mark.parametrize(
    ("follow_tau", "amp"),
    [(0.0, 0.3), (0.02, 0.3), (0.1, 0.9)],
    ids=["on its reference", "lagging 20 ms", "lagging 100 ms, three times as far"],
)
def test_a_late_driver_thread_pauses_the_motion_instead_of_jumping_the_reference(
    monkeypatch: pytest.MonkeyPatch, follow_tau: float, amp: float
) -> None:
    """The driver's thread stops publishing for 0.5 s of the arm's time, 0.8 s into the motion
    (as a loaded machine starves it): the arm holds the last reference it got, and the next
    reference continues the plan from there (the reference clock advances at most
    MAX_REFERENCE_STEP per publish): the motion pauses for the lost time instead of the arm
    being pulled 0.5 s along the plan at once. The motion completes 0.49 s later than planned,
    with the hold reported, the arm on the held plan, and no step in the recorded motion larger
    than the plan's speed allows. Before (2026-12-25) the reference jumped by the whole gap: the
    arm lagging 100 ms (a soft impedance) was still more than MAX_DEVIATION from it 0.1 s later
    and a good motion was stopped, as franky-sim's joint 7 was at 0.102 rad after a 0.143 s
    stall."""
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
    reference = _rise(robot.read_state().q, amp=amp)
    assert reference.yd is not None
    v_peak = float(np.max(np.abs(reference.yd)))
    start = franky.clock()
    executed = robot.execute(reference)
    report = robot.last_execution
    assert stalled["done"] and report is not None and not report.notes, report
    assert report.reference_max_gap_s >= 0.5
    # held: every gap's excess over MAX_REFERENCE_STEP, the 0.5 s stall's at least (on a
    # loaded machine this thread has other gaps over 0.05 s: 0.005 s more in a load series run)
    assert report.reference_held_s >= report.reference_max_gap_s - MAX_REFERENCE_STEP - 0.002
    # and the motion took the plan, the settle and the held time (plus, at most, the 0.1 s the
    # driver test allows for the stop after the settle)
    planned = reference.t[-1] + SETTLE_TIME
    assert planned + report.reference_held_s - 0.01 <= executed.t[-1]
    assert executed.t[-1] <= planned + report.reference_held_s + 0.1
    # on the held clock the arm is where an arm lagging follow_tau behind its reference is
    assert report.max_tracking_error_rad <= v_peak * (MAX_REFERENCE_STEP + 0.002 + 3 * follow_tau)
    step = float(np.max(np.abs(np.diff(executed.y, axis=0))))  # 4 ms apart
    assert step <= v_peak * (0.004 + MAX_REFERENCE_STEP + 0.002), step
    # the soft arm is still closing its last e^-4 after the settle (6e-5 rad measured)
    end_tolerance = 1e-9 if follow_tau <= 0.02 else 1e-4
    np.testing.assert_allclose(executed.y[-1], reference.y[-1], atol=end_tolerance)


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


def test_the_heap_is_kept_out_of_the_collector_while_the_arm_moves_and_only_then(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A full collection of a TUI's heap held the GIL for up to 142 ms (franky-sim TUI test,
    2026-12-25) and the driver's thread published nothing meanwhile: during a motion the objects
    that existed before it are frozen (none were before), and after it they are back, also when
    the motion is stopped by a fault."""
    import gc

    assert gc.get_freeze_count() == 0
    frozen_while_moving: list[int] = []

    def sleep(seconds: float) -> None:
        if not frozen_while_moving:  # the count walks the frozen objects: once is enough
            frozen_while_moving.append(gc.get_freeze_count())
        time.sleep(seconds)

    monkeypatch.setattr(
        franka_execution, "time", SimpleNamespace(sleep=sleep, monotonic=time.monotonic)
    )
    robot, _ = _robot()
    robot.execute(_rise(robot.read_state().q, duration=0.5))
    assert frozen_while_moving and frozen_while_moving[0] > 0
    assert gc.get_freeze_count() == 0
    blocked, _ = _robot(block_at=(0.3, 3))
    with pytest.raises(MotionInterrupted):
        blocked.execute(_rise(blocked.read_state().q))
    assert gc.get_freeze_count() == 0
