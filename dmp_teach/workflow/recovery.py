"""Persisting a teaching session (:func:`snapshot`) and resuming it after dmp-teach stopped
(see :meth:`TeachingSession.resume`).

A session that died in a lead-through state goes back to the state before it (the unfinished
recording was never saved); one that died while fitting or modifying repeats that step from the
saved recordings; one that died while the robot executed goes back to ``ready``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from dmp_teach.errors import RecordNotFound
from dmp_teach.robot import TaskResult
from dmp_teach.workflow import events as ev
from dmp_teach.workflow import machine as m
from dmp_teach.workflow.advice import state_now
from dmp_teach.workflow.automatic import create_dmp, modify
from dmp_teach.workflow.journal import (
    RECOVERED_NOTE,
    RECOVERED_SOURCE,
    journal_path,
    read_journal,
)

if TYPE_CHECKING:
    from dmp_teach.workflow.context import StepContext
    from dmp_teach.workflow.session import TeachingSession


def restore(ctx: StepContext, record: Any) -> None:
    """Put ``session`` in the state of the saved session ``record`` (a ``SessionRecord``), log
    what was done, and repeat an interrupted automatic step."""
    session = ctx.session
    saved_state = str(record.state)
    try:
        load_records(ctx, record)
        state, note, redo = recovery_plan(ctx, saved_state, record.updated_at)
        # the journal's recording is in the library now: committed before dmp-teach stopped,
        # or kept by recovery_plan (a crash before this line keeps the journal for next time)
        journal_path(ctx.store.library, session.session_id).unlink(missing_ok=True)
    except RecordNotFound as exc:
        # a record the session worked on was deleted (e.g. `library delete`) since it last
        # ran: start from idle rather than refuse to open
        ctx.set_no_dmp()
        ctx.clear_evaluation()
        ctx.clear_correction()
        session.demonstration, session.demonstration_id = None, None
        state, redo = m.IDLE, None
        note = f"could not continue the last session ({exc}); starting from idle"
    session.resume_note = note
    ctx.set_state(state)
    ctx.store.save(
        session.session_id,
        snapshot(session),
        "resume",
        saved_state,
        session.state,
        {"note": note},
    )
    ctx.emit(ev.StateChanged(saved_state, session.state, "resume"))
    ctx.log(note, "warning" if state != saved_state else "info")
    if redo == "fit":
        create_dmp(ctx)
    elif redo == "modify":
        modify(ctx)


def load_records(ctx: StepContext, record: Any) -> None:
    """Load the records a saved session works on (:class:`RecordNotFound` if one is gone)."""
    session = ctx.session
    ids: dict[str, int | None] = dict(record.ids)
    data: dict[str, Any] = dict(record.data)
    if ids.get("current_dmp_id") is not None:
        ctx.load_dmp(int(ids["current_dmp_id"]))  # type: ignore[arg-type]
    if ids.get("demonstration_id") is not None:
        session.demonstration_id = int(ids["demonstration_id"])  # type: ignore[arg-type]
        session.demonstration = ctx.store.get_trajectory(session.demonstration_id)
    if ids.get("evaluation_id") is not None:
        session.evaluation_id = int(ids["evaluation_id"])  # type: ignore[arg-type]
        session.evaluation = ctx.store.get_trajectory(session.evaluation_id)
        task = data.get("task") or {}
        if "success" in task:
            session.task_result = TaskResult(
                success=bool(task["success"]),
                collision=bool(task.get("collision", False)),
                stuck=bool(task.get("stuck", False)),
                summary=str(task.get("summary", "")),
            )
        session.evaluation_stopped = bool(task.get("stopped", False))
        proposed = data.get("proposed_success")
        session.proposed_success = None if proposed is None else bool(proposed)
    if ids.get("deficient_id") is not None:
        session.deficient_id = int(ids["deficient_id"])  # type: ignore[arg-type]
        session.deficient = ctx.store.get_trajectory(session.deficient_id)
    if ids.get("corrective_id") is not None:
        session.corrective_id = int(ids["corrective_id"])  # type: ignore[arg-type]
        session.corrective = ctx.store.get_trajectory(session.corrective_id)
    if ids.get("correction_id") is not None:
        session.correction_id = int(ids["correction_id"])  # type: ignore[arg-type]
    mark = ctx.store.mark_of(record)
    if mark is not None:
        session.mark_sample, session.mark_time = mark
    session.last_error = data.get("last_error")


def _saved_recording(
    ctx: StepContext, saved_at: Any, kind: str = "demonstration", dmp_id: int | None = None
) -> int | None:
    """The recording of ``kind`` (of DMP ``dmp_id``) the workflow committed after the
    session's last save (dmp-teach stopped between the recording's commit and the next
    transition), or ``None``."""
    library = getattr(ctx.store, "library", None)
    if library is None or saved_at is None:
        return None
    found = [
        s.id
        for s in library.list_trajectories(kind=kind)
        if s.dmp_id == dmp_id and s.source == "workflow" and s.created_at >= saved_at
    ]
    return int(found[-1]) if found else None


def _unfinished(ctx: StepContext, kind: str, dmp_id: int | None) -> str:
    """Store what the journal kept of the ``kind`` recording dmp-teach stopped in (unused,
    ``source`` "recovered") and say so; or say it was lost."""
    what = "demonstration" if kind == "demonstration" else "corrective demonstration"
    path = journal_path(ctx.store.library, ctx.session.session_id)
    recording = read_journal(path, kind)
    if recording is None:
        return (
            f"the {what} being recorded when dmp-teach stopped was lost (it was never "
            "finished, so never saved or used)"
        )
    kept = ctx.store.add_trajectory(recording, dmp_id, note=RECOVERED_NOTE, source=RECOVERED_SOURCE)
    return (
        f"the {what} being recorded when dmp-teach stopped was kept as trajectory {kept} "
        f"({recording.duration:.2f} s, up to when it stopped; unfinished, so not used: "
        f"`dmp-teach library trajectory {kept} -o FILE.csv` writes it out)"
    )


def recovery_plan(
    ctx: StepContext, saved: str, saved_at: Any = None
) -> tuple[str, str, str | None]:
    """``(state to resume in, log line, automatic step to repeat: "fit", "modify" or None)``
    for a session saved in state ``saved`` at ``saved_at`` (its record's ``updated_at``)."""
    session = ctx.session
    if saved == m.BACKING_OFF:  # the back-off is the first part of the corrective recording
        saved = m.CORRECTING
    back = m.READY if session.dmp is not None else m.IDLE
    now = f"now {state_now(back)}"
    if saved == m.DEMONSTRATING and (found := _saved_recording(ctx, saved_at)):
        session.demonstration_id = found
        session.demonstration = ctx.store.get_trajectory(found)
        return (
            m.CREATING_DMP,
            f"the demonstration recorded when dmp-teach stopped was saved (trajectory "
            f"{found}); resuming: fitting it",
            "fit",
        )
    if saved == m.DEMONSTRATING:
        return back, f"{_unfinished(ctx, 'demonstration', None)}; {now}", None
    corrective = (
        _saved_recording(ctx, saved_at, "corrective", session.dmp_id)
        if saved == m.CORRECTING and session.dmp_id is not None
        else None
    )
    if corrective is not None and session.deficient is not None and session.mark_sample:
        session.corrective_id = corrective
        session.corrective = ctx.store.get_trajectory(corrective)
        last = session.corrective.n_samples - 1
        session.mark_time = float(session.corrective.t[min(session.mark_sample, last)])
        return (
            m.MODIFYING,
            f"the corrective demonstration recorded when dmp-teach stopped was saved "
            f"(trajectory {corrective}); resuming: applying the correction",
            "modify",
        )
    if saved == m.CORRECTING:
        kept = _unfinished(ctx, "corrective", session.dmp_id)
        ctx.clear_correction()
        if session.evaluation is None:
            return back, f"{kept}; {now}", None
        return (
            m.AWAITING_VERDICT,
            f"{kept}; {state_now(m.AWAITING_VERDICT)} again: reject the evaluation again to "
            "start the correction again",
            None,
        )
    if saved == m.EVALUATING:
        ctx.clear_evaluation()
        return (
            back,
            f"the evaluation was interrupted when dmp-teach stopped; {now}: evaluate again",
            None,
        )
    if saved == m.CREATING_DMP:
        if session.demonstration is None:
            return back, f"the demonstration to fit is missing; {now}", None
        return m.CREATING_DMP, "resuming: fitting the saved demonstration again", "fit"
    if saved == m.MODIFYING:
        if session.corrective is None or session.deficient is None or session.mark_sample is None:
            ctx.clear_correction()
            return back, f"the correction to apply is incomplete; {now}", None
        return m.MODIFYING, "resuming: applying the saved correction again", "modify"
    if saved not in m.STATES:
        return back, f"the saved session is in a state this version does not know; {now}", None
    if saved in (m.AWAITING_VERDICT,) and session.evaluation is None:
        return back, f"the evaluation to judge is missing; {now}", None
    return saved, f"resumed session {session.session_id} where it stopped: {state_now(saved)}", None


def snapshot(session: TeachingSession) -> dict[str, Any]:
    """What is persisted after every transition."""
    return {
        "state": session.state,
        "ids": {
            "current_dmp_id": session.dmp_id,
            "demonstration_id": session.demonstration_id,
            "evaluation_id": session.evaluation_id,
            "deficient_id": session.deficient_id,
            "corrective_id": session.corrective_id,
            "correction_id": session.correction_id,
        },
        "mark": None
        if session.mark_sample is None
        else {"sample": session.mark_sample, "time": session.mark_time},
        "data": {
            "robot": session.robot.name,
            "cell": session.robot.cell,
            "scenario": session.options.scenario,
            "task": task_data(session) if session.evaluation is not None else None,
            "proposed_success": session.proposed_success,
            "last_error": session.last_error,
        },
    }


def task_data(session: TeachingSession) -> dict[str, Any]:
    """The task check of the last evaluation, as persisted and logged."""
    task = session.task_result
    if task is None:
        return {"stopped": session.evaluation_stopped}
    return {
        "success": task.success,
        "collision": task.collision,
        "stuck": task.stuck,
        "summary": task.summary,
        "stopped": session.evaluation_stopped,
        "first_collision_s": _float_or_none(task.details.get("first_collision_s")),
    }


def _float_or_none(value: Any) -> float | None:
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None
