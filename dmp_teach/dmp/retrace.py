"""Retracing a recorded joint path: the robot-led back-off's path and its online speed profile.

After a rejected evaluation the robot can move itself backwards along the *executed* (measured)
joints ``y_d`` of shape ``(N, n)`` (issue 27). This module is the numerics of that motion, for
every driver (the simulation's lead-through tick, the Franka's reference):

**The path.** The samples of ``y_d`` with repeated points dropped form a polyline in joint
space. Its parameter is the *Chebyshev arc length*

.. math::

    s_0 = 0, \\qquad s_{k+1} = s_k + \\max_j |y_{k+1,j} - y_{k,j}|  \\quad [\\mathrm{rad}],

so a path speed :math:`\\dot s` bounds the speed of every joint, :math:`|\\dot q_j| \\le
\\dot s` (the path is linear between samples, and there :math:`|\\dot q_j| = \\dot s\\,
|\\Delta y_j| / \\max_i |\\Delta y_i|`). A stretch where the arm stood still (stuck on a
contact while the reference ran on) has length zero and is passed at once. ``q(s)`` is the
linear interpolation; :meth:`RetracePath.time_at` gives the executed motion's own time at
``s`` (the progress the operator reads).

**The speed profile** (:class:`Retracer`, one control tick at a time, so that a release can
stop it at any moment): the path speed ``v`` follows a wanted speed

.. math::

    v^* = d \\cdot \\min\\bigl(v_{\\max}(s),\\; r / T_b\\bigr),\\qquad
    v_{\\max}(s) = \\begin{cases} v_{\\mathrm{creep}} & |s - s_0| < s_{\\mathrm{creep}} \\\\
    v_{\\mathrm{cruise}} & \\text{else} \\end{cases}

(``d`` = -1 backwards, +1 forwards, 0 stopping; ``r`` the path left in that direction,
``T_b`` = :data:`BRAKE_S`, an exponential approach to the path's end; ``s_0`` where this
motion started) with
the acceleration ``a`` bounded by ``a_max`` and changed by at most ``j_max dt`` per tick
(a jerk-limited first-order follower, time constant :data:`FOLLOW_S`)::

    a* = clip((v* - v) / FOLLOW_S, -a_max, a_max)
    a  = a + clip(a* - a, -j_max dt, j_max dt)
    v  = v + a dt,   s = clip(s + v dt, 0, L)

A stop (``d = 0``) is therefore a smooth deceleration: the jerk stays within ``j_max`` and the
speed decays to zero without reversing; below :data:`REST_RAD_S` it is rest. The
first :data:`CREEP_RAD` of every motion go at :data:`CREEP_RAD_S`: an arm that starts pressed
on a contact leaves it slowly, and backwards along the executed path it leaves the contact the
way it came in (for the peg on the case top: upwards, along the contact's normal).

The defaults (documented in docs/workflow.md, "Robot-led back-off"): cruise 0.10 rad/s on the
fastest joint (measured on the simulated arm: at most ~35 mm/s at the peg tip, a third of the
operator's own leading-back speed of 0.12 m/s, well below ISO 10218-1's 250 mm/s reduced
speed), creep 0.02 rad/s over the first 0.03 rad (measured: the first 4 mm at the tip below
12 mm/s), ``a_max`` 0.5 rad/s², ``j_max`` 5 rad/s³: a stop from cruise takes about 0.6 s and
0.02 rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory

FloatArray = NDArray[np.float64]

#: cruise path speed (rad/s, the fastest joint)
CRUISE_RAD_S = 0.10
#: the slow start of every motion: this speed (rad/s) over the first :data:`CREEP_RAD` rad
CREEP_RAD_S = 0.02
CREEP_RAD = 0.03
#: acceleration (rad/s²) and jerk (rad/s³) bounds of the path parameter
ACCEL_RAD_S2 = 0.5
JERK_RAD_S3 = 5.0
#: time constant of the speed follower (s)
FOLLOW_S = 0.08
#: at a path's end the wanted speed is the distance left over this time (s): an exponential
#: approach, no overshoot with the follower
BRAKE_S = 0.3
#: a speed below this (rad/s) with a small acceleration is rest; the end is reached within
#: :data:`END_RAD` rad
REST_RAD_S = 1e-4
END_RAD = 1e-5


class RetracePath:
    """The executed joints as a path with Chebyshev arc-length parameter (module docstring).

    Parameters
    ----------
    executed : Trajectory
        The executed (measured) motion, shape ``(N, n)``, ``N >= 2``.
    """

    def __init__(self, executed: Trajectory) -> None:
        y = np.asarray(executed.y, dtype=float)
        t = np.asarray(executed.t, dtype=float)
        step = np.max(np.abs(np.diff(y, axis=0)), axis=1)
        keep = np.concatenate([[True], step > 1e-9])
        self.y: FloatArray = y[keep]
        self.t: FloatArray = t[keep]
        self.s: FloatArray = np.concatenate([[0.0], np.cumsum(step[step > 1e-9])])
        self.n_dims = y.shape[1]
        self.duration = float(t[-1] - t[0])
        self.t0 = float(t[0])

    @property
    def length(self) -> float:
        """The path's length ``L`` (rad, Chebyshev)."""
        return float(self.s[-1])

    def point(self, s: float) -> FloatArray:
        """Joint positions ``q(s)`` (n,), linear between samples."""
        s = min(max(float(s), 0.0), self.length)
        if self.y.shape[0] == 1:
            return self.y[0].copy()
        k = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2))
        w = (s - self.s[k]) / (self.s[k + 1] - self.s[k])
        return np.asarray(self.y[k] + w * (self.y[k + 1] - self.y[k]))

    def tangent(self, s: float) -> FloatArray:
        """``dq/ds`` (n,) at ``s`` (each entry in [-1, 1]; zeros on a one-point path)."""
        if self.y.shape[0] == 1:
            return np.zeros(self.n_dims)
        s = min(max(float(s), 0.0), self.length)
        k = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2))
        return np.asarray((self.y[k + 1] - self.y[k]) / (self.s[k + 1] - self.s[k]))

    def time_at(self, s: float) -> float:
        """The executed motion's time (s, from its start) at path parameter ``s``."""
        return float(np.interp(s, self.s, self.t) - self.t0) if len(self.s) > 1 else 0.0

    def nearest(self, q: FloatArray) -> tuple[float, float]:
        """The path parameter of the sample nearest to ``q`` (n,) and that distance (rad, the
        largest joint difference). The samples are dense (250 Hz), so the nearest sample is
        within half a control period's motion of the nearest point."""
        gaps = np.max(np.abs(self.y - np.asarray(q, dtype=float)), axis=1)
        k = int(np.argmin(gaps))
        return float(self.s[k]), float(gaps[k])


@dataclass
class Retracer:
    """The online speed profile along a :class:`RetracePath` (module docstring).

    Parameters
    ----------
    length : float
        The path's length ``L`` (rad).
    s : float
        Where the motion starts on the path (rad).
    direction : int
        -1 back along the path (towards its start), +1 forwards.
    cruise, creep, creep_length, accel, jerk : float
        :data:`CRUISE_RAD_S`, :data:`CREEP_RAD_S`, :data:`CREEP_RAD`, :data:`ACCEL_RAD_S2`,
        :data:`JERK_RAD_S3` by default.

    Attributes
    ----------
    v, a : float
        Path speed (rad/s, signed) and acceleration (rad/s²) now.
    stopping : bool
        A stop was asked (:meth:`stop`): the wanted speed is zero.
    """

    length: float
    s: float
    direction: int
    cruise: float = CRUISE_RAD_S
    creep: float = CREEP_RAD_S
    creep_length: float = CREEP_RAD
    accel: float = ACCEL_RAD_S2
    jerk: float = JERK_RAD_S3
    v: float = 0.0
    a: float = 0.0
    stopping: bool = False

    def __post_init__(self) -> None:
        if self.direction not in (-1, 1):
            raise ValueError(f"direction must be -1 or +1, got {self.direction}")
        self.s = min(max(float(self.s), 0.0), self.length)
        self.s_start = self.s

    def stop(self) -> None:
        """Decelerate smoothly to rest (the release)."""
        self.stopping = True

    @property
    def at_end(self) -> bool:
        """The path's end in the motion's direction is reached."""
        end = 0.0 if self.direction < 0 else self.length
        return abs(self.s - end) < 1e-12

    @property
    def done(self) -> bool:
        """At rest after a stop, or at the path's end."""
        return (self.stopping or self.at_end) and self.v == 0.0 and self.a == 0.0

    def step(self, dt: float) -> float:
        """Advance one tick of ``dt`` s; returns the new ``s``."""
        d = self.direction
        remaining = max(self.s if d < 0 else self.length - self.s, 0.0)
        if self.stopping:
            wanted = 0.0
        else:
            vmax = self.creep if abs(self.s - self.s_start) < self.creep_length else self.cruise
            wanted = d * min(vmax, remaining / BRAKE_S)
        a_want = float(np.clip((wanted - self.v) / FOLLOW_S, -self.accel, self.accel))
        self.a += float(np.clip(a_want - self.a, -self.jerk * dt, self.jerk * dt))
        self.v += self.a * dt
        if self.v * d < 0.0:  # never reverse
            self.v = 0.0
        self.s = min(max(self.s + self.v * dt, 0.0), self.length)
        remaining = self.s if d < 0 else self.length - self.s
        slow = abs(self.v) < REST_RAD_S and abs(self.a) < 10 * REST_RAD_S
        if slow and (self.stopping or remaining < END_RAD):
            self.v, self.a = 0.0, 0.0  # at rest (within 1e-4 rad/s: below the sensors' noise)
            if not self.stopping:
                self.s = 0.0 if d < 0 else self.length
        return self.s


def retrace_reference(
    path: RetracePath,
    s: float,
    direction: int,
    dt: float,
    *,
    stop_after: float | None = None,
    offset: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The whole motion of a :class:`Retracer` from ``s`` to the path's end (or, with
    ``stop_after`` s, released then), sampled every ``dt``: times (K,) and joints (K, n).
    ``offset`` (n,): the arm's distance from the path at the start, blended out linearly over
    the first :data:`CREEP_RAD` of the path (so the first sample is where the arm is).

    For a driver that executes a precomputed reference (the Franka); the simulation steps the
    :class:`Retracer` itself every tick.
    """
    tracer = Retracer(path.length, s, direction)
    off = np.zeros(path.n_dims) if offset is None else np.asarray(offset, dtype=float)

    def at(s_now: float) -> FloatArray:
        blend = max(0.0, 1.0 - abs(s_now - tracer.s_start) / CREEP_RAD)
        return np.asarray(path.point(s_now) + blend * off)

    ts, qs = [0.0], [at(tracer.s)]
    k = 0
    while not tracer.done:
        k += 1
        if stop_after is not None and k * dt >= stop_after:
            tracer.stop()
        tracer.step(dt)
        ts.append(k * dt)
        qs.append(at(tracer.s))
        if k > 10_000_000:  # pragma: no cover - a bug guard, the profile always ends
            raise RuntimeError("retrace profile did not end")
    return np.asarray(ts), np.asarray(qs)
