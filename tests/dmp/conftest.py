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
