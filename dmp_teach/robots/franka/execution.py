"""Execution on a Franka arm: the reference streamed on the arm's clock and watched (a mixin
of :class:`~dmp_teach.robots.franka.FrankaRobot`, which provides the connection, the lock, the
mode and the moves).

:meth:`Execution.execute` checks the reference (7 joints, its start within :data:`START_GAP` of
the measured joints, the jerk of the command the driver sends at the arm's 1 kHz), plays it as a
:class:`~dmp_teach.robots.streaming.StreamPlan` through franky's joint impedance motion, and
watches every published reference: a franky error or the states stopping for
``state_timeout`` s (measured on the driver's ``clock``), or a joint more than
:data:`MAX_DEVIATION` from the references it may still be tracking (the range published in
the last :data:`FOLLOW_WINDOW` s of the arm's time, :meth:`Execution._check_deviation`), stops
the motion and raises :class:`~dmp_teach.errors.MotionInterrupted` with the measured motion so
far. The recording is resampled to 250 Hz of the reference's clock
(:meth:`Execution._finish_recording`).

The plan runs on the **reference clock**: the arm's, except that it advances at most
:data:`MAX_REFERENCE_STEP` between two publishes. When the driver's thread is late (a loaded
machine, a stall of the process), the arm holds the last reference meanwhile and the next one
continues from there instead of jumping by the whole gap: the motion pauses for the time the
thread lost (``reference_held_s`` in the report) rather than the arm being pulled across it.
"""

from __future__ import annotations

import gc
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory, MotionInterrupted, RobotError
from dmp_teach.robot import JointLimits, JointState, TickCallback
from dmp_teach.robots.franka.feedforward import Feedforward
from dmp_teach.robots.franka.support import ExecutionReport, _fingerprint, _one_line
from dmp_teach.robots.streaming import StateRecorder, StreamPlan

FloatArray = NDArray[np.float64]

#: Recording and reference rate (Hz); the arm itself runs at 1 kHz.
RECORD_RATE = 250.0
#: The arm's control rate (Hz).
ARM_RATE = 1000.0
#: Hold after the path before the motion is stopped (s).
SETTLE_TIME = 0.4
#: The motion is stopped when a joint is this far (rad) from the reference it tracks (a
#: collision, or the controller losing the arm).
MAX_DEVIATION = 0.1
#: The arm is given this long (s, on its own clock) to reach a reference: the deviation is taken
#: from the range of the references published in the last ``FOLLOW_WINDOW`` s (and the one in
#: force at its start), so a blocked arm is stopped at most this much later.
FOLLOW_WINDOW = 0.1
#: Most arm time (s) the reference clock advances between two publishes (they come every
#: ~1 ms): a later publish continues the plan from where the last one left it, so a step of
#: the reference is at most the plan's speed times this. Before, a 0.143 s stall of this thread
#: (an idle test machine, 2026-12-25) made the reference jump 0.143 s along the plan, and
#: franky-sim's joint 7 was still 0.102 rad from it 0.1 s later: a good motion stopped. Gaps
#: up to this still advance the plan by their length, as before: in the TUI on franky-sim the
#: publishing thread's gaps of 10-40 ms are common (with 0.01 s here the plan was held 0.3 s
#: in a 3 s motion); 0.05 s holds only the stalls beyond them.
MAX_REFERENCE_STEP = 0.05
#: A reference may start at most this far (rad) from the measured joints; the difference is
#: blended out over the first ``StreamPlan.BLEND`` s (the same tolerance as check_limits').
START_GAP = 5e-3
#: Wait (s) for the first state of a motion.
FIRST_STATE_TIMEOUT = 5.0

_RECOVER = "clear the arm's error with error recovery before the next motion"


class Execution:
    """Execution methods of the Franka driver (a mixin of ``FrankaRobot``)."""

    _lock: threading.RLock
    _mode: str  # idle | lead | execute
    _robot: Any
    _franky: Any
    _clock: Callable[[], float]
    _executed: set[bytes]
    _status_at: float
    _t0: float
    _reference_clock: list[tuple[float, float]]
    speed: float
    first_speed: float | None
    state_timeout: float
    last_execution: ExecutionReport | None

    if TYPE_CHECKING:  # provided by FrankaRobot

        @property
        def joint_names(self) -> tuple[str, ...]: ...

        @property
        def limits(self) -> JointLimits: ...

        def read_state(self) -> JointState: ...

        def _impedance_motion(
            self,
            q: FloatArray,
            recorder: StateRecorder,
            on_tick: Callable[[Any], None] | None = None,
        ) -> Any: ...

        def _safe_stop(self) -> None: ...

        def _feedforward(self) -> Feedforward: ...

    def execute(
        self,
        reference: Trajectory,
        *,
        stop: threading.Event | None = None,
        on_tick: TickCallback | None = None,
    ) -> Trajectory:
        """Stream ``reference`` at :meth:`speed_for` it, return the measured motion at 250 Hz.

        Raises
        ------
        InvalidTrajectory
            Not this arm's 7 joints.
        RobotError
            Busy, or the reference starts more than ``START_GAP`` from the measured joints.
        LimitViolation
            The 1 kHz command would exceed a joint's jerk (the step from rest included).
        MotionInterrupted
            A reflex, the user stop or a lost connection during the motion; ``recording`` is
            the measured motion up to it.
        """
        if reference.n_dims != 7:
            raise InvalidTrajectory(
                f"reference has {reference.n_dims} joints; a Franka arm has 7 "
                f"({', '.join(self.joint_names)})"
            )
        speed = self.speed_for(reference)
        start = self.read_state()
        gap = float(np.max(np.abs(reference.y[0] - start.q)))
        if gap > START_GAP:
            raise RobotError(
                f"the reference starts {gap:.4f} rad away from the arm's joints (allowed "
                f"{START_GAP:g}); move to the DMP's start first (or roll the DMP out from the "
                "current position); nothing was moved"
            )
        plan = StreamPlan(reference, speed, np.asarray(self.limits.acceleration), start.q)
        plan.check_command_jerk(self.limits.jerk, self.joint_names, ARM_RATE)  # at 1 kHz
        with self._lock:
            if self._mode != "idle":
                raise RobotError(f"cannot execute during {self._mode}")
            self._mode = "execute"
        report = ExecutionReport(speed=speed)
        recorder = StateRecorder(self._clock)
        try:
            self._stream(plan, recorder, report, stop, on_tick)
        finally:
            with self._lock:
                self._mode = "idle"
                self._status_at = -1e9  # the status line reads the arm afresh after a motion
        self._executed.add(_fingerprint(reference))
        return self._finish_recording(plan, recorder, report)

    def speed_for(self, reference: Trajectory) -> float:
        """The speed factor :meth:`execute` uses for ``reference`` (``speed``, capped at
        ``first_speed`` the first time)."""
        if self.first_speed is None or _fingerprint(reference) in self._executed:
            return self.speed
        return min(self.speed, self.first_speed)

    def _stream(
        self,
        plan: StreamPlan,
        recorder: StateRecorder,
        report: ExecutionReport,
        stop: threading.Event | None,
        on_tick: TickCallback | None,
    ) -> None:
        """Publish the plan's reference on the arm's clock until it has settled (or faults)."""
        franky = self._franky

        def tick(state: Any) -> None:  # on the reference's clock, like the recording
            assert on_tick is not None
            q, dq = np.array(state.q, float), np.array(state.dq, float)
            t, t_first = float(state.time.to_sec()), recorder.first_time()
            on_tick(JointState(t_first + (t - t_first) * plan.speed, q, dq / plan.speed))

        q0 = plan.reference_at(0.0)[0]
        feedforward = self._feedforward()
        motion = self._impedance_motion(q0, recorder, None if on_tick is None else tick)
        try:
            self._robot.move(motion, asynchronous=True)
            t0 = recorder.wait_first(FIRST_STATE_TIMEOUT)
        except (franky.Exception, RobotError) as exc:
            self._safe_stop()
            raise MotionInterrupted(
                f"the motion could not start: {_one_line(exc)}; {_RECOVER}",
                recording=None,
                recoverable=True,
            ) from None
        self._t0 = t0
        wall0 = time.monotonic()
        updates = 0
        last_publish = t_ref = 0.0
        # (arm time, reference time) of every publish: the reference clock (module docstring)
        self._reference_clock = clock = [(0.0, 0.0)]
        # the references the arm may still be tracking: (arm time published, reference)
        published: deque[tuple[float, FloatArray]] = deque([(0.0, q0)])
        with _collector_frozen():  # no full collection of the heap while the arm moves
            while True:
                t_arm, q_arm, _, _ = recorder.latest()
                t = t_arm - t0
                t_ref += min(max(t - last_publish, 0.0), MAX_REFERENCE_STEP)
                self._check_alive(recorder, plan, report)
                self._check_deviation(q_arm, _tracked_range(published, t), plan, recorder, report)
                if stop is not None and stop.is_set() and plan.stop_at is None:
                    plan.request_stop(t_ref)
                    report.stopped = True
                if plan.finished(t_ref, SETTLE_TIME):
                    break
                t_next = t_ref + 1.0 / ARM_RATE
                q_r, dq_r = plan.reference_at(t_next)
                tau_ff = feedforward.torque(q_r, dq_r, plan.acceleration_at(t_next))
                motion.set_reference(franky.JointReference(q=q_r, dq=dq_r, tau_ff=tau_ff))
                published.append((t, q_r))
                clock.append((t, t_ref))
                updates += 1
                report.reference_max_gap_s = max(report.reference_max_gap_s, t - last_publish)
                report.reference_held_s = t - t_ref
                last_publish = t
                time.sleep(0.0005)
        self._safe_stop()
        span = recorder.latest()[0] - t0
        report.reference_rate_hz = updates / span if span > 0 else 0.0
        wall = time.monotonic() - wall0
        report.clock_ratio = span / wall if wall > 0 else 0.0

    def _check_alive(
        self, recorder: StateRecorder, plan: StreamPlan, report: ExecutionReport
    ) -> None:
        """Raise :class:`MotionInterrupted` on a franky error or when the states stop coming."""
        reason = None
        try:
            # raises the motion's error, if any (franky 2.0 returns True once the motion has
            # ended, although its docstring says "still in motion": we only use the raise)
            self._robot.poll_motion()
            still_moving = bool(self._robot.is_in_control)
        except self._franky.NetworkException as exc:
            reason = f"the connection to the arm was lost ({_one_line(exc)})"
            still_moving = False
        except self._franky.Exception as exc:
            reason = f"the arm stopped the motion: {_one_line(exc)}"
            still_moving = False
        if reason is None and not still_moving:
            reason = self._why_ended()
        if reason is None and recorder.silence() > self.state_timeout:
            t_last = recorder.latest()[0] - self._t0
            reason = (
                f"the connection to the arm was lost (no state for {self.state_timeout:g} s; "
                f"the last came {t_last:.3f} s into the motion, {len(recorder)} states in all)"
            )
        if reason is None:
            return
        self._safe_stop()
        partial = self._finish_recording(plan, recorder, report)
        report.notes.append(reason)
        raise MotionInterrupted(
            f"{reason}; the {partial.t[-1]:.2f} s measured so far were kept; {_RECOVER}",
            recording=partial,
            recoverable=True,
        )

    def _why_ended(self) -> str:
        """Why a motion we did not stop has ended: the error franky reports when joined."""
        try:
            self._robot.join_motion(timeout=1.0)
        except self._franky.NetworkException as exc:
            return f"the connection to the arm was lost ({_one_line(exc)})"
        except self._franky.Exception as exc:
            return f"the arm stopped the motion: {_one_line(exc)}"
        return "the arm ended the motion by itself (user stop or safety)"

    def _check_deviation(
        self,
        q: FloatArray,
        tracked: tuple[FloatArray, FloatArray],
        plan: StreamPlan,
        recorder: StateRecorder,
        report: ExecutionReport,
    ) -> None:
        """Stop and raise :class:`MotionInterrupted` when the arm is far from the references it
        may be tracking: ``tracked = (low, high)``, per joint the least and the greatest of
        them (each shape ``(7,)``, :func:`_tracked_range`); the deviation is the distance from
        ``q`` to that interval, ``max(low - q, q - high, 0)``.

        Not the plan at the state's time: when this thread is late the arm rightly follows
        the older reference, and that lag (``reference_max_gap_s`` in the report) is ours, not
        the arm's. Not the last reference alone either: after a stall of this thread the next
        reference jumps by the whole gap and the arm needs its time to get there (the test
        runs of 2026-12-24 stopped good motions at 0.135 and 0.106 rad so, on a loaded
        machine); on its way it lies between the old reference and the new. A blocked arm
        falls behind every new reference, so it is still stopped, at most ``FOLLOW_WINDOW``
        s later.
        """
        deviation = _deviation(q, tracked)
        j = int(np.argmax(deviation))
        if deviation[j] <= MAX_DEVIATION:
            return
        self._safe_stop()
        partial = self._finish_recording(plan, recorder, report)
        reason = (
            f"joint {self.joint_names[j]} was {deviation[j]:.3f} rad from the reference it tracks "
            f"(more than {MAX_DEVIATION:g} rad from all it got in {FOLLOW_WINDOW:g} s: blocked "
            f"or not following; the driver's longest gap between references was "
            f"{report.reference_max_gap_s:.3f} s)"
        )
        report.notes.append(reason)
        raise MotionInterrupted(
            f"the motion was stopped: {reason}; the {partial.t[-1]:.2f} s measured so far "
            f"were kept; {_RECOVER}",
            recording=partial,
            recoverable=True,
        )

    def _finish_recording(
        self, plan: StreamPlan, recorder: StateRecorder, report: ExecutionReport
    ) -> Trajectory:
        """The 250 Hz recording from the motion's first state; fills ``report``."""
        t0, speed = self._t0, plan.speed
        res = recorder.resampled(RECORD_RATE * speed, t0)  # every 4 ms of the reference's time
        if res is None:
            raise MotionInterrupted("the arm sent no state; nothing was recorded", recording=None)
        t_raw, q_raw = recorder.arrays()
        t_rel = _reference_times(t_raw - t0, self._reference_clock)
        inside = t_rel <= plan.duration if plan.stop_at is None else t_rel <= plan.stop_at
        if np.any(inside):
            q_ref = np.asarray(plan.spline(np.clip(t_rel[inside], 0.0, plan.duration)))
            report.max_tracking_error_rad = float(np.max(np.abs(q_raw[inside] - q_ref)))
        report.duration_s = float(res.t[-1])
        report.raw_samples = res.raw_samples
        report.raw_max_gap_s = res.raw_max_gap_s
        report.arm_rate_hz = res.raw_rate_hz
        report.recorded_samples = int(res.t.size)
        self.last_execution = report
        return Trajectory(res.t * speed, res.q, self.joint_names, "evaluation")


@contextmanager
def _collector_frozen() -> Iterator[None]:
    """The objects that exist now kept out of Python's cyclic collector while the arm moves
    (:func:`gc.freeze`; back with :func:`gc.unfreeze` after): in the TUI's process a full
    collection of its heap held the GIL for 60-142 ms (measured 2026-12-25 in the franky-sim
    TUI test, ``gc.callbacks``), and this thread published nothing meanwhile: the longest gaps
    between references, 117-140 ms, were these. Frozen, a collection during the motion looks
    only at the objects made since."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _reference_times(t: FloatArray, clock: list[tuple[float, float]]) -> FloatArray:
    """The reference clock at the arm times ``t`` (shape ``(m,)``): interpolated between the
    publishes ``clock`` (``(arm time, reference time)``, in order), at the arm's rate after the
    last one."""
    arm, ref = np.array(clock, dtype=float).T
    return np.interp(t, arm, ref) + np.maximum(t - arm[-1], 0.0)


def _tracked_range(
    published: deque[tuple[float, FloatArray]], t: float
) -> tuple[FloatArray, FloatArray]:
    """Per joint the least and the greatest reference the arm may still be tracking at ``t``
    (s of the motion, the arm's clock): those published after ``t - FOLLOW_WINDOW`` and the one
    in force at that moment. Drops older ones from ``published`` (``(t_published, q)``, oldest
    first, each ``q`` of shape ``(7,)``)."""
    while len(published) > 1 and published[1][0] <= t - FOLLOW_WINDOW:
        published.popleft()
    q = np.array([reference for _, reference in published])
    return q.min(axis=0), q.max(axis=0)


def _deviation(q: FloatArray, tracked: tuple[FloatArray, FloatArray]) -> FloatArray:
    """Per joint the distance (rad, shape ``(7,)``) from ``q`` to the interval ``tracked =
    (low, high)``: ``max(low - q, q - high, 0)``."""
    low, high = tracked
    return np.maximum(np.maximum(low - q, q - high), 0.0)
