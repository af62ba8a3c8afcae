"""Checking a reference trajectory against a robot's joint limits before anything moves.

For a reference with positions ``y`` (shape ``(N, n_joints)``) and velocities ``yd`` (same shape;
from the DMP rollout, or central differences of ``y`` when absent) and limits
``lower <= y[k, j] <= upper`` and ``|yd[k, j]| <= velocity[j]``, the check finds the sample and
joint of the *largest* excess and raises :class:`~dmp_teach.errors.LimitViolation` naming the
joint, the time and the amount.  A tolerance ``tol`` (rad, rad/s) absorbs rounding.
"""

from __future__ import annotations

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation
from dmp_teach.robot import JointLimits


def check_limits(reference: Trajectory, limits: JointLimits, *, tol: float = 1e-9) -> None:
    """Raise :class:`LimitViolation` if ``reference`` leaves ``limits``.

    Parameters
    ----------
    reference : Trajectory
        ``t`` shape ``(N,)``, ``y`` shape ``(N, n_joints)``, optional ``yd`` shape
        ``(N, n_joints)``.
    limits : JointLimits
        ``lower``, ``upper`` and ``velocity`` of shape ``(n_joints,)``.
    tol : float
        Allowed excess (rad or rad/s).

    Raises
    ------
    LimitViolation
        With the joint name, the time in the reference and by how much; position violations
        are reported before velocity violations.
    """
    y = reference.y
    lower = np.asarray(limits.lower, float)
    upper = np.asarray(limits.upper, float)
    vmax = np.asarray(limits.velocity, float)
    n = reference.n_dims
    if lower.shape != (n,) or upper.shape != (n,) or vmax.shape != (n,):
        raise LimitViolation(
            f"the reference has {n} joints but the robot's limits are for {lower.shape[0]}; "
            "use a DMP taught on this robot"
        )
    names = reference.joint_names
    excess_low = lower[None, :] - y
    excess_high = y - upper[None, :]
    worst_low = float(excess_low.max())
    worst_high = float(excess_high.max())
    if max(worst_low, worst_high) > tol:
        if worst_high >= worst_low:
            k, j = np.unravel_index(int(np.argmax(excess_high)), y.shape)
            side, bound, amount = "upper", float(upper[j]), worst_high
        else:
            k, j = np.unravel_index(int(np.argmax(excess_low)), y.shape)
            side, bound, amount = "lower", float(lower[j]), worst_low
        raise LimitViolation(
            f"joint {names[j]} would pass its {side} position limit ({bound:.3f} rad) by "
            f"{amount:.3f} rad at t={reference.t[k] - reference.t[0]:.2f} s; nothing was moved "
            "(change the goal or start, or teach the motion again)"
        )
    yd = reference.yd
    if yd is None:
        yd = np.gradient(y, reference.t, axis=0) if reference.n_samples > 1 else np.zeros_like(y)
    excess_v = np.abs(yd) - vmax[None, :]
    if float(excess_v.max()) > tol:
        k, j = np.unravel_index(int(np.argmax(excess_v)), y.shape)
        raise LimitViolation(
            f"joint {names[j]} would move at {abs(yd[k, j]):.3f} rad/s, {float(excess_v[k, j]):.3f}"
            f" rad/s over its velocity limit ({vmax[j]:.3f} rad/s), at "
            f"t={reference.t[k] - reference.t[0]:.2f} s; nothing was moved (increase tau to "
            "slow the motion down)"
        )
