"""The execution's torque feed-forward (:mod:`dmp_teach.robots.franka.feedforward`): the
reference's acceleration against finite differences of its velocity, the torque published with
each reference on the stand-in arm, and franky-sim's friction against its compiled MuJoCo model.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from dmp_teach.errors import RobotError
from dmp_teach.robots import BUILTIN_DRIVERS, open_robot
from dmp_teach.robots.franka import FrankaRobot
from dmp_teach.robots.franka.execution import ARM_RATE
from dmp_teach.robots.franka.feedforward import (
    FRICTION_CHOICES,
    JointFriction,
    franky_sim_friction,
    friction_model,
)
from dmp_teach.robots.streaming import StreamPlan
from tests.robots.fake_franky import FakeFranky, JointImpedanceTrackingMotion
from tests.robots.test_franka_driver import _bump

Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
ACCEL = np.full(7, 10.0)


def _central_acceleration(plan: StreamPlan, t: np.ndarray, h: float = 1e-5) -> np.ndarray:
    return np.array(
        [(plan.reference_at(x + h)[1] - plan.reference_at(x - h)[1]) / (2 * h) for x in t]
    )


def test_the_acceleration_is_the_derivative_of_the_velocity_reference() -> None:
    """Through the start blend (an offset from the measured joints), the path, a smooth stop
    and after the end: ``acceleration_at`` equals central differences of ``reference_at``'s
    velocity."""
    plan = StreamPlan(_bump(Q0, 1.0), 1.0, ACCEL, start_q=Q0 + 2e-3)
    t = np.linspace(0.003, 1.2, 137)
    t = t[np.abs(t - plan.BLEND) > 1e-3]  # the blend's end is a kink of the third derivative
    expected = _central_acceleration(plan, t)
    got = np.array([plan.acceleration_at(x) for x in t])
    assert np.max(np.abs(got - expected)) < 1e-4 * np.max(np.abs(expected))
    assert np.max(np.abs(expected)) > 1.0  # the bump does accelerate
    plan.request_stop(0.5)
    t = np.linspace(0.502, 0.5 + plan.stop_time + 0.2, 61)
    t = t[np.abs(t - 0.5 - plan.stop_time) > 1e-3]
    expected = _central_acceleration(plan, t)
    got = np.array([plan.acceleration_at(x) for x in t])
    assert np.max(np.abs(got - expected)) < 1e-4 * np.max(np.abs(expected))


def test_the_friction_torque_is_coulomb_and_viscous() -> None:
    friction = JointFriction(np.full(7, 2.0), np.full(7, 0.5))
    dq = np.array([-1.0, -0.03, -1e-4, 0.0, 1e-4, 0.03, 1.0])
    expected = 2.0 * np.tanh(dq / 0.03) + 0.5 * dq
    assert np.allclose(friction.torque(dq), expected, rtol=0, atol=1e-15)
    assert friction.torque(np.zeros(7)).tolist() == [0.0] * 7  # at rest: nothing


class _Model:
    """A mass matrix that depends on the joints: ``diag(1 + q²) + 0.1`` off the diagonal."""

    def __init__(self) -> None:
        self.loads: list[tuple[Any, ...]] = []

    def mass(self, q: np.ndarray, i_total: Any, m_total: float, f_x_c: Any) -> np.ndarray:
        self.loads.append((np.asarray(i_total).shape, m_total, np.asarray(f_x_c).shape))
        return np.diag(1.0 + np.asarray(q) ** 2) + 0.1


def test_every_published_reference_carries_the_inertia_and_friction_torque(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """On the stand-in arm with a model: each reference's ``tau_ff`` is ``M(q_r) ddq_r +
    friction(dq_r)``, where the ``ddq_r`` it implies is the central difference of the plan's
    velocity at the reference time of that publish (the driver's reference clock; no wall
    time involved)."""
    model = _Model()
    fake = FakeFranky(q0=Q0, model=model)
    friction = JointFriction(np.full(7, 0.8), np.full(7, 0.2))
    robot = FrankaRobot("127.0.0.1", franky_module=fake, clock=fake.clock, friction=friction)  # type: ignore[arg-type]
    robot.first_speed = None
    published: list[Any] = []
    original = JointImpedanceTrackingMotion.set_reference

    def record(motion: JointImpedanceTrackingMotion, reference: Any) -> None:
        published.append(reference)
        original(motion, reference)

    monkeypatch.setattr(JointImpedanceTrackingMotion, "set_reference", record)
    reference = _bump(Q0, 1.0)
    try:
        robot.execute(reference)
    finally:
        robot.close()
    assert model.loads[0] == ((3, 3), 0.0, (3,))  # the arm's configured load
    refs = published[1:]  # [0]: the hold at the start, (q0, 0)
    # the plan time of each publish: the reference clock's entry, one arm cycle ahead
    t = np.array([t_ref for _, t_ref in robot._reference_clock[1:]]) + 1.0 / ARM_RATE
    assert len(t) == len(refs) > 100
    plan = StreamPlan(reference, 1.0, np.asarray(robot.limits.acceleration), Q0)
    expected = _central_acceleration(plan, t)
    mass = [np.diag(1.0 + r.q**2) + 0.1 for r in refs]
    implied = np.array(
        [
            np.linalg.solve(m, r.tau_ff - friction.torque(r.dq))
            for m, r in zip(mass, refs, strict=True)
        ]
    )
    assert np.max(np.abs(expected)) > 1.0
    assert np.max(np.abs(implied - expected)) < 1e-4 * np.max(np.abs(expected))


def test_an_arm_without_a_model_gets_no_inertia_torque() -> None:
    fake = FakeFranky(q0=Q0, model=False)
    robot = FrankaRobot("127.0.0.1", franky_module=fake, clock=fake.clock)  # type: ignore[arg-type]
    try:
        feedforward = robot._feedforward()
        assert feedforward.inertia is None and feedforward.friction is None
        assert feedforward.torque(Q0, np.ones(7), np.ones(7)).tolist() == [0.0] * 7
    finally:
        robot.close()


def test_franky_sims_friction_is_its_compiled_models() -> None:
    """Against franky-sim's own scene builder: ``dof_frictionloss`` and ``dof_damping`` of the
    arm's joints in the MuJoCo model it simulates."""
    from franky_sim.mujoco_simulator import MujocoSimulator

    sim = MujocoSimulator()
    arm = sim.add_robot()
    sim._start()
    dofs = arm._dof_addrs
    friction = franky_sim_friction()
    assert friction.coulomb.tolist() == sim.model.dof_frictionloss[dofs].tolist()
    assert friction.viscous.tolist() == sim.model.dof_damping[dofs].tolist()
    assert friction.coulomb[0] > 1.0  # joints 1-4: 1.137 Nm in franky-sim 1.0.4


def test_friction_names(monkeypatch: pytest.MonkeyPatch) -> None:
    assert FRICTION_CHOICES == ("none", "franky-sim")
    franka = next(d for d in BUILTIN_DRIVERS if d.name == "franka")
    option = next(o for o in franka.options if o.param == "joint_friction")
    assert option.choices is not None and tuple(option.choices()) == FRICTION_CHOICES  # the CLI's
    assert friction_model(None) is None and friction_model("none") is None
    with pytest.raises(
        RobotError, match=r"joint friction must be one of none, franky-sim, got 'dry'"
    ):
        friction_model("dry")
    with pytest.raises(
        RobotError, match=r"joint friction must be one of none, franky-sim, got 'dry'"
    ):
        open_robot("franka", host="127.0.0.1", joint_friction="dry")
    import builtins

    real_import = builtins.__import__

    def no_franky_sim(name: str, *args: Any, **kwargs: Any) -> Any:
        if name == "franky_sim":
            raise ImportError("No module named 'franky_sim'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_franky_sim)
    with pytest.raises(RobotError, match=r"franky-sim is not installed \(pip install franky-sim\)"):
        friction_model("franky-sim")
