"""The default basis count grows with the demonstration's duration (DEFAULT_BASES_PER_SECOND)."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp import DMP, Trajectory
from dmp_teach.dmp.fitting import default_n_basis
from dmp_teach.dmp.parameters import DEFAULT_BASES_PER_SECOND, DEFAULT_N_BASIS
from dmp_teach.dmp.profiles import min_jerk
from dmp_teach.dmp.trajectory import RECORDING_LIMITS


def _flat(duration: float, rate: float = 250.0) -> Trajectory:
    t = np.arange(round(duration * rate) + 1) / rate
    return Trajectory(t, np.zeros((t.shape[0], 2)))


@pytest.mark.parametrize(
    ("duration", "expected"), [(1.0, 50), (5.0, 50), (10.0, 100), (14.0, 140), (60.0, 533)]
)
def test_count_per_second_with_floor_and_design_cap(duration: float, expected: int) -> None:
    assert default_n_basis(_flat(duration)) == expected


def test_cap_keeps_the_design_matrix_within_the_recording_bound() -> None:
    traj = _flat(300.0)
    n = default_n_basis(traj)
    assert n < DEFAULT_BASES_PER_SECOND * 300.0
    assert 1.5 * traj.n_samples * n <= RECORDING_LIMITS.max_design_entries
    assert n >= DEFAULT_N_BASIS


def test_fit_uses_the_density_unless_told() -> None:
    traj = _flat(10.0)
    y = np.column_stack([0.3 * min_jerk(traj.t / 10.0), 0.1 * np.sin(traj.t)])
    assert DMP.fit(traj.t, y).n_basis == 100
    assert DMP.fit(traj.t, y, n_basis=50).n_basis == 50


def test_a_fast_feature_of_a_long_motion_is_reproduced() -> None:
    """A 12 s motion with a 0.15 s, 20 mrad drop at 9 s (a peg falling into its hole): the
    default (120 bases) reproduces it within 2.4 mrad; 50 bases were 5.4 mrad off (measured)."""
    t = np.arange(3001) / 250.0
    drop = 0.02 * min_jerk((t - 9.0) / 0.15)
    y = np.column_stack([0.3 * min_jerk(t / 8.0) + drop, 0.2 * np.sin(t / 3.0)])
    errors = {}
    for n_basis in (None, 50):
        dmp = DMP.fit(t, y, n_basis=n_basis)
        errors[dmp.n_basis] = float(np.abs(dmp.rollout(dt=0.004).y[: t.shape[0]] - y).max())
    assert set(errors) == {120, 50}
    assert errors[120] < 2.5e-3
    assert errors[50] > 2 * errors[120]
