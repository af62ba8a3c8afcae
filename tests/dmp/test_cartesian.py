"""The Cartesian DMP against independent solutions.

Quaternion algebra against scipy's ``Rotation`` (a different implementation); the rollout against
a slow adaptive integration (``solve_ivp``, RK45 at 1e-10) of the equations of
``dmp_teach.dmp.cartesian``'s docstring, with the goal filter as its own state; the rollout's
derivatives against finite differences; the goal change against the closed form of the goal
filter's response; the stepper against the rollout.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from dmp_teach.dmp import CARTESIAN_FORMULATION, CartesianDMP, Trajectory, fit_cartesian
from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.basis import basis_matrix
from dmp_teach.dmp.cartesian_pose import POSE_NAMES, pose_distance
from dmp_teach.dmp.formulations import get_formulation, resolve_formulation
from dmp_teach.errors import InvalidParameters, InvalidTrajectory
from tests.dmp.cartesian_data import pose_demo

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def fitted() -> tuple[CartesianDMP, Trajectory]:
    recording, _ = pose_demo()
    return fit_cartesian(recording), recording


# ------------------------------------------------------------------------ quaternion algebra


def test_quaternion_algebra_matches_scipy() -> None:
    a = Rotation.random(50, random_state=1)
    b = Rotation.random(50, random_state=2)
    qa, qb = a.as_quat(scalar_first=True), b.as_quat(scalar_first=True)
    # product: the composition a * b
    np.testing.assert_allclose(
        Rotation.from_quat(quat.multiply(qa, qb), scalar_first=True).as_matrix(),
        (a * b).as_matrix(),
        atol=1e-14,
    )
    # 2 log(q) is the rotation vector (on w >= 0) and exp inverts log, also for -q
    canonical = np.where(qa[:, :1] < 0, -qa, qa)
    np.testing.assert_allclose(2 * quat.log(canonical), a.as_rotvec(), atol=1e-13)
    for q in (qa, -qa):
        np.testing.assert_allclose(quat.exp(quat.log(q)), q, atol=1e-14)
    # the geodesic angle is the magnitude of the relative rotation, sign-free
    expected = (a * b.inv()).magnitude()
    np.testing.assert_allclose(quat.angle(qa, qb), expected, atol=1e-12)
    np.testing.assert_allclose(quat.angle(qa, -qb), expected, atol=1e-12)
    # log chooses no hemisphere: log(-q) = log(q) - pi u/|u|
    u = qa[:, 1:] / np.linalg.norm(qa[:, 1:], axis=1)[:, None]
    np.testing.assert_allclose(quat.log(-qa), quat.log(qa) - np.pi * u, atol=1e-13)
    # tiny rotations: exp and log stay exact near the identity
    v = np.array([[1e-12, -2e-12, 3e-13], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(quat.log(quat.exp(v)), v, rtol=1e-12, atol=1e-30)


def test_exp_derivatives_match_finite_differences() -> None:
    # v(t) along a curve through small and large angles (the series and closed forms)
    t = np.linspace(0.0, 1.0, 2001)
    h = t[1] - t[0]
    v = np.column_stack([1.5 * t**2 - 0.2, 0.3 * np.sin(3 * t), 0.1 * t - 0.05])
    vd = np.column_stack([3 * t, 0.9 * np.cos(3 * t), 0.1 + 0 * t])
    vdd = np.column_stack([3 + 0 * t, -2.7 * np.sin(3 * t), 0 * t])
    q, qd, qdd = quat.exp_derivatives(v, vd, vdd)
    np.testing.assert_allclose(q, quat.exp(v), atol=1e-15)
    fd1 = (q[2:] - q[:-2]) / (2 * h)
    fd2 = (q[2:] - 2 * q[1:-1] + q[:-2]) / (h * h)
    np.testing.assert_allclose(qd[1:-1], fd1, atol=2e-6)
    np.testing.assert_allclose(qdd[1:-1], fd2, atol=2e-5)


def test_make_continuous_flips_only_signs() -> None:
    q = Rotation.random(100, random_state=3).as_quat(scalar_first=True)
    q = quat.make_continuous(q)
    flipped = q * np.where(RNG.random(100) < 0.3, -1.0, 1.0)[:, None]
    flipped[0] = q[0]
    np.testing.assert_array_equal(quat.make_continuous(flipped), q)


# ------------------------------------------------------------------------ fit and rollout


def test_registered_with_its_alias_and_geometry() -> None:
    entry = get_formulation(CARTESIAN_FORMULATION)
    assert resolve_formulation("cartesian") == CARTESIAN_FORMULATION
    assert resolve_formulation("joint") == get_formulation("ijspeert2013-goal-scaled").id
    assert entry.junction_space == "pose-tangent" and entry.reference == "pose"
    with pytest.raises(InvalidParameters, match="unknown DMP formulation"):
        resolve_formulation("polar")


def test_fit_reproduces_the_recording(fitted: tuple[CartesianDMP, Trajectory]) -> None:
    dmp, recording = fitted
    assert dmp.tau == pytest.approx(10.0) and dmp.n_basis == 100
    ro = dmp.rollout()
    assert ro.joint_names == POSE_NAMES and ro.n_samples == recording.n_samples
    err = np.linalg.norm(ro.y[:, :3] - recording.y[:, :3], axis=1)
    ang = quat.angle(ro.y[:, 3:], recording.y[:, 3:])
    assert np.sqrt(np.mean(err**2)) < 5e-6 and err.max() < 2e-5  # m
    assert np.sqrt(np.mean(ang**2)) < 2e-5 and ang.max() < 1e-4  # rad
    # the reproduction errors in fit_info are computed on first read (one rollout)
    lazy = fit_cartesian(recording)
    assert lazy.facts(measure=False).fit is not None and lazy.facts(measure=False).fit.rmse is None
    assert lazy.fit_info["rmse"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-6)
    assert lazy.to_dict()["fit"]["rotation_rmse"] == pytest.approx(np.sqrt(np.mean(ang**2)))
    assert np.abs(np.linalg.norm(ro.y[:, 3:], axis=1) - 1).max() < 1e-12


def _integrate(dmp: CartesianDMP, goal_pose: np.ndarray | None, t_eval: np.ndarray) -> np.ndarray:
    """The equations of the module docstring by RK45: state ``[y (6), z (6), g_f (6), x]``."""
    g0 = dmp.task_goal
    g_new = g0 if goal_pose is None else dmp.task_coordinates(goal_pose)
    a, b, ag, ax, tau = dmp.alpha_z, dmp.beta_z, dmp.alpha_g, dmp.alpha_x, dmp.tau

    def rhs(_t: float, s: np.ndarray) -> np.ndarray:
        y, z, gf, x = s[:6], s[6:12], s[12:18], s[18]
        f = (basis_matrix(np.array([x]), dmp.centers, dmp.widths)[0] @ dmp.weights.T) * (
            dmp.amplitude
        )
        return np.concatenate(
            [z / tau, (a * (b * (gf - y) - z) + f) / tau, ag * (g_new - gf) / tau, [-ax * x / tau]]
        )

    s0 = np.concatenate([dmp.task_coordinates(dmp.y0), np.zeros(6), g0, [1.0]])
    sol = solve_ivp(rhs, (0, t_eval[-1]), s0, t_eval=t_eval, rtol=1e-10, atol=1e-12)
    coords = sol.y[:6].T
    q = quat.multiply(quat.exp(0.5 * coords[:, 3:]), dmp.q_anchor)
    return np.column_stack([coords[:, :3], q])


def test_rollout_matches_a_slow_integration(fitted: tuple[CartesianDMP, Trajectory]) -> None:
    dmp, _ = fitted
    goal = dmp.goal.copy()
    goal[:3] += [0.03, -0.02, 0.01]
    goal[3:] = quat.multiply(quat.exp(np.array([0.0, 0.1, 0.05])), goal[3:])
    ro = dmp.rollout(dt=0.004, goal=goal, duration=12.0)
    t_eval = ro.t[::50]
    ref = _integrate(dmp, goal, t_eval)
    np.testing.assert_allclose(ro.y[::50, :3], ref[:, :3], atol=2e-7)
    assert quat.angle(ro.y[::50, 3:], ref[:, 3:]).max() < 2e-7


def test_rollout_derivatives_match_finite_differences(
    fitted: tuple[CartesianDMP, Trajectory],
) -> None:
    dmp, _ = fitted
    ro = dmp.rollout(dt=0.001)
    assert ro.yd is not None and ro.ydd is not None
    h = 0.001
    fd1 = (ro.y[2:] - ro.y[:-2]) / (2 * h)
    fd2 = (ro.y[2:] - 2 * ro.y[1:-1] + ro.y[:-2]) / (h * h)
    scale1 = np.abs(ro.yd).max()
    scale2 = np.abs(ro.ydd).max()
    assert np.abs(ro.yd[1:-1] - fd1).max() < 1e-5 * scale1
    assert np.abs(ro.ydd[1:-1] - fd2).max() < 2e-3 * scale2


def test_a_moved_and_turned_goal_is_reached_on_the_sphere(
    fitted: tuple[CartesianDMP, Trajectory],
) -> None:
    dmp, _ = fitted
    goal = dmp.goal.copy()
    goal[:3] += 0.05 * np.array([0.6, 0.0, 0.8])  # 50 mm
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    turned = quat.multiply(quat.exp(0.5 * math.radians(30.0) * axis), goal[3:])  # 30 deg
    goal[3:] = -turned  # either sign means the same goal
    ro = dmp.rollout(goal=goal)
    end = ro.y[-1]
    assert np.linalg.norm(end[:3] - goal[:3]) < 1e-4  # 0.1 mm
    assert math.degrees(float(quat.angle(end[3:], goal[3:]))) < 0.05
    assert np.abs(np.linalg.norm(ro.y[:, 3:], axis=1) - 1.0).max() < 1e-9
    assert np.min(np.sum(ro.y[1:, 3:] * ro.y[:-1, 3:], axis=1)) > 0  # no sign flip
    # every sample moves by between 0 and the change (the filtered step's response is
    # monotone), the start not at all: against the closed form r(t) (three equal poles; the
    # first-order hold of the filter's exponential differs from it by < 3e-8 m here)
    base = dmp.rollout()
    s = dmp.alpha_z * base.t / (2 * dmp.tau)
    r = 1 - (1 + s + s * s / 2) * np.exp(-s)
    moved = ro.y[:, :3] - base.y[:, :3]
    np.testing.assert_allclose(moved, np.outer(r, goal[:3] - dmp.goal[:3]), atol=5e-8)
    assert np.all(np.diff(moved[:, 2]) >= 0)
    np.testing.assert_array_equal(ro.y[0], base.y[0])
    # the same goal through with_goal
    np.testing.assert_array_equal(dmp.with_goal(goal).rollout().y, ro.y)


def test_time_scaling_and_start(fitted: tuple[CartesianDMP, Trajectory]) -> None:
    dmp, _ = fitted
    fast = dmp.rollout(dt=0.004)
    slow = dmp.rollout(dt=0.008, tau=2 * dmp.tau)
    np.testing.assert_allclose(slow.y, fast.y, atol=1e-13)
    # a start away from y0 is removed at the system's rate d (1 + w t) exp(-w t)
    start = dmp.y0.copy()
    start[:3] += [0.002, -0.001, 0.0]
    ro = dmp.rollout(start=start)
    w = dmp.alpha_z / (2 * dmp.tau)
    decay = (1 + w * ro.t) * np.exp(-w * ro.t)
    np.testing.assert_allclose(
        ro.y[:, :3] - fast.y[:, :3], np.outer(decay, start[:3] - dmp.y0[:3]), atol=1e-12
    )
    np.testing.assert_array_equal(dmp.rollout(y0=start).y, ro.y)


def test_stepper_follows_the_rollout_and_stops_its_phase(
    fitted: tuple[CartesianDMP, Trajectory],
) -> None:
    dmp, _ = fitted
    goal = dmp.goal.copy()
    goal[:3] += [0.01, 0.0, -0.02]
    ro = dmp.rollout(goal=goal, duration=2.0)
    stepper = dmp.stepper(goal=goal)
    got = [stepper.y] + [stepper.step() for _ in range(ro.n_samples - 1)]
    np.testing.assert_allclose(np.array(got), ro.y, atol=1e-12)
    # phase stopping: a robot held 5 mm from the reference slows the phase by 1 + alpha_e d^2
    stepper = dmp.stepper(alpha_e=1e4)
    stepper.step()
    held = stepper.y.copy()
    held[0] += 0.005
    theta = stepper.theta
    ref = stepper.y
    stepper.step(held)
    d = pose_distance(held[None, :], ref)[0]
    assert stepper.theta == pytest.approx(theta + 0.004 / (dmp.tau * (1 + 1e4 * d * d)), rel=1e-12)
    assert stepper.slowed and not stepper.done


def test_signs_of_the_recording_do_not_matter() -> None:
    recording, _ = pose_demo(duration=4.0, rate=100.0)
    flips = np.where(RNG.random(recording.n_samples) < 0.5, -1.0, 1.0)
    y = recording.y.copy()
    y[:, 3:] *= flips[:, None]
    a = fit_cartesian(recording, compute_rmse=False)
    b = fit_cartesian(Trajectory(recording.t, y, POSE_NAMES), compute_rmse=False)
    sign = 1.0 if b.q_anchor @ a.q_anchor > 0 else -1.0
    np.testing.assert_array_equal(b.q_anchor, sign * a.q_anchor)
    np.testing.assert_allclose(b.rollout().y[:, :3], a.rollout().y[:, :3], atol=1e-15)
    assert quat.angle(b.rollout().y[:, 3:], a.rollout().y[:, 3:]).max() < 1e-12


def test_bad_recordings_are_refused_in_one_line() -> None:
    recording, _ = pose_demo(duration=2.0, rate=100.0)
    wrong = Trajectory(recording.t, recording.y, ("x", "y", "z", "qx", "qy", "qz", "qw"))
    with pytest.raises(InvalidTrajectory, match="needs the columns t,x,y,z,qw,qx,qy,qz"):
        fit_cartesian(wrong)
    y = recording.y.copy()
    y[17, 3:] = 0.0
    with pytest.raises(InvalidTrajectory, match=r"sample 17 \(t = 0.17 s\) is zero"):
        fit_cartesian(Trajectory(recording.t, y, POSE_NAMES))
    y[17, 3:] = [0.5, 0.5, 0.5, 0.0]
    with pytest.raises(InvalidTrajectory, match=r"has norm 0\.866"):
        fit_cartesian(Trajectory(recording.t, y, POSE_NAMES))
    # a whole turn from the end orientation: the chart's singularity
    t = np.linspace(0, 4, 401)
    rv = np.column_stack([0 * t, 0 * t, 2 * np.pi * 0.99 * (1 - t / 4)])
    q = Rotation.from_rotvec(rv).as_quat(scalar_first=True)
    spin = Trajectory(t, np.column_stack([0 * rv, q]), POSE_NAMES)
    with pytest.raises(InvalidTrajectory, match="less than 342°"):
        fit_cartesian(spin)


# ------------------------------------------------------------------------ document


def test_document_round_trip_and_problems(fitted: tuple[CartesianDMP, Trajectory]) -> None:
    dmp, _ = fitted
    doc = json.loads(json.dumps(dmp.to_dict()))
    back = get_formulation(CARTESIAN_FORMULATION).from_dict(doc)
    assert isinstance(back, CartesianDMP)
    assert back.rollout().y.tobytes() == dmp.rollout().y.tobytes()
    assert back.to_dict() == doc
    check = get_formulation(CARTESIAN_FORMULATION).check
    assert check(doc) == []
    bad = dict(doc, goal=[*doc["goal"][:3], 1.0, 0.1, 0.0, 0.0], weights=doc["weights"][:5])
    del bad["alpha_g"]
    assert check(bad) == ["alpha_g: missing"]
    bad["alpha_g"] = 0.0
    problems = check(bad)
    assert [p.split(":")[0] for p in problems] == ["goal", "alpha_g", "weights"]
    assert "unit quaternion" in problems[0] and "6 rows" in problems[2]
    with pytest.raises(InvalidParameters, match="goal: must be a unit quaternion"):
        CartesianDMP.from_dict(bad)


def test_store_load_rollout_gives_identical_bytes(
    fitted: tuple[CartesianDMP, Trajectory], tmp_path: object
) -> None:
    from pathlib import Path

    from dmp_teach.storage import Library

    dmp, _ = fitted
    with Library.open(Path(str(tmp_path)) / "lib.sqlite3") as library:
        rec = library.add_dmp(dmp, name="cartesian", origin="demonstration")
        listed = library.list_dmps()[0]
        assert listed.formulation == CARTESIAN_FORMULATION and listed.n_dims == 7
        loaded = library.get_dmp(rec.id).to_dmp()
        derived = library.derive_dmp(rec.id, tau=12.0).to_dmp()
    assert isinstance(loaded, CartesianDMP)
    assert loaded.rollout().y.tobytes() == dmp.rollout().y.tobytes()
    assert loaded.to_dict() == json.loads(json.dumps(dmp.to_dict()))
    assert derived.tau == 12.0
