"""DMP engine vs movement_primitives (PyPI), and the correction's timing targets.

One 7-joint, 10 s, 250 Hz demonstration (smooth, rest to rest, plus 1e-4 rad noise) for both
libraries; RMSE is against the noise-free motion. ``movement_primitives.dmp.DMP``: ``imitate``
(fit), ``configure`` + ``open_loop`` (rollout), ``step`` (one 250 Hz tick). Ours:
``DMP.fit(t, y)``, ``rollout``, ``DMPStepper.step``. The fit is timed twice: with 50 bases per
joint for both (``DMP.fit(t, y, n_basis=50)``, otherwise its defaults; a second row times the
fit plus reading the reproduction RMSE in ``fit_info``, which is computed on first read), and
with our defaults (``DMP.fit(t, y)``: 10 bases per second, 100 here) against ``imitate`` with
the same number of weights per joint (the same model: one weight per Gaussian, the least
squares of the same size), and, for information, against ``imitate`` at its own default
(``n_weights_per_dim=10``, a model 10x coarser). Times are the best of several rounds, every
round calling ours and the peer's in turn (:func:`common.best_times`). The correction rows use
a Scenario-A-like pair with ``M = 2000`` retained deficient samples x 7 joints; with limits,
one binds in the blend (:func:`active_limits`) and is solved over the blend window, by OSQP for
all joints (``solver="osqp"``) and by default (direct, OSQP for the bound joint only).
"""

from __future__ import annotations

import inspect
import sys
import time
from pathlib import Path
from typing import Literal

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from common import Row, best_time, best_times

from dmp_teach.dmp import DMP, CorrectionResult, Trajectory, correct, default_lam, smooth_junction
from dmp_teach.dmp.junction import DEFAULT_BLEND_TIME, blend_window
from dmp_teach.dmp.profiles import min_jerk as _min_jerk

N_BASIS = 50


def demonstration(noise: float = 1e-4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``t`` (2501,), noisy ``y`` and clean ``y`` (2501, 7)."""
    t = np.arange(2501) / 250.0
    s = _min_jerk(t / 10.0)
    clean = np.column_stack(
        [(0.5 + 0.1 * j) * s + 0.15 * np.sin(2 * np.pi * s * (1 + j / 3)) for j in range(7)]
    )
    noisy = clean + np.random.default_rng(0).normal(0.0, noise, clean.shape)
    return t, noisy, clean


def correction_pair() -> tuple[Trajectory, Trajectory, float]:
    """Deficient (overshooting) motion and a corrective recording; the cut lands at M = 2000."""
    t = np.arange(2501) / 250.0
    s = _min_jerk(t / 10.0)
    base = np.column_stack(
        [(0.5 + 0.1 * j) * s + 0.1 * np.sin(2 * np.pi * s + j) for j in range(7)]
    )
    y_d = base * 1.08
    back = np.linspace(2500, 2000, 400).round().astype(int)
    y_back = y_d[back] + 0.003 * np.sin(np.linspace(0, np.pi, 400))[:, None]
    tt = np.arange(1, 601) / 600.0
    y_new = y_d[2000] + (base[-1] - y_d[2000]) * _min_jerk(tt)[:, None]
    y_c = np.vstack([y_back, y_new]) + np.random.default_rng(1).normal(0, 1e-4, (1000, 7))
    t_c = 30.0 + np.arange(1000) / 250.0
    return (
        Trajectory(t, y_d, kind="deficient"),
        Trajectory(t_c, y_c, kind="corrective"),
        float(t_c[399]),
    )


def active_limits(res: CorrectionResult) -> tuple[np.ndarray, np.ndarray]:
    """Position limits like a real arm's near the junction: joint 7 (which rises to the cut and
    is blended 0.07 mrad beyond the junction) gets its upper limit halfway between the
    junction and that overshoot, so it binds in the blend; the others have 0.05 rad room."""
    hi = res.y_m.max(axis=0) + 0.05
    lo = res.y_m.min(axis=0) - 0.05
    end = max(res.y_cr[0, 6], 2 * res.y_cr[0, 6] - res.y_cr[1, 6])  # y_m[M], y_m[M-1]
    hi[6] = end + 0.5 * (res.y_m[:, 6].max() - end)
    assert res.y_m[:, 6].max() > hi[6] > end
    return lo, hi


def _time_limited(
    deficient: Trajectory,
    corrective: Trajectory,
    mark: float,
    limits: tuple[np.ndarray, np.ndarray],
    solver: Literal["auto", "osqp"],
) -> float:
    """Seconds of one ``correct()`` with the position limits (asserting that they hold and
    bind, and that the blend stayed in its window)."""
    t0 = time.perf_counter()
    res = correct(
        deficient, corrective, mark, position_limits=limits, solver=solver, n_basis=N_BASIS
    )
    elapsed = time.perf_counter() - t0
    assert res.max_violation <= 1e-9 and abs(res.blend - DEFAULT_BLEND_TIME) < 1e-9
    assert np.isclose(res.y_m[:, 6].max(), limits[1][6], rtol=0, atol=1e-12)
    return elapsed


def _rmse(y: np.ndarray, clean: np.ndarray) -> float:
    """RMSE of a rollout ``y`` (at least as many samples as ``clean``) against ``clean``."""
    return float(np.sqrt(np.mean((y[: clean.shape[0]] - clean) ** 2)))


def run(quick: bool) -> list[Row]:
    """The benchmark rows (see the module docstring)."""
    from movement_primitives.dmp import DMP as PeerDMP

    repeat = 3 if quick else 15
    t, y, clean = demonstration()

    def fit_ours() -> DMP:
        return DMP.fit(t, y, n_basis=N_BASIS)  # the defaults but the peer's basis count

    def fit_ours_rmse() -> float:
        return float(DMP.fit(t, y, n_basis=N_BASIS).fit_info["rmse"])

    def fit_default() -> DMP:
        return DMP.fit(t, y)  # what a user calls

    def make_peer(n_weights: int) -> PeerDMP:
        return PeerDMP(n_dims=7, execution_time=10.0, dt=0.004, n_weights_per_dim=n_weights)

    default_basis = fit_default().n_basis
    peer_own_basis = int(inspect.signature(PeerDMP).parameters["n_weights_per_dim"].default)
    peer, peer_same, peer_own = (make_peer(n) for n in (N_BASIS, default_basis, peer_own_basis))
    t_fit_ours, t_fit_peer, t_fit_rmse, t_fit_default, t_peer_same, t_peer_own = best_times(
        [
            fit_ours,
            lambda: peer.imitate(t, y),
            fit_ours_rmse,
            fit_default,
            lambda: peer_same.imitate(t, y),
            lambda: peer_own.imitate(t, y),
        ],
        repeat,
    )
    ours = fit_ours()
    peer.imitate(t, y)
    peer.configure(start_y=y[0], goal_y=y[-1])
    rmse_default = _rmse(fit_default().rollout(dt=0.004).y, clean)
    peer_same.imitate(t, y)
    peer_same.configure(start_y=y[0], goal_y=y[-1])
    rmse_peer_same = _rmse(np.asarray(peer_same.open_loop()[1]), clean)

    def roll_ours() -> object:
        return ours.rollout(dt=0.004)

    def roll_peer() -> object:
        return peer.open_loop()

    t_roll_ours = best_time(roll_ours, repeat)
    t_roll_peer = best_time(roll_peer, max(3, repeat // 3))
    rmse_ours = _rmse(ours.rollout(dt=0.004).y, clean)
    rmse_peer = _rmse(np.asarray(peer.open_loop()[1]), clean)

    n_steps = 250
    stepper = ours.stepper(dt=0.004)

    def step_ours() -> None:
        stepper.reset()
        for _ in range(n_steps):
            stepper.step()

    def step_peer() -> None:
        peer.reset()
        for _ in range(n_steps):
            peer.step(peer.current_y, peer.current_yd)

    t_step_ours = best_time(step_ours, max(3, repeat // 3)) / n_steps
    t_step_peer = best_time(step_peer, max(3, repeat // 3)) / n_steps

    deficient, corrective, mark = correction_pair()
    res = correct(deficient, corrective, mark, n_basis=N_BASIS)
    assert res.cut_index == 2000, res.cut_index
    y_dr, y_end, dy_end = res.y_dr, res.y_cr[0], res.y_cr[1] - res.y_cr[0]
    lam_whole = default_lam(deficient.sample_period)  # the whole part's default
    t_qp = best_time(lambda: smooth_junction(y_dr, y_end, dy_end, lam_whole), repeat * 3)
    window = blend_window(res.blend, deficient.sample_period)  # what correct() solves by default
    t_qp_w = best_time(lambda: smooth_junction(y_dr, y_end, dy_end, res.lam, window), repeat * 3)

    def whole(n_basis: int | None) -> float:
        t0 = time.perf_counter()
        if n_basis is None:
            correct(deficient, corrective, mark)  # what a user calls
        else:
            correct(deficient, corrective, mark, n_basis=n_basis)
        return time.perf_counter() - t0

    t_whole = min(whole(N_BASIS) for _ in range(repeat))
    t_whole_default = min(whole(None) for _ in range(repeat))
    refit_basis = correct(deficient, corrective, mark).dmp.n_basis
    lo, hi = active_limits(res)
    t_limits, t_limits_auto = (
        min(_time_limited(deficient, corrective, mark, (lo, hi), s) for _ in range(repeat // 3 + 3))
        for s in ("osqp", "auto")
    )

    ms = 1e3
    peer_name = "movement_primitives"
    return [
        Row(
            "dmp fit (7 joints, 2501 samples, 50 bases)",
            "ms",
            t_fit_ours * ms,
            t_fit_peer * ms,
            peer_name,
            t_fit_peer / t_fit_ours,
            ">= 5x faster",
            t_fit_peer / t_fit_ours >= 5.0,
        ),
        Row(
            "dmp fit + reading its reproduction RMSE (one rollout)",
            "ms",
            t_fit_rmse * ms,
            t_fit_peer * ms,
            peer_name,
            t_fit_peer / t_fit_rmse,
        ),
        Row(
            "dmp reproduction RMSE vs noise-free motion",
            "rad",
            rmse_ours,
            rmse_peer,
            peer_name,
            None,
            "<= peer",
            rmse_ours <= rmse_peer,
        ),
        Row(
            f"dmp fit, defaults ({default_basis} bases; peer: as many weights per joint)",
            "ms",
            t_fit_default * ms,
            t_peer_same * ms,
            peer_name,
            t_peer_same / t_fit_default,
            ">= 5x faster",
            t_peer_same / t_fit_default >= 5.0,
        ),
        Row(
            f"dmp fit, defaults (peer at its default {peer_own_basis} weights per joint)",
            "ms",
            t_fit_default * ms,
            t_peer_own * ms,
            peer_name,
            t_peer_own / t_fit_default,
        ),
        Row(
            f"dmp reproduction RMSE, defaults ({default_basis} bases, peer as many)",
            "rad",
            rmse_default,
            rmse_peer_same,
            peer_name,
            None,
            "<= peer",
            rmse_default <= rmse_peer_same,
        ),
        Row(
            "dmp full rollout (10 s at 250 Hz, 7 joints)",
            "ms",
            t_roll_ours * ms,
            t_roll_peer * ms,
            peer_name,
            t_roll_peer / t_roll_ours,
            ">= 20x faster",
            t_roll_peer / t_roll_ours >= 20.0,
        ),
        Row(
            "dmp online step (one 250 Hz tick)",
            "us",
            t_step_ours * 1e6,
            t_step_peer * 1e6,
            peer_name,
            t_step_peer / t_step_ours,
            "< 4000 us (250 Hz)",
            t_step_ours < 4e-3,
        ),
        Row(
            f"correction QP, direct, default {DEFAULT_BLEND_TIME:g} s window ({window} x 7 free)",
            "ms",
            t_qp_w * ms,
            target="< 1 ms",
            passed=t_qp_w < 1e-3,
        ),
        Row(
            "correction QP, direct, whole part (M=2000 x 7)",
            "ms",
            t_qp * ms,
            target="< 1 ms",
            passed=t_qp < 1e-3,
        ),
        Row(
            "correction total: cut + QP + refit",
            "ms",
            t_whole * ms,
            target="< 5 ms",
            passed=t_whole < 5e-3,
        ),
        Row(
            f"correction total, default refit ({refit_basis} bases for the merged 10.4 s)",
            "ms",
            t_whole_default * ms,
            target="< 5 ms",
            passed=t_whole_default < 5e-3,
        ),
        Row(
            "correction total with position limits (OSQP, all joints)",
            "ms",
            t_limits * ms,
            target="< 50 ms",
            passed=t_limits < 50e-3,
        ),
        Row(
            "correction total with position limits (default: OSQP for the bound joint)",
            "ms",
            t_limits_auto * ms,
            target="< 50 ms",
            passed=t_limits_auto < 50e-3,
        ),
    ]
