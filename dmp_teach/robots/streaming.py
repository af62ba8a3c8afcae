"""Streaming a joint reference to an arm and recording it: the parts any real-arm driver can use.

Nothing here knows the Franka or franky (the Franka driver, :mod:`dmp_teach.robots.franka`, is
their first user; tests/test_layers.py keeps this module to ``dmp``, ``robot`` and ``errors``):

* :class:`StreamPlan` — the reference (any sample times, usually the 250 Hz DMP rollout) played
  at a speed factor ``speed`` (reference time ``t / speed``), as a C² cubic spline with the
  reference's own end velocities: positions and velocities can be evaluated at any robot time
  (the arm's 1 kHz cycle). A smooth stop is a *time warp*: from the moment ``t_s`` the stop is
  asked for, the path parameter advances at a rate falling linearly from 1 to 0 over
  ``T_stop`` (``tau(t) = tau_s + u - u² / (2 T_stop)``, ``u = t - t_s``), so the arm decelerates
  along its path and halts where ``tau`` ends; the velocity reference is ``y'(tau) dtau/dt``.
* :class:`StateRecorder` — the measured states as they arrive (1 kHz from the motion callback,
  or a polling thread), thread safe, with the robot's clock; :meth:`StateRecorder.resampled`
  gives the recording on a uniform 250 Hz grid (linear interpolation of the measured joints)
  and reports the largest gap between raw samples.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation, RobotError

FloatArray = NDArray[np.float64]


class StreamPlan:
    """A reference played at ``speed`` with an optional smooth stop.

    Parameters
    ----------
    reference : Trajectory
        ``t`` shape ``(N,)`` (N >= 2), ``y`` shape ``(N, n)``, optional ``yd``.
    speed : float
        In ``(0, 1]``: the reference's duration is divided by it.
    acceleration : array, shape (n,)
        The deceleration budget of a smooth stop (half of it is used).
    start_q : array, shape (n,), optional
        The measured joints: the (small) difference ``start_q - y[0]`` is added to the
        reference with a minimum-jerk weight falling from 1 to 0 over :attr:`BLEND` s, so the
        first command is exactly where the arm is.
    """

    #: Duration (s) of the blend of the start offset.
    BLEND = 0.2

    def __init__(
        self,
        reference: Trajectory,
        speed: float,
        acceleration: FloatArray,
        start_q: FloatArray | None = None,
    ) -> None:
        if not 0.0 < speed <= 1.0:
            raise RobotError(f"speed must be in (0, 1], got {speed}", param="speed")
        if reference.n_samples < 2:
            raise RobotError("the reference needs at least two samples")
        t = (reference.t - reference.t[0]) / speed
        ends: tuple[tuple[int, FloatArray], tuple[int, FloatArray]] | str = "not-a-knot"
        if reference.yd is not None:
            yd = np.asarray(reference.yd, float) * speed
            ends = ((1, yd[0]), (1, yd[-1]))
        self.speed = float(speed)
        self.duration = float(t[-1])
        from scipy.interpolate import CubicSpline  # when first needed: 0.6 s at start-up

        self.spline = CubicSpline(t, reference.y, axis=0, bc_type=ends)
        self.velocity = self.spline.derivative()
        self._acceleration = self.spline.derivative(2)
        self.acceleration = np.asarray(acceleration, float)
        y0 = np.asarray(reference.y[0], float)
        self.offset = np.zeros_like(y0) if start_q is None else np.asarray(start_q, float) - y0
        self.stop_at: float | None = None
        self.stop_tau = 0.0
        self.stop_time = 0.0

    def request_stop(self, t: float) -> None:
        """Begin the smooth stop at plan time ``t`` (no-op when already stopping)."""
        if self.stop_at is not None:
            return
        tau = min(max(t, 0.0), self.duration)
        v = np.abs(self.velocity(tau))
        self.stop_at, self.stop_tau = t, tau
        self.stop_time = max(0.1, float(np.max(v / (0.5 * self.acceleration))))

    def tau(self, t: float) -> tuple[float, float]:
        """Path time and its rate ``dtau/dt`` at plan time ``t`` (clipped to the reference)."""
        if self.stop_at is None:
            tau, rate = t, 1.0
        else:
            u = min(max(t - self.stop_at, 0.0), self.stop_time)
            tau = self.stop_tau + u - u * u / (2.0 * self.stop_time)
            rate = 1.0 - u / self.stop_time
        if tau <= 0.0:
            return 0.0, rate
        if tau >= self.duration:
            return self.duration, 0.0
        return tau, rate

    def reference_at(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Joint positions and velocities, shape ``(n,)`` each, to command at plan time ``t``."""
        tau, rate = self.tau(t)
        q = np.asarray(self.spline(tau), float)
        dq = np.asarray(self.velocity(tau) * rate, float)
        if 0.0 <= t < self.BLEND:
            s = t / self.BLEND
            weight = 1.0 - (10 * s**3 - 15 * s**4 + 6 * s**5)
            dweight = -(30 * s**2 - 60 * s**3 + 30 * s**4) / self.BLEND
            q = q + weight * self.offset
            dq = dq + dweight * self.offset
        elif t < 0.0:
            q = q + self.offset
        return q, dq

    def acceleration_at(self, t: float) -> FloatArray:
        """Joint accelerations, shape ``(n,)``, of :meth:`reference_at`'s motion at plan time
        ``t``: ``q_r = s(tau(t)) + w(t) offset`` gives ``ddq_r = s''(tau) rate² + s'(tau) drate
        + w''(t) offset``, with ``rate = dtau/dt`` and, during a stop, ``drate = -1/stop_time``
        (0 before and after it, and past the path's end where ``rate`` is 0)."""
        tau, rate = self.tau(t)
        ddq = np.asarray(self._acceleration(tau), float) * rate**2
        if self.stop_at is not None and rate > 0.0 and t > self.stop_at:
            ddq = ddq - np.asarray(self.velocity(tau), float) / self.stop_time
        if 0.0 <= t < self.BLEND:
            s = t / self.BLEND
            ddweight = -(60 * s - 180 * s**2 + 120 * s**3) / self.BLEND**2
            ddq = ddq + ddweight * self.offset
        return ddq

    def commands(self, rate: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The references :meth:`reference_at` gives at ``t_k = k / rate`` without a stop.

        ``k = 0 … K-1`` covers the blend, the path and the first sample after its end (where
        the velocity reference drops to 0). Returns ``t`` shape ``(K,)`` and ``q``, ``dq``
        shape ``(K, n)``; vectorised, equal to :meth:`reference_at` at those times.
        """
        count = int(np.ceil(self.duration * rate - 1e-9)) + 2
        t = np.arange(count) / float(rate)
        tau = np.clip(t, 0.0, self.duration)
        q = np.asarray(self.spline(tau), float)
        dq = np.asarray(self.velocity(tau), float)
        dq[tau >= self.duration] = 0.0  # tau() ends with the rate 0
        s = t / self.BLEND
        blend = t < self.BLEND
        weight = 1.0 - (10 * s**3 - 15 * s**4 + 6 * s**5)
        dweight = -(30 * s**2 - 60 * s**3 + 30 * s**4) / self.BLEND
        q[blend] += weight[blend, None] * self.offset
        dq[blend] += dweight[blend, None] * self.offset
        return t, q, dq

    def check_command_jerk(
        self, jerk: FloatArray | None, joint_names: tuple[str, ...], rate: float
    ) -> None:
        """Refuse a plan whose command, sent at ``rate`` Hz, would exceed a joint's ``jerk``
        limit (shape ``(n,)``, rad/s³; ``None``: none documented): the check made on the
        command itself, not on the 250 Hz reference (issue 25 item 2).

        The arm is at rest before the motion (velocity and acceleration references 0), so the
        first commands count the step from rest: a reference starting with an acceleration
        ``a`` jerks about ``a * rate`` in its first cycle, four times what the same step is on
        250 Hz samples. The command's acceleration and jerk are the backward differences of the
        velocity reference on the ``1 / rate`` grid.

        Raises
        ------
        LimitViolation
            Naming the joint, the time on the arm, the jerk, the limit and what to change.
        """
        if jerk is None:
            return
        jerk = np.asarray(jerk, float)
        t, _, dq = self.commands(rate)
        rest = np.zeros((2, dq.shape[1]))
        accel = np.diff(np.vstack([rest, dq]), axis=0) * rate
        jerks = np.diff(accel, axis=0) * rate  # (K, n), the k-th command's jerk
        excess = np.abs(jerks) - jerk[None, :]
        k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[k, j] <= 1e-9 * float(jerk[j]):
            return
        at_start = t[k] < 0.05
        why = (
            f"the reference starts with an acceleration of {abs(accel[k + 1, j]):.3g} rad/s², "
            "which the arm would take in one cycle from rest"
            if at_start
            else "its acceleration changes too fast there"
        )
        raise LimitViolation(
            f"joint {joint_names[j]}'s command at the arm's {rate:.0f} Hz would jerk "
            f"{abs(jerks[k, j]):.0f} rad/s³ at t = {t[k]:.3f} s (limit {float(jerk[j]):.0f} "
            f"rad/s³): {why}; execute it at a lower speed (the jerk scales with the speed "
            "squared) or make the DMP start more gently (a longer tau); nothing was moved"
        )

    def finished(self, t: float, settle: float) -> bool:
        """The path has ended (or the stop has come to rest) and ``settle`` s have passed."""
        if self.stop_at is not None:
            return t >= self.stop_at + self.stop_time + settle
        return t >= self.duration + settle


@dataclass(frozen=True)
class Resampled:
    """A recording on a uniform grid: ``t`` (K,) from 0, ``q`` (K, n), and the raw statistics."""

    t: FloatArray
    q: FloatArray
    raw_samples: int
    raw_max_gap_s: float
    raw_rate_hz: float


class StateRecorder:
    """Thread-safe store of measured ``(t_robot, q, dq)`` samples, in arrival order.

    ``clock`` stamps each sample's arrival (the driver's watchdog compares it with the same
    clock): wall time (``time.monotonic``) on an arm; a stand-in arm passes its own clock.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Condition()
        self._t: list[float] = []
        self._q: list[FloatArray] = []
        self._dq: list[FloatArray] = []
        self._wall_last = 0.0

    def add(self, t: float, q: FloatArray, dq: FloatArray) -> None:
        """Append one sample (ignored when its robot time is not newer than the last)."""
        with self._lock:
            if self._t and t <= self._t[-1]:
                return
            self._t.append(float(t))
            self._q.append(np.array(q, dtype=float))
            self._dq.append(np.array(dq, dtype=float))
            self._wall_last = self._clock()
            self._lock.notify_all()

    def wait_first(self, timeout: float) -> float:
        """Robot time of the first sample; :class:`RobotError` when none comes in ``timeout``."""
        with self._lock:
            if not self._lock.wait_for(lambda: bool(self._t), timeout):
                raise RobotError(
                    f"the arm sent no state within {timeout:g} s of starting the motion; "
                    "nothing was recorded (check the connection)"
                )
            return self._t[0]

    def latest(self) -> tuple[float, FloatArray, FloatArray, float]:
        """Newest robot time, q, dq, and the time it arrived (on the recorder's ``clock``)."""
        with self._lock:
            return self._t[-1], self._q[-1], self._dq[-1], self._wall_last

    def silence(self) -> float:
        """Seconds on the recorder's ``clock`` since the newest sample arrived (what the
        watchdog's "no state for 1 s" measures)."""
        with self._lock:
            return self._clock() - self._wall_last

    def first_time(self) -> float:
        """The first state's robot time (s); 0 when empty."""
        with self._lock:
            return self._t[0] if self._t else 0.0

    def __len__(self) -> int:
        with self._lock:
            return len(self._t)

    def window(self, span: float) -> tuple[FloatArray, FloatArray]:
        """The joint positions and velocities, each shape (K, n), of the samples within the
        last ``span`` s of robot time (the newest included; empty arrays when none)."""
        with self._lock:
            if not self._t:
                return np.zeros((0, 0)), np.zeros((0, 0))
            first = len(self._t) - 1
            while first > 0 and self._t[first - 1] >= self._t[-1] - span:
                first -= 1
            return np.array(self._q[first:]), np.array(self._dq[first:])

    def index_at(self, t0: float, rate: float) -> int:
        """Index in the ``rate`` Hz grid from ``t0`` of the newest sample (``-1`` if none)."""
        with self._lock:
            if not self._t:
                return -1
            return int(np.floor((self._t[-1] - t0) * rate + 1e-9))

    def arrays(self) -> tuple[FloatArray, FloatArray]:
        """Copies of the raw times (M,) and joint positions (M, n)."""
        with self._lock:
            return np.array(self._t), np.array(self._q)

    def resampled(self, rate: float, t0: float | None = None) -> Resampled | None:
        """The recording on ``t0 + k / rate`` (``t0``: first sample), or ``None`` if empty."""
        t_raw, q_raw = self.arrays()
        if t_raw.size == 0:
            return None
        start = float(t_raw[0]) if t0 is None else float(t0)
        span = float(t_raw[-1]) - start
        k = int(np.floor(span * rate + 1e-9)) + 1 if span >= 0 else 1
        grid = start + np.arange(k) / rate
        q = np.column_stack([np.interp(grid, t_raw, q_raw[:, j]) for j in range(q_raw.shape[1])])
        gaps = np.diff(t_raw)
        return Resampled(
            t=grid - start,
            q=q,
            raw_samples=int(t_raw.size),
            raw_max_gap_s=float(gaps.max()) if gaps.size else 0.0,
            raw_rate_hz=float((t_raw.size - 1) / span) if span > 0 else 0.0,
        )
