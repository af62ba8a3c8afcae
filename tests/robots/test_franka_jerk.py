"""The Franka's jerk is checked on the command the driver sends at 1 kHz (issue 25 item 2).

A DMP starts from rest with the acceleration ``alpha_z beta_z (g - y0) / tau²`` (no forcing
term): 6.4 rad/s² is inside the FR3's 10 rad/s², and on the 250 Hz reference its step from
rest is a jerk of 6.4 × 250 = 1600 rad/s³, inside the 5000 rad/s³; the arm's 1 kHz command
takes the same step in one millisecond: 6400 rad/s³.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from dmp_teach.dmp import DMP
from dmp_teach.errors import LimitViolation
from dmp_teach.robots.franka import ARM_RATE
from dmp_teach.robots.streaming import StreamPlan
from dmp_teach.workflow import check_limits
from tests.robots.test_franka_driver import _bump, _robot

ALPHA_Z, BETA_Z, TAU = 25.0, 6.25, 2.0


def _abrupt_dmp(q0: np.ndarray, names: tuple[str, ...], accel: float, joint: int = 1) -> DMP:
    """A DMP from ``q0`` whose joint ``joint`` starts with ``accel`` rad/s² (zero weights)."""
    goal = q0.copy()
    goal[joint] += accel * TAU**2 / (ALPHA_Z * BETA_Z)
    n_basis = 10
    return DMP.from_dict(
        {
            "format": "dmp-teach/dmp",
            "version": 1,
            "formulation": DMP.FORMULATION_ID,
            "joint_names": list(names),
            "tau": TAU,
            "goal": goal.tolist(),
            "y0": q0.tolist(),
            "alpha_z": ALPHA_Z,
            "beta_z": BETA_Z,
            "alpha_x": 1.0 / 3.0,
            "centers": np.exp(-np.linspace(0, 1, n_basis)).tolist(),
            "widths": [1.0] * n_basis,
            "weights": np.zeros((len(names), n_basis)).tolist(),
            "scaling": ["goal-start"] * len(names),
            "amplitude": [1.0] * len(names),
            "fit": {},
        }
    )


def _command_jerk(plan: StreamPlan) -> np.ndarray:
    """The largest jerk per joint of what :meth:`StreamPlan.reference_at` gives on the arm's
    1 kHz clock (the driver's own command, one call per cycle; the arm at rest before)."""
    times = np.arange(0.0, plan.duration + 0.01, 1.0 / ARM_RATE)
    dq = np.array([plan.reference_at(t)[1] for t in times])
    dq = np.vstack([np.zeros((2, dq.shape[1])), dq])
    return np.asarray(np.abs(np.diff(dq, n=2, axis=0)).max(axis=0) * ARM_RATE**2)


def test_a_start_that_jerks_past_the_limit_at_1_khz_is_refused_before_moving() -> None:
    robot, fake = _robot(speed=1.0, first_speed=None)
    state = robot.read_state()
    reference = _abrupt_dmp(state.q, robot.joint_names, 6.4).rollout(0.004)
    assert reference.ydd is not None
    assert abs(reference.ydd[0, 1]) == pytest.approx(6.4, rel=1e-3)
    check_limits(reference, robot.limits, start=state)  # the 250 Hz reference passes
    plan = StreamPlan(reference, 1.0, np.asarray(robot.limits.acceleration), state.q)
    measured = _command_jerk(plan)
    assert measured[1] == pytest.approx(6400, rel=0.02)  # what the arm would be sent
    with pytest.raises(LimitViolation) as info:
        robot.execute(reference)
    message = str(info.value)
    assert re.search(r"fr3_joint2's command at the arm's 1000 Hz would jerk 6[0-9]{3} rad/s³ at "
                     r"t = 0\.001 s", message), message  # fmt: skip
    assert "(limit 5000 rad/s³)" in message and "nothing was moved" in message
    assert "\n" not in message
    assert fake.arms[0]._thread is None  # no motion was started


def test_the_same_start_at_a_lower_speed_runs_and_its_command_is_within_the_limit() -> None:
    robot, _ = _robot(speed=0.8, first_speed=None, tick_s=0.001)
    state = robot.read_state()
    reference = _abrupt_dmp(state.q, robot.joint_names, 6.4).rollout(0.004)
    plan = StreamPlan(reference, 0.8, np.asarray(robot.limits.acceleration), state.q)
    assert _command_jerk(plan)[1] == pytest.approx(6400 * 0.8**2, rel=0.02)  # speed squared
    out = robot.execute(reference)
    assert out.t[-1] >= reference.t[-1] - 0.01


def test_the_checked_command_is_the_one_the_driver_publishes() -> None:
    q0 = np.linspace(-0.5, 0.5, 7)
    reference = _bump(q0, duration=0.6, amp=0.3)
    plan = StreamPlan(reference, 0.7, np.full(7, 10.0), q0 + 0.002)
    t, q, dq = plan.commands(ARM_RATE)
    assert t[-1] >= plan.duration  # the path and the drop of the velocity reference after it
    for k in range(0, t.size, 7):
        q_k, dq_k = plan.reference_at(float(t[k]))
        assert np.allclose(q[k], q_k, atol=1e-12) and np.allclose(dq[k], dq_k, atol=1e-12)
    # a gentle reference passes the check; its command's jerk is measured independently
    assert np.all(_command_jerk(plan) < 5000.0)
    plan.check_command_jerk(np.full(7, 5000.0), reference.joint_names, ARM_RATE)
    with pytest.raises(LimitViolation, match="would jerk"):
        plan.check_command_jerk(np.full(7, 0.5 * float(_command_jerk(plan).max())),
                                reference.joint_names, ARM_RATE)  # fmt: skip
