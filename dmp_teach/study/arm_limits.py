"""Would a Franka run it: a method's DMP checked against the FR3's joint limits.

The simulated arm is YuMi-like (its own joints and ranges), so the FR3's *position* ranges do
not apply to its joint angles; what carries over is how fast, how hard and how abruptly a
7-joint arm of that size may move each joint. Each method's DMP, rolled out as it was executed
(from the evaluation's start, at the FR3's 1 kHz control rate), is checked against the FR3's
datasheet velocity (2.62-5.26 rad/s), acceleration (10 rad/s²) and jerk (5000 rad/s³) limits
(:mod:`dmp_teach.robots.franka.spec`) with the workflow's own check
(:func:`dmp_teach.workflow.limits.check_limits`: the arm at rest before the motion, jerk as
the backward difference of the acceleration at 1 kHz). A refusal is what ``evaluate`` on an
FR3 would say before anything moves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import LimitViolation
from dmp_teach.robot import JointLimits
from dmp_teach.robots.franka.spec import franka_model
from dmp_teach.workflow.limits import check_limits

FloatArray = NDArray[np.float64]

#: the FR3's control period (s)
FR3_DT = 0.001


def fr3_limits(n_joints: int = 7) -> JointLimits:
    """The FR3's velocity, acceleration and jerk limits, positions unbounded (module
    docstring)."""
    spec = franka_model("fr3").limits()
    return JointLimits(
        lower=np.full(n_joints, -np.inf),
        upper=np.full(n_joints, np.inf),
        velocity=np.asarray(spec.velocity, float)[:n_joints],
        acceleration=np.asarray(spec.acceleration, float)[:n_joints],
        jerk=None if spec.jerk is None else np.asarray(spec.jerk, float)[:n_joints],
    )


def fr3_verdict(
    dmp: Any, start: FloatArray, goal: FloatArray | None = None
) -> tuple[bool, str | None]:
    """``(ok, why not)``: ``dmp`` rolled out from ``start`` (with ``goal``) at 1 kHz within the
    FR3's limits, or the first limit it leaves in the workflow's words."""
    reference = dmp.rollout(dt=FR3_DT, start=start, goal=goal)
    try:
        check_limits(reference, fr3_limits(reference.n_dims), tol=1e-6)
    except LimitViolation as exc:
        return False, str(exc).split("; nothing was moved")[0]
    return True, None
