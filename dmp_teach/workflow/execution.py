"""The evaluate / execute step, one path for the session and ``dmp-teach execute``.

:func:`plan_reference` is the reference a robot is given for a DMP: the rollout at the robot's
control rate, from the DMP's ``y0`` or from the measured start (``rollout(start=q)``: the DMP
keeps its ``y0`` and removes the offset at its own rate), played at a speed factor, and checked
against the robot's limits before anything moves (:mod:`dmp_teach.workflow.limits`).
:func:`tracking_error` measures an execution against it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dmp_teach.dmp.formulations import REFERENCE_TYPES, Primitive, get_formulation
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import RobotError
from dmp_teach.robot import JointLimits, JointState
from dmp_teach.workflow.limits import check_limits, check_limits_away_from_start

__all__ = ["at_speed", "plan_reference", "tracking_error"]


def at_speed(reference: Trajectory, speed: float) -> Trajectory:
    """``reference`` played at ``speed``: times / speed, velocities × speed, accelerations
    × speed² (shapes unchanged, ``(N, n_dims)``)."""
    if speed == 1.0:
        return reference
    yd = None if reference.yd is None else reference.yd * speed
    ydd = None if reference.ydd is None else reference.ydd * speed**2
    return Trajectory(
        reference.t[0] + (reference.t - reference.t[0]) / speed,
        reference.y,
        reference.joint_names,
        reference.kind,
        yd,
        ydd,
    )


def plan_reference(
    dmp: Primitive,
    control_rate: float,
    limits: JointLimits,
    *,
    start: JointState | None = None,
    speed: float = 1.0,
) -> Trajectory:
    """The checked reference (kind ``"rollout"``) for ``dmp`` on a robot.

    Parameters
    ----------
    dmp : Primitive
    control_rate : float
        The robot's reference rate (Hz): the rollout's sample period is its inverse.
    limits : JointLimits
        Checked before anything moves.
    start : JointState, optional
        The measured state the motion starts from: the rollout starts there
        (``rollout(start=start.q)``); the DMP's own rollout is checked first, then this one,
        which must begin at ``start`` (a start too far away is refused naming the offset).
        ``None``: from the DMP's ``y0``.
    speed : float
        Speed factor (``at_speed``).

    Raises
    ------
    LimitViolation
        The reference leaves ``limits`` (nothing moved).
    RobotError
        The formulation's rollout is not a joint reference (nothing moved).
    """
    kind = get_formulation(dmp.formulation).reference
    if kind not in REFERENCE_TYPES:
        raise RobotError(
            f"DMP formulation {dmp.formulation!r} rolls out {kind!r} references; a robot "
            f"executes {', '.join(REFERENCE_TYPES)} references only; nothing moved",
            param="formulation",
        )
    dt = 1.0 / float(control_rate)
    q_start = np.asarray(dmp.y0 if start is None else start.q, float)
    reference = at_speed(dmp.rollout(dt=dt, start=q_start).with_kind("rollout"), speed)
    if start is None:
        check_limits(reference, limits)
    else:
        own = at_speed(dmp.rollout(dt=dt), speed)
        check_limits_away_from_start(reference, own, limits, start)
    return reference


def executable_problem(
    dmp_id: int, formulation: str, joint_names: Sequence[str], robot_joint_names: Sequence[str]
) -> str | None:
    """Why DMP ``dmp_id`` cannot run on a robot with ``robot_joint_names``, in one line (the
    same words for every front end), or ``None``: a formulation whose rollout is no joint
    reference first (a Cartesian DMP: its coordinates are no joints either), then joints that
    are not the robot's."""
    kind = get_formulation(formulation).reference
    if kind not in REFERENCE_TYPES:
        return (
            f"DMP {dmp_id} rolls out {kind} references ({formulation}); a robot executes "
            f"{', '.join(REFERENCE_TYPES)} references only (no inverse kinematics here yet): "
            f"pick a joint DMP; nothing moved"
        )
    if tuple(joint_names) != tuple(robot_joint_names):
        return (
            f"DMP {dmp_id} is for joints {list(joint_names)}, not this robot's "
            f"{list(robot_joint_names)}; pick a DMP taught on this robot"
        )
    return None


def tracking_error(reference: Trajectory, executed: Trajectory) -> float:
    """Largest ``|executed - reference|`` (rad) at the executed samples within the reference.

    Both start at their first sample (the robot's recording starts with the motion); the
    reference is linearly interpolated at the executed times.
    """
    t_ref = reference.t - reference.t[0]
    t_exe = executed.t - executed.t[0]
    inside = t_exe <= t_ref[-1] + 1e-9
    if not np.any(inside):
        return float("nan")
    errors = [
        np.abs(executed.y[inside, j] - np.interp(t_exe[inside], t_ref, reference.y[:, j]))
        for j in range(reference.n_dims)
    ]
    return float(np.max(errors))
