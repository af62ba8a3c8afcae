"""The robot-led back-off of :class:`~dmp_teach.sim.robot.SimRobot` (issue 27).

A mixin of ``SimRobot`` implementing :class:`dmp_teach.robot.SupportsBackOff`. In lead-through
the arm leaves compliance and follows the executed motion's joints with its stiff joint servo,
along the path and speed profile of :mod:`dmp_teach.dmp.retrace` (0.10 rad/s on the fastest
joint, the first 0.03 rad at 0.02 rad/s), one profile step per 250 Hz control tick, inside
the same tick loop as the hand (the synchronous ``advance`` or the realtime thread). Every tick
is appended to the lead-through recording, so the back-off is the first part of the corrective
recording. When it comes to rest (released, at the path's end, or blocked) the arm is compliant
again, the hand target where the tcp stopped, so the hand's lead-through goes on from there.

Checks, each a one-line error before anything moves (:meth:`BackOffMixin.start_back_off`):

* the remaining path within the joint position limits (``LimitViolation``), and the profile's
  speed and acceleration within the arm's velocity and acceleration limits;
* the arm within :data:`OFF_PATH_RAD` of the path (largest joint); the offset is blended out
  over the slow first :data:`~dmp_teach.dmp.retrace.CREEP_RAD`, so nothing jumps.

While it moves, a measured joint more than :data:`TRACK_RAD` from the commanded point (the arm
is blocked: it would leave the recorded path) stops it at once where it is, with the reason.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.retrace import (
    ACCEL_RAD_S2,
    CREEP_RAD,
    CRUISE_RAD_S,
    RetracePath,
    Retracer,
)
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation, RobotError
from dmp_teach.robot import BackOffStatus, JointLimits

FloatArray = NDArray[np.float64]

#: the farthest the arm may be from the executed path when a back-off starts (rad, largest
#: joint; about 15 mm at the peg tip): farther, the operator has led it away by hand
OFF_PATH_RAD = 0.05
#: the farthest a measured joint may lag the commanded point while backing off (rad; about
#: 9 mm at the tip): the arm is blocked, it would leave the recorded path
TRACK_RAD = 0.03
#: after a back-off the operator's other hand takes the elbow again gently: the lead-through's
#: null-space posture spring (``SimRobot``'s) ramps up from zero over this time (s). The
#: executed motion's posture is up to ~0.03 rad off the spring's rest; at full stiffness at
#: once the elbow would swing there at 0.4 rad/s while the tool stays put (measured)
NULL_RAMP_S = 2.0


@dataclass
class _Motion:
    path: RetracePath
    tracer: Retracer
    offset: FloatArray
    start_sample: int
    executed: Trajectory
    reason: str | None = None


class BackOffMixin:
    """:class:`dmp_teach.robot.SupportsBackOff` for :class:`~dmp_teach.sim.robot.SimRobot`."""

    model: mujoco.MjModel
    data: mujoco.MjData
    realtime_factor: float | None
    _lock: threading.RLock
    _clock: threading.Condition
    _n: int
    _mode: str
    _tick_dt: float
    _rec_t: list[float]
    _rec_q: list[FloatArray]
    _rec_t0: float
    _hand: object
    _hand_pos: FloatArray
    _hand_quat: FloatArray
    _hand_mocap: int
    _weld: int
    _thread_error: BaseException | None

    _backoff: _Motion | None = None
    _backoff_last: tuple[float, BackOffStatus, Trajectory] | None = None
    _backoff_ended_at: float = -np.inf

    if TYPE_CHECKING:  # SimRobot's own

        @property
        def limits(self) -> JointLimits: ...

        @property
        def viewer_leads(self) -> bool: ...

        def tcp_pose(self) -> tuple[FloatArray, FloatArray]: ...

        def _set_servo(self, *, lead: bool) -> None: ...

        def _step_tick(self) -> None: ...

        def _lead_tick(
            self, pos: FloatArray | None = None, quat: FloatArray | None = None
        ) -> None: ...

    # ------------------------------------------------------------------ SupportsBackOff
    def start_back_off(self, executed: Trajectory, *, direction: int = -1) -> BackOffStatus:
        """Start backing off along ``executed`` (``direction`` -1) or forwards (+1); see the
        module docstring for the checks. Pressing again while the arm decelerates goes on."""
        if direction not in (-1, 1):
            raise RobotError(f"the back-off direction is -1 or +1, not {direction}")
        if executed.n_dims != self._n or executed.n_samples < 2:
            raise RobotError("the back-off needs an executed motion of this arm's joints")
        with self._lock:
            if self._mode != "lead":
                raise RobotError("the robot backs off in lead-through only: reject first")
            running = self._backoff
            if running is not None:
                if running.tracer.direction != direction:
                    raise RobotError("the arm is still moving the other way; release it first")
                running.tracer.stopping = False
                return self._status(running)
            path, s0, gap = self._start_point(executed)
            self._check(path, s0, direction, gap)
            q_now = self.data.qpos[: self._n].copy()
            tracer = Retracer(path.length, s0, direction)
            motion = _Motion(path, tracer, q_now - path.point(s0), len(self._rec_t) - 1, executed)
            self.data.eq_active[self._weld] = 0
            self._set_servo(lead=False)
            self.data.ctrl[: self._n] = q_now
            self.data.ctrl[self._n : 2 * self._n] = 0.0
            self.data.qfrc_applied[: self._n] = 0.0
            self._backoff = motion
            return self._status(motion)

    def stop_back_off(self) -> None:
        """Decelerate smoothly to rest (returns at once)."""
        with self._lock:
            if self._backoff is not None:
                self._backoff.tracer.stop()

    def back_off_status(self) -> BackOffStatus | None:
        """The running back-off, else the last one of this lead-through (``None``: none)."""
        with self._lock:
            if self._backoff is not None:
                return self._status(self._backoff)
            last = self._backoff_last
            return last[1] if last is not None and last[0] == self._rec_t0 else None

    def wait_back_off(self) -> BackOffStatus:
        """Until the back-off is at rest: synchronous, the ticks run here; realtime, wait for
        the physics thread."""
        if self.realtime_factor is None:
            with self._lock:
                while self._backoff is not None and self._mode == "lead":
                    self._lead_tick()
        else:
            with self._clock:
                while self._backoff is not None and self._mode == "lead":
                    if self._thread_error is not None:
                        break
                    self._clock.wait(0.05)
        status = self.back_off_status()
        if status is None:
            raise RobotError("no back-off in this lead-through")
        return status

    # ------------------------------------------------------------------ internals
    def _null_scale(self) -> float:
        """The lead-through's null-space stiffness factor now (:data:`NULL_RAMP_S`)."""
        return float(min(1.0, (self.data.time - self._backoff_ended_at) / NULL_RAMP_S))

    def _start_point(self, executed: Trajectory) -> tuple[RetracePath, float, float]:
        """The path and where on it the arm is: where the last back-off of this lead-through
        on the same motion stopped, when the arm is still there, else the nearest sample."""
        q = self.data.qpos[: self._n]
        last = self._backoff_last
        if last is not None and last[0] == self._rec_t0 and last[2] is executed:
            path = RetracePath(executed)
            at = path.point(last[1].s)
            gap = float(np.max(np.abs(q - at)))
            if gap <= TRACK_RAD:
                return path, last[1].s, gap
        path = RetracePath(executed)
        s0, gap = path.nearest(q)
        return path, s0, gap

    def _check(self, path: RetracePath, s0: float, direction: int, gap: float) -> None:
        """The limit and distance checks before anything moves (module docstring)."""
        from dmp_teach.sim.spec import JOINT_NAMES

        if gap > OFF_PATH_RAD:
            raise RobotError(
                f"cannot back off: the arm is {gap:.3f} rad from the executed motion (more than "
                f"{OFF_PATH_RAD} rad); lead it back near the path by hand first"
            )
        lim = self.limits
        ahead = path.y[path.s <= s0] if direction < 0 else path.y[path.s >= s0]
        low, high = ahead < lim.lower, ahead > lim.upper
        if low.any() or high.any():
            j = int(np.flatnonzero((low | high).any(axis=0))[0])
            raise LimitViolation(
                f"cannot back off: the executed motion leaves {JOINT_NAMES[j]}'s range "
                f"[{lim.lower[j]:.3f}, {lim.upper[j]:.3f}] rad on the way"
            )
        slow = np.flatnonzero(lim.velocity < CRUISE_RAD_S)
        if slow.size:
            raise LimitViolation(
                f"cannot back off: {JOINT_NAMES[slow[0]]}'s velocity limit is below the "
                f"back-off's {CRUISE_RAD_S} rad/s"
            )
        if lim.acceleration is not None and np.any(lim.acceleration < ACCEL_RAD_S2):
            j = int(np.argmin(lim.acceleration))
            raise LimitViolation(
                f"cannot back off: {JOINT_NAMES[j]}'s acceleration limit is below the "
                f"back-off's {ACCEL_RAD_S2} rad/s²"
            )
        if path.length - s0 < 1e-9 if direction > 0 else s0 < 1e-9:
            where = "end" if direction > 0 else "start"
            raise RobotError(f"cannot move on: the arm is at the {where} of the executed motion")

    def _status(self, motion: _Motion, stop_sample: int = -1) -> BackOffStatus:
        p, tr = motion.path, motion.tracer
        return BackOffStatus(
            moving=stop_sample < 0,
            direction=tr.direction,
            s=tr.s,
            length=p.length,
            t_path=p.time_at(tr.s),
            duration=p.duration,
            start_sample=motion.start_sample,
            stop_sample=stop_sample,
            reason=motion.reason,
        )

    def _back_off_tick(self) -> None:
        """One control tick of the back-off (called by the lead-through tick, under the lock)."""
        motion = self._backoff
        assert motion is not None
        n, data, tracer, path = self._n, self.data, motion.tracer, motion.path
        tracer.step(self._tick_dt)
        blend = max(0.0, 1.0 - abs(tracer.s - tracer.s_start) / CREEP_RAD)
        q_cmd = path.point(tracer.s) + blend * motion.offset
        data.ctrl[:n] = q_cmd
        data.ctrl[n : 2 * n] = path.tangent(tracer.s) * tracer.v
        data.qfrc_applied[:n] = 0.0
        self._step_tick()
        self._rec_t.append(float(data.time) - self._rec_t0)
        self._rec_q.append(data.qpos[:n].copy())
        lag = np.abs(data.qpos[:n] - q_cmd)
        if float(lag.max()) > TRACK_RAD:
            from dmp_teach.sim.spec import JOINT_NAMES

            j = int(np.argmax(lag))
            motion.reason = (
                f"stopped: {JOINT_NAMES[j]} lags the executed path by {lag[j]:.3f} rad "
                f"(more than {TRACK_RAD} rad: the arm is blocked); lead it on by hand"
            )
            self._end_back_off(motion)
        elif tracer.done:
            if motion.reason is None:
                if tracer.stopping:
                    motion.reason = "released"
                else:
                    where = "start" if tracer.direction < 0 else "end"
                    motion.reason = f"reached the {where} of the executed motion"
            self._end_back_off(motion)

    def _end_back_off(self, motion: _Motion) -> None:
        """At rest: compliant again, the hand target where the tcp is; the status kept."""
        pos, quat = self.tcp_pose()
        self._set_servo(lead=True)
        self.data.qfrc_applied[: self._n] = 0.0
        self._hand = None
        self._hand_pos, self._hand_quat = pos, quat
        self.data.mocap_pos[self._hand_mocap] = pos
        self.data.mocap_quat[self._hand_mocap] = quat
        self.data.eq_active[self._weld] = 0 if self.viewer_leads else 1
        status = self._status(motion, stop_sample=len(self._rec_t) - 1)
        self._backoff_last = (self._rec_t0, status, motion.executed)
        self._backoff = None
        self._backoff_ended_at = float(self.data.time)
        self._clock.notify_all()
