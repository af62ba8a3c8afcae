"""Shared fixtures for the storage tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.dmp import FORMULATION
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.storage import Library


def dmp_doc(n_dims: int = 3, n_basis: int = 8, seed: int = 0) -> dict[str, Any]:
    """A DMP JSON document of the documented shape (random weights)."""
    rng = np.random.default_rng(seed)
    return {
        "format": "dmp-teach/dmp",
        "version": 1,
        "formulation": FORMULATION,
        "alpha_z": 25.0,
        "beta_z": 6.25,
        "alpha_x": 1.0 / 3.0,
        "tau": 1.0 + rng.random(),
        "goal": rng.normal(size=n_dims).tolist(),
        "y0": rng.normal(size=n_dims).tolist(),
        "weights": rng.normal(size=(n_dims, n_basis)).tolist(),
        "centers": np.exp(-np.linspace(0, 1, n_basis)).tolist(),
        "widths": (1.0 + rng.random(n_basis)).tolist(),
        "joint_names": [f"j{i + 1}" for i in range(n_dims)],
        "scaling": ["goal-start"] * n_dims,
        "amplitude": (1.0 + rng.random(n_dims)).tolist(),
        "fit": {"method": "test", "seed": seed},
    }


def trajectory(n: int = 50, n_dims: int = 3, kind: str = "demonstration") -> Trajectory:
    """A smooth test trajectory with ``n`` samples at 250 Hz."""
    t = np.arange(n) / 250.0
    y = np.sin(np.outer(t, np.arange(1, n_dims + 1))) + 0.1
    return Trajectory(t, y, tuple(f"j{i + 1}" for i in range(n_dims)), kind)  # type: ignore[arg-type]


@pytest.fixture
def db_path(tmp_path: Path) -> Path:
    return tmp_path / "lib.sqlite3"


@pytest.fixture
def lib(db_path: Path) -> Iterator[Library]:
    with Library.open(db_path, timeout=1.0) as library:
        yield library
