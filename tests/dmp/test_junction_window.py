"""The default correction keeps what the operator approved: the junction QP over a window.

Measured on ``junction_pairs.pair(seed)``, seeds 0–5 (2026-12-16, this 2-core VM), default
``correct`` (0.5 s window, ``lam = (0.5 s / h) ** 4``): start and every sample > 0.5 s before
the cut unchanged (0 mrad); blend width (samples moved > 1 mrad) 0.45–0.47 s; largest second
difference within ±0.5 s of the junction 3.80, 1.43, 1.11, 1.39, 1.92, 2.84x the deficient
recording's own (seeds 0–5; the former 0.4 s window with ``(0.2 s / h) ** 4`` gave 4.78, 2.00,
1.29, 1.76, 2.43, 3.49x). The retained corrective part is at rest there (its own second
differences are 0.002–0.005x the deficient's), so seed 0's excess is the junction's, not the
operator's: the deficient motion arrives at the cut at 0.46 rad/s (joint 3, own peak
acceleration 1.1 rad/s²) and must stop within the window. No ``lam`` does better with the
paper's objective than its ``lam -> inf`` limit, the smoothest path (minimum ``||D_2 y||²``)
between the window's boundary states: 3.80x for seed 0 (3.795x; over 0.4 s: 4.66x). Only another
objective could meet 3x there (the minimax-acceleration path over 0.5 s, a linear programme
solved with scipy's HiGHS, needs 2.35x). So seeds 1–5 are asserted to meet the literal 3x, and
every pair the precise statement: at most 3x the larger of the deficient recording's and the
retained corrective part's own, or within 1 % of the smoothest blend the window allows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory, correct
from dmp_teach.dmp.correction import CorrectionResult
from dmp_teach.dmp.junction import DEFAULT_BLEND_TIME, default_lam, smooth_junction
from tests.dmp.conftest import scenario_a_pair
from tests.dmp.junction_pairs import pair

H = 0.004
NEAR = round(0.5 / H)  # ±0.5 s around the junction, in samples


def _dense_qp(y: np.ndarray, y_end: np.ndarray, dy_end: np.ndarray, lam: float, window: int):
    """The paper's QP with the window's extra equalities, by a dense KKT solve (independent)."""
    n = y.shape[0]
    d2 = np.zeros((n - 2, n))
    for i in range(n - 2):
        d2[i, i : i + 3] = [1.0, -2.0, 1.0]
    hess = 2.0 * (np.eye(n) + lam * d2.T @ d2)
    out = np.empty_like(y)
    kept = n - 2 - window
    for j in range(y.shape[1]):
        rows = [np.eye(n)[k] for k in range(kept)] + [np.eye(n)[-1], np.eye(n)[-1] - np.eye(n)[-2]]
        rhs = [y[k, j] for k in range(kept)] + [y_end[j], dy_end[j]]
        a = np.array(rows)
        kkt = np.block([[hess, a.T], [a, np.zeros((len(rows), len(rows)))]])
        out[:, j] = np.linalg.solve(kkt, np.concatenate([2.0 * y[:, j], rhs]))[:n]
    return out


def test_windowed_qp_is_the_papers_qp_with_the_window_equalities() -> None:
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(size=(120, 3)), axis=0) * 0.01
    y_end, dy_end = y[-1] + 0.05, np.array([1e-3, -2e-3, 0.0])
    for lam, window in ((10.0, 30), (1e5, 50), (6.25e6, 100)):
        ours = smooth_junction(y, y_end, dy_end, lam, window=window)
        ref = _dense_qp(y, y_end, dy_end, lam, window)
        assert np.max(np.abs(ours - ref)) < 1e-8 * max(1.0, np.max(np.abs(ref)))
        assert np.array_equal(ours[: 120 - 2 - window], y[: 120 - 2 - window])


def _peak_near_junction(y_m: np.ndarray, res: CorrectionResult) -> float:
    """Largest |second difference| of ``[y_m; y_cr[1:]]`` within ±0.5 s of the junction."""
    merged = np.vstack([y_m, res.y_cr[1:]])
    m = res.cut_index
    return float(np.max(np.abs(np.diff(merged, 2, axis=0))[m - NEAR : m + NEAR]))


def _smoothest_blend(res: CorrectionResult, free: int) -> np.ndarray:
    """The ``lam -> inf`` limit of the windowed QP, by dense least squares (independent):
    minimum ``||D_2 y||²`` over the last ``free`` samples before the two junction samples,
    the two samples before them kept, shape (M + 1, n_dims)."""
    y = res.y_dr.copy()
    n = y.shape[0]
    a = n - 2 - free
    d2 = np.zeros((free + 2, free + 4))
    for i in range(free + 2):
        d2[i, i : i + 3] = [1.0, -2.0, 1.0]
    ends = np.vstack([y[a - 2 : a], res.y_cr[0] - (res.y_cr[1] - res.y_cr[0]), res.y_cr[0]])
    fixed_cols = [0, 1, free + 2, free + 3]
    rhs = -d2[:, fixed_cols] @ ends
    y[a : n - 2] = np.linalg.lstsq(d2[:, 2 : free + 2], rhs, rcond=None)[0]
    y[n - 2 :] = ends[2:]
    return y


def _own_peaks(deficient: Trajectory, res: CorrectionResult) -> tuple[float, float]:
    """Largest |second difference| of the deficient recording, and of the retained
    corrective part over its first 0.5 s (the operator's own data after the mark)."""
    own_d = float(np.max(np.abs(np.diff(deficient.y, 2, axis=0))))
    own_c = float(np.max(np.abs(np.diff(res.y_cr[: NEAR + 1], 2, axis=0))))
    return own_d, own_c


@pytest.mark.parametrize("seed", range(6))
def test_default_correction_keeps_the_approved_part_and_joins_smoothly(seed: int) -> None:
    deficient, corrective, mark, _ = pair(seed)
    res = correct(deficient, corrective, mark)  # the defaults: no lam, no blend
    m = res.cut_index
    y_d = deficient.y
    assert np.max(np.abs(res.merged.y[0] - y_d[0])) <= 1e-3
    assert np.max(np.abs(res.merged.y[: m - NEAR] - y_d[: m - NEAR])) <= 1e-3
    assert res.blend == pytest.approx(DEFAULT_BLEND_TIME) == pytest.approx(0.5)
    assert res.lam == pytest.approx((0.5 / H) ** 4)
    changed = np.flatnonzero(np.max(np.abs(res.y_m - res.y_dr), axis=1) > 1e-3)
    assert 0.4 <= (m - changed[0]) * H <= DEFAULT_BLEND_TIME  # the real width: within 0.5 s
    peak = _peak_near_junction(res.y_m, res)
    own_d, own_c = _own_peaks(deficient, res)
    smoothest = _peak_near_junction(_smoothest_blend(res, round(0.5 / H) - 1), res)
    assert peak <= max(3.0 * max(own_d, own_c), 1.01 * smoothest)
    if seed != 0:
        assert peak <= 3.0 * own_d  # the target, literally
    else:  # the paper's objective cannot meet it here (module docstring)
        assert smoothest > 3.0 * own_d and own_c < 0.01 * own_d


def test_noisy_corrective_data_bounds_the_junction() -> None:
    """With 1e-4 rad noise on the operator's recording its own second differences (not the
    blend) set the junction's largest one: 359x the noise-free deficient recording's."""
    deficient, corrective, mark, _ = scenario_a_pair(noise=1e-4)
    res = correct(deficient, corrective, mark)
    own_d, own_c = _own_peaks(deficient, res)
    peak = _peak_near_junction(res.y_m, res)
    assert own_c > 100.0 * own_d
    assert peak <= 3.0 * max(own_d, own_c)
    assert (
        np.max(np.abs(res.merged.y[: res.cut_index - NEAR] - deficient.y[: res.cut_index - NEAR]))
        == 0.0
    )


def test_the_whole_part_qp_moves_the_start() -> None:
    """The defect (so the test above can fail): the paper's QP over all of y_dr."""
    deficient, corrective, mark, _ = pair(1)
    res = correct(deficient, corrective, mark, blend=math.inf)
    assert res.blend == math.inf
    assert np.max(np.abs(res.merged.y[0] - deficient.y[0])) > 5e-3


def test_blend_option_and_limits() -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=3)
    res = correct(deficient, corrective, mark, blend=0.2)
    assert res.blend == pytest.approx(0.2)
    assert np.array_equal(res.y_m[: res.cut_index - 51], res.y_dr[: res.cut_index - 51])
    wide = np.full(3, 10.0)
    lim = correct(deficient, corrective, mark, position_limits=(-wide, wide), velocity_limits=wide)
    assert lim.solver == "direct" and lim.blend == pytest.approx(DEFAULT_BLEND_TIME)
    with pytest.raises(Exception, match="blend must be a positive number"):
        correct(deficient, corrective, mark, blend=-1.0)
    assert default_lam(H) == pytest.approx(50.0**4)
