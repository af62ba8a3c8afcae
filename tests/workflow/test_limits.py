"""check_limits: the worst excess, named by joint, time and amount."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation
from dmp_teach.robot import JointLimits
from dmp_teach.workflow import check_limits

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
