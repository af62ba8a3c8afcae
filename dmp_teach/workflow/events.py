"""Small event dataclasses a :class:`~dmp_teach.workflow.session.TeachingSession` emits.

Listeners (``session.add_listener(callback)``) are called synchronously, in the thread that
fired the trigger, with one of these. They are frozen and cheap; the TUI turns them into
messages for its widgets. ``time`` is the wall clock (``time.time()``) when it happened.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Literal

from dmp_teach.robot import BackOffStatus, TaskResult
from dmp_teach.workflow.advice import Advice


def _now() -> float:
    return _time.time()


@dataclass(frozen=True)
class StateChanged:
    """The machine moved from ``old`` to ``new`` by ``trigger`` (also for ``old == new``)."""

    old: str
    new: str
    trigger: str
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class LogLine:
    """One line for the operator's event log. A line that tells the operator what to do (a
    refused trigger's reason) also carries it as ``advice``, for a front end to word its own
    way (the TUI names the keys); ``text`` is its plain wording (:class:`Advice` ``str()``)."""

    text: str
    level: Literal["info", "warning", "error"] = "info"
    time: float = field(default_factory=_now)
    advice: Advice | None = None


@dataclass(frozen=True)
class RecordingSaved:
    """A trajectory was written to the library (before anything processed it)."""

    trajectory_id: int
    kind: str
    n_samples: int
    duration: float
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class DmpChanged:
    """The current DMP changed (created, modified, undone, selected, reset to none)."""

    dmp_id: int | None
    origin: str
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class EvaluationResult:
    """An evaluation finished (or was stopped).

    ``proposed_success`` is the task check's proposal (``None`` when the robot cannot judge);
    the operator confirms it with ``accept`` or ``reject``.
    """

    trajectory_id: int
    task: TaskResult | None
    proposed_success: bool | None
    stopped: bool
    execute_s: float
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class MarkPlaced:
    """The separation mark landed on ``sample`` (time ``t`` in the corrective recording)."""

    sample: int
    t: float
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class BackOffMoved:
    """The robot-led back-off started (``status.moving``) or came to rest (``status.reason``
    says why; ``mark`` is the separation mark it placed, ``None`` while it moves)."""

    status: BackOffStatus
    mark: int | None = None
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class CorrectionResult:
    """A correction produced a modified DMP.

    ``cut_index`` is the automatic cut M on the deficient trajectory, ``mark_index`` the sample
    of the corrective recording where ``y_cr`` starts; ``modify_ms`` is cut + QP + refit time.
    """

    correction_id: int
    dmp_id: int
    parent_id: int
    cut_index: int
    mark_index: int
    modify_ms: float
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class ErrorOccurred:
    """Something went wrong; ``message`` is one clear line for the operator."""

    message: str
    error_type: str
    state: str
    time: float = field(default_factory=_now)


@dataclass(frozen=True)
class OperatorPhase:
    """The virtual operator's progress (posted by :mod:`dmp_teach.workflow.operator`).

    ``task`` is ``"demonstration"`` or ``"correction"``; ``phase`` one of
    :data:`dmp_teach.robot.OPERATOR_PHASES` (``"demonstrating"``, ``"leading back"``,
    ``"waiting for the mark"``, ``"demonstrating the ending"``, ``"done"``). A ``"done"`` has
    ``stopped`` when the lead-through ended under the script (the operator's d, f or esc) and
    ``error`` (one line) when the script itself failed. Posted from the operator's own thread
    when it runs in the background: listeners must be thread-safe for this event.
    """

    task: Literal["demonstration", "correction"]
    phase: str
    stopped: bool = False
    error: str | None = None
    time: float = field(default_factory=_now)


Event = (
    StateChanged
    | LogLine
    | RecordingSaved
    | DmpChanged
    | EvaluationResult
    | MarkPlaced
    | BackOffMoved
    | CorrectionResult
    | ErrorOccurred
    | OperatorPhase
)
"""Any event a session emits."""
