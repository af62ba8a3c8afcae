"""The virtual operator's driver: runs a robot's scripted operator against a teaching session.

A robot with the :class:`~dmp_teach.robot.SupportsVirtualOperator` capability (the simulation)
comes with a scripted operator (:class:`dmp_teach.robot.VirtualOperator`). This driver pairs it
with a :class:`~dmp_teach.workflow.session.TeachingSession` and posts the operator's phases as
:class:`~dmp_teach.workflow.events.OperatorPhase` events through the session's event stream:

* demonstration: ``demonstrating`` → ``done``;
* correction: ``leading back`` → ``waiting for the mark`` (only when a person marks) →
  ``demonstrating the ending`` → ``done``; when a person backs the robot off
  (``back_off="robot"``) there is no ``leading back``: the hand waits for the mark off the arm.

Two ways to run it:

* **In the caller's thread** (headless runs, tests): :meth:`OperatorDriver.demonstrate` (start
  pose, ``start_demonstration``, the script) and :meth:`OperatorDriver.correct` (``reject``, the
  script, ``mark_separation`` at the operator's own mark); the caller then finishes with
  ``finish_demonstration`` / ``finish_correction``.
* **In the background** (the TUI): :meth:`start_demonstration` / :meth:`start_correction` fire
  the trigger in the session's thread and run the script in the driver's own thread; during a
  correction the hand waits at the end of the backward motion for the person's mark
  (:meth:`press_mark`; the TUI stamps the mark itself with the robot's sample). The phase
  events then come from the driver's thread.

A script that stops because the lead-through ended under it (the person finished or aborted)
ends with ``done`` and ``stopped``; one that failed ends with ``done`` and ``error``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Literal

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import DmpTeachError, TrialError
from dmp_teach.robot import SupportsBackOff, VirtualOperator
from dmp_teach.workflow.events import OperatorPhase
from dmp_teach.workflow.session import TeachingSession

Task = Literal["demonstration", "correction"]


class OperatorDriver:
    """Runs ``operator`` (the robot's virtual operator) on ``session``.

    Parameters
    ----------
    session : TeachingSession
        The session whose robot the operator leads; phase events go through its listeners.
    operator : dmp_teach.robot.VirtualOperator
        From ``robot.virtual_operator(seed)``.
    """

    def __init__(
        self, session: TeachingSession, operator: VirtualOperator, *, back_off: str = "hand"
    ) -> None:
        if back_off not in ("hand", "robot"):
            raise TrialError(f"back_off is 'hand' or 'robot', not {back_off!r}")
        self.session = session
        self.operator = operator
        #: who leads back in a background correction: "hand" (the operator's script) or
        #: "robot" (a person holds the back-off key while the hand waits, off the arm)
        self.back_off = back_off
        #: the running (or last) background correction leaves the way back to the robot
        self.hands_off = False
        self._lock = threading.Lock()
        self._task: Task | None = None
        self._phase: str | None = None
        self._thread: threading.Thread | None = None

    # -- what it is doing (any thread) ---------------------------------------------------
    @property
    def task(self) -> Task | None:
        """``"demonstration"`` or ``"correction"`` while a script runs, else ``None``."""
        with self._lock:
            return self._task

    @property
    def phase(self) -> str | None:
        """The running script's phase (``None`` when none runs)."""
        with self._lock:
            return self._phase

    @property
    def waiting_for_mark(self) -> bool:
        """The hand waits at the end of the backward motion for :meth:`press_mark`."""
        return self.phase == "waiting for the mark"

    def press_mark(self) -> bool:
        """The person marked: release a hand waiting for it. Returns whether one waited (an
        early mark does not release the hand: it goes on back and waits)."""
        if not self.waiting_for_mark:
            return False
        self.operator.press_mark()
        return True

    def cancel(self) -> None:
        """Release a hand waiting for the mark (the lead-through is ending; any thread)."""
        self.operator.press_mark()

    def join(self, timeout: float | None = None) -> bool:
        """Wait for a background script; ``True`` when none runs any more."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    # -- in the caller's thread ----------------------------------------------------------
    def demonstrate(self, *, deficient: bool = True) -> None:
        """Start pose, ``start_demonstration``, then the operator's demonstration (blocks)."""
        self._begin_demonstration()
        self._script(
            "demonstration",
            lambda: self.operator.demonstrate(deficient=deficient),
            "demonstrating",
            background=False,
        )

    def correct(self, *, back_off: bool = False) -> int:
        """``reject``, the operator's correction with its own mark, ``mark_separation``.

        With ``back_off`` the robot leads back (issue 27): the operator holds the key
        (``back_off``) and lets go (``release_back_off``) where it sees the motion was still
        good; the release is the mark. Returns the sample the mark landed on.
        """
        executed = self._begin_correction()
        marks: list[int] = []
        keys = _SessionKeys(self.session) if back_off else None

        def run() -> None:
            marks.append(
                self.operator.correct(
                    executed, on_phase=self._on_phase("correction"), back_off=keys
                )
            )

        self._script("correction", run, None, background=False)
        if not marks:
            raise TrialError("the virtual operator's correction ended without a mark")
        return self.session.mark_separation(marks[0])

    # -- in the background ---------------------------------------------------------------
    def start_demonstration(self) -> None:
        """Start pose and ``start_demonstration`` here; the script in the driver's thread."""
        self._begin_demonstration()
        self._background("demonstration", self.operator.demonstrate, "demonstrating")

    def start_correction(self) -> None:
        """``reject`` here; the correction in the driver's thread, waiting for the mark.

        With ``back_off="robot"`` on a robot that backs off by itself the hand stays off the
        arm while it waits (:attr:`hands_off`): the person holds the back-off key, and
        :meth:`press_mark` after its release (or the mark key) lets the hand lead the ending
        from where the arm stopped (issue 27).
        """
        executed = self._begin_correction()
        hands_off = self.back_off == "robot" and self.session.can_back_off()
        self.hands_off = hands_off

        def run() -> None:
            self.operator.correct(
                executed,
                wait_for_mark=True,
                on_phase=self._on_phase("correction"),
                hands_off=hands_off,
            )

        self._background("correction", run, None)

    # -- internals -----------------------------------------------------------------------
    def _begin_demonstration(self) -> None:
        robot = self.session.robot
        robot.reset(self.operator.start_configuration())
        self.session.start_demonstration()

    def _begin_correction(self) -> Trajectory:
        executed = self.session.evaluation
        if executed is None:
            raise TrialError("nothing was evaluated yet: there is no motion to correct")
        self.session.reject()
        return executed

    def _on_phase(self, task: Task) -> Callable[[str], None]:
        def post(phase: str) -> None:
            with self._lock:
                self._task, self._phase = task, phase
            self.session.post_event(OperatorPhase(task, phase))

        return post

    def _background(self, task: Task, fn: Callable[[], object], first: str | None) -> None:
        if self._thread is not None and self._thread.is_alive():
            raise TrialError("the virtual operator is still busy with its last script")
        if first is not None:  # posted here, in the caller's (the session's) thread, in order
            self._on_phase(task)(first)
        else:
            with self._lock:
                self._task, self._phase = task, None
        thread = threading.Thread(
            target=self._script,
            args=(task, fn, None),
            kwargs={"background": True},
            name=f"operator-{task}",
            daemon=True,
        )
        self._thread = thread
        thread.start()

    def _script(
        self, task: Task, fn: Callable[[], object], first: str | None, *, background: bool
    ) -> None:
        """Post ``first`` (if any), run ``fn``, post ``done``.

        In the caller's thread an error is raised after ``done``; in the background it is
        posted with ``done`` (``stopped`` instead when the lead-through ended under it).
        """
        if first is not None:
            self._on_phase(task)(first)
        error: str | None = None
        stopped = False
        try:
            fn()
            # a realtime script may simply run out when the lead-through ends under it
            stopped = background and self.session.robot.recording_sample() < 0
        except Exception as exc:
            if not background:
                raise
            if self.session.robot.recording_sample() < 0:
                stopped = True  # the person ended the lead-through: not the script's fault
            elif isinstance(exc, DmpTeachError):
                error = str(exc)
            else:  # a bug in the script must not go unnoticed
                error = f"{type(exc).__name__}: {exc}"
        finally:
            with self._lock:
                self._task, self._phase = None, None
            self.session.post_event(OperatorPhase(task, "done", stopped=stopped, error=error))


class _SessionKeys:
    """The back-off key through the session's triggers (:class:`~dmp_teach.robot.BackOffKeys`)."""

    def __init__(self, session: TeachingSession) -> None:
        self.session = session

    def press(self) -> None:
        self.session.back_off()

    def moving(self) -> bool:
        robot = self.session.robot
        status = robot.back_off_status() if isinstance(robot, SupportsBackOff) else None
        return bool(status is not None and status.moving)

    def release(self) -> int:
        return self.session.release_back_off()
