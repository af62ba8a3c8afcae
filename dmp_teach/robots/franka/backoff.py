"""The robot-led back-off on a Franka arm (issue 27): a mixin of
:class:`~dmp_teach.robots.franka.FrankaRobot` implementing :class:`dmp_teach.robot.SupportsBackOff`.

In lead-through the driver locks guiding mode, plays the executed motion's joints backwards
(or forwards) as a reference (:func:`dmp_teach.dmp.retrace.retrace_reference`: the same path,
speed profile and slow start as the simulation's, 0.10 rad/s on the fastest joint, low-passed
over :data:`SMOOTH_S` against the recording's noise) through the
same joint impedance streaming as an evaluation (:meth:`Execution._stream
<dmp_teach.robots.franka.execution.Execution._stream>`: its deviation watchdog, its smooth stop
when the stop event is set), and unlocks guiding mode again when the arm is at rest. The lead
recording's thread polls the arm's state throughout, so the back-off is the first part of the
corrective recording. Checks before anything moves, each one line: the arm within
:data:`OFF_PATH_RAD` of the path, the rest of the path within the joint position limits, the
1 kHz command within the jerk limits. A fault during the back-off (a reflex, a joint more than
the driver's ``MAX_DEVIATION`` from its reference) ends it with the reason; guiding mode then
stays locked until the arm is recovered.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.retrace import RetracePath, retrace_reference
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation, MotionInterrupted, RobotError
from dmp_teach.robot import BackOffStatus, JointLimits
from dmp_teach.robots.franka.support import ExecutionReport
from dmp_teach.robots.streaming import StateRecorder, StreamPlan

FloatArray = NDArray[np.float64]

#: the farthest the arm may be from the executed path when a back-off starts (rad, largest
#: joint): the same as the simulation's
OFF_PATH_RAD = 0.05
#: the recording and reference rate (Hz)
RATE = 250.0
#: the retraced reference is low-passed (Gaussian, this std in s) before it is streamed: the
#: recorded joints carry the arm's measurement noise, and a polyline through noisy samples has a
#: velocity step at every sample, which the 1 kHz command's jerk check refuses (measured on
#: franky-sim: 6052 rad/s³ against the FR3's 5000 unsmoothed)
SMOOTH_S = 0.05


#: samples of the recorded path closer than this (rad, largest joint) to the last one kept are
#: dropped: at rest the arm's measured joints jitter, and through that jitter the path's arc
#: length would grow with every sample the arm stood still (on franky-sim the 0.4 s of rest
#: after a motion was longer than the motion)
NOISE_RAD = 5e-4


def _denoised(executed: Trajectory) -> Trajectory:
    """``executed`` with the samples within :data:`NOISE_RAD` of the last kept one dropped
    (the first and the last kept)."""
    y = np.asarray(executed.y, float)
    keep = [0]
    for k in range(1, len(y)):
        if float(np.max(np.abs(y[k] - y[keep[-1]]))) >= NOISE_RAD:
            keep.append(k)
    if keep[-1] != len(y) - 1:
        keep.append(len(y) - 1)
    if len(keep) < 2:
        keep = [0, len(y) - 1]
    idx = np.asarray(keep)
    return Trajectory(executed.t[idx], y[idx], executed.joint_names, executed.kind)


def _smoothed(y: FloatArray) -> FloatArray:
    """``y`` (K, 7) low-passed along time (:data:`SMOOTH_S`; the ends held, ``nearest``: the
    profile starts and ends at rest, so the ends stay where they are to within the noise)."""
    from scipy.ndimage import gaussian_filter1d

    return np.asarray(gaussian_filter1d(y, SMOOTH_S * RATE, axis=0, mode="nearest"))


class _Run:
    def __init__(self, path: RetracePath, executed: Trajectory, direction: int, start: int) -> None:
        self.path, self.executed, self.direction, self.start = path, executed, direction, start
        self.stop = threading.Event()
        self.reason: str | None = None
        self.stop_sample = -1
        self.s = 0.0
        self.thread: threading.Thread | None = None


class BackOff:
    """:class:`dmp_teach.robot.SupportsBackOff` for the Franka driver."""

    _lock: threading.RLock
    _mode: str
    _lead: Any
    _clock: Any
    configure_guiding: bool
    _back_run: _Run | None = None
    _back_last: _Run | None = None

    if TYPE_CHECKING:  # FrankaRobot's own

        @property
        def joint_names(self) -> tuple[str, ...]: ...

        @property
        def limits(self) -> JointLimits: ...

        def read_state(self) -> Any: ...

        def _set_guiding_mode(self, mode: tuple[list[bool], bool], what: str) -> None: ...

        def _stream(
            self,
            plan: StreamPlan,
            recorder: StateRecorder,
            report: ExecutionReport,
            stop: threading.Event | None,
            on_tick: Any,
        ) -> None: ...

    def start_back_off(self, executed: Trajectory, *, direction: int = -1) -> BackOffStatus:
        """Start the back-off along ``executed`` (module docstring); one line and nothing
        moved when a check fails."""
        from dmp_teach.robots.franka.execution import ARM_RATE
        from dmp_teach.robots.franka.lead import GUIDING_OFF

        if direction not in (-1, 1):
            raise RobotError(f"the back-off direction is -1 or +1, not {direction}")
        with self._lock:
            if self._mode != "lead" or self._lead is None:
                raise RobotError("the robot backs off in lead-through only: reject first")
            if self._back_run is not None:
                raise RobotError("the arm is still backing off; release it first")
            q = np.asarray(self.read_state().q, float)
            path = RetracePath(_denoised(executed))
            s0, gap = path.nearest(q)
            if gap > OFF_PATH_RAD:
                raise RobotError(
                    f"cannot back off: the arm is {gap:.3f} rad from the executed motion (more "
                    f"than {OFF_PATH_RAD} rad); lead it back near the path by hand first"
                )
            lim = self.limits
            ahead = path.y[path.s <= s0] if direction < 0 else path.y[path.s >= s0]
            bad = (ahead < lim.lower) | (ahead > lim.upper)
            if bad.any():
                j = int(np.flatnonzero(bad.any(axis=0))[0])
                raise LimitViolation(
                    f"cannot back off: the executed motion leaves {self.joint_names[j]}'s range "
                    f"[{lim.lower[j]:.3f}, {lim.upper[j]:.3f}] rad on the way"
                )
            t, y = retrace_reference(path, s0, direction, 1.0 / RATE, offset=q - path.point(s0))
            if len(t) < 2:
                where = "end" if direction > 0 else "start"
                raise RobotError(
                    f"cannot move on: the arm is at the {where} of the executed motion"
                )
            reference = Trajectory(t, _smoothed(y), self.joint_names, "rollout")
            plan = StreamPlan(reference, 1.0, np.asarray(lim.acceleration), q)
            plan.check_command_jerk(lim.jerk, self.joint_names, ARM_RATE)
            if self.configure_guiding:
                self._set_guiding_mode(GUIDING_OFF, "locking guiding mode for the back-off")
            run = _Run(path, executed, direction, int(self._lead.sample()))
            run.s = s0
            run.thread = threading.Thread(
                target=self._back_off_loop, args=(run, plan), name="franka-back-off", daemon=True
            )
            self._back_run = run
            run.thread.start()
            return self._back_status(run)

    def stop_back_off(self) -> None:
        """The smooth stop of the streamed reference (returns at once)."""
        run = self._back_run
        if run is not None:
            run.stop.set()

    def back_off_status(self) -> BackOffStatus | None:
        """The running back-off, else the last one (``None``: none)."""
        run = self._back_run or self._back_last
        if run is None:
            return None
        if run.stop_sample < 0:
            run.s = run.path.nearest(np.asarray(self.read_state().q, float))[0]
        return self._back_status(run)

    def wait_back_off(self) -> BackOffStatus:
        """Until the arm is at rest (the motion's thread has ended)."""
        run = self._back_run or self._back_last
        if run is None:
            raise RobotError("no back-off in this lead-through")
        if run.thread is not None:
            run.thread.join()
        return self._back_status(run)

    def _back_status(self, run: _Run) -> BackOffStatus:
        return BackOffStatus(
            moving=run.stop_sample < 0,
            direction=run.direction,
            s=run.s,
            length=run.path.length,
            t_path=run.path.time_at(run.s),
            duration=run.path.duration,
            start_sample=run.start,
            stop_sample=run.stop_sample,
            reason=run.reason,
        )

    def _back_off_loop(self, run: _Run, plan: StreamPlan) -> None:
        """The motion's thread: stream, then guiding mode unlocked again at rest."""
        from dmp_teach.robots.franka.lead import GUIDING_ON

        failed = False
        try:
            self._stream(
                plan, StateRecorder(self._clock), ExecutionReport(speed=1.0), run.stop, None
            )
            if run.stop.is_set():
                run.reason = "released"
            else:
                where = "start" if run.direction < 0 else "end"
                run.reason = f"reached the {where} of the executed motion"
        except (MotionInterrupted, RobotError) as exc:
            failed = True
            run.reason = f"stopped: {exc}"
        finally:
            lead = self._lead
            run.s = run.path.nearest(np.asarray(self.read_state().q, float))[0]
            run.stop_sample = max(0, int(lead.sample())) if lead is not None else 0
            if self.configure_guiding and not failed:
                try:
                    self._set_guiding_mode(GUIDING_ON, "unlocking guiding mode after the back-off")
                except RobotError as exc:
                    run.reason = f"{run.reason}; {exc}"
            with self._lock:
                self._back_last, self._back_run = run, None
