"""Limits keep the blend in its window: the QP with limits over the window's samples only.

Checked against an independent dense KKT solve of the paper's QP with the window's equalities
(the kept samples) and the active limits as equalities, and the multipliers' signs (the exact
optimum, not just a feasible point).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory, correct, smooth_junction, smooth_junction_osqp
from tests.dmp.junction_pairs import pair

H = 0.004


def _kkt(
    y: np.ndarray, y_end: float, dy_end: float, lam: float, kept: int, active: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """One joint: ``min ||y - x||² + lam ||D_2 x||²`` with ``x[k] = y[k]`` (``k < kept``), the
    junction, and ``row @ x = value`` for each ``(row, value)`` in ``active`` (stacked as
    ``active[i] = [*row, value]``). Returns ``x`` (n,) and the active rows' multipliers."""
    n = y.shape[0]
    d2 = np.zeros((n - 2, n))
    for i in range(n - 2):
        d2[i, i : i + 3] = [1.0, -2.0, 1.0]
    hess = 2.0 * (np.eye(n) + lam * d2.T @ d2)
    eye = np.eye(n)
    rows = [eye[k] for k in range(kept)] + [eye[-1], eye[-1] - eye[-2]]
    rhs = [y[k] for k in range(kept)] + [y_end, dy_end]
    rows += [a[:n] for a in active]
    rhs += [a[n] for a in active]
    a_eq = np.array(rows)
    kkt = np.block([[hess, a_eq.T], [a_eq, np.zeros((len(rows), len(rows)))]])
    sol = np.linalg.solve(kkt, np.concatenate([2.0 * y, rhs]))
    return sol[:n], sol[n + kept + 2 :]


def test_windowed_qp_with_active_position_limits_is_the_windowed_optimum() -> None:
    """A ramp whose junction lies a little lower: the blend overshoots it, the limit cuts."""
    n, window, lam = 400, 80, 1e6
    t = np.arange(n) * H
    y_dr = np.column_stack([0.5 * t, -0.3 * t])
    y_end = y_dr[-1] + np.array([-0.15, 0.09])  # just beyond the kept part: overshoot
    dy_end = np.zeros(2)
    free = smooth_junction(y_dr, y_end, dy_end, lam, window)
    hi = np.array([y_end[0] + 0.5 * (free[:, 0].max() - y_end[0]), 5.0])
    lo = np.array([-5.0, y_end[1] - 0.5 * (y_end[1] - free[:, 1].min())])
    assert free[:, 0].max() > hi[0] and free[:, 1].min() < lo[1]  # both limits bind
    y_m, info = smooth_junction_osqp(
        y_dr, y_end, dy_end, lam, position_limits=(lo, hi), window=window
    )
    assert info["converged"]
    kept = n - 2 - window
    assert np.array_equal(y_m[:kept], y_dr[:kept])
    assert np.all(y_m >= lo - 1e-12) and np.all(y_m <= hi + 1e-12)
    for j, bound in ((0, hi[0]), (1, lo[1])):
        act = np.flatnonzero(np.abs(y_m[:, j] - bound) < 1e-10)
        assert act.size > 0 and act.min() >= kept
        rows = [np.concatenate([np.eye(n)[k], [bound]]) for k in act]
        ref, mult = _kkt(y_dr[:, j], y_end[j], dy_end[j], lam, kept, rows)
        np.testing.assert_allclose(y_m[:, j], ref, rtol=0, atol=1e-8)
        # upper bound active: multipliers >= 0; lower: <= 0 (this sign convention)
        assert np.all(mult >= -1e-8) if j == 0 else np.all(mult <= 1e-8)


def _velocity_case() -> tuple[Trajectory, Trajectory, float, np.ndarray]:
    """``pair(0)``: the blend of joints 1–4 is faster than the kept motion ever was; their
    limit lies halfway between (active in the window only), the others have room."""
    deficient, corrective, mark, _ = pair(0)
    free = correct(deficient, corrective, mark)
    a = free.cut_index - round(0.5 / H)
    kept = np.max(np.abs(np.diff(free.y_dr[:a], axis=0)), axis=0) / H
    blend = np.max(np.abs(np.diff(free.y_m[a - 1 :], axis=0)), axis=0) / H
    vmax = np.where(blend > 1.05 * kept, 0.5 * (kept + blend), 10.0)
    assert np.count_nonzero(vmax < 10.0) == 4
    return deficient, corrective, mark, vmax


def test_default_correction_with_velocity_limits_keeps_the_approved_part() -> None:
    deficient, corrective, mark, vmax = _velocity_case()
    res = correct(deficient, corrective, mark, velocity_limits=vmax)
    assert res.solver == "direct+osqp" and res.blend == pytest.approx(0.5)
    assert res.solver_info["converged"] and res.max_violation <= 1e-12
    m, step = res.cut_index, vmax * H
    assert np.array_equal(res.y_m[: m - round(0.5 / H)], deficient.y[: m - round(0.5 / H)])
    diffs = np.diff(res.y_m, axis=0)
    for j in np.flatnonzero(vmax < 10.0):
        up = np.flatnonzero(np.abs(diffs[:, j] - step[j]) < 1e-10)
        down = np.flatnonzero(np.abs(diffs[:, j] + step[j]) < 1e-10)
        assert up.size + down.size > 0
        rows = []
        for k, sign in [(k, 1.0) for k in up] + [(k, -1.0) for k in down]:
            row = np.zeros(m + 2)
            row[k + 1], row[k], row[m + 1] = 1.0, -1.0, sign * step[j]
            rows.append(row)
        y_end = res.y_cr[0, j]
        ref, mult = _kkt(res.y_dr[:, j], y_end, res.y_cr[1, j] - y_end, res.lam, m - 1 - 124, rows)
        np.testing.assert_allclose(res.y_m[:, j], ref, rtol=0, atol=1e-8)
        assert np.all(mult[: up.size] >= -1e-8) and np.all(mult[up.size :] <= 1e-8)


def test_limits_no_blend_in_the_window_can_meet_solve_the_whole_part() -> None:
    """A velocity limit below the kept motion's own speed: only the whole-part QP meets it."""
    deficient, corrective, mark, _ = pair(0)
    free = correct(deficient, corrective, mark)
    tight = 0.9 * np.max(np.abs(np.diff(free.y_m, axis=0)), axis=0) / H
    tight = np.maximum(tight, 1.01 * np.abs(free.y_cr[1] - free.y_cr[0]) / H)
    res = correct(deficient, corrective, mark, velocity_limits=tight)
    assert res.blend == math.inf and res.lam == pytest.approx((0.2 / H) ** 4)
    assert res.max_violation <= 1e-9
    assert np.all(np.abs(np.diff(res.y_m, axis=0)) <= tight * H + 1e-9)
