"""How long the Franka driver's slow moves to a pose take (:meth:`FrankaRobot.plan_move`).

A move to a pose is franky's ``JointMotion`` at the relative dynamics factor ``r``
(:data:`~dmp_teach.robots.franka.RESET_DYNAMICS`): a time-optimal, jerk-limited profile from
rest to rest, every joint's velocity, acceleration and jerk limits (``v``, ``a``, ``j``, the
values franky uses) scaled by ``r``, the joints synchronised to the slowest. For one joint
moving ``d`` the symmetric profile accelerates to a peak velocity ``v_p <= v`` in

    T(v_p) = v_p / a + a / j       (when v_p >= a² / j: the acceleration limit is reached)
    T(v_p) = 2 sqrt(v_p / j)       (otherwise)

covering ``v_p T(v_p) / 2``; the move takes ``2 T(v) + (d - v T(v)) / v`` when that leaves a
cruise (``d >= v T(v)``), else ``2 T(v_p)`` with ``v_p`` where ``v_p T(v_p) = d`` (bisection).
Measured on franky-sim (2026-12-16, this 2-core VM), ``r = 0.1``, joint 4 moving 0.05, 0.3 and
1.0 rad: 0.422, 1.574 and 4.796 s on the arm's clock; this estimate: 0.41, 1.56, 4.77 s.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.robot import JointLimits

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
