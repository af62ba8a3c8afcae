"""Small pieces of the Franka driver (:mod:`dmp_teach.robots.franka`): importing franky, the
execution report, commands with a timeout, and helpers that turn franky's errors into one
line."""

from __future__ import annotations

import hashlib
import ipaddress
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import RobotError

T = TypeVar("T")


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def _import_franky() -> Any:
    try:
        import franky
    except ImportError:
        raise RobotError(
            "the franka driver needs franky-control: pip install 'dmp-teach[franka]'"
        ) from None
    return franky


@dataclass
class ExecutionReport:
    """Figures of the last :meth:`FrankaRobot.execute` (for ``dmp-teach execute --json``).

    ``duration_s`` is on the arm's clock (the recording runs on the reference's: arm time ×
    ``speed``). ``max_tracking_error_rad`` is the largest ``|q_measured - q_reference|`` over
    the raw 1 kHz samples while the path ran (reference evaluated at each sample's arm time);
    ``arm_rate_hz`` the measured state rate on the arm's clock; ``reference_rate_hz`` the
    reference updates per arm second and ``reference_max_gap_s`` the longest arm time between
    two (the arm's controller holds the last reference meanwhile: a Python thread starved by a
    loaded machine shows up here); ``reference_held_s`` the arm time the plan was held because
    this thread was late by more than ``MAX_REFERENCE_STEP`` (the motion took that much longer;
    the tracking error is against the plan on that held clock); ``clock_ratio`` arm
    seconds per wall second (1 on a real arm; franky-sim runs slower when loaded).
    """

    duration_s: float = 0.0
    speed: float = 1.0
    stopped: bool = False
    max_tracking_error_rad: float = float("nan")
    arm_rate_hz: float = 0.0
    reference_rate_hz: float = 0.0
    reference_max_gap_s: float = 0.0
    reference_held_s: float = 0.0
    raw_samples: int = 0
    raw_max_gap_s: float = 0.0
    clock_ratio: float = 0.0
    recorded_samples: int = 0
    notes: list[str] = field(default_factory=list)


class _Closed:
    """Stands in for the franky connection after :meth:`FrankaRobot.close`."""

    def __getattr__(self, name: str) -> Any:
        raise RobotError("the connection to the Franka was closed; open the robot again")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text.removeprefix("libfranka: ")


def _error_names(errors: Any) -> list[str]:
    """The set flags of a franky ``Errors`` (its ``str`` is a list like ``[joint_reflex]``)."""
    text = str(errors).strip().strip("[]")
    return [part.strip() for part in text.split(",") if part.strip()]


def _status_of(state: Any) -> dict[str, Any]:
    """:meth:`FrankaRobot.status` of a franky ``RobotState``."""
    return {
        "robot_mode": str(state.robot_mode.name),
        "errors": _error_names(state.current_errors),
        "last_motion_errors": _error_names(state.last_motion_errors),
        "joint_contact": [bool(x) for x in np.asarray(state.joint_contact) > 0],
        "joint_collision": [bool(x) for x in np.asarray(state.joint_collision) > 0],
        "guiding": str(state.robot_mode.name) == "Guiding",
    }


def _status_line(info: dict[str, Any], joint_names: tuple[str, ...]) -> str:
    """One line of :meth:`FrankaRobot.status`: ``"Idle; no errors; no contact"``."""
    line = f"{info['robot_mode']}; "
    line += "errors: " + ", ".join(info["errors"]) if info["errors"] else "no errors"
    if info["last_motion_errors"] and not info["errors"]:
        line += "; the last motion ended by " + ", ".join(info["last_motion_errors"])
    contact = [n for n, c in zip(joint_names, info["joint_contact"], strict=True) if c]
    return line + ("; contact at " + ", ".join(contact) if contact else "; no contact")


def _fault(info: dict[str, Any]) -> str | None:
    """Why the arm of :meth:`FrankaRobot.status` needs error recovery, or ``None``."""
    mode, errors = info["robot_mode"], info["errors"]
    if mode == "Reflex":
        named = errors or info["last_motion_errors"]
        return "reflex" + (": " + ", ".join(named) if named else "")
    if mode == "UserStopped":
        return "the user stop is pressed (release it first)"
    if errors:
        return "errors: " + ", ".join(errors)
    return None


def _fingerprint(reference: Trajectory) -> bytes:
    """Identity of a reference for the first-execution rule (times and positions, rounded)."""
    data = np.round(np.column_stack([reference.t - reference.t[0], reference.y]), 6)
    return hashlib.sha256(np.ascontiguousarray(data).tobytes()).digest()


def _timed(call: Callable[[], T], timeout: float, what: str) -> T:
    """Run ``call`` in a helper thread; :class:`RobotError` on its error or after ``timeout`` s
    (a franky call that never returns leaves only that daemon thread behind)."""
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = call()
        except BaseException as exc:  # franky's exceptions are reported as one line
            box["error"] = exc

    worker = threading.Thread(target=run, name="franka-command", daemon=True)
    worker.start()
    worker.join(timeout)
    if worker.is_alive():
        raise RobotError(f"{what}: no answer within {timeout:g} s (is the arm reachable?)")
    if "error" in box:
        raise RobotError(f"{what} failed: {_one_line(box['error'])}")
    return box["value"]


def _connect_error(host: str, text: str) -> RobotError:
    """The one line for a failed connection (``text``: what connecting raised)."""
    if "refused" in text.lower():
        return RobotError(
            f"cannot connect to the Franka at {host}: connection refused (is the address "
            "right, the arm's brakes open and FCI activated in Desk, or franky-sim running?)",
            param="host",
        )
    if "realtime" in text.lower():
        return RobotError(
            f"cannot control the Franka at {host}: this kernel has no realtime scheduling (a "
            "real arm needs a PREEMPT_RT kernel; see docs/robots.md)"
        )
    return RobotError(f"cannot connect to the Franka at {host}: {text}")
