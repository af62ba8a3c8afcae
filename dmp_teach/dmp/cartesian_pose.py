"""Poses of the Cartesian DMP: checks, the chart of the orientation, the pose distance.

A pose is 7 numbers ``(x, y, z, qw, qx, qy, qz)``: the tool's position in metres and its
orientation as a unit quaternion, scalar first (:mod:`dmp_teach.dmp.quaternion`). A pose
recording is a :class:`~dmp_teach.dmp.Trajectory` with exactly the columns
:data:`POSE_NAMES`; arrays of poses have shape ``(N, 7)``.

The **chart** of :mod:`dmp_teach.dmp.cartesian` maps a pose to the 6 task coordinates
``[p, e]`` with ``e = 2 log(q ⊗ q̄_a)`` (rad; the rotation vector from the anchor
orientation ``q_a``), and back with ``q = exp(e / 2) ⊗ q_a``.

The **pose distance** (what places the correction's cut, and what phase stopping measures) is

.. math::

    d(P_1, P_2) = \\sqrt{\\|p_1 - p_2\\|^2 + (\\rho\\, \\theta(q_1, q_2))^2}

with ``theta`` the geodesic angle (:func:`~dmp_teach.dmp.quaternion.angle`, rad, the same for
``q`` and ``-q``) and ``rho`` the rotation weight in metres per radian (default
:data:`DEFAULT_ROTATION_WEIGHT` = 0.1 m/rad: a turn of 1 rad counts as much as a move of
0.1 m — what a point 10 cm from the rotation axis, about a gripper's length, travels; 1° counts
as 1.75 mm).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.parameters import MAX_ABS_POSITION
from dmp_teach.errors import InvalidParameters, InvalidTrajectory

FloatArray = NDArray[np.float64]

CARTESIAN_FORMULATION = "cartesian-log-quaternion"
"""The formulation id every Cartesian DMP document stores (:mod:`dmp_teach.dmp.cartesian`)."""
POSE_NAMES = ("x", "y", "z", "qw", "qx", "qy", "qz")
"""The columns of a pose recording (and of a Cartesian DMP's rollout)."""
TASK_NAMES = ("x", "y", "z", "ex", "ey", "ez")
"""The task coordinates of the chart: position (m) and rotation vector from the anchor (rad)."""
DEFAULT_ROTATION_WEIGHT = 0.1
"""``rho`` of the pose distance, metres per radian (module docstring)."""
RECORDING_NORM_TOLERANCE = 1e-3
"""A recorded quaternion's norm may differ from 1 by this much (it is then normalised): a
CSV written with 4 significant digits still passes; a quaternion that is not one is refused."""
STORED_NORM_TOLERANCE = 1e-9
"""A stored document's quaternions (written normalised) must have a norm within this of 1."""
MAX_CHART_HALF_ANGLE = 0.95 * np.pi
"""Largest ``|log(q ⊗ q̄_a)|`` (half the turn from the anchor, along the recording's own
sign-continuous path) the chart accepts: 342° of turning from the anchor; at 360° the chart is
singular (``q = -q_a``)."""


def check_pose_columns(names: tuple[str, ...]) -> None:
    """Refuse a recording whose columns are not :data:`POSE_NAMES` (one line naming them)."""
    if tuple(names) != POSE_NAMES:
        raise InvalidTrajectory(
            f"a Cartesian recording needs the columns t,{','.join(POSE_NAMES)} (position in m, "
            f"unit quaternion w first), got t,{','.join(names)}",
            param="formulation",
        )


def recorded_quaternions(q: FloatArray, t: FloatArray | None = None) -> FloatArray:
    """The recorded quaternions ``q`` (shape ``(N, 4)``) normalised and made sign-continuous.

    Raises
    ------
    InvalidTrajectory
        A zero quaternion, or one whose norm differs from 1 by more than
        :data:`RECORDING_NORM_TOLERANCE` (the first such sample, with its time).
    """
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(~(np.abs(norms - 1.0) <= RECORDING_NORM_TOLERANCE))
    if bad.size:
        k = int(bad[0])
        when = "" if t is None else f" (t = {t[k]:.6g} s)"
        what = "is zero" if norms[k] == 0 else f"has norm {norms[k]:.6g}"
        raise InvalidTrajectory(
            f"the quaternion qw,qx,qy,qz of sample {k}{when} {what}; a pose recording needs "
            f"unit quaternions (norm within {RECORDING_NORM_TOLERANCE:g} of 1)"
        )
    return quat.make_continuous(q / norms[:, None])


def pose_vector(
    value: ArrayLike, name: str, tolerance: float = RECORDING_NORM_TOLERANCE
) -> FloatArray:
    """``value`` as a pose ``(7,)``: finite, ``|p| <= 1e6``, its quaternion normalised (its
    norm within ``tolerance`` of 1, else :class:`InvalidParameters` with ``param=name``)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidParameters(f"{name} must be 7 numbers x,y,z,qw,qx,qy,qz", param=name) from exc
    if arr.shape != (7,) or not np.all(np.isfinite(arr)):
        raise InvalidParameters(
            f"{name} must be 7 finite numbers x,y,z,qw,qx,qy,qz, got {np.shape(arr)}", param=name
        )
    if np.any(np.abs(arr[:3]) > MAX_ABS_POSITION):
        raise InvalidParameters(
            f"{name}: positions must be within ±{MAX_ABS_POSITION:g} m", param=name
        )
    norm = float(np.linalg.norm(arr[3:]))
    if not abs(norm - 1.0) <= tolerance:
        raise InvalidParameters(
            f"{name}: the quaternion qw,qx,qy,qz has norm {norm:.6g}; it must be a unit "
            f"quaternion (norm within {tolerance:g} of 1)",
            param=name,
        )
    arr[3:] /= norm
    return arr


def aligned(q: FloatArray, reference: FloatArray) -> FloatArray:
    """``q`` or ``-q`` (shape ``(4,)``), whichever is nearer ``reference``: the same
    orientation, reached from ``reference`` by the shorter turn."""
    return q if float(q @ reference) >= 0.0 else -q


def to_chart(poses: FloatArray, anchor: FloatArray) -> FloatArray:
    """Task coordinates ``[p, 2 log(q ⊗ q̄_a)]`` of poses ``(N, 7)`` -> ``(N, 6)``."""
    rel = quat.multiply(poses[:, 3:], quat.conjugate(anchor))
    return np.concatenate([poses[:, :3], 2.0 * quat.log(rel)], axis=1)


def from_chart(coords: FloatArray, anchor: FloatArray) -> FloatArray:
    """Poses ``[p, exp(e / 2) ⊗ q_a]`` of task coordinates ``(N, 6)`` -> ``(N, 7)``."""
    q = quat.multiply(quat.exp(0.5 * coords[:, 3:]), anchor)
    return np.concatenate([coords[:, :3], q], axis=1)


def chart_half_angle(poses: FloatArray, anchor: FloatArray) -> FloatArray:
    """``|log(q ⊗ q̄_a)|`` per pose ``(N, 7)`` -> ``(N,)`` (half the turn from the anchor
    along the quaternions' own signs; :data:`MAX_CHART_HALF_ANGLE` is the most accepted)."""
    rel = quat.multiply(poses[:, 3:], quat.conjugate(anchor))
    return np.asarray(np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), rel[:, 0]))


def pose_distance(
    points: FloatArray, point: FloatArray, rotation_weight: float = DEFAULT_ROTATION_WEIGHT
) -> FloatArray:
    """The pose distance (module docstring) of each of ``points`` ``(N, 7)`` to ``point``
    ``(7,)``: ``(N,)``, in metres."""
    dp = points[:, :3] - point[:3]
    theta = quat.angle(points[:, 3:], point[3:])
    return np.asarray(np.sqrt(np.sum(dp * dp, axis=1) + (rotation_weight * theta) ** 2))


def shifted_pose(pose: ArrayLike, shift: ArrayLike) -> FloatArray:
    """``pose`` (7,) moved with a part: by ``shift`` = ``(dx, dy, dz)`` or
    ``(dx, dy, dz, rx, ry, rz)`` in **mm** and **degrees**.

    The position moves by ``d`` (in the frame the poses are in: the robot's base); the
    orientation turns about the pose's own point by the rotation vector ``r`` (degrees, base-frame
    axes), applied on the left:

    .. math::

        p' = p + 10^{-3}\\, d, \\qquad q' = \\exp\\big(\\tfrac{\\pi}{360}\\, r\\big) \\otimes q

    (``exp(v / 2)`` is the turn by ``|v|`` rad about ``v``). Returns the new pose (7,), its
    quaternion on the hemisphere of ``q``.

    Raises
    ------
    InvalidParameters
        ``shift`` is not 3 or 6 finite numbers (``param="goal_shift"``); ``pose`` is no pose.
    """
    p = pose_vector(pose, "goal")
    d = np.asarray(shift, dtype=float).reshape(-1)
    if d.shape not in ((3,), (6,)) or not np.all(np.isfinite(d)):
        raise InvalidParameters(
            f"a goal shift is dx,dy,dz or dx,dy,dz,rx,ry,rz (mm and degrees), got {d.size} values",
            param="goal_shift",
        )
    out = p.copy()
    out[:3] = p[:3] + 1e-3 * d[:3]
    if d.size == 6:
        out[3:] = aligned(quat.multiply(quat.exp(np.radians(d[3:]) / 2.0), p[3:]), p[3:])
    return out
