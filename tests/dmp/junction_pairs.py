"""Deficient/corrective pairs like the ones issue 10 measured the junction on."""

from __future__ import annotations

import numpy as np

from dmp_teach.dmp import DMP, Trajectory
from tests.dmp.conftest import min_jerk
from tests.dmp.test_goal_scaling import via_point_demo

RATE = 250.0


def pair(
    seed: int, back: float = 0.3, pause: float = 0.5
) -> tuple[Trajectory, Trajectory, float, int]:
    """7 joints at 250 Hz: the deficient motion is a DMP rollout (of a via-point
    demonstration); the corrective one goes back along its last ``back`` of the samples at the
    same speed, pauses ``pause`` s and demonstrates a 2 s minimum-jerk new ending. Returns
    ``(deficient, corrective, mark_time, k_back)`` with the mark at the start of the pause."""
    dmp = DMP.fit_trajectory(via_point_demo(seed))
    d = dmp.rollout(dt=1.0 / RATE)
    k_back = round((1.0 - back) * (d.n_samples - 1))
    y_back = d.y[::-1][: d.n_samples - k_back]
    y_pause = np.repeat(d.y[k_back][None], round(pause * RATE), axis=0)
    goal = d.y[-1] + np.random.default_rng(seed).normal(0.0, 0.15, d.n_dims)
    s = np.arange(1, round(2 * RATE) + 1) / (2 * RATE)
    y_new = d.y[k_back] + (goal - d.y[k_back]) * min_jerk(s)[:, None]
    y_c = np.vstack([y_back, y_pause, y_new])
    t_c = 20.0 + np.arange(y_c.shape[0]) / RATE
    deficient = Trajectory(d.t, d.y, d.joint_names, "deficient")
    corrective = Trajectory(t_c, y_c, d.joint_names, "corrective")
    return deficient, corrective, float(t_c[y_back.shape[0]]), k_back
