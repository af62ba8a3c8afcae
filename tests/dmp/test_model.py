"""DMP fit, rollout, stepping and serialisation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmp_teach.dmp import DMP, Trajectory
from dmp_teach.errors import InvalidParameters, InvalidTrajectory

from .conftest import smooth_demo


def test_fit_reproduces_demonstration(demo: Trajectory) -> None:
    dmp = DMP.fit(demo.t, demo.y, joint_names=demo.joint_names)
    ro = dmp.rollout(dt=demo.sample_period)
    assert ro.kind == "rollout"
    assert ro.n_samples == demo.n_samples
    np.testing.assert_allclose(ro.t, demo.t - demo.t[0], atol=1e-9)
    rmse = float(np.sqrt(np.mean((ro.y - demo.y) ** 2)))
    assert rmse < 2e-4
    assert dmp.fit_info["rmse"] == pytest.approx(rmse)
    assert dmp.tau == pytest.approx(demo.duration)
    np.testing.assert_allclose(dmp.goal, demo.y[-1], atol=1e-6)
    np.testing.assert_allclose(dmp.y0, demo.y[0], atol=1e-6)


def test_stepper_equals_batch_rollout(noisy_demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(noisy_demo)
    goal = dmp.goal + 0.1
    ro = dmp.rollout(dt=0.004, goal=goal, tau=8.0)
    st = dmp.stepper(dt=0.004, goal=goal, tau=8.0)
    ys = [st.y] + [st.step() for _ in range(ro.n_samples - 1)]
    np.testing.assert_allclose(np.array(ys), ro.y, rtol=0, atol=1e-12)


def test_json_round_trip_is_bit_identical(noisy_demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(noisy_demo, n_basis=30)
    d = json.loads(json.dumps(dmp.to_dict()))
    assert d["format"] == "dmp-teach/dmp" and d["version"] == 1
    again = DMP.from_dict(d)
    a, b = dmp.rollout(), again.rollout()
    assert np.array_equal(a.y, b.y) and np.array_equal(a.ydd, b.ydd)
    assert again.joint_names == noisy_demo.joint_names


def test_from_dict_names_bad_field() -> None:
    d = DMP.fit_trajectory(smooth_demo(n_dims=2)).to_dict()
    bad = dict(d, tau=-1.0)
    with pytest.raises(InvalidParameters, match="'tau'"):
        DMP.from_dict(bad)
    del bad["tau"]
    with pytest.raises(InvalidParameters, match="'tau' is missing"):
        DMP.from_dict(bad)
    with pytest.raises(InvalidParameters, match="'goal'"):
        DMP.from_dict(dict(d, goal=[0.0]))


def test_too_few_samples() -> None:
    with pytest.raises(InvalidTrajectory, match="at least"):
        DMP.fit([0.0, 0.1, 0.2], [[0.0], [0.1], [0.2]])


def test_noisy_fit_is_accurate(noisy_demo: Trajectory) -> None:
    clean = smooth_demo()
    dmp = DMP.fit_trajectory(noisy_demo)
    ro = dmp.rollout(dt=noisy_demo.sample_period)
    assert float(np.sqrt(np.mean((ro.y - clean.y) ** 2))) < 3e-4
    lwr = DMP.fit_trajectory(noisy_demo, method="lwr")
    assert lwr.fit_info["method"] == "lwr"
    # the paper's LWR is much less accurate with the same bases (documented)
    assert lwr.fit_info["rmse"] > 5 * dmp.fit_info["rmse"]


def test_changed_goal_is_reached_without_large_overshoot(demo: Trajectory) -> None:
    # the paper's scaling scales the shape with g - y0 (the default: test_goal_scaling.py)
    dmp = DMP.fit_trajectory(demo, scaling="paper")
    for delta in (0.3, -0.2):
        goal = dmp.goal + delta
        ro = dmp.rollout(goal=goal, duration=1.5 * dmp.tau)
        np.testing.assert_allclose(ro.y[-1], goal, atol=2e-3)
        span = np.abs(goal - dmp.y0)
        # beyond the goal by at most 5 % of the start-goal distance (the demo is monotone
        # near its end)
        over = np.where(goal > dmp.y0, ro.y - goal, goal - ro.y).max(axis=0)
        assert np.all(over <= 0.05 * span + 1e-3)
    # with_goal gives the same as rollout(goal=...)
    g = dmp.goal + 0.1
    assert np.array_equal(dmp.with_goal(g).rollout().y, dmp.rollout(goal=g).y)


def test_tau_scales_time_exactly(demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(demo)
    a = dmp.rollout(dt=0.004)
    b = dmp.rollout(dt=0.008, tau=2 * dmp.tau)
    assert b.n_samples == a.n_samples
    np.testing.assert_allclose(b.t, 2 * a.t, rtol=1e-12)
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.yd, a.yd / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.ydd, a.ydd / 4, rtol=0, atol=1e-10)
    c = dmp.with_tau(5.0)
    assert c.tau == 5.0 and c.rollout().duration == pytest.approx(5.0)


def test_rollout_derivatives_are_consistent(demo: Trajectory) -> None:
    ro = DMP.fit_trajectory(demo).rollout(dt=0.002)
    yd_num = np.gradient(ro.y, ro.t, axis=0)
    ydd_num = np.gradient(ro.yd, ro.t, axis=0)
    assert np.max(np.abs(yd_num - ro.yd)[5:-5]) < 1e-3
    assert np.max(np.abs(ydd_num - ro.ydd)[5:-5]) < 1e-2


def test_goal_equal_to_start_joint_keeps_its_shape() -> None:
    t = np.arange(1001) / 250.0
    s = t / t[-1]
    bump = 0.6 * np.sin(np.pi * s) ** 2  # leaves and comes back: g == y0
    ramp = 0.5 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    dmp = DMP.fit(t, np.column_stack([bump, ramp]), joint_names=["back", "ramp"], scaling="paper")
    assert dmp.scaling == ("fixed", "goal-start")
    assert dmp.amplitude[0] == pytest.approx(0.6, rel=1e-3)
    ro = dmp.rollout(dt=0.004)
    np.testing.assert_allclose(ro.y[:, 0], bump, atol=2e-3)
    assert np.all(np.isfinite(dmp.weights)) and np.max(np.abs(dmp.weights)) < 1e5
    # a new goal for the fixed joint keeps the bump (shape is not collapsed or blown up)
    ro2 = dmp.rollout(goal=[0.1, dmp.goal[1]], duration=1.5 * dmp.tau)
    assert ro2.y[:, 0].max() > 0.5
    assert ro2.y[-1, 0] == pytest.approx(0.1, abs=2e-3)
    # a joint that never moves: finite, stays put
    flat = DMP.fit(t, np.column_stack([np.full_like(t, 0.3), ramp]), scaling="paper")
    assert flat.scaling[0] == "fixed"
    np.testing.assert_allclose(flat.rollout().y[:, 0], 0.3, atol=1e-9)
    flat = DMP.fit(t, np.column_stack([np.full_like(t, 0.3), ramp]))  # the default scaling
    assert flat.amplitude[0] == 1.0
    np.testing.assert_allclose(flat.rollout().y[:, 0], 0.3, atol=1e-9)


def test_non_uniform_timestamps(demo: Trajectory) -> None:
    rng = np.random.default_rng(7)
    t = demo.t + rng.uniform(-0.0015, 0.0015, demo.n_samples)
    t[0], t[-1] = demo.t[0], demo.t[-1]
    y = smooth_demo().y  # same positions at jittered times: evaluate the true curve
    from .conftest import min_jerk

    s = min_jerk(t / 10.0)
    y = np.column_stack(
        [
            (0.5 + 0.1 * j) * s + 0.15 * np.sin(2 * np.pi * s * (1 + j / 3)) * (j % 3 != 2)
            for j in range(7)
        ]
    )
    dmp = DMP.fit(t, y)
    assert dmp.tau == pytest.approx(10.0)
    assert dmp.fit_info["rmse"] < 5e-4


def test_stepper_phase_stopping_waits_for_the_robot(demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(demo)
    free = dmp.stepper(dt=0.004)
    held = dmp.stepper(dt=0.004, alpha_e=1e4)
    stuck = dmp.y0.copy()
    for _ in range(500):
        free.step()
        held.step(y_actual=stuck)  # the robot does not move at all
    assert free.theta == pytest.approx(0.2)
    assert held.theta < 0.5 * free.theta  # the phase has slowed right down
    assert np.max(np.abs(held.y - dmp.y0)) < np.max(np.abs(free.y - dmp.y0))
    # with a perfectly tracking robot phase stopping changes nothing
    track = dmp.stepper(dt=0.004, alpha_e=1e4)
    ro = dmp.rollout(dt=0.004)
    ys = [track.y]
    for _ in range(ro.n_samples - 1):
        ys.append(track.step(y_actual=track.y))
    np.testing.assert_allclose(np.array(ys), ro.y, atol=1e-12)
    assert track.done


def test_summary_and_bad_options(demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(demo, n_basis=20)
    text = dmp.summary()
    assert "20 Gaussian bases" in text and "tau" in text and "j1" in text
    # each joint's row names its own goal scaling (a hoffmann2009 joint is not "fixed")
    rows = text.splitlines()[-dmp.n_dims :]
    assert all(row.split()[4] == "hoffmann2009" for row in rows), rows
    paper = DMP.fit_trajectory(demo, n_basis=20, scaling="paper")
    assert "hoffmann2009" not in paper.summary()
    with pytest.raises(InvalidParameters, match="method"):
        DMP.fit_trajectory(demo, method="nope")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameters, match="n_basis"):
        DMP.fit_trajectory(demo, n_basis=0)
    with pytest.raises(InvalidParameters, match="goal"):
        dmp.rollout(goal=[1.0, 2.0])
    with pytest.raises(InvalidParameters, match="tau"):
        dmp.rollout(tau=-1.0)
    with pytest.raises(InvalidParameters, match="dt"):
        dmp.rollout(dt=0.0)
    with pytest.raises(InvalidTrajectory, match="finite"):
        DMP.fit(demo.t, np.where(demo.y > 0.5, np.nan, demo.y))
    with pytest.raises(InvalidTrajectory, match="strictly increasing"):
        DMP.fit(demo.t[::-1], demo.y)
    with pytest.raises(InvalidTrajectory, match="timestamps"):
        DMP.fit(demo.t[:-1], demo.y)
    with pytest.raises(InvalidTrajectory, match="joint names"):
        DMP.fit(demo.t, demo.y, joint_names=["a"])


def test_basis_far_from_every_centre_is_normalised() -> None:
    from dmp_teach.dmp.model import basis_centers_widths, basis_matrix

    centers, widths = basis_centers_widths(400)
    x = np.exp(-np.log(100.0) * np.linspace(0.0, 4.0, 900))  # far beyond the last centre
    phi = basis_matrix(x, centers, widths)
    assert np.all(np.isfinite(phi))
    np.testing.assert_allclose(phi.sum(axis=1), x, rtol=1e-12)
    assert np.all(phi >= 0)
    dmp = DMP.fit_trajectory(smooth_demo(n_dims=2), n_basis=400)
    ro = dmp.rollout(duration=3 * dmp.tau)
    assert np.all(np.isfinite(ro.y))
    np.testing.assert_allclose(ro.y[-1], dmp.goal, atol=1e-3)


def test_caller_arrays_stay_writable(demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(demo)
    goal = dmp.goal + 0.1
    other = dmp.with_goal(goal)
    goal[0] = 5.0  # the caller's array is not frozen, and the DMP kept its own copy
    assert other.goal[0] != 5.0
    with pytest.raises(ValueError):
        other.goal[0] = 1.0  # the DMP's arrays are read-only
