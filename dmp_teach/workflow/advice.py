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

import numpy as np

from dmp_teach.robot import SupportsMoveToStart, SupportsRecovery
from dmp_teach.workflow import machine as m

if TYPE_CHECKING:
    from dmp_teach.dmp.trajectory import Trajectory
    from dmp_teach.workflow.session import TeachingSession

_PLACEHOLDER = re.compile(r"\{([a-z_]+)\}")

#: The session command that runs a real arm's error recovery (:mod:`dmp_teach.workflow.arm`).
RECOVER_ARM: Final = "recover_arm"
#: The session command that stops a running evaluation (:meth:`TeachingSession.request_stop`).
STOP: Final = "stop"
#: Session commands that are not transitions of the machine, named in advice like triggers.
COMMANDS: Final[tuple[str, ...]] = (RECOVER_ARM, STOP)


def seconds_into(recording: Trajectory | None, sample: int) -> str:
    """Sample ``sample`` of ``recording`` as the time from its start, ``"1.30 s"`` (the
    operator's words; sample numbers stay in the library view). ``"?"`` when it is not there."""
    if recording is None or not 0 <= sample < recording.n_samples:
        return "? s"
    return f"{float(recording.t[sample] - recording.t[0]):.2f} s"


#: how far (rad, any joint) the arm moves before it counts as moving, or as having moved off
#: the pose it holds: above a hand's tremor (the realistic virtual operator's, waiting for the
#: mark: 2.4 mrad; 2 mrad counted its 12 s wait as motion), far below a motion's (0.4 rad)
STILL_RAD = 1e-2


def motion_seconds(recording: Trajectory | None, sample: int) -> float | None:
    """How long the arm *moved* in ``recording`` before sample ``sample``: from its first
    motion to where it came to the pose it holds at ``sample``.

    What the operator saw: the still time before the hand starts and the wait at the mark
    (e.g. 20 s until the mark key was pressed) are left out; the recording's own clock counts
    them (a mark "at 24.61 s" after 3 s of leading back). ``None`` when ``sample`` is not in
    the recording.
    """
    if recording is None or not 0 <= sample < recording.n_samples:
        return None
    y = recording.y[: sample + 1]
    t = recording.t
    moved = np.flatnonzero(np.max(np.abs(y - y[0]), axis=1) > STILL_RAD)
    if moved.size == 0:
        return 0.0
    start = max(int(moved[0]) - 1, 0)
    away = np.flatnonzero(np.max(np.abs(y - y[-1]), axis=1) > STILL_RAD)
    arrived = int(away[-1]) + 1 if away.size else 0
    return float(t[max(arrived, start)] - t[start])


def marked_after(recording: Trajectory | None, sample: int) -> str:
    """Where a mark is, in the operator's words: ``"after 3.02 s of the corrective motion"``."""
    seconds = motion_seconds(recording, sample)
    if seconds is None:
        return "at ? s"
    return f"after {seconds:.2f} s of the corrective motion"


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
        :func:`trigger_name`), with a capital where it begins a sentence (at the start, or
        after ``.``, ``!`` or ``?``); placeholders of names not in :attr:`triggers` stay as
        they are."""
        wording = word or trigger_name

        def replace(match: re.Match[str]) -> str:
            name = match.group(1)
            if name not in self.triggers:
                return match.group(0)
            said = wording(name)
            before = self.text[: match.start()].rstrip()
            if not before or before.endswith((".", "!", "?")):
                said = said[:1].upper() + said[1:]
            return said

        return _PLACEHOLDER.sub(replace, self.text)

    def __str__(self) -> str:
        return self.render()


# -- refusals -----------------------------------------------------------------------------------

#: What is going on in each state, in the operator's words: the first half of a refusal made in
#: that state (the machine's state names never reach the operator).
_NOW: Final[dict[str, str]] = {
    m.IDLE: "No DMP is chosen yet",
    m.DEMONSTRATING: "A demonstration is being recorded",
    m.CREATING_DMP: "A DMP is being fitted to the demonstration",
    m.READY: "The DMP has not been evaluated yet",
    m.EVALUATING: "The robot is executing the DMP",
    m.AWAITING_VERDICT: "The evaluation is waiting for your verdict",
    m.CORRECTING: "A correction is being recorded",
    m.BACKING_OFF: "The robot is backing off along the executed motion",
    m.MODIFYING: "The DMP is being modified with your correction",
    m.SUCCESSFUL: "The run was accepted as good",
    m.ERROR: "An automatic step failed (the log says why)",
}


def state_now(state: str) -> str:
    """What is going on in ``state``, in the operator's words (no state name), lower case for
    the middle of a sentence: e.g. ``"the evaluation is waiting for your verdict"``."""
    text = _NOW[state]
    return text[0].lower() + text[1:]


#: The resting states (nothing under way): there a refusal says what the trigger lacks.
_RESTING: Final = frozenset({m.IDLE, m.READY, m.SUCCESSFUL})

#: What a refused trigger lacks in a resting state (else the state's :data:`_NOW` is said).
_LACKS: Final[dict[str, str]] = {
    "finish_demonstration": "No demonstration is being recorded",
    "evaluate": "Nothing to evaluate yet",
    "accept": "There is no evaluation to accept yet",
    "reject": "There is no evaluation to reject yet",
    "mark_separation": "No correction is being recorded",
    "finish_correction": "No correction is being recorded",
    "back_off": "No correction is being recorded",
    "release_back_off": "The robot is not backing off",
}
_LACKS_AFTER_SUCCESS: Final[dict[str, str]] = {
    "accept": "The evaluation is already accepted",
    "reject": "The evaluation is already accepted",
}

#: Why ``abort`` is refused in each state that has no ``abort`` row, and what to do instead.
_NOTHING_TO_ABORT: Final[dict[str, str]] = {
    m.IDLE: "Nothing to cancel now: {start_demonstration} or {select_dmp}",
    m.READY: "Nothing to cancel now: the DMP is ready; {evaluate} it, or {reset}",
    m.SUCCESSFUL: (
        "Nothing to cancel now: the run was accepted as good; {evaluate} it again, or {reset}"
    ),
    m.CREATING_DMP: (
        "A DMP is being fitted to the demonstration (a fit cannot be cancelled): wait until it "
        "is ready, then {start_demonstration} again or {reset}"
    ),
    m.EVALUATING: "The robot is executing the DMP: {stop} (it holds its position)",
    m.MODIFYING: (
        "The DMP is being modified with your correction (this cannot be cancelled): wait until "
        "it is ready, then {undo}"
    ),
}

_GUARD_HINTS: Final[dict[str, str]] = {
    "has_dmp": "No DMP is chosen: first {start_demonstration} or {select_dmp}",
    "has_parent": (
        "This DMP is an original demonstration, it has no parent to go back to (to work on "
        "another one: {select_dmp})"
    ),
    "has_execution": "The evaluation recorded no motion: first {abort}, then {evaluate} again",
    "can_back_off": (
        "This robot does not back off by itself (or there is no executed motion to retrace): "
        "lead the arm back by hand and {mark_separation} where the motion was still good"
    ),
    "has_mark": (
        "The separation is not marked yet: {mark_separation} where the motion was still good "
        "(you can mark again, the last mark wins), then {finish_correction}"
    ),
}


def refusal(trigger: str, state: str, failed_guard: str | None = None) -> Advice:
    """Why ``trigger`` is refused in ``state`` and what to do first, in the operator's words:
    what is going on now, then the triggers to fire first (never a state's name).

    ``failed_guard`` names the guard (:data:`~dmp_teach.workflow.machine.GUARDS`) that stopped
    an otherwise valid trigger.
    """
    if trigger not in m.TRIGGERS:
        return Advice(f"unknown trigger {trigger!r}; valid names: {', '.join(m.TRIGGERS)}", ())
    if failed_guard is not None:
        return Advice.of(_GUARD_HINTS[failed_guard])
    if trigger == "abort" and state in _NOTHING_TO_ABORT:
        return Advice.of(_NOTHING_TO_ABORT[state])
    if state == m.ERROR:
        return Advice.of(f"{_NOW[state]}: first {{abort}} or {{reset}}")
    path = m.path_to(state, trigger)
    steps = path or []
    if state in m.TRANSIENT_STATES:
        stop = " (or {stop})" if state == m.EVALUATING else ""
        after = _then([*steps, trigger])
        return Advice.of(f"{_NOW[state]}: wait until it has finished{stop}, then {after}")
    if state in _RESTING:
        lacks = _LACKS_AFTER_SUCCESS if state == m.SUCCESSFUL else _LACKS
        now = lacks.get(trigger, _NOW[state])
    else:
        now = _NOW[state]
    if path is None:  # not reachable from here in a few steps (not so in the machine today)
        return Advice.of(f"{now}: first {{reset}}")
    if not steps:  # asked about a trigger that is valid now
        return Advice.of(f"Nothing stops it now: {{{trigger}}}")
    first = _then(steps)
    if state == m.IDLE and steps[0] == "select_dmp":  # or teach one
        first = ", then ".join(["{select_dmp} or {start_demonstration}", *map(_then, steps[1:])])
    return Advice.of(f"{now}: first {first}")


def _then(steps: list[str] | str) -> str:
    """``"{a}, then {b}"``: the trigger(s) of ``steps`` as placeholders, in order."""
    return ", then ".join(f"{{{s}}}" for s in ([steps] if isinstance(steps, str) else steps))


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
            f"{_verdict_fact(session)} {{accept}}, or {{reject}} it and demonstrate a correction."
        )
    elif s == m.CORRECTING:
        text = _correcting_step(session)
    elif s == m.BACKING_OFF:
        text = (
            "The robot backs off along the executed motion while you hold the key; "
            "{release_back_off} where the motion was still good: that is the separation mark."
        )
    elif s == m.SUCCESSFUL:
        text = (
            f"{_accepted_fact(session, name)} {{evaluate}} it again, or teach a new motion: "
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


def _accepted_fact(session: TeachingSession, name: str) -> str:
    """What the accepted verdict was: the task done, or the operator's word over the check."""
    if getattr(session, "evaluation_stopped", False):
        return f"You accepted the run of {name} as good, although you stopped it."
    if session.proposed_success is False:
        return f"You accepted the run of {name} as good, although the task check said it failed."
    return f"{name} does the task."


def evaluation_line(session: TeachingSession) -> str:
    """The log line at the end of an evaluation: how it ended and the task check's proposal."""
    duration = session.evaluation.duration if session.evaluation is not None else 0.0
    if session.evaluation_stopped:
        head = f"evaluation stopped by the operator after {duration:.2f} s"
    else:
        head = f"evaluation finished ({duration:.2f} s of motion)"
    if session.task_result is None:
        return f"{head}; judge it: accept or reject it"
    verdict = "success" if session.proposed_success else "failure"
    return f"{head}; task check proposes {verdict}: {session.task_result.summary}"


def _verdict_fact(session: TeachingSession) -> str:
    if getattr(session, "evaluation_stopped", False):
        evaluation = session.evaluation
        after = f" after {evaluation.duration:.1f} s of motion" if evaluation is not None else ""
        return f"You stopped the run{after}."
    if session.proposed_success is None:
        return "The robot cannot judge the task."
    verdict = "succeeded" if session.proposed_success else "failed"
    summary = f": {session.task_result.summary}" if session.task_result else ""
    return f"The task check says the task {verdict}{summary}."


def _correcting_step(session: TeachingSession) -> str:
    if session.mark_sample is None:
        robot = (
            " (or hold {back_off}: the robot backs off by itself)" if session.can_back_off() else ""
        )
        return (
            f"Lead the arm back along the faulty path{robot} to where the motion was still good "
            "and {mark_separation} there; then lead it along the right ending and "
            "{finish_correction}."
        )
    at = marked_after(session.robot.recording(), session.mark_sample)
    return (
        f"Separation marked {at}. "
        "Lead the arm along the right ending and {finish_correction} (to move the mark: "
        "{mark_separation} again)."
    )
