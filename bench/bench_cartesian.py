"""Cartesian DMP (position + unit quaternion) vs movement_primitives' ``CartesianDMP`` (PyPI).

One synthetic pose recording for both libraries: 10 s at 250 Hz (2501 samples), rest to rest,
0.25 m along a curve and a turn of about 37° about a moving axis, plus Gaussian noise of
0.1 mm on the position and 0.03° (5e-4 rad) about a random axis on the orientation; the
quaternions are sign-continuous (both libraries get the same array). Both fit with the same
number of weights per dimension (ours: our default, 10 bases per second = 100; the peer's
``n_weights_per_dim`` = 100), and the accuracy is against the **noise-free** motion: position
RMSE (m) and the RMS geodesic angle (rad) between the rollout's and the clean orientation.

Ours: ``fit_cartesian(traj)`` (its defaults; a second row adds reading the reproduction error
in ``fit_info``, one rollout, computed on first read), ``rollout(dt=0.004)``,
``CartesianStepper.step``. The peer: ``CartesianDMP(execution_time=10, dt=0.004,
n_weights_per_dim=100)`` (its other defaults: ``int_dt=0.001`` Euler sub-steps for the
quaternion, the Cython step functions), ``imitate(T, Y)``, ``configure(start_y=Y[0],
goal_y=Y[-1])`` + ``open_loop()``, ``step``. Times are the best of several rounds, every round
calling ours and the peer's in turn (:func:`common.best_times`). Two rows for information fit
both to the noise-free recording: the peer differentiates its recording by finite differences
(``numpy.gradient``) without smoothing, which is most of its error on the noisy one.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from common import Row, best_times

from dmp_teach.dmp import Trajectory, fit_cartesian
from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.profiles import min_jerk

N_WEIGHTS = 100


def pose_recording() -> tuple[Trajectory, np.ndarray]:
    """The noisy recording (2501, 7) and the noise-free poses (2501, 7)."""
    t = np.arange(2501) / 250.0
    s = min_jerk(t / 10.0)
    p = np.column_stack([0.4 + 0.2 * s, 0.1 * np.sin(np.pi * s), 0.3 - 0.1 * s])
    rv = np.column_stack([0.5 * s, 0.3 * np.sin(np.pi * s), -0.4 * s + 0.1 * s * s])
    rot = Rotation.from_rotvec(rv)
    clean = np.column_stack([p, quat.make_continuous(rot.as_quat(scalar_first=True))])
    rng = np.random.default_rng(0)
    noisy_rot = Rotation.from_rotvec(rng.normal(0.0, 5e-4, rv.shape)) * rot
    noisy = np.column_stack(
        [
            p + rng.normal(0.0, 1e-4, p.shape),
            quat.make_continuous(noisy_rot.as_quat(scalar_first=True)),
        ]
    )
    return Trajectory(t, noisy, POSE_NAMES), clean


def errors(y: np.ndarray, clean: np.ndarray) -> tuple[float, float]:
    """Position RMSE (m) and RMS geodesic angle (rad) of poses ``y`` against ``clean``."""
    n = clean.shape[0]
    dp = y[:n, :3] - clean[:, :3]
    theta = quat.angle(y[:n, 3:], clean[:, 3:])
    return float(np.sqrt(np.mean(np.sum(dp * dp, axis=1)))), float(np.sqrt(np.mean(theta**2)))


def run(quick: bool) -> list[Row]:
    """The benchmark rows (see the module docstring)."""
    from movement_primitives.dmp import CartesianDMP as PeerDMP

    repeat = 3 if quick else 15
    traj, clean = pose_recording()
    t, y = traj.t, traj.y
    peer = PeerDMP(execution_time=10.0, dt=0.004, n_weights_per_dim=N_WEIGHTS)

    def fit_ours() -> object:
        return fit_cartesian(traj)  # what a user calls (the reproduction error is lazy)

    def fit_ours_rmse() -> object:
        return fit_cartesian(traj).fit_info["rmse"]

    t_fit, t_fit_peer, t_fit_rmse = best_times(
        [fit_ours, lambda: peer.imitate(t, y), fit_ours_rmse], repeat
    )
    ours = fit_cartesian(traj, compute_rmse=False)
    assert ours.n_basis == N_WEIGHTS, ours.n_basis
    peer.imitate(t, y)
    peer.configure(start_y=y[0], goal_y=y[-1])
    t_roll, t_roll_peer = best_times(
        [lambda: ours.rollout(dt=0.004), peer.open_loop], max(3, repeat // 3)
    )
    pos_ours, rot_ours = errors(ours.rollout(dt=0.004).y, clean)
    pos_peer, rot_peer = errors(np.asarray(peer.open_loop()[1]), clean)

    # for information: both fitted to the noise-free recording (what the fits can represent)
    clean_traj = Trajectory(t, clean, POSE_NAMES)
    peer_clean = PeerDMP(execution_time=10.0, dt=0.004, n_weights_per_dim=N_WEIGHTS)
    peer_clean.imitate(t, clean)
    peer_clean.configure(start_y=clean[0], goal_y=clean[-1])
    ours_clean = fit_cartesian(clean_traj, compute_rmse=False)
    clean_ours = errors(ours_clean.rollout(dt=0.004).y, clean)
    clean_peer = errors(np.asarray(peer_clean.open_loop()[1]), clean)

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

    t_step, t_step_peer = (
        x / n_steps for x in best_times([step_ours, step_peer], max(3, repeat // 3))
    )
    ms, name = 1e3, "movement_primitives CartesianDMP"
    return [
        Row(
            f"cartesian fit (2501 poses, {N_WEIGHTS} weights per dimension for both)",
            "ms",
            t_fit * ms,
            t_fit_peer * ms,
            name,
            t_fit_peer / t_fit,
            ">= 5x faster",
            t_fit_peer / t_fit >= 5.0,
        ),
        Row(
            "cartesian fit + reading its reproduction error in fit_info (one rollout)",
            "ms",
            t_fit_rmse * ms,
            t_fit_peer * ms,
            name,
            t_fit_peer / t_fit_rmse,
        ),
        Row(
            "cartesian rollout (10 s at 250 Hz)",
            "ms",
            t_roll * ms,
            t_roll_peer * ms,
            name,
            t_roll_peer / t_roll,
            ">= 20x faster",
            t_roll_peer / t_roll >= 20.0,
        ),
        Row(
            "cartesian position RMSE vs the noise-free motion",
            "mm",
            pos_ours * 1e3,
            pos_peer * 1e3,
            name,
            None,
            "<= peer",
            pos_ours <= pos_peer,
        ),
        Row(
            "cartesian orientation error (RMS geodesic angle) vs the noise-free motion",
            "deg",
            float(np.degrees(rot_ours)),
            float(np.degrees(rot_peer)),
            name,
            None,
            "<= peer",
            rot_ours <= rot_peer,
        ),
        Row(
            "cartesian position RMSE, both fitted to the noise-free recording",
            "mm",
            clean_ours[0] * 1e3,
            clean_peer[0] * 1e3,
            name,
        ),
        Row(
            "cartesian orientation error, both fitted to the noise-free recording",
            "deg",
            float(np.degrees(clean_ours[1])),
            float(np.degrees(clean_peer[1])),
            name,
        ),
        Row(
            "cartesian online step (one 250 Hz tick)",
            "us",
            t_step * 1e6,
            t_step_peer * 1e6,
            name,
            t_step_peer / t_step,
            "< 4000 us (250 Hz)",
            t_step < 4e-3,
        ),
    ]
