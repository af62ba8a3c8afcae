"""How long the Franka driver's slow moves to a pose take (:meth:`FrankaRobot.plan_move`).

A move to a pose is franky's ``JointMotion`` at the relative dynamics factor ``r``
(:data:`~dmp_teach.robots.franka.driver.RESET_DYNAMICS`): a time-optimal, jerk-limited profile from
rest to rest, every joint's velocity, acceleration and jerk limits (``v``, ``a``, ``j``, the
values franky uses) scaled by ``r``, the joints synchronised to the slowest. For one joint
moving ``d`` the symmetric profile accelerates to a peak velocity ``v_p <= v`` in

    T(v_p) = v_p / a + a / j       (when v_p >= a² / j: the acceleration limit is reached)
    T(v_p) = 2 sqrt(v_p / j)       (otherwise)

covering ``v_p T(v_p) / 2``; the move takes ``2 T(v) + (d - v T(v)) / v`` when that leaves a
cruise (``d >= v T(v)``), else ``2 T(v_p)`` with ``v_p`` where ``v_p T(v_p) = d`` (bisection).
Measured on franky-sim (2026-12-16, this 2-core VM), ``r = 0.1``, joint 4 moving 0.05, 0.3 and
1.0 rad: 0.422, 1.574 and 4.796 s on the arm's clock; this estimate: 0.41, 1.56, 4.77 s.

When franky's profile has ended the arm is still a little behind (franky-sim: 9-13 mrad, up to
0.22 rad/s) and must be at rest before a reference can start from it. :func:`hold_until_settled`
holds the target with the driver's own joint impedance controller until every joint has stayed
within a position and a speed tolerance for a window of the arm's time, or a timeout passes.
Why hold instead of only waiting: after a ``JointMotion`` franky-sim holds the arm with its own
joint PD (2000 Nm/rad, 200 Nm s/rad on joint 7, whose inertia with the motor's armature is about
0.076 kg m²: ``kv dt / I`` = 2.6 > 2 at its 1 ms step, a damping term unstable in discrete
time); measured 2026-12-16 on this VM after moves of joint 7 by 0.3 rad: joint 7's velocity
flips between +0.0773 and -0.0773 rad/s every 1-5 ms, 1.7-1.8 mrad from the target, unchanged
7 s on -- it never settles by waiting. Under the driver's hold (critically damped for the
joints' inertias) the same arm was at rest (every joint under 1e-4 rad/s) and stayed so after
the hold ended. On a real arm the hold costs the settling time and nothing else.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import RobotError
from dmp_teach.robot import JointLimits
from dmp_teach.robots.streaming import StateRecorder

FloatArray = NDArray[np.float64]


def _ramp(v_peak: float, a: float, j: float) -> float:
    """Time to accelerate from rest to ``v_peak`` under acceleration ``a`` and jerk ``j``."""
    if v_peak >= a * a / j:
        return v_peak / a + a / j
    return 2.0 * float(np.sqrt(v_peak / j))


def joint_move_time(d: float, v: float, a: float, j: float) -> float:
    """Duration (s) of a rest-to-rest move of ``|d|`` rad under limits ``v``, ``a``, ``j``."""
    d = abs(float(d))
    if d == 0.0:
        return 0.0
    ramp = _ramp(v, a, j)
    if d >= v * ramp:
        return 2.0 * ramp + (d - v * ramp) / v
    lo, hi = 0.0, v
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mid * _ramp(mid, a, j) < d:
            lo = mid
        else:
            hi = mid
    return 2.0 * _ramp(hi, a, j)


def move_time(
    delta: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    jerk: FloatArray,
    factor: float,
) -> float:
    """Duration (s) of a synchronised joint move by ``delta`` (shape (n,)) at dynamics
    ``factor`` of the limits (each shape (n,)): the slowest joint's time."""
    times = [
        joint_move_time(d, factor * v, factor * a, factor * j)
        for d, v, a, j in zip(delta, velocity, acceleration, jerk, strict=True)
    ]
    return float(max(times, default=0.0))


def franky_limits(robot: Any, limits: JointLimits) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The velocity, acceleration and jerk limits, each shape (n,), franky's motions use: the
    franky ``Robot``'s own (``joint_velocity_limit.max`` ...; franky 2.0 reported the Panda's
    datasheet values on franky-sim), else ``limits`` (the datasheet's)."""
    found = []
    for name, fallback in (
        ("joint_velocity_limit", limits.velocity),
        ("joint_acceleration_limit", limits.acceleration),
        ("joint_jerk_limit", limits.jerk),
    ):
        value = getattr(getattr(robot, name, None), "max", None)
        found.append(np.asarray(fallback if value is None else value, float))
    return found[0], found[1], found[2]


@dataclass(frozen=True)
class Settling:
    """How the arm came to rest at a pose (:func:`hold_until_settled`).

    Attributes
    ----------
    settled : bool
        Every joint stayed within the tolerances for the whole window.
    time_s : float
        Arm time (s) from the hold's first state until the window was met, or until the timeout.
    position_error_rad, speed_rad_s : array, shape (n,)
        Per joint, the largest ``|q - target|`` and ``|dq|`` over the last window.
    """

    settled: bool
    time_s: float
    position_error_rad: FloatArray
    speed_rad_s: FloatArray

    def within(self, position_tol: float, speed_tol: float) -> bool:
        """Every joint within ``position_tol`` (rad) and ``speed_tol`` (rad/s) in the window."""
        position_ok = np.all(self.position_error_rad <= position_tol)
        return bool(position_ok and np.all(self.speed_rad_s <= speed_tol))

    def worst(self, position_tol: float, speed_tol: float) -> int:
        """The joint furthest outside the tolerances (relative to each)."""
        excess = np.maximum(self.position_error_rad / position_tol, self.speed_rad_s / speed_tol)
        return int(np.argmax(excess))


def hold_until_settled(
    robot: Any,
    motion: Any,
    recorder: StateRecorder,
    target: FloatArray,
    *,
    position_tol: float,
    speed_tol: float,
    window: float,
    timeout: float,
    first_state_timeout: float,
    state_timeout: float,
) -> Settling:
    """Start ``motion`` (which holds ``target``, shape (n,), and feeds ``recorder`` with every
    state) on the franky ``robot`` and watch the arm until it is at rest there.

    At rest: over the last ``window`` s of the arm's clock every sample has
    ``|q - target| <= position_tol`` and ``|dq| <= speed_tol`` on every joint. Gives up after
    ``timeout`` s of arm time (``settled`` False). The caller stops the motion.

    Raises
    ------
    RobotError
        No first state within ``first_state_timeout`` s (wall), no new state for
        ``state_timeout`` s (on the recorder's clock: wall time on an arm), or the motion
        ended by itself (the user stop, a safety).
    franky.Exception
        What ``poll_motion`` raises: the arm's error (a reflex) or a lost connection.
    """
    robot.move(motion, asynchronous=True)
    t0 = recorder.wait_first(first_state_timeout)
    while True:
        robot.poll_motion()  # raises the motion's error, if any
        if not robot.is_in_control:
            raise RobotError("the arm ended the hold by itself (user stop or safety)")
        t_last = recorder.latest()[0]
        if recorder.silence() > state_timeout:
            raise RobotError(
                f"the connection to the arm was lost (no state for {state_timeout:g} s)"
            )
        q, dq = recorder.window(window)
        elapsed = t_last - t0
        result = Settling(
            False,
            elapsed,
            np.max(np.abs(q - target[None, :]), axis=0),
            np.max(np.abs(dq), axis=0),
        )
        if elapsed >= window and result.within(position_tol, speed_tol):
            return Settling(True, elapsed, result.position_error_rad, result.speed_rad_s)
        if elapsed >= timeout:
            return result
        time.sleep(0.005)
