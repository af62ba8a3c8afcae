"""Shared fixtures for the storage tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.dmp import FORMULATION
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.storage import Library, open_library

from .pgserver import PgServer, server_binaries, start_server

#: The backends every contract test runs on (``store`` / ``library_url``).
BACKENDS = ("sqlite", "postgresql")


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


@pytest.fixture(scope="session")
def pg_server() -> Iterator[PgServer]:
    """One throwaway PostgreSQL server per test process (xdist worker), started on first use
    and stopped (``pg_ctl stop -m fast``, directory removed) at the end, failed tests or not."""
    if server_binaries() is None:
        pytest.skip("no PostgreSQL server binaries (initdb, pg_ctl) on this machine")
    server = start_server()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(params=BACKENDS)
def library_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """Where a new, empty library goes: an SQLite file, or a fresh schema on the server."""
    if request.param == "sqlite":
        return str(tmp_path / "lib.sqlite3")
    server: PgServer = request.getfixturevalue("pg_server")
    return server.new_schema()


@pytest.fixture
def store(library_url: str) -> Iterator[Library]:
    """A new library on each backend (the library's contract tests use it)."""
    with open_library(library_url, timeout=1.0) as library:
        yield library
