"""Recordings as tool poses, for the formulations whose coordinates are poses.

A lead-through records joints (N, n_joints). A formulation whose ``reference`` is ``"pose"``
(the Cartesian DMP) is fitted to, and corrected with, the tool poses of those joints (N, 7:
``x, y, z, qw, qx, qy, qz``), computed by the robot's forward kinematics
(:meth:`dmp_teach.robot.PoseKinematics.poses`, same times, sample for sample, so a separation
mark's time and sample stay where the operator put them). The joint recordings are what the
library keeps; the poses are derived from them whenever a step needs them.
"""

from __future__ import annotations

from collections.abc import Callable

from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.formulations import get_formulation, resolve_formulation
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import RobotError
from dmp_teach.robot import PoseKinematics, Robot, SupportsPoseKinematics

__all__ = ["coordinates_for", "is_pose_formulation", "pose_kinematics", "recording_for"]


def is_pose_formulation(formulation: str | None) -> bool:
    """Whether ``formulation`` (an id or alias; ``None``: the default) rolls out poses."""
    if formulation is None:
        return False
    return get_formulation(resolve_formulation(formulation)).reference == "pose"


def pose_kinematics(robot: Robot) -> PoseKinematics | None:
    """A new pose kinematics object of ``robot`` (its own scratch state), or ``None``."""
    return robot.pose_kinematics() if isinstance(robot, SupportsPoseKinematics) else None


def recording_for(
    formulation: str | None, recording: Trajectory, kinematics: PoseKinematics | None
) -> Trajectory:
    """``recording`` (N, n_joints) as ``formulation`` fits it: its tool poses (N, 7) for a pose
    formulation, else (or when it is poses already) itself unchanged.

    Raises
    ------
    RobotError
        A pose formulation on a robot without pose kinematics (one line; nothing is fitted).
    """
    if not is_pose_formulation(formulation) or tuple(recording.joint_names) == POSE_NAMES:
        return recording
    if kinematics is None:
        raise _no_kinematics(formulation)
    return kinematics.poses(recording)


def _no_kinematics(formulation: str | None) -> RobotError:
    return RobotError(
        f"the {formulation} formulation fits tool poses, and this robot has no forward "
        "kinematics to compute them from its joints; use --formulation joint",
        param="formulation",
    )


def coordinates_for(
    formulation: str | None, robot: Robot
) -> Callable[[Trajectory], Trajectory] | None:
    """What ``formulation`` fits of a recording of ``robot``'s joints: ``None`` (the recording
    as it is) for a joint formulation, else :func:`recording_for` with the robot's pose
    kinematics (refused in one line, before any fit, on a robot without them)."""
    if not is_pose_formulation(formulation):
        return None
    kinematics = pose_kinematics(robot)
    if kinematics is None:
        raise _no_kinematics(formulation)
    return lambda recording: recording_for(formulation, recording, kinematics)
