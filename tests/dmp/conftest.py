"""Shared synthetic trajectories for the dmp tests."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory


def min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 0 → 1 over s in [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def smooth_demo(
    n_dims: int = 7, duration: float = 10.0, rate: float = 250.0, noise: float = 0.0, seed: int = 0
) -> Trajectory:
    """A smooth joint-space demonstration starting and ending at rest."""
    t = np.arange(round(duration * rate) + 1) / rate
    s = min_jerk(t / duration)
    y = np.column_stack(
        [
            (0.5 + 0.1 * j) * s + 0.15 * np.sin(2 * np.pi * s * (1 + j / 3)) * (j % 3 != 2)
            for j in range(n_dims)
        ]
    )
    if noise > 0:
        y = y + np.random.default_rng(seed).normal(0.0, noise, y.shape)
    return Trajectory(t, y, tuple(f"j{k + 1}" for k in range(n_dims)))


@pytest.fixture
def demo() -> Trajectory:
    return smooth_demo()


@pytest.fixture
def noisy_demo() -> Trajectory:
    return smooth_demo(noise=1e-4)


def scenario_a_pair(
    overshoot: bool = True, n_dims: int = 7, noise: float = 1e-4, seed: int = 1
) -> tuple[Trajectory, Trajectory, float, int]:
    """A deficient motion and a corrective recording like the paper's Scenario A.

    The deficient motion goes past (``overshoot``) or stops short of the right goal along its
    last part; the corrective recording starts where the deficient motion ended, goes back
    along it (with a small lateral deviation) to the sample ``k_back``, and then demonstrates
    a new ending. Returns ``(deficient, corrective, mark_time, k_back)``.
    """
    rate = 250.0
    t = np.arange(2501) / rate
    s = min_jerk(t / 10.0)
    base = np.column_stack(
        [(0.5 + 0.1 * j) * s + 0.1 * np.sin(2 * np.pi * s + j) for j in range(n_dims)]
    )
    y_d = base * (1.08 if overshoot else 0.92)
    k_back = 2000
    back = np.linspace(2500, k_back, 400).round().astype(int)
    lateral = 0.003 * np.sin(np.linspace(0, np.pi, 400))[:, None]
    y_back = y_d[back] + lateral
    goal = base[-1]
    tt = np.arange(1, 601) / 600.0
    y_new = y_d[k_back] + (goal - y_d[k_back]) * min_jerk(tt)[:, None]
    y_c = np.vstack([y_back, y_new])
    if noise > 0:
        y_c = y_c + np.random.default_rng(seed).normal(0.0, noise, y_c.shape)
    t_c = 30.0 + np.arange(y_c.shape[0]) / rate
    names = tuple(f"j{k + 1}" for k in range(n_dims))
    deficient = Trajectory(t, y_d, names, "deficient")
    corrective = Trajectory(t_c, y_c, names, "corrective")
    return deficient, corrective, float(t_c[399]), k_back
