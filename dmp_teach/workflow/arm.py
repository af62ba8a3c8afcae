"""What a real arm adds to the teaching session: the confirmed move to a DMP's start, and error
recovery.

A robot that moves in the operator's workspace (:class:`~dmp_teach.robot.SupportsMoveToStart`,
the Franka) moves to the DMP's start before an evaluation only after the operator confirmed
that slow move: :func:`start_move` is what :meth:`TeachingSession.evaluate` would make first
(how far, how long), a front end shows it (:func:`move_advice`) and passes the confirmed move
back (``evaluate(start_move=...)``); without it :meth:`~TeachingSession.evaluate` refuses before
anything moves. A robot whose errors and reflexes are cleared by a command
(:class:`~dmp_teach.robot.SupportsRecovery`) is recovered with :func:`recover_arm`; its
refusals and results are :class:`~dmp_teach.workflow.advice.Advice` like every other text of
the core. The simulation has neither capability: its evaluation moves to the start at once,
as before.

The command words: ``recover_arm`` is a session command, not a transition of the machine (the
session stays in its state; from ``error`` the operator then aborts or resets); it is named
as a placeholder, ``{recover_arm}``, like the triggers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dmp_teach.errors import DmpTeachError, RobotError
from dmp_teach.robot import PoseMove, SupportsMoveToStart, SupportsRecovery
from dmp_teach.workflow import events as ev
from dmp_teach.workflow import machine as m
from dmp_teach.workflow.advice import RECOVER_ARM, Advice
from dmp_teach.workflow.execution import plan_on, start_joints
from dmp_teach.workflow.poses import is_pose_formulation, pose_kinematics

if TYPE_CHECKING:
    from dmp_teach.workflow.session import TeachingSession

__all__ = [
    "RECOVER_ARM",
    "Recovery",
    "confirmed_move",
    "move_advice",
    "move_to_start",
    "recover_arm",
    "reset_robot",
    "start_move",
]


def start_move(session: TeachingSession) -> PoseMove | None:
    """The slow move to the current DMP's start that ``evaluate`` would make first, for the
    operator to confirm; ``None`` when the robot does not ask (the simulation), the session
    rolls out from the measured joints (``start_from_dmp_y0=False``), no DMP is current, or
    the arm is at the start already. Raises :class:`~dmp_teach.errors.RobotError` when the
    start is outside the arm's range."""
    robot = session.robot
    dmp = session.dmp
    if not isinstance(robot, SupportsMoveToStart) or dmp is None:
        return None
    if not session.options.start_from_dmp_y0:
        return None
    return robot.plan_move(_start_target(session))


#: How far (rad) a confirmed move to a pose DMP's start may be from the one planned again at
#: the evaluation: its joints are the inverse kinematics of ``y0`` from the measured posture,
#: which a resting arm's measurement noise moves by far less.
POSE_START_TOL = 1e-3


def _start_target(session: TeachingSession) -> np.ndarray:
    """The joints to move to before an evaluation from ``y0``: ``y0`` itself for a joint DMP;
    for a pose DMP (Cartesian) the inverse kinematics of its start pose from the measured
    posture (``start_joints`` of the reference ``plan_on`` makes, limits checked), never the
    pose's numbers taken for joints."""
    dmp = session.dmp
    assert dmp is not None
    if not is_pose_formulation(dmp.formulation):
        return np.asarray(dmp.y0, float)
    kinematics = pose_kinematics(session.robot)
    reference = plan_on(session.robot, dmp, kinematics=kinematics)
    return start_joints(dmp, reference)


def _how_far(move: PoseMove) -> str:
    return f"at most {move.distance_rad:.2f} rad ({move.joint}), about {move.duration_s:.1f} s"


def move_advice(move: PoseMove) -> Advice:
    """What the operator confirms: how far and how long the slow move to the start is."""
    return Advice(
        f"Before the evaluation the arm moves slowly to the DMP's start: {_how_far(move)}. "
        "Keep the workspace clear and the stop at hand.",
        (),
    )


def confirmed_move(session: TeachingSession, confirmed: PoseMove | None) -> PoseMove | None:
    """The move ``evaluate`` makes, checked against the operator's confirmation.

    Raises :class:`~dmp_teach.errors.RobotError` (nothing moved) when a move is needed and was
    not confirmed, or was confirmed for another start.
    """
    needed = start_move(session)
    if needed is None:
        return None
    if confirmed is None:
        raise RobotError(
            f"the arm must first move slowly to the DMP's start ({_how_far(needed)}) and the "
            "operator has not confirmed that move; nothing was moved"
        )
    assert session.dmp is not None
    tol = POSE_START_TOL if is_pose_formulation(session.dmp.formulation) else 1e-9
    if not np.allclose(confirmed.target, needed.target, atol=tol):
        raise RobotError(
            "the confirmed move was to another start than the current DMP's; confirm the "
            "move again; nothing was moved"
        )
    return confirmed


def move_to_start(session: TeachingSession, move: PoseMove | None, q_start: np.ndarray) -> None:
    """Before an evaluation: the confirmed ``move``, or (a robot that does not ask, the
    simulation) ``robot.reset(q_start)`` when the session starts from the DMP's ``y0``."""
    robot = session.robot
    if move is not None and isinstance(robot, SupportsMoveToStart):
        robot.move_to(move)
    elif session.options.start_from_dmp_y0:
        robot.reset(q_start)


def reset_robot(session: TeachingSession) -> str:
    """The robot's part of starting over, in words: the simulation moves home; a robot that
    asks before moving (a real arm) holds where it is — the next evaluation moves it to its
    DMP's start once the operator confirmed that."""
    robot = session.robot
    if isinstance(robot, SupportsMoveToStart):
        return "the arm holds its position"
    try:
        robot.reset()
    except DmpTeachError as exc:  # start over anyway: the session must not stay stuck
        session.post_event(ev.LogLine(f"the robot did not move home: {exc}", "warning"))
        return "the robot did not move home"
    return "robot at home"


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_arm` did.

    Attributes
    ----------
    done : bool
        The recovery ran and the arm's errors were cleared.
    advice : Advice
        The result or the refusal, in the core's words.
    """

    done: bool
    advice: Advice


def arm_fault(session: TeachingSession) -> str | None:
    """What the arm reports that needs recovery (``SupportsRecovery.arm_fault``), or ``None``."""
    robot = session.robot
    return robot.arm_fault() if isinstance(robot, SupportsRecovery) else None


def recover_arm(session: TeachingSession) -> Recovery:
    """Run the arm's error recovery when it reports a fault; else say why not."""
    robot = session.robot
    if not isinstance(robot, SupportsRecovery):
        return Recovery(False, Advice(f"{robot.name} has no error recovery; nothing to do", ()))
    if session.state in m.TRANSIENT_STATES | m.LEAD_THROUGH_STATES:
        return Recovery(
            False, Advice.of(f"cannot recover the arm while '{session.state}': wait or {{abort}}")
        )
    fault = robot.arm_fault()
    if fault is None:
        return Recovery(False, Advice("the arm reports no error; nothing to recover", ()))
    try:
        cleared = robot.recover()
    except DmpTeachError as exc:
        session.post_event(ev.LogLine(f"the arm was not recovered: {exc}", "error"))
        return Recovery(False, Advice(f"the arm was not recovered: {exc}", ()))
    if not cleared:
        session.post_event(
            ev.LogLine(f"the error recovery did not clear the arm's errors ({fault})", "warning")
        )
        return Recovery(
            False, Advice(f"the error recovery did not clear the arm's errors ({fault})", ())
        )
    then = " To go on: {abort}." if session.state == m.ERROR else ""
    session.post_event(ev.LogLine(f"arm recovered: {fault} cleared", "info"))
    return Recovery(True, Advice.of(f"the arm's errors are cleared ({fault}).{then}"))
