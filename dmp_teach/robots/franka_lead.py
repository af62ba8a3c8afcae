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
    A thread polls the arm's newest state (:class:`~dmp_teach.robots.franka_stream.LeadRecording`)
    at the arm's rate; the recording is the measured joints resampled to 250 Hz on the arm's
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
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted, RobotError
from dmp_teach.robots.franka_stream import LeadRecording
from dmp_teach.robots.franka_support import _Closed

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
