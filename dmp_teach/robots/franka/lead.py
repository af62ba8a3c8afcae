"""Lead-through on a Franka arm: the part of :class:`~dmp_teach.robots.franka.FrankaRobot` that
switches guiding mode and records the measured joints while the operator leads the arm.

Guiding mode
    On the arm the operator holds the enabling device and presses the guide buttons at the
    flange; the arm is then gravity compensated and follows the hand in the directions libfranka's
    ``setGuidingMode`` unlocked. :meth:`LeadThrough.start_lead_through` unlocks all six Cartesian
    directions and the elbow (``set_guiding_mode([True] * 6, True)``);
    :meth:`LeadThrough.stop_lead_through` locks them again (``set_guiding_mode([False] * 6,
    False)``), so that outside a demonstration or a correction the guide buttons do not move the
    arm (a push on it is then a contact the arm reports, not a motion nobody records). A lost
    connection ends the recording; nothing is sent then.
Recording
    A thread polls the arm's newest state (:class:`LeadRecording`, into a
    :class:`~dmp_teach.robots.streaming.StateRecorder`) at the arm's rate; the recording is
    the measured joints resampled to 250 Hz on the arm's
    clock from the first state, and the separation mark is the 250 Hz sample of the newest
    measured state (:meth:`LeadThrough.recording_sample`).
franky-sim
    franky-sim 1.0.4 has no handler for the guiding command (its server exits on it:
    ``KeyError: 6``): ``configure_guiding`` is off for a loopback host (a simulator); sent anyway,
    the driver says "guiding mode is not supported by the server" once the server stops
    answering.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted, RobotError
from dmp_teach.robots.franka.support import _Closed, _one_line
from dmp_teach.robots.streaming import StateRecorder

FloatArray = NDArray[np.float64]

T = TypeVar("T")

#: What the operator must do on the arm in lead-through (the task panel shows it).
LEAD_THROUGH_HINT = (
    "guiding: hold the enabling device and press the two guide buttons at the flange, "
    "then lead the arm"
)
#: ``set_guiding_mode`` arguments: every Cartesian direction and the elbow free, or locked.
GUIDING_ON = ([True] * 6, True)
GUIDING_OFF = ([False] * 6, False)


class LeadThrough:
    """Lead-through methods of the Franka driver (a mixin of ``FrankaRobot``, which provides the
    connection, the lock and the mode)."""

    _lock: threading.RLock
    _mode: str  # idle | lead | execute
    _lead: LeadRecording | None
    _robot: Any
    _franky: Any
    host: str
    configure_guiding: bool
    record_rate: float

    if TYPE_CHECKING:  # provided by FrankaRobot

        @property
        def joint_names(self) -> tuple[str, ...]: ...

        def read_state(self) -> Any: ...

        def _command(self, call: Callable[[], T], what: str) -> T: ...

        def _read_raw_state(self, timeout_factor: float) -> Any: ...

        def stop_back_off(self) -> None: ...

        def wait_back_off(self) -> Any: ...

        def back_off_status(self) -> Any: ...

    def start_lead_through(self) -> None:
        """Guiding mode on (all directions and the elbow free) and recording of the measured
        joints at 250 Hz.

        On the arm the operator must hold the enabling device and press the guide buttons at
        the flange; the arm is then gravity compensated and follows the hand.
        """
        with self._lock:
            if self._mode != "idle":
                raise RobotError(f"cannot start lead-through during {self._mode}")
            if self.configure_guiding:
                self._set_guiding_mode(GUIDING_ON, "switching to guiding mode")
            first = self.read_state()
            self._lead = LeadRecording(
                lambda: self._robot.state,
                self._franky.Exception,
                (first.t, first.q, first.qd),
                self.joint_names,
                self.record_rate,
            )
            self._mode = "lead"

    def _set_guiding_mode(self, mode: tuple[list[bool], bool], what: str) -> None:
        """``set_guiding_mode(*mode)``; a server that does not implement it is named as such."""
        axes, elbow = mode
        try:
            self._command(lambda: self._robot.set_guiding_mode(list(axes), elbow), what)
        except RobotError as exc:
            try:
                self._read_raw_state(2.0)
            except RobotError:
                # franky-sim 1.0.4 has no handler for libfranka's kSetGuidingMode (6): its
                # server exits on it (KeyError: 6) and the command is never answered
                self._robot = _Closed()
                raise RobotError(
                    f"guiding mode is not supported by the server at {self.host}: it stopped "
                    "answering on the guiding-mode command (franky-sim does not implement it; "
                    "restart it). On a simulator, lead-through records without guiding mode"
                ) from None
            raise exc from None

    def recording_sample(self) -> int:
        """The 250 Hz sample index of the newest measured state (``-1`` when not recording)."""
        with self._lock:
            lead = self._lead if self._mode == "lead" else None
        return -1 if lead is None else lead.sample()

    def recording(self) -> Trajectory | None:
        """The lead-through recording so far at 250 Hz (``None`` when not recording)."""
        with self._lock:
            lead = self._lead if self._mode == "lead" else None
        return None if lead is None else lead.trajectory()

    def lead_fault(self) -> str | None:
        """Why the lead-through recording ended by itself (the connection was lost), or
        ``None`` (also when not recording)."""
        lead = self._lead if self._mode == "lead" else None
        return None if lead is None else lead.error

    def stop_lead_through(self) -> Trajectory:
        """Stop recording, lock guiding mode again, and return the recording (kind
        ``"demonstration"``, 250 Hz).

        Raises :class:`MotionInterrupted` (with the recording) when the connection was lost
        (guiding mode is then left as it was: nothing can be sent), or when locking guiding
        mode failed (the recording is whole: the arm did not answer the command).
        """
        status = self.back_off_status()
        if status is not None and status.moving:  # a back-off still moving: stop it first
            self.stop_back_off()
            self.wait_back_off()
        with self._lock:
            lead = self._lead
            if self._mode != "lead" or lead is None:
                raise RobotError("lead-through is not on")
            self._mode = "idle"
            self._lead = None
        recording = lead.stop()  # raises MotionInterrupted with the recording when lost
        if self.configure_guiding:
            try:
                self._set_guiding_mode(GUIDING_OFF, "locking guiding mode")
            except RobotError as exc:
                raise MotionInterrupted(
                    f"{exc}; the guide buttons may still move the arm; the "
                    f"{recording.t[-1]:.2f} s recorded were kept",
                    recording=recording,
                    recoverable=False,
                ) from None
        return recording

    @property
    def in_lead_through(self) -> bool:
        """Recording a lead-through now."""
        return self._mode == "lead"


class LeadRecording:
    """A lead-through recording: a thread polls the arm's measured state into a
    :class:`StateRecorder` (libfranka's ``state`` blocks until the next 1 kHz packet).

    Parameters
    ----------
    poll : callable
        Returns the arm's newest state (franky's ``Robot.state``: ``.time``, ``.q``, ``.dq``).
    lost : exception type
        What ``poll`` raises when the connection is lost (franky's ``Exception``).
    first : tuple (t, q, dq)
        The first measured state (t: robot clock, s; q, dq: shape (7,)); the recording's t = 0.
    joint_names : tuple of str
    rate : float
        The recording's rate (Hz).
    """

    def __init__(
        self,
        poll: Callable[[], Any],
        lost: type[BaseException],
        first: tuple[float, FloatArray, FloatArray],
        joint_names: tuple[str, ...],
        rate: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._poll, self._lost = poll, lost
        self.recorder = StateRecorder(clock)
        self.recorder.add(*first)
        self.t0 = first[0]
        self.joint_names, self.rate = joint_names, rate
        #: why the recording ended by itself (the connection was lost), else ``None``
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="franka-lead-through", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                state = self._poll()
            except self._lost as exc:
                self.error = f"the connection to the arm was lost: {_one_line(exc)}"
                return
            self.recorder.add(
                float(state.time.to_sec()), np.array(state.q, float), np.array(state.dq, float)
            )
            time.sleep(0.0005)

    def sample(self) -> int:
        """The index of the newest measured state on the recording's grid."""
        return self.recorder.index_at(self.t0, self.rate)

    def trajectory(self) -> Trajectory | None:
        """The recording so far (kind ``"demonstration"``; ``None`` only when empty)."""
        res = self.recorder.resampled(self.rate, self.t0)
        if res is None:
            return None
        return Trajectory(res.t, res.q, self.joint_names, "demonstration")

    def stop(self) -> Trajectory:
        """Stop the thread (waits at most 2 s) and return the recording.

        Raises :class:`~dmp_teach.errors.MotionInterrupted` (with the recording) when the
        connection was lost meanwhile.
        """
        self._stop.set()
        self._thread.join(timeout=2.0)
        rec = self.trajectory()
        assert rec is not None  # the first state was added at the start
        if self.error is not None:
            raise MotionInterrupted(
                f"{self.error}; the {rec.t[-1]:.2f} s recorded were kept",
                recording=rec,
                recoverable=False,
            )
        return rec
