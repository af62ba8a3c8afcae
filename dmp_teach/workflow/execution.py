"""The evaluate / execute step, one path for the session and ``dmp-teach execute``.

:func:`plan_reference` is the reference a robot is given for a DMP: the rollout at the robot's
control rate, from the DMP's ``y0`` or from the measured start (``rollout(start=q)``: the DMP
keeps its ``y0`` and removes the offset at its own rate), played at a speed factor, and checked
against the robot's limits before anything moves (:mod:`dmp_teach.workflow.limits`).
:func:`tracking_error` measures an execution against it.

A DMP whose rollout is tool poses (``reference == "pose"``, the Cartesian DMP) is executed
through the robot's inverse kinematics (:class:`~dmp_teach.robot.PoseKinematics`): the pose
rollout (from the DMP's ``y0``, or from the tool pose of the measured joints) becomes a joint
reference (N, n_joints) by ``joint_reference(poses, q_s)`` from the measured joints ``q_s``, and
*that* joint reference is played at the speed factor and checked against the same joint position,
velocity, acceleration and jerk limits as a joint DMP's, before anything moves. A pose that
cannot be reached is refused by the inverse kinematics naming it
(:class:`~dmp_teach.errors.UnreachablePose`). The robot is moved to a pose DMP's start with
:func:`start_joints` (the joint reference's first sample) instead of ``y0``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp.formulations import REFERENCE_TYPES, Primitive, get_formulation
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import RobotError
from dmp_teach.robot import (
    CartesianLimits,
    JointLimits,
    JointState,
    PoseKinematics,
    Robot,
    SupportsCartesianLimits,
)
from dmp_teach.workflow.limits import (
    check_cartesian_limits,
    check_limits,
    check_limits_away_from_start,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "at_speed",
    "executable_problem",
    "plan_on",
    "plan_reference",
    "start_joints",
    "tracking_error",
]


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
    kinematics: PoseKinematics | None = None,
    posture: ArrayLike | None = None,
    cartesian_limits: CartesianLimits | None = None,
) -> Trajectory:
    """The checked joint reference (kind ``"rollout"``) for ``dmp`` on a robot.

    Parameters
    ----------
    dmp : Primitive
    control_rate : float
        The robot's reference rate (Hz): the rollout's sample period is its inverse.
    limits : JointLimits
        Checked before anything moves.
    start : JointState, optional
        The measured state the motion starts from: the rollout starts there
        (``rollout(start=start.q)``; a pose DMP: from the tool pose at ``start.q``); the DMP's
        own rollout is checked first, then this one, which must begin at ``start`` (a start too
        far away is refused naming the offset). ``None``: from the DMP's ``y0``.
    speed : float
        Speed factor (``at_speed``).
    kinematics : PoseKinematics, optional
        The robot's tool-pose kinematics: needed by a DMP whose rollout is poses.
    posture : array-like, shape (n_joints,), optional
        A pose DMP without ``start``: the joints the inverse kinematics starts from and pulls
        the redundancy towards (the arm's measured joints); with ``start``: ``start.q``.
    cartesian_limits : CartesianLimits, optional
        A pose DMP: its rollout (at ``speed``) is checked against them before the inverse
        kinematics (:func:`~dmp_teach.workflow.limits.check_cartesian_limits`).

    Raises
    ------
    LimitViolation
        The (joint) reference leaves ``limits`` (nothing moved).
    UnreachablePose
        A pose of a pose DMP's rollout cannot be reached (nothing moved).
    RobotError
        The formulation's rollout is no reference a robot executes, or a pose rollout on a
        robot without pose kinematics (nothing moved).
    """
    kind = get_formulation(dmp.formulation).reference
    if kind not in REFERENCE_TYPES or (kind == "pose" and kinematics is None):
        how = (
            "" if kind not in REFERENCE_TYPES else " (pose references need its inverse kinematics)"
        )
        raise RobotError(
            f"DMP formulation {dmp.formulation!r} rolls out {kind!r} references; this robot "
            f"cannot execute them{how}; nothing moved",
            param="formulation",
        )
    dt = 1.0 / float(control_rate)
    if kind == "pose":
        assert kinematics is not None
        q_s = np.asarray(start.q if start is not None else posture, float)
        if start is None and posture is None:
            raise RobotError("a pose DMP needs the arm's joints to start its inverse kinematics")
        pose_start = None if start is None else kinematics.pose_of(np.asarray(start.q, float))
        rollout = dmp.rollout(dt=dt, start=pose_start)
        if cartesian_limits is not None:
            check_cartesian_limits(at_speed(rollout, speed), cartesian_limits)
        reference = kinematics.joint_reference(rollout.with_kind("rollout"), q_s)
        own = kinematics.joint_reference(dmp.rollout(dt=dt), q_s) if start is not None else None
    else:
        q_start = np.asarray(dmp.y0 if start is None else start.q, float)
        reference = dmp.rollout(dt=dt, start=q_start).with_kind("rollout")
        own = dmp.rollout(dt=dt) if start is not None else None
    reference = at_speed(reference, speed)
    if start is None:
        check_limits(reference, limits)
    else:
        assert own is not None
        check_limits_away_from_start(reference, at_speed(own, speed), limits, start)
    return reference


def plan_on(
    robot: Robot,
    dmp: Primitive,
    *,
    start: JointState | None = None,
    speed: float = 1.0,
    kinematics: PoseKinematics | None = None,
) -> Trajectory:
    """:func:`plan_reference` on ``robot``: its control rate, limits (its Cartesian limits too,
    :class:`~dmp_teach.robot.SupportsCartesianLimits`), ``kinematics`` (its
    pose kinematics, for a pose DMP) and, for a pose DMP without ``start``, the posture of its
    joints now (``robot.read_state()``, read only then)."""
    posture = None
    if (
        start is None
        and kinematics is not None
        and get_formulation(dmp.formulation).reference == "pose"
    ):
        posture = np.asarray(robot.read_state().q, float)
    return plan_reference(
        dmp,
        robot.control_rate,
        robot.limits,
        start=start,
        speed=speed,
        kinematics=kinematics,
        posture=posture,
        cartesian_limits=(
            robot.cartesian_limits if isinstance(robot, SupportsCartesianLimits) else None
        ),
    )


def start_joints(dmp: Primitive, reference: Trajectory) -> FloatArray:
    """The joints (n,) to move the arm to before ``reference`` (planned from the DMP's ``y0``):
    ``y0`` for a joint DMP, the reference's first sample for a pose DMP (its start pose's
    inverse kinematics)."""
    if get_formulation(dmp.formulation).reference == "pose":
        return np.array(reference.y[0], dtype=float)
    return np.asarray(dmp.y0, float)


def executable_problem(
    dmp_id: int,
    formulation: str,
    joint_names: Sequence[str],
    robot_joint_names: Sequence[str],
    *,
    pose_kinematics: bool = False,
) -> str | None:
    """Why DMP ``dmp_id`` cannot run on a robot with ``robot_joint_names``, in one line (the
    same words for every front end), or ``None``.

    A formulation whose rollout is no reference a robot executes first; a pose rollout (a
    Cartesian DMP) on a robot without inverse kinematics (``pose_kinematics`` false: no
    :class:`~dmp_teach.robot.SupportsPoseKinematics`); then a joint DMP whose joints are not
    the robot's (a pose DMP's coordinates are the tool's, on any arm with pose kinematics).
    """
    kind = get_formulation(formulation).reference
    if kind not in REFERENCE_TYPES:
        return (
            f"DMP {dmp_id} rolls out {kind} references ({formulation}); a robot executes "
            f"{', '.join(REFERENCE_TYPES)} references only: pick a joint DMP; nothing moved"
        )
    if kind == "pose":
        if pose_kinematics:
            return None
        return (
            f"DMP {dmp_id} rolls out pose references ({formulation}); this robot has no "
            f"inverse kinematics to turn them into joint positions: pick a joint DMP; "
            f"nothing moved"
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
