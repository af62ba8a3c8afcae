"""What the operator should do next, or why a trigger is refused, in the core's words.

The core speaks triggers and facts, never keys: a text names the triggers to fire as
placeholders, e.g. ``"DMP 2 is ready: {evaluate} it on the robot"``. A front end words each
trigger its own way (the TUI from its key table: "press e"), :meth:`Advice.render` without a
wording uses the trigger's name (``"evaluate"``, ``"mark separation"``).

:func:`next_step` is :meth:`TeachingSession.next_step`; :func:`refusal` is the message of
:class:`~dmp_teach.errors.InvalidTransition` and :meth:`TeachingSession.explain_refusal`.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

from dmp_teach.robot import SupportsMoveToStart, SupportsRecovery
from dmp_teach.workflow import machine as m

if TYPE_CHECKING:
    from dmp_teach.dmp.trajectory import Trajectory
    from dmp_teach.workflow.session import TeachingSession

_PLACEHOLDER = re.compile(r"\{([a-z_]+)\}")

#: The session command that runs a real arm's error recovery (:mod:`dmp_teach.workflow.arm`).
RECOVER_ARM: Final = "recover_arm"
#: Session commands that are not transitions of the machine, named in advice like triggers.
COMMANDS: Final[tuple[str, ...]] = (RECOVER_ARM,)


def seconds_into(recording: Trajectory | None, sample: int) -> str:
    """Sample ``sample`` of ``recording`` as the time from its start, ``"1.30 s"`` (the
    operator's words; sample numbers stay in the library view). ``"?"`` when it is not there."""
    if recording is None or not 0 <= sample < recording.n_samples:
        return "? s"
    return f"{float(recording.t[sample] - recording.t[0]):.2f} s"


def trigger_name(trigger: str) -> str:
    """The default wording of a trigger: its name with ``_`` → space (``"mark separation"``)."""
    return trigger.replace("_", " ")


@dataclass(frozen=True)
class Advice:
    """What to do next, or why a trigger is refused, in the core's words: facts, with the
    triggers to fire as placeholders in `text`, e.g. "DMP 2 is ready: {evaluate} it".

    Attributes
    ----------
    text : str
        The sentence; ``{trigger}`` marks where a trigger is named. Other text (facts such as
        an error message) is never interpreted, braces included.
    triggers : tuple of str
        The trigger names used as placeholders, in order of first use.
    """

    text: str
    triggers: tuple[str, ...]

    @classmethod
    def of(cls, text: str) -> Advice:
        """An advice whose :attr:`triggers` are the operator triggers (and :data:`COMMANDS`)
        named in ``text``."""
        found: list[str] = []
        for name in _PLACEHOLDER.findall(text):
            if (name in m.TRIGGERS or name in COMMANDS) and name not in found:
                found.append(name)
        return cls(text, tuple(found))

    def render(self, word: Callable[[str], str] | None = None) -> str:
        """The text with each trigger placeholder replaced by ``word(trigger)`` (default:
        :func:`trigger_name`); placeholders of names not in :attr:`triggers` stay as they are."""
        wording = word or trigger_name

        def replace(match: re.Match[str]) -> str:
            name = match.group(1)
            return wording(name) if name in self.triggers else match.group(0)

        return _PLACEHOLDER.sub(replace, self.text)

    def __str__(self) -> str:
        return self.render()


# -- refusals -----------------------------------------------------------------------------------

_GUARD_HINTS: Final[dict[str, str]] = {
    "has_dmp": ("no DMP is chosen; teach one ({start_demonstration}) or pick one ({select_dmp})"),
    "has_parent": "the current DMP is an original demonstration and has no parent to go back to",
    "has_execution": "the evaluation recorded no motion; {abort}, then {evaluate} again",
    "has_mark": (
        "the separation is not marked yet; {mark_separation} where the motion was still good "
        "(you can mark again, the last mark wins), then {finish_correction}"
    ),
}


def refusal(trigger: str, state: str, failed_guard: str | None = None) -> Advice:
    """Why ``trigger`` is refused in ``state`` and what to do first.

    ``failed_guard`` names the guard (:data:`~dmp_teach.workflow.machine.GUARDS`) that stopped
    an otherwise valid trigger.
    """
    verb = m.VERBS.get(trigger, trigger)
    if trigger not in m.TRIGGERS:
        return Advice(f"unknown trigger {trigger!r}; valid names: {', '.join(m.TRIGGERS)}", ())
    head = f"cannot {verb} while '{state}'"
    if failed_guard is not None:
        return Advice.of(f"{head}: {_GUARD_HINTS[failed_guard]}")
    if state in m.TRANSIENT_STATES:
        return Advice.of(
            f"{head}: wait until the automatic step has finished ({m.STATE_DESCRIPTIONS[state]})"
        )
    if trigger == "abort":
        return Advice(f"nothing to abort while '{state}'", ())
    if state == m.ERROR:
        return Advice.of(f"{head}: {{abort}} or {{reset}} first")
    steps = m.path_to(state, trigger)
    if steps:
        return Advice.of(f"{head}: " + ", then ".join(f"{{{s}}}" for s in steps) + " first")
    where = sorted({s for spec in m.TRANSITIONS if spec.trigger == trigger for s in spec.source})
    return Advice(f"{head}: only possible while {' or '.join(where)}", ())


# -- the next step ------------------------------------------------------------------------------


def next_step(session: TeachingSession) -> Advice:
    """What the operator of ``session`` should do next (:meth:`TeachingSession.next_step`)."""
    s = session.state
    name = f"DMP {session.dmp_id}" if session.dmp_id is not None else "the DMP"
    back = " Or {undo}." if session.has_parent() else ""
    if s == m.IDLE:
        text = (
            "No DMP yet: {start_demonstration} and lead the arm through the whole motion, then "
            "{finish_demonstration}; or {select_dmp} from the library."
        )
    elif s == m.DEMONSTRATING:
        text = (
            "Lead the arm through the motion; {finish_demonstration} when it has reached the goal."
        )
    elif s == m.CREATING_DMP:
        text = "Fitting a DMP to the demonstration…"
    elif s == m.MODIFYING:
        text = "Modifying the DMP: cut, smooth, merge, fit…"
    elif s == m.READY:
        first = "; first slowly to its start, once you confirm"
        moves = first if isinstance(session.robot, SupportsMoveToStart) else ""
        text = f"{name} is ready: {{evaluate}} it on the robot (the arm will move{moves}).{back}"
    elif s == m.EVALUATING:
        text = f"The robot is executing {name}; stop it if it is about to collide."
    elif s == m.AWAITING_VERDICT:
        text = (
            f"{_verdict_fact(session)} {{accept}} it, or {{reject}} it and demonstrate a "
            "correction."
        )
    elif s == m.CORRECTING:
        text = _correcting_step(session)
    elif s == m.SUCCESSFUL:
        text = (
            f"{name} does the task. {{evaluate}} it again, or teach a new motion: "
            f"{{start_demonstration}}.{back}"
        )
    else:
        text = f"Error: {session.last_error} Then {{abort}}, or {{reset}}."
    return Advice.of(_arm_fault(session) + text)


def _arm_fault(session: TeachingSession) -> str:
    """The next step's first sentence when the arm reports a fault to recover from."""
    robot = session.robot
    fault = robot.arm_fault() if isinstance(robot, SupportsRecovery) else None
    if fault is None or session.state in m.TRANSIENT_STATES:
        return ""
    return f"The arm reports {fault}: {{{RECOVER_ARM}}} first. "


def _verdict_fact(session: TeachingSession) -> str:
    if session.proposed_success is None:
        return "The robot cannot judge the task."
    verdict = "succeeded" if session.proposed_success else "failed"
    summary = f": {session.task_result.summary}" if session.task_result else ""
    return f"The task check says the task {verdict}{summary}."


def _correcting_step(session: TeachingSession) -> str:
    if session.mark_sample is None:
        return (
            "Lead the arm back along the faulty path to where the motion was still good and "
            "{mark_separation} there; then lead it along the right ending and "
            "{finish_correction}."
        )
    at = seconds_into(session.robot.recording(), session.mark_sample)
    return (
        f"Separation marked {at} into the correction. "
        "Lead the arm along the right ending and {finish_correction} (to move the mark: "
        "{mark_separation} again)."
    )
