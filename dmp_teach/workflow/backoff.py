"""The robot-led back-off of a correction (issue 27): the session's ``back_off`` and
``release_back_off`` triggers.

In the paper's correction the operator leads the arm *backwards* along the faulty path to where
the motion was still good, marks the separation there and demonstrates the right ending. With a
robot that backs off by itself (:class:`~dmp_teach.robot.SupportsBackOff`) the first part is
the robot's: ``back_off`` (the operator holds the key) moves the arm slowly back along the
*executed* motion, the measured joints of the rejected evaluation (``session.deficient``, not
the DMP's plan); ``back_off(direction=+1)`` forwards along it again. ``release_back_off``
(the key released) stops it with a smooth deceleration and places the separation mark on the
recording sample where the arm came to rest. The lead-through recording runs throughout, so
the back-off is the first part of the corrective recording ``y_c`` and the paper's cut
interpretation (``y_cr`` starts at the mark, ``M = argmin |y_d - y_cr[0]|``) and the same
correction engine apply unchanged; the hand's lead-through of the right ending starts where the
back-off stopped. The mark key still works as before (the last mark wins).
"""

from __future__ import annotations

from dmp_teach.errors import DmpTeachError, RobotError
from dmp_teach.robot import BackOffStatus, SupportsBackOff
from dmp_teach.workflow import events as ev
from dmp_teach.workflow.advice import marked_after
from dmp_teach.workflow.context import StepContext


def can_back_off(ctx: StepContext) -> bool:
    """The robot backs off by itself and there is an executed motion being corrected."""
    session = ctx.session
    deficient = session.deficient
    return (
        isinstance(session.robot, SupportsBackOff)
        and deficient is not None
        and deficient.n_samples >= 2
    )


def progress(status: BackOffStatus) -> str:
    """``"at 3.1 s of the 5.0 s executed motion (62 %)"``: where on the executed path."""
    share = 100.0 * status.t_path / status.duration if status.duration > 0 else 0.0
    return (
        f"at {status.t_path:.1f} s of the {status.duration:.1f} s executed motion ({share:.0f} %)"
    )


def start(ctx: StepContext, direction: int) -> BackOffStatus:
    """The ``back_off`` trigger: start (or go on) moving along the executed motion.

    Raises whatever the robot refuses with (a limit, too far from the path; one line, nothing
    moved, the state unchanged).
    """
    session = ctx.session
    robot = session.robot
    assert isinstance(robot, SupportsBackOff) and session.deficient is not None
    try:
        status = robot.start_back_off(session.deficient, direction=direction)
    except DmpTeachError as exc:
        ctx.log(f"back-off refused: {exc}", "warning")
        raise
    ctx.fire("back_off", direction=direction, s=status.s)
    ctx.emit(ev.BackOffMoved(status))
    way = "back" if direction < 0 else "forward"
    ctx.log(f"backing off {way} along the executed motion from {progress(status)[3:]}")
    return status


def release(ctx: StepContext) -> int:
    """The ``release_back_off`` trigger: decelerate to rest; the mark goes where it stopped.

    Returns the mark's sample in the corrective recording.
    """
    session = ctx.session
    robot = session.robot
    assert isinstance(robot, SupportsBackOff)
    robot.stop_back_off()
    status = robot.wait_back_off()
    sample = status.stop_sample
    if sample < 0:
        raise RobotError("the back-off did not come to rest")
    recording = robot.recording()
    t_mark = float(recording.t[sample]) if recording is not None else float("nan")

    def apply() -> None:
        session.mark_sample = sample
        session.mark_time = t_mark

    ctx.fire("release_back_off", apply, sample=sample, t=t_mark, reason=status.reason)
    ctx.emit(ev.BackOffMoved(status, mark=sample))
    ctx.emit(ev.MarkPlaced(sample, t_mark))
    why = "" if status.reason == "released" else f" ({status.reason})"
    ctx.log(
        f"back-off stopped {progress(status)}{why}; separation marked "
        f"{marked_after(recording, sample)}: lead the right ending from here"
    )
    return sample
