"""The teaching session: runs the machine of :mod:`dmp_teach.workflow.machine` on a robot.

See the package docstring (:mod:`dmp_teach.workflow`) for the public API and its rules.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from dmp_teach.dmp.correction import CorrectionResult
from dmp_teach.dmp.formulations import Primitive, resolve_formulation
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import (
    CorrectionError,
    DmpTeachError,
    InvalidTransition,
    MotionInterrupted,
    RobotError,
)
from dmp_teach.robot import JointState, PoseMove, Robot, SupportsTaskCheck, TaskResult
from dmp_teach.storage.models import DmpRecord
from dmp_teach.storage.protocol import LibraryStore
from dmp_teach.workflow import advice, arm, backoff
from dmp_teach.workflow import events as ev
from dmp_teach.workflow import machine as m
from dmp_teach.workflow.advice import Advice, marked_after, seconds_into, state_now
from dmp_teach.workflow.automatic import create_dmp, modify
from dmp_teach.workflow.context import StepContext
from dmp_teach.workflow.execution import executable_problem, plan_on, start_joints
from dmp_teach.workflow.journal import RecordingJournal, start_journal
from dmp_teach.workflow.options import SessionOptions
from dmp_teach.workflow.poses import pose_kinematics
from dmp_teach.workflow.recovery import restore, snapshot, task_data
from dmp_teach.workflow.store import SessionStore

Listener = Callable[[ev.Event], None]
TickListener = Callable[[JointState], None]


class _Model:
    """The plain-class model the :mod:`transitions` machine runs on (holds ``state``).

    Its guard methods ask the session; they never change anything.
    """

    state: str

    def __init__(self, session: TeachingSession) -> None:
        self._session = session

    def has_dmp(self) -> bool:
        return self._session.has_dmp()

    def has_parent(self) -> bool:
        return self._session.has_parent()

    def has_execution(self) -> bool:
        return self._session.has_execution()

    def has_mark(self) -> bool:
        return self._session.has_mark()

    def can_back_off(self) -> bool:
        return self._session.can_back_off()


class _Steps:
    """The session's :class:`~dmp_teach.workflow.context.StepContext`: what its step modules
    (automatic, recovery) may do with it, delegated to its private members."""

    def __init__(self, session: TeachingSession) -> None:
        self.session = session
        self.store = session._store
        self.log = session._log
        self.emit = session._emit
        self.fire = session._fire
        self.automatic = session._automatic
        self.set_dmp = session._set_dmp
        self.load_dmp = session._load_dmp
        self.set_no_dmp = session._set_no_dmp
        self.clear_evaluation = session._clear_evaluation
        self.clear_correction = session._clear_correction

    def set_state(self, state: str) -> None:
        self.session._machine.set_state(state, model=self.session._model)


class TeachingSession:
    """The paper's teaching loop on one robot and one library. See :mod:`dmp_teach.workflow`."""

    # -- construction ---------------------------------------------------------------------

    def __init__(
        self,
        robot: Robot,
        library: LibraryStore,
        *,
        lam: float | None = None,
        fit_options: dict[str, Any] | None = None,
        correction_limits: bool = True,
        start_from_dmp_y0: bool = True,
        scenario: str | None = None,
        operator_note: str = "",
        trim_rest: bool = True,
        blend: float | None = None,
        max_gap: float | None = None,
        solver: str = "auto",
        formulation: str | None = None,
        _resume: bool = False,
    ) -> None:
        self.robot = robot
        self.library = library
        self.options = SessionOptions(
            lam=lam,
            fit_options=dict(fit_options or {}),
            correction_limits=correction_limits,
            start_from_dmp_y0=start_from_dmp_y0,
            scenario=scenario,
            operator_note=operator_note,
            trim_rest=trim_rest,
            blend=blend,
            max_gap=max_gap,
            solver=solver,
            formulation=None if formulation is None else resolve_formulation(formulation),
        )
        self._pose_kinematics = pose_kinematics(robot)
        self._store = SessionStore(library)
        self._listeners: list[Listener] = []
        self._tick_listeners: list[TickListener] = []
        self._stop = threading.Event()
        self._model = _Model(self)
        self._machine = m.build_machine(self._model)
        self._steps: StepContext = _Steps(self)

        #: The current DMP (a ``dmp_teach.dmp.DMP``) and its library id.
        self.dmp: Primitive | None = None
        self.dmp_id: int | None = None
        self.dmp_parent_id: int | None = None
        #: The last demonstration (lead-through recording) and its id.
        self.demonstration: Trajectory | None = None
        self.demonstration_id: int | None = None
        #: The reference streamed in the last evaluation (DMP rollout at the control rate).
        self.reference: Trajectory | None = None
        #: The executed (measured) motion of the last evaluation; the deficient one if rejected.
        self.evaluation: Trajectory | None = None
        self.evaluation_id: int | None = None
        #: The deficient trajectory being / last corrected: the evaluation that was rejected.
        self.deficient: Trajectory | None = None
        self.deficient_id: int | None = None
        #: The corrective recording and the separation mark (sample index in it, and its time).
        self.corrective: Trajectory | None = None
        self.corrective_id: int | None = None
        self.mark_sample: int | None = None
        self.mark_time: float | None = None
        #: The engine's result of the last correction (``.cut_index``, ``.y_m``, ``.merged`` …).
        self.correction: CorrectionResult | None = None
        self.correction_id: int | None = None
        #: The task check of the last evaluation and the verdict it proposes.
        self.task_result: TaskResult | None = None
        self.proposed_success: bool | None = None
        self.evaluation_stopped: bool = False
        #: The message of the error that led to the ``error`` state.
        self.last_error: str | None = None
        #: Wall-clock timings (s) of the last automatic steps: ``fit``, ``execute``, ``modify``.
        self.timings: dict[str, float] = {}
        #: What :meth:`resume` did (one line), ``None`` for a new session.
        self.resume_note: str | None = None

        self.session_id: int = self._store.create(snapshot(self)) if not _resume else -1
        #: the recording in progress, kept on disk while it runs (:mod:`.journal`)
        self._journal: RecordingJournal | None = None

    @classmethod
    def resume(
        cls,
        robot: Robot,
        library: LibraryStore,
        *,
        listener: Listener | None = None,
        **options: Any,
    ) -> TeachingSession:
        """Continue the library's latest session (a new one if there is none).

        A session that died in a lead-through state goes back to the state before it (what
        the journal kept of the unfinished recording is stored, unused, and its id reported:
        :mod:`~dmp_teach.workflow.journal`); one that died while fitting
        or modifying repeats that step from the saved recordings; one that died while the robot
        executed goes back to ``ready``. ``listener`` (optional) is added before anything
        happens, so it also gets the resume's own events; ``resume_note`` holds its log line.
        """
        record = SessionStore(library).latest()
        if record is None:
            session = cls(robot, library, **options)
            if listener is not None:
                session.add_listener(listener)
            return session
        session = cls(robot, library, _resume=True, **options)
        if listener is not None:
            session.add_listener(listener)
        session.session_id = record.id
        restore(session._steps, record)
        return session

    # -- listeners ------------------------------------------------------------------------

    def add_listener(self, callback: Listener) -> Callable[[], None]:
        """Call ``callback(event)`` for every event (synchronously, in the firing thread).

        Returns a function that removes the listener.
        """
        self._listeners.append(callback)
        return lambda: self._listeners.remove(callback)

    def add_tick_listener(self, callback: TickListener) -> Callable[[], None]:
        """Call ``callback(joint_state)`` on every control tick of an evaluation, *from the
        robot's control thread* (keep it cheap). Returns a function that removes it."""
        self._tick_listeners.append(callback)
        return lambda: self._tick_listeners.remove(callback)

    def _emit(self, event: ev.Event) -> None:
        for callback in list(self._listeners):
            callback(event)

    def post_event(self, event: ev.Event) -> None:
        """Hand ``event`` to the listeners in the calling thread: for drivers that run beside
        the session (the virtual operator's :class:`~dmp_teach.workflow.events.OperatorPhase`);
        it changes nothing in the session."""
        self._emit(event)

    def _log(self, text: str, level: str = "info", why: Advice | None = None) -> None:
        self._emit(ev.LogLine(text, level, advice=why))  # type: ignore[arg-type]

    # -- guards (side-effect free; used by the machine) ------------------------------------

    def has_dmp(self) -> bool:
        """A DMP is current."""
        return self.dmp is not None

    def has_parent(self) -> bool:
        """The current DMP has a parent to go back to."""
        return self.dmp is not None and self.dmp_parent_id is not None

    def has_execution(self) -> bool:
        """The last evaluation recorded at least two samples."""
        return self.evaluation is not None and self.evaluation.n_samples >= 2

    def has_mark(self) -> bool:
        """The separation is marked in the current corrective demonstration."""
        return self.mark_sample is not None

    def can_back_off(self) -> bool:
        """The robot backs off by itself along the executed motion being corrected."""
        return backoff.can_back_off(self._steps)

    # -- queries for the UI ---------------------------------------------------------------

    def valid_triggers(self) -> tuple[str, ...]:
        """The operator triggers that are valid right now (guards included), in TRIGGERS order."""
        return tuple(t for t in m.TRIGGERS if self._may(t))

    def is_valid(self, trigger: str) -> bool:
        """``trigger`` is valid right now (guards included)."""
        return trigger in m.TRIGGERS and self._may(trigger)

    def _may(self, trigger: str) -> bool:
        return bool(getattr(self._model, f"may_{trigger}")())

    @property
    def state(self) -> str:
        """The machine's current state (one of :data:`~dmp_teach.workflow.machine.STATES`)."""
        return str(self._model.state)

    def explain_refusal(self, trigger: str) -> Advice:
        """Why ``trigger`` is refused now and what to do first (``str()`` of it is the
        :class:`~dmp_teach.errors.InvalidTransition` message)."""
        failed = m.failed_guard(self.state, trigger, lambda guard: bool(getattr(self, guard)()))
        return advice.refusal(trigger, self.state, failed)

    def _require(self, trigger: str) -> None:
        if not self._may(trigger):
            why = self.explain_refusal(trigger)
            self._log(str(why), "warning", why)
            raise InvalidTransition(str(why))

    def next_step(self) -> Advice:
        """What the operator should do next: facts, and the triggers to fire as placeholders
        (:class:`~dmp_teach.workflow.advice.Advice`; ``str()`` words them by name)."""
        return advice.next_step(self)

    def request_stop(self) -> None:
        """Ask a running evaluation to stop (thread-safe; the robot holds its position).

        The stopped motion is saved and can be judged (typically rejected) like a full one.
        """
        self._stop.set()

    # -- machine plumbing -----------------------------------------------------------------

    def _fire(self, trigger: str, apply: Callable[[], None] | None = None, **data: Any) -> None:
        """Fire ``trigger`` on the machine, then ``apply`` the new data, persist, emit."""
        old = self.state
        if not self._machine.events[trigger].trigger(self._model):
            raise InvalidTransition(str(self.explain_refusal(trigger)))  # guarded by _require
        if apply is not None:
            apply()
        self._store.save(self.session_id, snapshot(self), trigger, old, self.state, data)
        self._emit(ev.StateChanged(old, self.state, trigger))

    def _fail(self, exc: BaseException, step: str) -> None:
        message = str(exc) or type(exc).__name__
        self.last_error = f"{step} failed: {message}"
        old = self.state
        self._machine.events["failed"].trigger(self._model)
        self._store.save(
            self.session_id,
            snapshot(self),
            "failed",
            old,
            self.state,
            {"error": self.last_error, "type": type(exc).__name__},
        )
        self._emit(ev.StateChanged(old, self.state, "failed"))
        self._emit(ev.ErrorOccurred(self.last_error, type(exc).__name__, old))
        self._log(self.last_error, "error")

    @contextmanager
    def _automatic(self, step: str) -> Iterator[None]:
        try:
            yield
        except DmpTeachError as exc:
            self._fail(exc, step)

    # -- triggers ---------------------------------------------------------------------------

    def start_demonstration(self) -> str:
        """Lead-through on: the operator leads the arm through the motion. Returns the state."""
        self._require("start_demonstration")
        self.robot.start_lead_through()
        self._start_journal()
        self._clear_evaluation()
        self._clear_correction()
        self._fire("start_demonstration")
        self._log("lead-through on: recording the demonstration")
        return self.state

    def finish_demonstration(self) -> str:
        """Stop recording, save the demonstration, then fit the DMP (automatic)."""
        self._require("finish_demonstration")
        recording = self._stop_lead("demonstration")
        self.demonstration = recording
        self.demonstration_id = self._save_recording(recording, "demonstration")
        self._fire("finish_demonstration", trajectory_id=self.demonstration_id)
        create_dmp(self._steps)
        return self.state

    def evaluate(self, *, start_move: PoseMove | None = None) -> str:
        """Roll the DMP out, check the limits (before anything moves), execute, record.

        ``start_move``: the slow move to the DMP's start as the operator confirmed it, for a
        robot that asks (:func:`dmp_teach.workflow.arm.start_move`).

        Raises
        ------
        LimitViolation
            The rollout would leave the joint limits; nothing moved, the state is unchanged.
        RobotError
            The robot asks for a confirmed move to the start and ``start_move`` is not it;
            nothing moved, the state is unchanged.
        """
        self._require("evaluate")
        dmp = self.dmp
        assert dmp is not None
        measured = None if self.options.start_from_dmp_y0 else self.robot.read_state()
        try:
            reference = plan_on(self.robot, dmp, start=measured, kinematics=self._pose_kinematics)
            q_start = start_joints(dmp, reference) if measured is None else measured.q
            move = arm.confirmed_move(self, start_move)
        except DmpTeachError as exc:
            self._log(f"evaluation refused: {exc}", "warning")
            raise
        self._clear_evaluation()
        self.reference = reference
        self._fire("evaluate", dmp_id=self.dmp_id)
        with self._automatic("the evaluation"):
            self._stop.clear()
            arm.move_to_start(self, move, q_start)
            t0 = time.perf_counter()
            try:
                executed = self.robot.execute(reference, stop=self._stop, on_tick=self._on_tick)
            except MotionInterrupted as exc:  # a fault: keep what was measured, then fail
                self._save_partial(exc, "evaluation", self.dmp_id)
                raise
            self.timings["execute"] = time.perf_counter() - t0
            self.evaluation_stopped = self._stop.is_set()
            self._stop.clear()
            executed = executed.with_kind("evaluation")
            self.evaluation = executed
            self.evaluation_id = self._save_recording(executed, "evaluation", dmp_id=self.dmp_id)
            task: TaskResult | None = None
            if isinstance(self.robot, SupportsTaskCheck):
                task = self.robot.task_result()
            self.task_result = task
            if self.evaluation_stopped:
                self.proposed_success = False
            else:
                self.proposed_success = (
                    None if task is None else bool(task.success and not task.collision)
                )
            self._fire("executed", trajectory_id=self.evaluation_id, **task_data(self))
            self._emit(
                ev.EvaluationResult(
                    self.evaluation_id,
                    task,
                    self.proposed_success,
                    self.evaluation_stopped,
                    self.timings["execute"],
                )
            )
            self._log(advice.evaluation_line(self))
        return self.state

    def accept(self) -> str:
        """The operator confirms the evaluation succeeded (the paper's "successful")."""
        self._require("accept")
        self._fire("accept", dmp_id=self.dmp_id)
        if self.evaluation_stopped:
            self._log("you accepted the run as good although you stopped it", "warning")
        elif self.proposed_success is False:
            self._log(
                "you accepted the run as good although the task check said it failed", "warning"
            )
        self._log(f"DMP {self.dmp_id} accepted")
        return self.state

    def reject(self) -> str:
        """The evaluation was deficient: lead-through on for the corrective demonstration."""
        self._require("reject")
        self.robot.start_lead_through()
        self._start_journal()
        self._clear_correction()
        self.deficient = self.evaluation
        self.deficient_id = self.evaluation_id
        self._fire("reject", deficient_id=self.deficient_id)
        self._log(
            "rejected: lead the arm back along the faulty path, mark the separation where it was "
            "still good, then demonstrate the right ending and finish the correction"
        )
        return self.state

    def mark_separation(self, sample: int | None = None) -> int:
        """Mark the separation point at recording ``sample`` (``None``: the newest sample now).

        The last mark wins. Returns the sample the mark landed on.

        Raises
        ------
        CorrectionError
            Nothing recorded yet, or ``sample`` is not in the recording so far.
        """
        self._require("mark_separation")
        newest = int(self.robot.recording_sample())
        if sample is None:
            sample = newest
        if newest < 0:
            raise CorrectionError(
                "nothing is recorded yet; move the arm a little, then mark the separation again"
            )
        sample = int(sample)
        if not 0 <= sample <= newest:
            raise CorrectionError(
                f"mark sample {sample} is outside the recording so far (samples 0…{newest})"
            )
        recording = self.robot.recording()
        t_mark = float(recording.t[sample]) if recording is not None else float("nan")
        moved = self.mark_sample is not None
        self.mark_sample = sample
        self.mark_time = t_mark
        self._fire("mark_separation", sample=sample, t=t_mark)
        self._emit(ev.MarkPlaced(sample, t_mark))
        self._log(f"separation {'moved' if moved else 'marked'} {marked_after(recording, sample)}")
        return sample

    def back_off(self, direction: int = -1) -> str:
        """The robot moves slowly back (``direction`` -1) or forwards (+1) along the rejected
        evaluation's executed motion, recording (:mod:`dmp_teach.workflow.backoff`)."""
        self._require("back_off")
        backoff.start(self._steps, direction)
        return self.state

    def release_back_off(self) -> int:
        """Stop the back-off smoothly; the separation mark goes where it stopped (its sample)."""
        self._require("release_back_off")
        return backoff.release(self._steps)

    def finish_correction(self) -> str:
        """Stop recording, save the corrective demonstration, then modify the DMP (automatic).

        Raises
        ------
        CorrectionError
            Nothing was recorded after the mark yet; the recording goes on, nothing changes.
        """
        self._require("finish_correction")
        assert self.mark_sample is not None
        newest = int(self.robot.recording_sample())
        if self.mark_sample >= newest - 1:
            recording = self.robot.recording()
            message = (
                "cannot finish the correction yet: the separation mark "
                f"({seconds_into(recording, self.mark_sample)}) is at the end of the recording "
                f"({seconds_into(recording, newest)} so far); lead the arm along the right "
                "ending first, then finish the correction (the recording goes on)"
            )
            self._log(message, "warning")
            raise CorrectionError(message)
        recording = self._stop_lead("corrective", self.dmp_id)
        self.corrective = recording
        self.corrective_id = self._save_recording(recording, "corrective", dmp_id=self.dmp_id)
        if self.mark_sample is not None:
            self.mark_time = float(recording.t[min(self.mark_sample, recording.n_samples - 1)])
        self._fire("finish_correction", trajectory_id=self.corrective_id)
        modify(self._steps)
        return self.state

    def undo(self) -> str:
        """Go back to the parent of the current DMP."""
        self._require("undo")
        assert self.dmp_parent_id is not None
        child = self.dmp_id
        parent = self._store.get_dmp(self.dmp_parent_id)

        def apply() -> None:
            self._set_dmp(parent)
            self._clear_evaluation()
            self._clear_correction()

        self._fire("undo", apply, dmp_id=parent.id, undone=child)
        self._emit(ev.DmpChanged(self.dmp_id, "undo"))
        self._log(f"undo: back from DMP {child} to its parent, DMP {self.dmp_id}")
        return self.state

    def select_dmp(self, dmp_id: int) -> str:
        """Make library DMP ``dmp_id`` the current one.

        Raises
        ------
        RecordNotFound
            No such DMP; nothing changes.
        InvalidTransition
            The DMP's joints are not this robot's.
        """
        self._require("select_dmp")
        record = self._store.get_dmp(int(dmp_id))
        message = executable_problem(
            int(dmp_id),
            record.parameters.formulation,
            record.parameters.joint_names,
            self.robot.joint_names,
            pose_kinematics=self._pose_kinematics is not None,
        )
        if message is not None:
            self._log(message, "warning")
            raise InvalidTransition(message)
        self._set_dmp(record)
        self._clear_evaluation()
        self._clear_correction()
        self._fire("select_dmp", dmp_id=self.dmp_id)
        self._emit(ev.DmpChanged(self.dmp_id, "select"))
        self._log(f"selected DMP {self.dmp_id} ({record.name})")
        return self.state

    def abort(self) -> str:
        """Cancel the current step and go back to the last safe state.

        A recording in progress is stopped and saved (marked aborted), but not used.
        """
        self._require("abort")
        was = self.state
        self._stop_recording_if_any("aborted")
        if was in (m.CORRECTING, m.BACKING_OFF):
            self._clear_correction()
        self.last_error = None
        self._fire("abort")
        self._log(f"cancelled; now {state_now(self.state)}")
        return self.state

    def reset(self) -> str:
        """Start over: stop any recording (saved), move the robot home, no current DMP."""
        self._require("reset")
        self._stop_recording_if_any("reset")
        where = arm.reset_robot(self)  # a real arm holds: it moves only when confirmed
        self._set_no_dmp()
        self.demonstration = None
        self.demonstration_id = None
        self._clear_evaluation()
        self._clear_correction()
        self.last_error = None
        self._fire("reset")
        self._emit(ev.DmpChanged(None, "reset"))
        self._log(f"reset: {where}, no DMP chosen")
        return self.state

    # -- helpers --------------------------------------------------------------------------

    def _on_tick(self, state: JointState) -> None:
        for callback in list(self._tick_listeners):
            callback(state)

    def _save_recording(
        self, trajectory: Trajectory, what: str, dmp_id: int | None = None, note: str = ""
    ) -> int:
        trajectory_id = self._store.add_trajectory(trajectory, dmp_id, note=note)
        if trajectory.kind in ("demonstration", "corrective"):  # committed: no journal of it
            self._end_journal()
        self._emit(
            ev.RecordingSaved(
                trajectory_id, trajectory.kind, trajectory.n_samples, trajectory.duration
            )
        )
        self._log(f"{what} saved as trajectory {trajectory_id} ({trajectory.duration:.2f} s)")
        return trajectory_id

    def _stop_lead(self, kind: str, dmp_id: int | None = None) -> Trajectory:
        """Stop the lead-through; a recording a fault cut short is saved before the error."""
        try:
            return self.robot.stop_lead_through().with_kind(kind)  # type: ignore[arg-type]
        except MotionInterrupted as exc:
            self._save_partial(exc, kind, dmp_id)
            raise

    def _save_partial(self, exc: MotionInterrupted, kind: str, dmp_id: int | None) -> None:
        rec = exc.recording
        if isinstance(rec, Trajectory) and rec.n_samples >= 2:
            note = f"partial: {exc}"
            self._save_recording(rec.with_kind(kind), f"partial {kind}", dmp_id, note=note)  # type: ignore[arg-type]

    def _stop_recording_if_any(self, why: str) -> None:
        if self.state not in m.LEAD_THROUGH_STATES:
            return
        kind = "demonstration" if self.state == m.DEMONSTRATING else "corrective"
        try:
            recording = self.robot.stop_lead_through()
        except MotionInterrupted as exc:  # a fault ended it: what was measured comes with it
            self._save_partial(exc, kind, None)
            return
        except RobotError as exc:
            self._log(f"could not stop the recording cleanly: {exc}", "warning")
            return
        if recording.n_samples >= 1:
            self._save_recording(
                recording.with_kind(kind),  # type: ignore[arg-type]
                f"{why} {kind} recording (not used)",
                note=why,
            )
        self._end_journal()  # nothing recorded: nothing to keep either

    def _start_journal(self) -> None:
        self._end_journal()  # one recording at a time
        warn = lambda text: self._log(text, "warning")  # noqa: E731
        self._journal = start_journal(self.library, self.session_id, self.robot.recording, warn)

    def _end_journal(self) -> None:
        if self._journal is not None:
            self._journal.discard()
            self._journal = None

    def _set_dmp(self, record: DmpRecord, dmp: Primitive | None = None) -> None:
        self.dmp = dmp if dmp is not None else record.to_dmp()
        self.dmp_id = int(record.id)
        self.dmp_parent_id = None if record.parent_id is None else int(record.parent_id)

    def _load_dmp(self, dmp_id: int) -> None:
        self._set_dmp(self._store.get_dmp(dmp_id))

    def _clear_evaluation(self) -> None:
        self.reference = None
        self.evaluation = None
        self.evaluation_id = None
        self.task_result = None
        self.proposed_success = None
        self.evaluation_stopped = False

    def _clear_correction(self) -> None:
        self.deficient = None
        self.deficient_id = None
        self.corrective = None
        self.corrective_id = None
        self.mark_sample = None
        self.mark_time = None
        self.correction = None
        self.correction_id = None

    def _set_no_dmp(self) -> None:
        self.dmp = None
        self.dmp_id = None
        self.dmp_parent_id = None
