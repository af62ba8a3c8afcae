"""The check of a pose reference against an arm's Cartesian limits
(:func:`dmp_teach.workflow.limits.check_cartesian_limits`): against the analytic speeds and
accelerations of a sinusoidal move and turn, and on the Franka (stand-in arm) before any inverse
kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory, fit_cartesian
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.errors import LimitViolation
from dmp_teach.robot import CartesianLimits
from dmp_teach.robots.franka import FrankaRobot
from dmp_teach.robots.franka.spec import MODELS
from dmp_teach.workflow.execution import plan_on
from dmp_teach.workflow.limits import check_cartesian_limits
from tests.robots.fake_franky import FakeFranky

#: the move: x = A sin(W t) (m), a turn about the axis AXIS by B sin(W t) (rad), 250 Hz, 2 s
A, B, W = 0.1, 0.6, 2.0 * np.pi
AXIS = np.array([0.6, 0.0, 0.8])


def _poses() -> Trajectory:
    t = np.arange(0.0, 2.0 + 1e-9, 0.004)
    half = 0.5 * B * np.sin(W * t)
    q = np.column_stack([np.cos(half), np.sin(half)[:, None] * AXIS[None, :]])
    p = np.column_stack([A * np.sin(W * t), np.zeros_like(t), 0.3 + np.zeros_like(t)])
    return Trajectory(t, np.hstack([p, q]), POSE_NAMES, "rollout")


#: the analytic maxima: speed A W, acceleration A W², angular speed B W, angular acceleration B W²
EXACT = CartesianLimits(A * W, A * W**2, B * W, B * W**2)


def _scaled(**factors: float) -> CartesianLimits:
    values = {k: getattr(EXACT, k) * factors.get(k, 1.01) for k in EXACT.__dataclass_fields__}
    return CartesianLimits(**values)


def test_a_motion_just_inside_the_limits_passes() -> None:
    check_cartesian_limits(_poses(), _scaled())  # 1 % above each analytic maximum


@pytest.mark.parametrize(
    ("quantity", "words"),
    [
        ("translation_velocity", r"the tool would move at 0\.628 m/s"),
        ("translation_acceleration", r"the tool would accelerate at 3\.9\d m/s²"),
        ("rotation_velocity", r"the tool would turn at 3\.77 rad/s"),
        ("rotation_acceleration", r"the tool would accelerate its turn at 23\.\d rad/s²"),
    ],
)
def test_each_limit_refuses_a_motion_1_percent_over_it(quantity: str, words: str) -> None:
    with pytest.raises(LimitViolation, match=words) as refused:
        check_cartesian_limits(_poses(), _scaled(**{quantity: 0.99}), arm="the FR3")
    message = str(refused.value)
    assert "over the FR3's Cartesian limit" in message and "nothing was moved" in message
    assert "\n" not in message


def test_the_franka_refuses_a_too_fast_cartesian_dmp_before_its_inverse_kinematics() -> None:
    """A 0.25 m move in 0.1 s (a peak speed near 4.7 m/s, over the FR3's 3 m/s): refused by
    ``plan_on`` on the Franka before any inverse kinematics (the stand-in's model has none)."""
    fake = FakeFranky()
    robot = FrankaRobot("127.0.0.1", franky_module=fake, clock=fake.clock)  # type: ignore[arg-type]
    try:
        assert robot.cartesian_limits == MODELS["fr3"].cartesian
        kinematics = robot.pose_kinematics()
        start = kinematics.pose_of(robot.read_state().q)
        t = np.arange(0.0, 0.1 + 1e-9, 0.004)
        s = t / 0.1
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        y = np.tile(start, (t.size, 1))
        y[:, 0] += 0.25 * blend
        dmp = fit_cartesian(Trajectory(t, y, POSE_NAMES, "demonstration"))
        with pytest.raises(LimitViolation, match=r"the tool would move at .* m/s .*\(3 m/s\)"):
            plan_on(robot, dmp, kinematics=kinematics)
    finally:
        robot.close()
