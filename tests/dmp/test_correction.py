"""Correction interpretation: cut, smoothing QP (direct and OSQP), merge, refit, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmp_teach.dmp import (
    Trajectory,
    correct,
    default_lam,
    smooth_junction,
    smooth_junction_osqp,
    suggest_mark,
)
from dmp_teach.errors import CorrectionError, InvalidParameters, InvalidTrajectory

from .conftest import scenario_a_pair


def dense_kkt(y_dr: np.ndarray, y_end: np.ndarray, dy_end: np.ndarray, lam: float) -> np.ndarray:
    """Independent solve: the full KKT system of the equality-constrained QP with numpy."""
    n = y_dr.shape[0]
    d2 = np.zeros((n - 2, n))
    for r in range(n - 2):
        d2[r, r : r + 3] = (1.0, -2.0, 1.0)
    h = 2.0 * (np.eye(n) + lam * d2.T @ d2)
    a = np.zeros((2, n))
    a[0, n - 1] = 1.0
    a[1, n - 1], a[1, n - 2] = 1.0, -1.0
    kkt = np.block([[h, a.T], [a, np.zeros((2, 2))]])
    rhs = np.vstack([2.0 * y_dr, np.vstack([y_end, dy_end])])
    return np.linalg.solve(kkt, rhs)[:n]


@pytest.mark.parametrize("lam", [0.0, 1.0, 1e3, 1e5])
def test_direct_qp_equals_dense_kkt_and_meets_constraints(lam: float) -> None:
    rng = np.random.default_rng(3)
    y_dr = np.cumsum(rng.normal(0, 0.01, (120, 3)), axis=0)
    y_end = y_dr[-1] + np.array([0.02, -0.01, 0.005])
    dy_end = np.array([0.001, 0.0, -0.002])
    y_m = smooth_junction(y_dr, y_end, dy_end, lam)
    ref = dense_kkt(y_dr, y_end, dy_end, lam)
    np.testing.assert_allclose(y_m, ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y_m[-1], y_end, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y_m[-1] - y_m[-2], dy_end, rtol=0, atol=1e-12)


def test_osqp_agrees_with_direct_when_limits_inactive() -> None:
    deficient, corrective, mark, _ = scenario_a_pair()
    # the limit-enforcing solvers work over the whole retained part: compare that QP
    direct = correct(deficient, corrective, mark, blend=math.inf)
    lo = np.min(direct.y_m, axis=0) - 0.5
    hi = np.max(direct.y_m, axis=0) + 0.5
    via_osqp = correct(
        deficient,
        corrective,
        mark,
        position_limits=(lo, hi),
        velocity_limits=np.full(7, 50.0),
        solver="osqp",
        blend=math.inf,
    )
    assert via_osqp.solver == "osqp"
    np.testing.assert_allclose(via_osqp.y_m, direct.y_m, rtol=0, atol=1e-9)


def test_osqp_with_active_position_limits_holds_them_and_is_optimal() -> None:
    rng = np.random.default_rng(5)
    n = 300
    y_dr = np.column_stack(
        [np.sin(np.linspace(0, 3, n)), -np.sin(np.linspace(0, 3, n))]
    ) + rng.normal(0, 1e-3, (n, 2))
    y_end = y_dr[-1] + 0.01
    dy_end = np.array([0.001, -0.001])
    lam = 1e4
    free = smooth_junction(y_dr, y_end, dy_end, lam)
    lo = np.array([-2.0, np.min(free[:, 1]) + 0.05])
    hi = np.array([np.max(free[:, 0]) - 0.05, 2.0])
    y_m, info = smooth_junction_osqp(y_dr, y_end, dy_end, lam, position_limits=(lo, hi))
    assert info["converged"]
    assert np.all(y_m >= lo - 1e-9) and np.all(y_m <= hi + 1e-9)
    np.testing.assert_allclose(y_m[-1], y_end, atol=1e-12)
    np.testing.assert_allclose(y_m[-1] - y_m[-2], dy_end, atol=1e-12)
    # independent check of optimality: KKT with the active bounds as equality constraints
    for j in range(2):
        act = np.flatnonzero(
            (np.abs(y_m[:, j] - lo[j]) < 1e-10) | (np.abs(y_m[:, j] - hi[j]) < 1e-10)
        )
        act = act[act < n - 2]
        assert act.size > 0
        d2 = np.zeros((n - 2, n))
        for r in range(n - 2):
            d2[r, r : r + 3] = (1.0, -2.0, 1.0)
        h = 2.0 * (np.eye(n) + lam * d2.T @ d2)
        rows = [np.eye(n)[n - 1], np.eye(n)[n - 1] - np.eye(n)[n - 2], *np.eye(n)[act]]
        a = np.array(rows)
        c = np.concatenate([[y_end[j], dy_end[j]], y_m[act, j]])
        kkt = np.block([[h, a.T], [a, np.zeros((len(rows), len(rows)))]])
        sol = np.linalg.solve(kkt, np.concatenate([2.0 * y_dr[:, j], c]))
        np.testing.assert_allclose(y_m[:, j], sol[:n], atol=1e-8)
        mult = sol[n + 2 :]
        at_hi = np.abs(y_m[act, j] - hi[j]) < 1e-10
        # multipliers push the right way (upper: >= 0, lower: <= 0 in this sign convention)
        assert np.all(mult[at_hi] >= -1e-8) and np.all(mult[~at_hi] <= 1e-8)


def test_velocity_limits_hold() -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=3)
    free = correct(deficient, corrective, mark)
    h = deficient.sample_period
    vmax = 0.8 * np.max(np.abs(np.diff(free.y_m, axis=0)), axis=0) / h
    vmax = np.maximum(vmax, np.abs(free.y_cr[1] - free.y_cr[0]) / h * 1.01)
    res = correct(deficient, corrective, mark, velocity_limits=vmax)
    assert res.solver in ("osqp", "direct+osqp")
    assert res.max_violation <= 1e-9
    assert res.solver_info["converged"]
    assert np.all(np.abs(np.diff(res.y_m, axis=0)) <= vmax * h + 1e-9)


@pytest.mark.parametrize("overshoot", [True, False])
def test_scenario_a_merged_ends_at_corrective_end_continuously(overshoot: bool) -> None:
    deficient, corrective, mark, k_back = scenario_a_pair(overshoot=overshoot)
    res = correct(deficient, corrective, mark)
    assert abs(res.auto_cut_index - k_back) <= 5
    assert res.cut_index == res.auto_cut_index
    assert res.mark_index == 399 and not res.suggested
    merged = res.merged
    assert merged.kind == "merged"
    np.testing.assert_array_equal(merged.y[-1], corrective.y[-1])
    # times continue at the deficient sample period
    np.testing.assert_allclose(np.diff(merged.t), deficient.sample_period, rtol=1e-9)
    m = res.cut_index
    # continuity at the junction: position and per-sample velocity
    np.testing.assert_allclose(merged.y[m], corrective.y[res.mark_index], atol=1e-12)
    np.testing.assert_allclose(
        merged.y[m] - merged.y[m - 1], merged.y[m + 1] - merged.y[m], atol=2e-3 * 0.004 + 5e-4
    )
    jump = np.max(np.abs(np.diff(merged.y, axis=0)))
    assert jump < 0.01  # no step anywhere (the raw gap is removed by y_m)
    # the modified DMP reproduces the merged trajectory and reaches the new goal
    ro = res.dmp.rollout(dt=deficient.sample_period, duration=res.dmp.tau * 1.5)
    np.testing.assert_allclose(ro.y[-1], corrective.y[-1], atol=2e-3)
    assert res.dmp.joint_names == deficient.joint_names


def test_default_lam_and_cut_time_override() -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=2)
    res = correct(deficient, corrective, mark, cut_time=7.0)
    assert res.cut_index == deficient.nearest_sample(7.0) and res.auto_cut_index != res.cut_index
    h = deficient.sample_period
    assert res.lam == pytest.approx((0.5 / h) ** 4)  # the default blend window's
    whole = correct(deficient, corrective, mark, blend=math.inf)
    assert whole.lam == pytest.approx(default_lam(h)) == pytest.approx((0.2 / h) ** 4)
    assert res.y_dr.shape == (res.cut_index + 1, 2)
    res2 = correct(deficient, corrective, mark, lam=10.0)
    assert res2.lam == 10.0


def test_suggested_mark_is_where_backward_motion_ends() -> None:
    deficient, corrective, _, k_back = scenario_a_pair()
    s = suggest_mark(deficient, corrective)
    assert abs(s.index - 399) <= 10
    assert abs(s.deficient_index - k_back) <= 5
    assert "suggest" in s.reason
    res = correct(deficient, corrective, None)
    assert res.suggested and res.suggestion is not None
    assert "SUGGESTION" in res.summary()


def test_errors() -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=3)
    with pytest.raises(CorrectionError, match="outside the corrective recording"):
        correct(deficient, corrective, corrective.t[-1] + 5.0)
    with pytest.raises(CorrectionError, match="last sample"):
        correct(deficient, corrective, float(corrective.t[-1]))
    far = Trajectory(corrective.t, corrective.y + 1.0, corrective.joint_names, "corrective")
    with pytest.raises(CorrectionError, match=r"never comes within .*closest approach 1\.6"):
        correct(deficient, far, mark)
    with pytest.raises(CorrectionError, match="never comes within"):
        suggest_mark(deficient, far)
    other = Trajectory(corrective.t, corrective.y[:, :2], ("j1", "j2"), "corrective")
    with pytest.raises(InvalidTrajectory, match="joint counts"):
        correct(deficient, other, mark)
    renamed = Trajectory(corrective.t, corrective.y, ("a", "b", "c"), "corrective")
    with pytest.raises(InvalidTrajectory, match="joint names"):
        correct(deficient, renamed, mark)
    with pytest.raises(CorrectionError, match="cut time"):
        correct(deficient, corrective, mark, cut_time=100.0)
    with pytest.raises(CorrectionError, match="almost nothing"):
        correct(deficient, corrective, mark, cut_time=0.0)
    with pytest.raises(CorrectionError, match="at least 3 samples"):
        correct(deficient.slice(0, 2), corrective, mark)
    with pytest.raises(CorrectionError, match="position limits"):
        correct(deficient, corrective, mark, position_limits=(np.full(3, 5.0), np.full(3, 6.0)))
    with pytest.raises(InvalidParameters, match="direct"):
        correct(deficient, corrective, mark, velocity_limits=np.ones(3), solver="direct")
    with pytest.raises(InvalidParameters, match="lam"):
        correct(deficient, corrective, mark, lam=-1.0)
    with pytest.raises(CorrectionError, match="finite"):
        correct(deficient, corrective, float("nan"))
    bad_t = corrective.t.copy()
    bad_t[5] = bad_t[4]
    with pytest.raises(InvalidTrajectory, match="strictly increasing"):
        Trajectory(bad_t, corrective.y)
    bad_y = corrective.y.copy()
    bad_y[3, 1] = np.inf
    with pytest.raises(InvalidTrajectory, match="not finite"):
        Trajectory(corrective.t, bad_y)


def test_corrective_at_another_rate_is_resampled() -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=3, noise=0.0)
    slow = Trajectory(corrective.t[::2], corrective.y[::2], corrective.joint_names, "corrective")
    jitter = np.random.default_rng(2).uniform(-4e-4, 4e-4, slow.n_samples)
    jitter[0] = jitter[-1] = 0.0
    jittery = Trajectory(slow.t + jitter, slow.y, slow.joint_names, "corrective")
    for rec in (slow, jittery):
        res = correct(deficient, rec, mark)
        np.testing.assert_array_equal(res.merged.y[-1], rec.y[-1])
        np.testing.assert_allclose(np.diff(res.merged.t), deficient.sample_period, rtol=1e-9)
        step = res.y_cr[1] - res.y_cr[0]
        assert np.max(np.abs(step)) < 0.01
        m = res.cut_index
        np.testing.assert_allclose(res.merged.y[m] - res.merged.y[m - 1], step, atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(
    st.integers(1, 7),
    st.booleans(),
    st.floats(10.0, 1e7),
    st.integers(0, 2**16),
)
def test_correction_properties(n_dims: int, overshoot: bool, lam: float, seed: int) -> None:
    deficient, corrective, mark, _ = scenario_a_pair(overshoot=overshoot, n_dims=n_dims, seed=seed)
    res = correct(deficient, corrective, mark, lam=lam, n_basis=20)
    m = res.cut_index
    assert res.merged.n_samples == m + 1 + res.y_cr.shape[0] - 1
    np.testing.assert_array_equal(res.merged.y[-1], corrective.y[-1])
    np.testing.assert_allclose(res.y_m[-1], res.y_cr[0], atol=1e-12)
    np.testing.assert_allclose(res.y_m[-1] - res.y_m[-2], res.y_cr[1] - res.y_cr[0], atol=1e-12)
    assert res.dmp.n_dims == n_dims and np.all(np.isfinite(res.dmp.weights))
