"""Small pieces of the Franka driver (:mod:`dmp_teach.robots.franka`): importing franky, the
execution report, and helpers that turn franky's errors into one line."""

from __future__ import annotations

import hashlib
import ipaddress
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import RobotError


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

    ``max_tracking_error_rad`` is the largest ``|q_measured - q_reference|`` over the raw
    1 kHz samples while the path ran (reference evaluated at each sample's arm time);
    ``arm_rate_hz`` the measured state rate on the arm's clock; ``reference_rate_hz`` the
    reference updates per arm second and ``reference_max_gap_s`` the longest arm time between
    two (the arm's controller holds the last reference meanwhile: a Python thread starved by a
    loaded machine shows up here, as an error of about speed × gap); ``clock_ratio`` arm
    seconds per wall second (1 on a real arm; franky-sim runs slower when loaded).
    """

    duration_s: float = 0.0
    speed: float = 1.0
    stopped: bool = False
    max_tracking_error_rad: float = float("nan")
    arm_rate_hz: float = 0.0
    reference_rate_hz: float = 0.0
    reference_max_gap_s: float = 0.0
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


def _fingerprint(reference: Trajectory) -> bytes:
    """Identity of a reference for the first-execution rule (times and positions, rounded)."""
    data = np.round(np.column_stack([reference.t - reference.t[0], reference.y]), 6)
    return hashlib.sha256(np.ascontiguousarray(data).tobytes()).digest()
