"""Synthetic pose recordings for the Cartesian DMP tests (and the benchmark's shape)."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from dmp_teach.dmp import Trajectory, fit_cartesian
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from tests.dmp.conftest import min_jerk


def pose_demo(
    duration: float = 10.0,
    rate: float = 250.0,
    noise: float = 0.0,
    rotation_noise: float = 0.0,
    seed: int = 0,
    turn: float = 1.0,
) -> tuple[Trajectory, Trajectory]:
    """A smooth pose motion, rest to rest: 0.25 m along a curve and a turn of about 40° x
    ``turn`` about a moving axis. Returns ``(recording, clean)``: the recording with Gaussian
    noise (``noise`` m on the position, ``rotation_noise`` rad about a random axis) and its
    quaternions' signs as scipy gives them, and the noise-free motion."""
    t = np.arange(round(duration * rate) + 1) / rate
    s = min_jerk(t / duration)
    p = np.column_stack([0.4 + 0.2 * s, 0.1 * np.sin(np.pi * s), 0.3 - 0.1 * s])
    rv = turn * np.column_stack([0.5 * s, 0.3 * np.sin(np.pi * s), -0.4 * s + 0.1 * s * s])
    rot = Rotation.from_rotvec(rv)
    clean = np.column_stack([p, rot.as_quat(scalar_first=True)])
    rng = np.random.default_rng(seed)
    noisy_p = p + rng.normal(0.0, noise, p.shape) if noise else p
    if rotation_noise:
        rot = Rotation.from_rotvec(rng.normal(0.0, rotation_noise, rv.shape)) * rot
    noisy = np.column_stack([noisy_p, rot.as_quat(scalar_first=True)])
    return Trajectory(t, noisy, POSE_NAMES), Trajectory(t, clean, POSE_NAMES)


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q, scalar_first=True)


def pose_pair() -> tuple[Trajectory, Trajectory, float]:
    """The deficient motion (a rollout of a fitted pose DMP) and a corrective recording: back
    along it from its end to sample 2000 with a 2 mm lateral bulge, then a new ending 20 mm
    and 12° away; noisy (0.05 mm, 0.02°) and with the opposite quaternion signs."""
    recording, _ = pose_demo()
    deficient = fit_cartesian(recording, compute_rmse=False).rollout().with_kind("deficient")
    back = np.linspace(2500, 2000, 400).round().astype(int)
    y_back = deficient.y[back].copy()
    y_back[:, 1] += 0.002 * np.sin(np.linspace(0, np.pi, 400))
    s = min_jerk(np.arange(1, 601) / 600.0)
    start = deficient.y[2000]
    p_new = start[:3] + np.outer(s, [0.016, -0.012, 0.0])
    r_new = Rotation.from_rotvec(np.outer(s, [0.0, 0.0, math.radians(12)])) * _rot(start[3:])
    y_c = np.vstack([y_back, np.column_stack([p_new, r_new.as_quat(scalar_first=True)])])
    rng = np.random.default_rng(4)
    noise = Rotation.from_rotvec(rng.normal(0.0, math.radians(0.02), (1000, 3)))
    y_c[:, 3:] = -(noise * _rot(y_c[:, 3:])).as_quat(scalar_first=True)
    y_c[:, :3] += rng.normal(0.0, 5e-5, (1000, 3))
    t_c = 30.0 + np.arange(1000) / 250.0
    corrective = Trajectory(t_c, y_c, POSE_NAMES, "corrective")
    return deficient, corrective, float(t_c[399])
