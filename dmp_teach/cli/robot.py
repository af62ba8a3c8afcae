"""`dmp-teach robot ...` and `dmp-teach execute`: a robot's state, and one stored DMP run on it.

* ``dmp-teach robot check --robot franka --host HOST [--model fr3|panda] [--json]`` — connects,
  reads the state and prints the joints, their positions, the limits, the control rate (and the
  measured state rate) and whether the arm is in guiding mode. JSON:
  ``{"connected": true, "robot": ..., "joints": [...], "q": [...], "limits": {...},
  "control_rate_hz": ..., "recording_rate_hz": ..., "guiding": ..., ...}``; a failed connection
  prints one line and, with ``--json``, ``{"connected": false, "error": ...}`` (exit 2).
* ``dmp-teach robot recover --robot franka --host HOST`` — the arm's automatic error recovery.
* ``dmp-teach execute DMP_ID [--robot sim|franka] [--host HOST] [--speed F] [--yes]
  [--json OUT] [--db PATH]`` — checks the DMP against the robot's limits at that speed (nothing
  moves on a refusal), moves the arm slowly to the DMP's start (the operator confirms it; ``--yes``
  confirms in advance), runs the rollout once at the speed factor (default 0.25 for a DMP never
  executed before, 1.0 after; Ctrl-C stops the arm smoothly), saves the execution as an
  ``evaluation`` trajectory of the DMP — also a partial one when the motion ends by a fault —
  and prints (or writes, ``--json``) ``trajectory_id``, ``duration_s``,
  ``max_tracking_error_rad`` (measured against the reference at the recording's samples) and
  ``stopped``; a robot that judges the task itself (the simulation) adds ``task``: ``success``,
  ``collision``, ``stuck`` and its ``summary`` ("inserted 30 mm deep"); a real arm adds ``arm``:
  its own figures, and ``settle_s``, how long the arm took to come to rest at the start after
  the move to it.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

from dmp_teach.cli.common import (
    add_db_option,
    add_robot_options,
    check_output,
    completes_dmp_ids,
    print_json,
    robot_from_args,
    write_text,
)
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import DmpTeachError, MotionInterrupted, OutputNotWritable, RobotError
from dmp_teach.robot import (
    Robot,
    SupportsClose,
    SupportsExecutionReport,
    SupportsRecovery,
    SupportsSpeedPolicy,
    SupportsStatusReport,
    SupportsTaskCheck,
)
from dmp_teach.storage import Library
from dmp_teach.workflow.execution import executable_problem, tracking_error

if TYPE_CHECKING:
    from dmp_teach.storage import Library

#: The speed factor of a DMP's first execution on a robot (no evaluation saved for it yet).
FIRST_EXECUTION_SPEED = 0.25


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add ``robot check``, ``robot recover`` and ``execute``."""
    robot = sub.add_parser("robot", help="a robot's state and error recovery")
    robot_sub = robot.add_subparsers(dest="robot_command", metavar="ROBOT_COMMAND")
    robot.set_defaults(func=lambda args: (robot.print_help(), 2)[1])
    check = robot_sub.add_parser(
        "check", help="connect, read the state, print joints, limits, rate and guiding mode"
    )
    add_robot_options(check)
    check.add_argument("--json", action="store_true", help="print JSON instead of text")
    check.set_defaults(func=cmd_check)
    recover = robot_sub.add_parser("recover", help="clear the arm's errors (automatic recovery)")
    add_robot_options(recover)
    recover.set_defaults(func=cmd_recover)

    execute = sub.add_parser("execute", help="run a stored DMP once on a robot and save it")
    completes_dmp_ids(
        execute.add_argument("dmp_id", metavar="DMP_ID", help="id of the DMP in the library")
    )
    add_robot_options(execute, skip=("speed",))
    execute.add_argument(
        "--speed",
        dest="execution_speed",  # not the robot factory's `speed` option (the sim's clock)
        type=_speed,
        default=None,
        help="speed factor 0.1…1 (default: 0.25 the first time this DMP runs, then 1)",
    )
    execute.add_argument(
        "--yes", action="store_true", help="confirm the slow move to the DMP's start in advance"
    )
    execute.add_argument("--json", metavar="OUT", default=None, help="write the result as JSON")
    add_db_option(execute)
    execute.set_defaults(func=cmd_execute)


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.1 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"the speed factor must be in 0.1…1, got {text}")
    return value


def make_robot(args: argparse.Namespace, *, confirm: Callable[[str], bool] | None = None) -> Robot:
    """The robot the options name, from the robot factory.

    A driver that plays references itself at a speed (the Franka) is opened at speed 1: the
    command scales the reference, so every robot gets the same one. ``confirm`` becomes the
    driver's ``confirm_motion`` when it has one.
    """
    from dmp_teach.robots import open_robot, takes_option

    name, options = robot_from_args(args)
    if takes_option(name, "speed") and name != "sim":
        options["speed"] = 1.0
    robot = open_robot(name, **options)
    if isinstance(robot, SupportsSpeedPolicy):
        robot.first_speed = None  # the command applies the first-execution rule itself
        robot.confirm_motion = confirm
    return robot


def _close(robot: Robot) -> None:
    if isinstance(robot, SupportsClose):
        robot.close()


# ---------------------------------------------------------------------- robot check / recover
def cmd_check(args: argparse.Namespace) -> int:
    """``robot check``: connect, read the state, print it."""
    try:
        robot = make_robot(args)
    except DmpTeachError as exc:
        if args.json:
            print_json({"connected": False, "robot": robot_from_args(args)[0], "error": str(exc)})
        raise
    try:
        info = robot_info(robot)
    finally:
        _close(robot)
    if args.json:
        print_json(info)
        return 0
    print(f"{info['robot']} ({info['cell']}): connected")
    for j, name in enumerate(info["joints"]):
        lim = info["limits"]
        print(
            f"  {name:14s} q={info['q'][j]:+.4f} rad  range [{lim['lower'][j]:+.3f}, "
            f"{lim['upper'][j]:+.3f}]  v<={lim['velocity'][j]:.3f} rad/s"
            + (f"  a<={lim['acceleration'][j]:g}" if lim["acceleration"] else "")
            + (f"  j<={lim['jerk'][j]:g}" if lim["jerk"] else "")
        )
    print(
        f"control rate {info['control_rate_hz']:g} Hz, recording rate "
        f"{info['recording_rate_hz']:g} Hz, guiding mode: {'yes' if info['guiding'] else 'no'}"
    )
    if info.get("errors"):
        print("errors: " + ", ".join(info["errors"]))
    return 0


def robot_info(robot: Robot) -> dict[str, Any]:
    """What ``robot check`` reports, as a JSON-ready dict."""
    state = robot.read_state()
    lim = robot.limits
    info: dict[str, Any] = {
        "connected": True,
        "robot": robot.name,
        "cell": robot.cell,
        "joints": list(robot.joint_names),
        "q": np.asarray(state.q).tolist(),
        "dq": np.asarray(state.qd).tolist(),
        "t": float(state.t),
        "limits": {
            "lower": np.asarray(lim.lower).tolist(),
            "upper": np.asarray(lim.upper).tolist(),
            "velocity": np.asarray(lim.velocity).tolist(),
            "acceleration": None
            if lim.acceleration is None
            else np.asarray(lim.acceleration).tolist(),
            "jerk": None if lim.jerk is None else np.asarray(lim.jerk).tolist(),
        },
        "recording_rate_hz": float(robot.control_rate),
        "control_rate_hz": float(robot.control_rate),
        "guiding": False,
    }
    if isinstance(robot, SupportsStatusReport):  # a real arm's own (mode, errors, its 1 kHz)
        info.update(robot.status())
        info["host"] = robot.host
    return info


def cmd_recover(args: argparse.Namespace) -> int:
    """``robot recover``: the arm's automatic error recovery."""
    robot = make_robot(args)
    try:
        if not isinstance(robot, SupportsRecovery):
            print(f"{robot.name} has no error recovery; nothing to do")
            return 0
        if not robot.recover():
            raise RobotError("the error recovery did not clear the arm's errors (see Desk)")
        print(f"{robot.name}: errors cleared")
        return 0
    finally:
        _close(robot)


# ---------------------------------------------------------------------- execute
def cmd_execute(args: argparse.Namespace) -> int:
    """``execute``: run one stored DMP on the robot, save the execution, report it."""
    from dmp_teach.storage import open_library
    from dmp_teach.workflow.execution import plan_on, start_joints
    from dmp_teach.workflow.poses import pose_kinematics

    out = check_output(args.json, what="JSON output") if args.json else None
    library = open_library(args.db, create=False)  # running a stored DMP makes no library
    try:
        record = library.get_dmp(_dmp_id(args.dmp_id))
        dmp = record.to_dmp()
        first = not library.list_trajectories(dmp_id=record.id, kind="evaluation")
        speed = args.execution_speed
        if speed is None:
            speed = FIRST_EXECUTION_SPEED if first else 1.0
        robot = make_robot(args, confirm=None if args.yes else _ask)
        try:
            kinematics = pose_kinematics(robot)
            problem = executable_problem(
                record.id,
                dmp.formulation,
                dmp.joint_names,
                robot.joint_names,
                pose_kinematics=kinematics is not None,
            )
            if problem is not None:
                raise RobotError(problem, param="dmp_id")
            own = plan_on(robot, dmp, speed=speed, kinematics=kinematics)  # before any motion
            robot.reset(start_joints(dmp, own))
            start = robot.read_state()
            reference = plan_on(robot, dmp, start=start, speed=speed, kinematics=kinematics)
            result = _run(robot, reference, library, record.id, speed)
        finally:
            _close(robot)
    finally:
        library.close()
    if out is not None:
        try:
            write_text(out, json.dumps(result, indent=2) + "\n")
        except OutputNotWritable as exc:  # the arm moved: its recording stays saved
            raise OutputNotWritable(
                f"{exc}; the execution is saved as trajectory {result['trajectory_id']}"
            ) from None
    else:
        print_json(result)
    return 130 if result.get("stopped") else 0  # Ctrl-C stopped it: saved, but not done


def _dmp_id(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise RobotError(f"DMP_ID must be a number, got {text!r}", param="dmp_id") from None


def _ask(question: str) -> bool:
    """Ask the operator on the terminal; a non-interactive stdin cannot confirm."""
    if not sys.stdin or not sys.stdin.isatty():
        raise RobotError(
            f"cannot ask the operator to confirm ({question}) without a terminal; confirm in "
            "advance with --yes"
        )
    answer = input(f"{question}: go ahead? [y/N] ").strip().lower()
    return answer in ("y", "yes")


@contextmanager
def _stop_on_interrupt() -> Iterator[threading.Event]:
    """An event set by Ctrl-C (SIGINT) while the motion runs: the robot stops smoothly."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


def _run(
    robot: Robot, reference: Trajectory, library: Library, dmp_id: int, speed: float
) -> dict[str, Any]:
    """Execute, save the (possibly partial) recording, and return the JSON result."""
    with _stop_on_interrupt() as stop:
        try:
            executed = robot.execute(reference, stop=stop)
        except MotionInterrupted as exc:
            if isinstance(exc.recording, Trajectory) and exc.recording.n_samples >= 2:
                saved = library.add_trajectory(
                    exc.recording.with_kind("evaluation"),
                    dmp_id=dmp_id,
                    source=f"execute on {robot.name}",
                    note=f"partial: {exc}",
                )
                raise RobotError(f"{exc} (saved as trajectory {saved.id})") from None
            raise
    saved = library.add_trajectory(
        executed.with_kind("evaluation"),
        dmp_id=dmp_id,
        source=f"execute on {robot.name}",
        note=f"speed {speed:g}" + ("; stopped by the operator" if stop.is_set() else ""),
    )
    result: dict[str, Any] = {
        "trajectory_id": saved.id,
        "dmp_id": dmp_id,
        "robot": robot.name,
        "speed": speed,
        "duration_s": float(executed.t[-1] - executed.t[0]),
        "samples": int(executed.n_samples),
        "max_tracking_error_rad": tracking_error(reference, executed),
        "stopped": bool(stop.is_set()),
    }
    if isinstance(robot, SupportsTaskCheck):  # the robot judges the task: say how it went
        task = robot.task_result()
        result["task"] = {
            "success": bool(task.success),
            "collision": bool(task.collision),
            "stuck": bool(task.stuck),
            "summary": task.summary,
        }
    if isinstance(robot, SupportsExecutionReport):
        result.update(_arm_figures(robot))
    return result


def _arm_figures(robot: SupportsExecutionReport) -> dict[str, Any]:
    """``{"arm": {...}}``: a real arm's own figures of the execution and of the move to the
    start (``settle_s``, also when the execution left no report), or ``{}``."""
    arm: dict[str, Any] = {}
    report = robot.last_execution
    if report is not None:
        arm = {
            "max_tracking_error_rad_1khz": report.max_tracking_error_rad,
            "arm_rate_hz": report.arm_rate_hz,
            "reference_rate_hz": report.reference_rate_hz,
            "reference_max_gap_s": report.reference_max_gap_s,
            "reference_held_s": report.reference_held_s,
            "raw_samples": report.raw_samples,
            "raw_max_gap_s": report.raw_max_gap_s,
            "clock_ratio": report.clock_ratio,
        }
    settling = robot.last_settling
    if settling is not None:  # the move to the start came to rest in this many arm seconds
        arm["settle_s"] = settling.time_s
    return {"arm": arm} if arm else {}
