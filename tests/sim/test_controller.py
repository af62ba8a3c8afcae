"""The 250 Hz position controller: tracking, resampling, limits, stop, callbacks, stability."""

from __future__ import annotations

import threading
import warnings
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory, LimitViolation, RobotError, SimulationUnstable
from dmp_teach.robot import Robot, SupportsTaskCheck
from dmp_teach.sim import SimRobot, contact
from dmp_teach.sim.robot import resample


def min_jerk_reference(robot: SimRobot, goal_tip: np.ndarray, duration: float) -> Trajectory:
    q0 = robot.read_state().q
    q1 = robot.ik_tip(goal_tip)
    t = np.arange(0.0, duration + 1e-9, 0.01)  # 100 Hz: the robot resamples to 250 Hz
    s = t / duration
    y = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    return Trajectory(t, y, robot.joint_names, "rollout")


def test_implements_the_robot_protocols() -> None:
    robot = SimRobot("A")
    assert isinstance(robot, Robot) and isinstance(robot, SupportsTaskCheck)
    assert robot.control_rate == 250.0
    assert robot.name == "yumi-sim-left" and robot.cell == "scenario-A"


def test_tracking_error_on_a_smooth_reference_is_below_half_a_millimetre() -> None:
    robot = SimRobot("A")
    ref = min_jerk_reference(robot, np.array([0.30, -0.10, 0.14]), 3.0)
    executed = robot.execute(ref)
    assert executed.kind == "evaluation"
    assert executed.sample_period == pytest.approx(0.004)
    log = robot.last_log
    tcp_ref = robot.site_positions(log["q_ref"], "tcp")
    err = np.linalg.norm(tcp_ref - log["tcp"], axis=1)
    assert err.max() < 5e-4  # measured: ~0.15 mm (PD + velocity/acceleration feed-forward)
    assert np.abs(log["q_ref"] - log["q"]).max() < 2e-3
    assert executed.n_samples == 751 + 100  # 3 s at 250 Hz (both ends) + 0.4 s settling


def test_resample_is_linear_interpolation_at_the_control_rate() -> None:
    t = np.array([0.0, 0.1, 0.3])
    y = np.array([[0.0], [1.0], [2.0]])
    q, qd, _ = resample(Trajectory(t, y), 250.0)
    assert q.shape == (76, 1)
    np.testing.assert_allclose(q[25, 0], 1.0)  # t = 0.1
    np.testing.assert_allclose(q[50, 0], 1.5)  # t = 0.2
    np.testing.assert_allclose(qd[60, 0], 5.0)  # slope of the second segment


def test_refuses_references_outside_the_limits_before_moving() -> None:
    robot = SimRobot("A")
    q0 = robot.read_state().q
    y = np.repeat(q0[None], 50, axis=0)
    y[25:, 0] = robot.limits.upper[0] + 0.1
    y[:25, 0] = np.linspace(q0[0], robot.limits.upper[0] + 0.1, 25)
    with pytest.raises(LimitViolation, match="yumi_joint_1_l"):
        robot.execute(Trajectory(np.arange(50) * 0.004, y, robot.joint_names))
    fast = np.repeat(q0[None], 10, axis=0)
    fast[:, 4] += np.linspace(0, 0.5, 10)  # 0.5 rad in 36 ms: ~14 rad/s
    with pytest.raises(LimitViolation, match="velocity"):
        robot.execute(Trajectory(np.arange(10) * 0.004, fast, robot.joint_names))
    np.testing.assert_allclose(robot.read_state().q, q0, atol=1e-9)


def test_refuses_wrong_joint_count_far_start_and_calls_in_lead_through() -> None:
    robot = SimRobot("A")
    with pytest.raises(InvalidTrajectory):
        robot.execute(Trajectory(np.arange(3) * 0.004, np.zeros((3, 6))))
    far = robot.read_state().q + 0.2
    with pytest.raises(RobotError, match="reset"):
        robot.execute(Trajectory(np.arange(3) * 0.004, np.repeat(far[None], 3, 0)))
    robot.start_lead_through()
    with pytest.raises(RobotError, match="lead-through"):
        robot.execute(min_jerk_reference(robot, robot.scenario.start_tip, 0.5))
    robot.stop_lead_through()
    with pytest.raises(RobotError, match="no execution"):
        robot.task_result()


def test_on_tick_once_per_control_period_and_stop_holds_position() -> None:
    robot = SimRobot("A")
    ref = min_jerk_reference(robot, np.array([0.30, -0.10, 0.14]), 2.0)
    stop = threading.Event()
    ticks: list[float] = []

    def on_tick(state: object) -> None:
        ticks.append(state.t)  # type: ignore[attr-defined]
        if len(ticks) == 200:
            stop.set()

    executed = robot.execute(ref, stop=stop, on_tick=on_tick)
    assert len(ticks) == 200 == executed.n_samples
    np.testing.assert_allclose(np.diff(ticks), 0.004, atol=1e-9)
    assert robot.task_result().details["stopped"] is True
    q_stop = robot.read_state().q
    robot.start_lead_through()  # compliant mode is also a way to check the hold: no jump
    robot.advance(0.1)
    robot.stop_lead_through()
    assert np.abs(robot.read_state().q - q_stop).max() < 0.02


def test_a_stop_before_the_first_tick_is_judged_where_the_arm_is() -> None:
    """Stopped before any tick: the one logged sample is the arm's pose, not unset memory (it
    was ``np.empty``: a zero peg axis made the tilt divide by zero)."""
    robot = SimRobot("A")
    tip_before = robot.data.site_xpos[robot._tip].copy()
    stop = threading.Event()
    stop.set()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        executed = robot.execute(
            min_jerk_reference(robot, np.array([0.30, -0.10, 0.14]), 0.5), stop=stop
        )
        result = robot.task_result()
    assert executed.n_samples == 1
    np.testing.assert_array_equal(executed.y[0], robot.read_state().q)
    np.testing.assert_array_equal(robot._last_log["tip"][0], tip_before)
    assert result.details["stopped"] is True
    axis = robot._last_log["axis"]
    assert abs(result.details["tilt_deg"] - float(contact.tilt_deg(axis)[0])) < 1e-12
    assert np.isclose(np.linalg.norm(robot._last_log["axis"][0]), 1.0)


def test_stability_guard_raises_on_divergence(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to ./MUJOCO_LOG.TXT
    robot = SimRobot("A")
    robot.data.qvel[0] = np.nan
    with pytest.raises(SimulationUnstable, match="unstable"):
        robot.execute(
            Trajectory(np.arange(60) * 0.004, np.repeat(robot.read_state().q[None], 60, 0))
        )


def test_the_lead_throughs_solve_is_numpys_bit_for_bit() -> None:
    """The null-space posture solves ``(J J^T + eps I) x = J tau`` 60 times a second through
    numpy's solver without its wrapper (``sim.control.solve``): the same bits as
    ``np.linalg.solve``, and a solution (against the residual)."""
    from dmp_teach.sim.control import solve

    rng = np.random.default_rng(11)
    for _ in range(200):
        jac = rng.normal(size=(6, 7))
        a, b = jac @ jac.T + 1e-6 * np.eye(6), rng.normal(size=6)
        x = solve(a, b)
        assert x.tobytes() == np.linalg.solve(a, b).tobytes()
        np.testing.assert_allclose(a @ x, b, rtol=0, atol=1e-9 * (1 + np.abs(b).max()))
