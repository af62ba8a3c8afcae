"""The teaching state machine: states, triggers and guards.

This module is the single definition of the paper's work flow (Karlsson et al. 2017, Fig. 2)
as a :mod:`transitions` machine. :class:`~dmp_teach.workflow.session.TeachingSession` runs it;
:mod:`dmp_teach.workflow.diagram` draws it; the TUI binds its keys to :data:`TRIGGERS`.

The flow::

    idle --start_demonstration--> demonstrating --finish_demonstration--> creating_dmp
    creating_dmp --(fit, automatic)--> ready --evaluate--> evaluating
    evaluating --(executed, automatic)--> awaiting_verdict
    awaiting_verdict --accept--> successful          (the paper's "further improvement")
    awaiting_verdict --reject--> correcting          (lead-through of the corrective demo)
    correcting --mark_separation--> correcting       (the last mark wins)
    correcting --back_off--> backing_off             (the robot retraces the executed motion)
    backing_off --release_back_off--> correcting     (at rest: the release is the mark)
    correcting --finish_correction--> modifying --(modified, automatic)--> ready (new DMP)

plus ``undo`` (back to the parent DMP), ``select_dmp`` (any DMP of the library), ``abort``
(cancel the current step, back to the last safe state) and ``reset`` (back to ``idle``).
The automatic steps (:data:`AUTO_TRIGGERS`) are fired by the session itself, never by a user;
an error in one of them leads to ``error``, which ``abort`` or ``reset`` leave.

Guards (:data:`GUARDS`) are side-effect-free predicates on the session model. What a refusal
says (in triggers, never keys) is :func:`dmp_teach.workflow.advice.refusal`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

from transitions import Machine

# -- states -----------------------------------------------------------------------------------

IDLE: Final = "idle"
DEMONSTRATING: Final = "demonstrating"
CREATING_DMP: Final = "creating_dmp"
READY: Final = "ready"
EVALUATING: Final = "evaluating"
AWAITING_VERDICT: Final = "awaiting_verdict"
CORRECTING: Final = "correcting"
BACKING_OFF: Final = "backing_off"
MODIFYING: Final = "modifying"
SUCCESSFUL: Final = "successful"
ERROR: Final = "error"

STATES: Final[tuple[str, ...]] = (
    IDLE,
    DEMONSTRATING,
    CREATING_DMP,
    READY,
    EVALUATING,
    AWAITING_VERDICT,
    CORRECTING,
    BACKING_OFF,
    MODIFYING,
    SUCCESSFUL,
    ERROR,
)
"""Every state, in the order of the paper's flow."""

STATE_DESCRIPTIONS: Final[dict[str, str]] = {
    IDLE: "no DMP chosen; teach one or pick one from the library",
    DEMONSTRATING: "lead-through: the operator leads the arm, the robot records",
    CREATING_DMP: "software: fit a DMP to the saved demonstration",
    READY: "a DMP is chosen and can be evaluated",
    EVALUATING: "the robot executes the DMP's rollout; the motion is recorded",
    AWAITING_VERDICT: "the operator judges the evaluation (the task check proposes)",
    CORRECTING: "lead-through: back along the faulty path, mark, then the right ending",
    BACKING_OFF: "the robot moves slowly back (or forward) along the executed motion, recording",
    MODIFYING: "software: cut, smooth (QP), merge and fit the modified DMP",
    SUCCESSFUL: "the DMP did the task (the paper's 'further improvement' step)",
    ERROR: "an automatic step failed; abort or reset to go on",
}

TRANSIENT_STATES: Final[frozenset[str]] = frozenset({CREATING_DMP, EVALUATING, MODIFYING})
"""States the session passes through inside one trigger call (software or robot motion)."""

LEAD_THROUGH_STATES: Final[frozenset[str]] = frozenset({DEMONSTRATING, CORRECTING, BACKING_OFF})
"""States in which the robot is recording a lead-through (compliant, or backing off by itself)."""

# -- triggers ---------------------------------------------------------------------------------

TRIGGERS: Final[tuple[str, ...]] = (
    "start_demonstration",
    "finish_demonstration",
    "evaluate",
    "accept",
    "reject",
    "mark_separation",
    "back_off",
    "release_back_off",
    "finish_correction",
    "undo",
    "select_dmp",
    "abort",
    "reset",
)
"""The operator's triggers (the TUI binds keys to exactly these names)."""

AUTO_TRIGGERS: Final[tuple[str, ...]] = ("fitted", "executed", "modified", "failed")
"""Triggers the session fires itself after an automatic step."""

VERBS: Final[dict[str, str]] = {
    "start_demonstration": "start a demonstration",
    "finish_demonstration": "finish the demonstration",
    "evaluate": "evaluate",
    "accept": "accept the evaluation",
    "reject": "reject the evaluation",
    "mark_separation": "mark the separation",
    "back_off": "back off along the executed motion",
    "release_back_off": "release the back-off",
    "finish_correction": "finish the correction",
    "undo": "undo",
    "select_dmp": "select a DMP",
    "abort": "abort",
    "reset": "reset",
}

GUARDS: Final[dict[str, str]] = {
    "has_dmp": "a DMP is current",
    "has_parent": "the current DMP has a parent",
    "has_execution": "the last evaluation recorded motion",
    "has_mark": "the separation is marked",
    "can_back_off": "the robot backs off by itself along the motion being corrected",
}
"""Guard names (methods of the session model) and what they mean."""


@dataclass(frozen=True)
class TransitionSpec:
    """One row of the transition table.

    ``dest`` is ``None`` for an internal transition (the state stays, no enter/exit).
    ``conditions`` must all hold and ``unless`` must all fail for the row to apply; rows of one
    trigger are tried in order and the first that applies wins.
    """

    trigger: str
    source: tuple[str, ...]
    dest: str | None
    conditions: tuple[str, ...] = ()
    unless: tuple[str, ...] = ()


_STABLE = (IDLE, DEMONSTRATING, READY, AWAITING_VERDICT, CORRECTING, BACKING_OFF, SUCCESSFUL, ERROR)

TRANSITIONS: Final[tuple[TransitionSpec, ...]] = (
    TransitionSpec("start_demonstration", (IDLE, READY, SUCCESSFUL), DEMONSTRATING),
    TransitionSpec("finish_demonstration", (DEMONSTRATING,), CREATING_DMP),
    TransitionSpec("fitted", (CREATING_DMP,), READY),
    TransitionSpec("evaluate", (READY, SUCCESSFUL), EVALUATING, conditions=("has_dmp",)),
    TransitionSpec("executed", (EVALUATING,), AWAITING_VERDICT),
    TransitionSpec("accept", (AWAITING_VERDICT,), SUCCESSFUL, conditions=("has_execution",)),
    TransitionSpec("reject", (AWAITING_VERDICT,), CORRECTING, conditions=("has_execution",)),
    TransitionSpec("mark_separation", (CORRECTING,), None),
    TransitionSpec("back_off", (CORRECTING,), BACKING_OFF, conditions=("can_back_off",)),
    TransitionSpec("back_off", (BACKING_OFF,), None),
    TransitionSpec("release_back_off", (BACKING_OFF,), CORRECTING),
    TransitionSpec("finish_correction", (CORRECTING,), MODIFYING, conditions=("has_mark",)),
    TransitionSpec("modified", (MODIFYING,), READY),
    TransitionSpec("failed", (CREATING_DMP, EVALUATING, MODIFYING), ERROR),
    TransitionSpec(
        "undo", (READY, AWAITING_VERDICT, SUCCESSFUL), READY, conditions=("has_parent",)
    ),
    TransitionSpec("select_dmp", (IDLE, READY, AWAITING_VERDICT, SUCCESSFUL), READY),
    TransitionSpec("abort", (DEMONSTRATING, ERROR), READY, conditions=("has_dmp",)),
    TransitionSpec("abort", (DEMONSTRATING, ERROR), IDLE, unless=("has_dmp",)),
    TransitionSpec("abort", (CORRECTING, BACKING_OFF), AWAITING_VERDICT),
    TransitionSpec("abort", (AWAITING_VERDICT,), READY),
    TransitionSpec("reset", _STABLE, IDLE),
)
"""The whole machine. The diagram in ``docs/state-diagram.md`` is generated from it."""


def build_machine(model: Any) -> Machine:
    """A :class:`transitions.Machine` running :data:`TRANSITIONS` on ``model``.

    ``model`` must be a plain object (not a pydantic model) with the guard methods named in
    :data:`GUARDS`; the machine adds ``state``, the trigger methods and ``may_<trigger>()``.
    The model starts in ``idle``.
    """
    machine = Machine(
        model=model,
        states=list(STATES),
        initial=IDLE,
        auto_transitions=False,
        ignore_invalid_triggers=False,
        send_event=False,
    )
    for spec in TRANSITIONS:
        machine.add_transition(
            spec.trigger,
            list(spec.source),
            spec.dest,
            conditions=list(spec.conditions),
            unless=list(spec.unless),
        )
    return machine


def triggers_from(state: str) -> tuple[str, ...]:
    """Operator triggers that have a row leaving ``state`` (ignoring guards), in order."""
    return tuple(t for t in TRIGGERS if any(state in s.source for s in _rows(t)))


def failed_guard(state: str, trigger: str, holds: Callable[[str], bool]) -> str | None:
    """The guard that stops ``trigger`` in ``state``, or ``None`` (no row leaves ``state``, or
    one applies). ``holds(guard)`` tells whether a guard of :data:`GUARDS` holds now; of the
    rows that do not apply, the first one's first failing guard is named."""
    failed: str | None = None
    for spec in _rows(trigger):
        if state not in spec.source:
            continue
        bad = [c for c in spec.conditions if not holds(c)] + [u for u in spec.unless if holds(u)]
        if not bad:
            return None
        failed = failed or bad[0]
    return failed


def _rows(trigger: str) -> tuple[TransitionSpec, ...]:
    return tuple(s for s in TRANSITIONS if s.trigger == trigger)


_NOT_A_WAY: Final = frozenset({"reset", "abort", "failed"})


def path_to(state: str, trigger: str, max_steps: int = 4) -> list[str] | None:
    """Shortest list of operator triggers leading from ``state`` to one where ``trigger``
    has a row (ignoring guards), or ``None``. Used to tell the operator what to do first."""
    if trigger in triggers_from(state):
        return []
    seen = {state}
    queue: deque[tuple[str, list[str]]] = deque([(state, [])])
    while queue:
        here, steps = queue.popleft()
        if len(steps) >= max_steps:
            continue
        for spec in TRANSITIONS:
            if here not in spec.source or spec.dest is None or spec.trigger in _NOT_A_WAY:
                continue
            nxt = spec.dest
            new_steps = steps if spec.trigger in AUTO_TRIGGERS else [*steps, spec.trigger]
            if nxt in seen:
                continue
            if trigger in triggers_from(nxt):
                return new_steps
            seen.add(nxt)
            queue.append((nxt, new_steps))
    return None
