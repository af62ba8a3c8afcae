"""Synthetic pose recordings for the Cartesian DMP tests (and the benchmark's shape)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from dmp_teach.dmp import Trajectory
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
