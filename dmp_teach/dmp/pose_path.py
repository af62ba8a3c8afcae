"""Joints along a path of tool poses: the sample loop that every pose kinematics shares (the
simulator's MuJoCo model, :mod:`dmp_teach.sim.poses`; libfranka's model,
:mod:`dmp_teach.robots.franka.poses`), each with its own inverse-kinematics solver.

Sample ``k``'s pose ``x_k = (p, q)`` (quaternion normalised) is solved from the guess
``clip(2 q_{k-1} - q_{k-2})`` (the path's own pace; ``q_{-1} = q_{-2} = clip(q_start)``), with
``q_start`` as the posture a solver pulls its null space to. A pose is **reached** when the
solver's residual is at most :data:`POSITION_TOL` (m) in position and :data:`ANGLE_TOL` (rad) in
orientation; the first one that is not raises :class:`~dmp_teach.errors.UnreachablePose` naming
its time, position (mm), orientation and residual, before anything moves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory, UnreachablePose

FloatArray = NDArray[np.float64]

__all__ = ["ANGLE_TOL", "POSITION_TOL", "PoseSolver", "joints_along"]

POSITION_TOL = 1e-6
"""Largest position residual (m) of a reached pose: 1 µm."""
ANGLE_TOL = 1e-6
"""Largest orientation residual (rad) of a reached pose: 5.7e-5 degrees."""

PoseSolver = Callable[[FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
"""``solve(pose (7,), guess (n,), posture (n,)) -> (q (n,), residual (6,))``: the joints found
from ``guess`` and the residual (position m, rotation vector rad) at those joints."""


def joints_along(
    reference: Trajectory,
    q_start: FloatArray,
    joint_names: Sequence[str],
    limits: tuple[FloatArray, FloatArray],
    solve: PoseSolver,
    arm: str,
) -> Trajectory:
    """Joints ``(N, n)`` whose tool poses are ``reference``'s ``(N, 7)`` poses, from ``q_start``.

    Parameters
    ----------
    reference : Trajectory
        Poses with the columns :data:`~dmp_teach.dmp.cartesian_pose.POSE_NAMES`.
    q_start : array, shape (n,)
        The joints the motion starts from (the first guess and the solver's posture).
    joint_names : sequence of str
        The arm's ``n`` joints, the result's columns.
    limits : (lower, upper), each shape (n,)
        The joint limits the guesses are clipped to (the solver keeps to them too).
    solve : PoseSolver
        The arm's inverse kinematics of one pose.
    arm : str
        How a refusal names what cannot reach the pose (``"inside the joint limits"``).

    Returns
    -------
    Trajectory
        Same times and kind, no velocities.
    """
    if tuple(reference.joint_names) != POSE_NAMES:
        raise InvalidTrajectory(
            f"a Cartesian reference has the columns {','.join(POSE_NAMES)}, "
            f"not {','.join(reference.joint_names)}"
        )
    n = len(joint_names)
    q_s = np.asarray(q_start, dtype=float).reshape(-1)
    if q_s.shape != (n,):
        raise InvalidTrajectory(f"the start needs {n} joint positions, got {q_s.size}")
    lower, upper = limits
    out = np.empty((reference.n_samples, n))
    q = q_previous = np.clip(q_s, lower, upper)
    for k in range(reference.n_samples):
        pose = np.array(reference.y[k], dtype=float)
        pose[3:] /= np.linalg.norm(pose[3:])
        guess = np.clip(2.0 * q - q_previous, lower, upper)
        q_previous = q
        q, e = solve(pose, guess, q_s)
        dp, dr = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if dp > POSITION_TOL or dr > ANGLE_TOL:
            raise UnreachablePose(_unreached(float(reference.t[k]), pose, dp, dr, arm))
        out[k] = q
    return Trajectory(reference.t, out, tuple(joint_names), reference.kind)


def _unreached(t: float, pose: FloatArray, dp: float, dr: float, arm: str) -> str:
    """The one line of an unreached pose."""
    x, y, z = 1e3 * pose[:3]
    qw, qx, qy, qz = pose[3:]
    return (
        f"the tool pose at t = {t:.3f} s (position {x:.1f}, {y:.1f}, {z:.1f} mm; orientation "
        f"qw,qx,qy,qz = {qw:.4f}, {qx:.4f}, {qy:.4f}, {qz:.4f}) cannot be reached {arm}: "
        f"residual {1e3 * dp:.3g} mm, {np.degrees(dr):.3g} deg; nothing moved (move the part "
        "or the goal into the arm's workspace)"
    )
