"""check_limits: the worst excess, named by joint, time and amount."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import DMP
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation
from dmp_teach.robot import JointLimits, JointState
from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession, check_limits

LIM = JointLimits(
    lower=np.array([-1.0, -2.0]), upper=np.array([1.0, 2.0]), velocity=np.array([1.0, 4.0])
)


def _traj(y: np.ndarray, t: np.ndarray | None = None, yd: np.ndarray | None = None) -> Trajectory:
    t = np.arange(len(y)) * 0.01 + 5.0 if t is None else t
    return Trajectory(t, y, ("a", "b"), "rollout", yd)


def test_inside_limits_passes() -> None:
    y = np.column_stack([np.linspace(-0.9, 0.9, 300), np.zeros(300)])
    check_limits(_traj(y), LIM)  # 1.8 rad in 2.99 s: 0.6 rad/s < 1 rad/s


def test_worst_lower_violation_is_reported() -> None:
    y = np.zeros((100, 2))
    y[10, 0] = -1.2  # joint a: 0.2 below
    y[40, 1] = -2.5  # joint b: 0.5 below (the worst)
    yd = np.zeros_like(y)
    with pytest.raises(LimitViolation) as e:
        check_limits(_traj(y, yd=yd), LIM)
    msg = str(e.value)
    assert "joint b would pass its lower position limit (-2.000 rad) by 0.500 rad" in msg
    assert "t=0.40 s" in msg  # relative to the reference's start


def test_velocity_from_finite_differences_when_yd_missing() -> None:
    t = np.arange(101) * 0.01
    y = np.column_stack([0.5 * np.sin(4 * t), np.zeros_like(t)])  # |yd| up to 2 rad/s
    with pytest.raises(LimitViolation, match=r"joint a would move at (1\.99\d|2\.00\d) rad/s") as e:
        check_limits(_traj(y, t=t), LIM)
    assert "t=0.00 s" in str(e.value)  # the peak speed is at the start


def test_tolerance_and_joint_count() -> None:
    y = np.column_stack([np.full(5, 1.0 + 1e-12), np.zeros(5)])
    check_limits(_traj(y, yd=np.zeros((5, 2))), LIM)
    three = JointLimits(np.zeros(3), np.ones(3), np.ones(3))
    with pytest.raises(LimitViolation, match="2 joints but the robot's limits are for 3"):
        check_limits(_traj(np.zeros((5, 2))), three)


# --- acceleration, jerk and the start (issue 11, motion safety) ---------------------------

LIM_ACC = JointLimits(
    lower=np.array([-1.0, -2.0]),
    upper=np.array([1.0, 2.0]),
    velocity=np.array([1.0, 4.0]),
    acceleration=np.array([5.0, 5.0]),
    jerk=np.array([100.0, 100.0]),
)


def test_acceleration_over_the_limit_is_refused() -> None:
    t = np.arange(201) * 0.01
    y = np.column_stack([np.zeros_like(t), 0.2 * np.sin(6.0 * t)])  # |ydd| up to 7.2 rad/s²
    yd = np.column_stack([np.zeros_like(t), 1.2 * np.cos(6.0 * t)])  # 1.2 < 4 rad/s
    ydd = np.column_stack([np.zeros_like(t), -7.2 * np.sin(6.0 * t)])
    ref = Trajectory(t, y, ("a", "b"), "rollout", yd, ydd)
    no_jerk = JointLimits(LIM_ACC.lower, LIM_ACC.upper, LIM_ACC.velocity, LIM_ACC.acceleration)
    with pytest.raises(LimitViolation, match=r"joint b would accelerate at 7\.2 rad/s², over its"):
        check_limits(ref, no_jerk)
    # without documented accelerations the same reference passes (position and velocity ok)
    check_limits(ref, LIM)


def test_acceleration_jump_at_the_start_is_a_jerk_from_rest() -> None:
    t = np.arange(41) * 0.01  # 0.4 s: the speed stays under 1 rad/s
    a0 = 2.0  # constant acceleration from t=0: 2 rad/s² within 5, but a jump from rest
    y = np.column_stack([0.5 * a0 * t**2 - 0.5, np.zeros_like(t)])
    yd = np.column_stack([a0 * t, np.zeros_like(t)])
    ydd = np.column_stack([np.full_like(t, a0), np.zeros_like(t)])
    ref = Trajectory(t, y, ("a", "b"), "rollout", yd, ydd)
    with pytest.raises(LimitViolation) as e:
        check_limits(ref, LIM_ACC)
    msg = str(e.value)
    assert "joint a would change its acceleration at 200.0 rad/s³" in msg  # 2 / 0.01 s
    assert "at the start (from rest)" in msg and "nothing was moved" in msg


def test_reference_must_start_at_the_measured_state() -> None:
    y = np.zeros((50, 2))
    ref = _traj(y, yd=np.zeros_like(y))
    check_limits(ref, LIM, start=JointState(0.0, np.array([0.004, 0.0]), np.zeros(2)))
    far = JointState(0.0, np.array([0.0, 0.3]), np.zeros(2))
    with pytest.raises(LimitViolation, match=r"starts 0\.3000 rad away .* joint b"):
        check_limits(ref, LIM, start=far)
    moving = JointState(0.0, np.zeros(2), np.array([0.5, 0.0]))
    with pytest.raises(
        LimitViolation, match=r"arm moves at 0\.500 rad/s .*allowed difference 0\.05 "
    ):
        check_limits(ref, LIM, start=moving)
    # with documented accelerations the velocity step is one: 5 rad/s² x 0.01 s = 0.05 rad/s
    slow = JointState(0.0, np.zeros(2), np.array([0.04, 0.0]))
    check_limits(ref, LIM_ACC, start=slow)
    with pytest.raises(LimitViolation, match=r"arm moves at 0\.060 rad/s"):
        check_limits(ref, LIM_ACC, start=JointState(0.0, np.zeros(2), np.array([0.06, 0.0])))


def test_session_refuses_a_dmp_2_percent_over_the_velocity_limit_before_moving(
    tmp_path: Path,
) -> None:
    """Issue 11: tau 2 % above the velocity-critical tau, acceleration jumping at t=0."""
    from dmp_teach.sim import SimRobot

    robot = SimRobot("A")
    library = Library.open(tmp_path / "lib.sqlite")
    try:
        q0 = robot.start_configuration()
        duration, amplitude = 0.5, 1.0  # joint 1: a cosine ramp, ydd(0) = A pi^2 / (2 T^2)
        t = np.arange(0.0, duration + 1e-9, 1.0 / robot.control_rate)
        y = np.repeat(q0[None, :], t.size, axis=0)
        y[:, 0] += amplitude * 0.5 * (1.0 - np.cos(np.pi * t / duration))
        dmp = DMP.fit(t, y, joint_names=robot.joint_names)
        rollout = dmp.rollout(dt=1.0 / robot.control_rate, y0=q0)
        assert rollout.yd is not None
        ratio = float(np.max(np.abs(rollout.yd) / robot.limits.velocity[None, :]))
        dmp = dmp.with_tau(dmp.tau * ratio * 1.02)  # 2 % slower than the velocity limit allows
        reference = dmp.rollout(dt=1.0 / robot.control_rate, y0=q0)
        assert reference.yd is not None and reference.ydd is not None
        assert np.max(np.abs(reference.yd) / robot.limits.velocity) < 1.0  # velocity passes
        assert np.max(np.abs(reference.ydd[0])) > 15.0  # the jump at t = 0
        dmp_id = library.add_dmp(dmp, name="too fast", origin="demonstration").id
        session = TeachingSession(robot, library)
        session.select_dmp(dmp_id)
        robot.reset(q0)
        before = robot.read_state()
        with pytest.raises(LimitViolation, match=r"would accelerate at .* nothing was moved"):
            session.evaluate()
        after = robot.read_state()
        assert after.t == before.t and np.array_equal(after.q, before.q)  # nothing stepped
        assert session.state == "ready" and session.evaluation is None
    finally:
        library.close()
        robot.close()
