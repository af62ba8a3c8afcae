"""Checking a reference trajectory against a robot's limits before anything moves.

For a reference with times ``t`` (shape ``(N,)``), positions ``y`` (shape ``(N, n_joints)``),
velocities ``yd`` and accelerations ``ydd`` (same shape; from the DMP rollout, or finite
differences when absent), the check refuses, in this order:

1. a reference that does not start at the measured state (when ``start`` is given):
   ``|y[0] - q| <= start_tol_q`` for every joint, and a velocity step the arm can take: with
   documented accelerations, ``|yd[0] - qd| / dt <= acceleration`` (the measured state is the
   sample one period ``dt`` before the reference, so the step is an acceleration like any
   other), else ``|yd[0] - qd| <= start_tol_qd``;
2. positions outside ``lower <= y[k, j] <= upper``;
3. velocities ``|yd[k, j]| > velocity[j]``;
4. accelerations ``|ydd[k, j]| > acceleration[j]`` (when the robot documents them);
5. jerks ``|jerk[k, j]| > jerk[j]`` (when the robot documents them), with the jerk taken as the
   backward difference ``(ydd[k] - ydd[k-1]) / (t[k] - t[k-1])`` and ``ydd[-1] = 0`` one sample
   period before ``t[0]``: the arm is at rest before the motion, so a reference whose
   acceleration jumps at ``t = 0`` has a jerk of ``ydd[0] / dt`` there. The jerk is thus
   evaluated at the reference's own sample period (the driver's control period when the
   workflow rolls out at ``control_rate``).

A pose reference (a Cartesian DMP's rollout) on an arm with documented Cartesian limits is
first checked against those (:func:`check_cartesian_limits`: the tool's speed, angular speed
and their accelerations), before its inverse kinematics.

Each violation raises :class:`~dmp_teach.errors.LimitViolation` naming the joint, the time, the
value, the limit and how to fix it; within one kind the *largest* excess is reported. A
tolerance ``tol`` (in the unit of each quantity) absorbs rounding.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation
from dmp_teach.robot import CartesianLimits, JointLimits, JointState

FloatArray = NDArray[np.float64]

#: Default start tolerances: the reference's first sample may differ from the measured state
#: by this much (rad, rad/s) — a few encoder ticks and the noise of a resting arm's velocity.
START_TOL_Q = 5e-3
START_TOL_QD = 0.05

_NOTHING_MOVED = "nothing was moved"


def check_limits(
    reference: Trajectory,
    limits: JointLimits,
    *,
    tol: float = 1e-9,
    start: JointState | None = None,
    start_tol_q: float = START_TOL_Q,
    start_tol_qd: float = START_TOL_QD,
) -> None:
    """Raise :class:`LimitViolation` if ``reference`` leaves ``limits`` or starts elsewhere.

    Parameters
    ----------
    reference : Trajectory
        ``t`` shape ``(N,)``, ``y`` shape ``(N, n_joints)``, optional ``yd`` and ``ydd`` of
        shape ``(N, n_joints)``.
    limits : JointLimits
        ``lower``, ``upper``, ``velocity`` and the optional ``acceleration`` and ``jerk``, each
        of shape ``(n_joints,)``.
    tol : float
        Allowed excess (rad, rad/s, rad/s², rad/s³).
    start : JointState, optional
        The measured state the motion will start from; the reference must begin there.
    start_tol_q, start_tol_qd : float
        Allowed start mismatch in position (rad) and velocity (rad/s).

    Raises
    ------
    LimitViolation
        With the joint name, the time in the reference and by how much.
    """
    n = reference.n_dims
    shapes = [np.shape(limits.lower), np.shape(limits.upper), np.shape(limits.velocity)]
    shapes += [np.shape(x) for x in (limits.acceleration, limits.jerk) if x is not None]
    if any(s != (n,) for s in shapes):
        raise LimitViolation(
            f"the reference has {n} joints but the robot's limits are for "
            f"{np.shape(limits.lower)[0]}; use a DMP taught on this robot"
        )
    names = reference.joint_names
    t_rel = reference.t - reference.t[0]
    yd, ydd = _derivatives(reference)
    if start is not None:
        dt0 = float(reference.t[1] - reference.t[0]) if reference.n_samples > 1 else 1.0
        _check_start(reference.y[0], start, names, start_tol_q)
        _check_start_velocity(yd[0], start, names, limits.acceleration, dt0, start_tol_qd)
    _check_positions(reference.y, t_rel, limits, names, tol)
    excess_v = np.abs(yd) - np.asarray(limits.velocity, float)[None, :]
    if float(excess_v.max()) > tol:
        k, j = np.unravel_index(int(np.argmax(excess_v)), excess_v.shape)
        raise LimitViolation(
            f"joint {names[j]} would move at {abs(yd[k, j]):.3f} rad/s, {float(excess_v[k, j]):.3f}"
            f" rad/s over its velocity limit ({limits.velocity[j]:.3f} rad/s), at "
            f"t={t_rel[k]:.2f} s; {_NOTHING_MOVED} (increase tau to slow the motion down)"
        )
    if limits.acceleration is not None:
        _check_bound(ydd, limits.acceleration, t_rel, names, tol, "accelerate", "rad/s²")
    if limits.jerk is not None:
        jerk = _jerk(ydd, reference.t)
        _check_bound(jerk, limits.jerk, t_rel, names, tol, "change its acceleration", "rad/s³")


def check_limits_away_from_start(
    reference: Trajectory,
    own: Trajectory,
    limits: JointLimits,
    start: JointState,
    *,
    tol: float = 1e-9,
) -> None:
    """:func:`check_limits` for a DMP started away from its ``y0`` (``rollout(start=q)``).

    ``own`` is the DMP's rollout from its own ``y0``. It is checked first: a DMP that is too
    fast in itself is refused with that advice (increase tau). Then ``reference``, the rollout
    from ``start.q``: the DMP removes the start offset ``d = q - y0`` at its own rate, with an
    initial acceleration ``alpha_z beta_z d / tau²``, so when only this one leaves the limits
    the offset is the cause, and the message names it and asks for the arm to be moved closer
    to the DMP's start.

    Raises
    ------
    LimitViolation
        Either rollout leaves ``limits``, or ``reference`` does not start at ``start``.
    """
    check_limits(own, limits, tol=tol)
    try:
        check_limits(reference, limits, tol=tol, start=start)
    except LimitViolation as exc:
        fact, moved, _ = str(exc).partition(f"; {_NOTHING_MOVED}")
        if not moved:  # not a limit of the motion (e.g. the start check): as it is
            raise
        gap = np.abs(np.asarray(start.q, float) - np.asarray(own.y[0], float))
        j = int(np.argmax(gap))
        raise LimitViolation(
            f"the arm is {gap[j]:.3f} rad from the DMP's start at joint "
            f"{reference.joint_names[j]}, and started "
            f"there {fact}; {_NOTHING_MOVED} (move the arm closer to the DMP's start first)"
        ) from exc


def _derivatives(reference: Trajectory) -> tuple[FloatArray, FloatArray]:
    """Velocities and accelerations (N, n): the reference's own, else ``np.gradient``."""
    y, t = reference.y, reference.t
    single = reference.n_samples < 2
    yd = reference.yd
    if yd is None:
        yd = np.zeros_like(y) if single else np.gradient(y, t, axis=0)
    ydd = reference.ydd
    if ydd is None:
        ydd = np.zeros_like(y) if single else np.gradient(yd, t, axis=0)
    return np.asarray(yd, float), np.asarray(ydd, float)


def _jerk(ydd: FloatArray, t: FloatArray) -> FloatArray:
    """Backward-difference jerk (N, n) with the arm at rest (``ydd = 0``) before ``t[0]``."""
    dt = np.diff(t)
    first_dt = float(dt[0]) if dt.size else 1.0
    previous = np.vstack([np.zeros((1, ydd.shape[1])), ydd[:-1]])
    steps = np.concatenate([[first_dt], dt])
    return np.asarray((ydd - previous) / steps[:, None], float)


def _check_start(y0: FloatArray, start: JointState, names: tuple[str, ...], tol_q: float) -> None:
    q = np.asarray(start.q, float)
    if q.shape != y0.shape:
        raise LimitViolation(
            f"the robot reports {q.shape[0]} joints but the reference has {y0.shape[0]}; "
            "use a DMP taught on this robot"
        )
    gap = np.abs(y0 - q)
    j = int(np.argmax(gap))
    if gap[j] > tol_q:
        raise LimitViolation(
            f"the reference starts {gap[j]:.4f} rad away from the measured position of joint "
            f"{names[j]} (allowed {tol_q:g} rad); {_NOTHING_MOVED} (move the arm to the DMP's "
            "start first, or roll the DMP out from the current position)"
        )


def _check_start_velocity(
    yd0: FloatArray,
    start: JointState,
    names: tuple[str, ...],
    acceleration: FloatArray | None,
    dt0: float,
    tol_qd: float,
) -> None:
    qd = np.asarray(start.qd, float)
    gap_v = np.abs(yd0 - qd)
    allowed = np.full(gap_v.shape, tol_qd) if acceleration is None else np.abs(acceleration) * dt0
    j = int(np.argmax(gap_v - allowed))
    if gap_v[j] > allowed[j]:
        raise LimitViolation(
            f"the reference starts at {yd0[j]:.3f} rad/s on joint {names[j]} but the arm moves "
            f"at {qd[j]:.3f} rad/s (allowed difference {allowed[j]:.3g} rad/s); {_NOTHING_MOVED} "
            "(wait until the arm is at rest)"
        )


def _check_positions(
    y: FloatArray, t_rel: FloatArray, limits: JointLimits, names: tuple[str, ...], tol: float
) -> None:
    lower = np.asarray(limits.lower, float)
    upper = np.asarray(limits.upper, float)
    excess_low = lower[None, :] - y
    excess_high = y - upper[None, :]
    worst_low = float(excess_low.max())
    worst_high = float(excess_high.max())
    if max(worst_low, worst_high) <= tol:
        return
    if worst_high >= worst_low:
        k, j = np.unravel_index(int(np.argmax(excess_high)), y.shape)
        side, bound, amount = "upper", float(upper[j]), worst_high
    else:
        k, j = np.unravel_index(int(np.argmax(excess_low)), y.shape)
        side, bound, amount = "lower", float(lower[j]), worst_low
    raise LimitViolation(
        f"joint {names[j]} would pass its {side} position limit ({bound:.3f} rad) by "
        f"{amount:.3f} rad at t={t_rel[k]:.2f} s; {_NOTHING_MOVED} "
        "(change the goal or start, or teach the motion again)"
    )


def _check_bound(
    values: FloatArray,
    bound: FloatArray,
    t_rel: FloatArray,
    names: tuple[str, ...],
    tol: float,
    verb: str,
    unit: str,
) -> None:
    """Refuse ``|values[k, j]| > bound[j]`` (acceleration or jerk), naming the worst excess."""
    limit = np.asarray(bound, float)
    excess = np.abs(values) - limit[None, :]
    if float(excess.max()) <= tol:
        return
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    where = "at the start (from rest)" if k == 0 else f"at t={t_rel[k]:.2f} s"
    raise LimitViolation(
        f"joint {names[j]} would {verb} at {abs(values[k, j]):.1f} {unit}, over its limit "
        f"({limit[j]:.1f} {unit}), {where}; {_NOTHING_MOVED} (increase tau to slow the "
        "motion down, or teach a smoother motion)"
    )


def check_cartesian_limits(
    poses: Trajectory, limits: CartesianLimits, *, arm: str = "the arm", tol: float = 1e-9
) -> None:
    """Raise :class:`LimitViolation` if the tool motion ``poses`` leaves ``limits``.

    ``poses``: ``t`` shape ``(N,)``, ``y`` shape ``(N, 7)`` (``x, y, z, qw, qx, qy, qz``). The
    speeds are taken between consecutive samples, ``|p[k+1] - p[k]| / dt_k`` and the angular
    ``|w_k|`` with ``w_k = 2 log(q[k+1] ⊗ q̄[k]) / dt_k`` (the rotation vector of the step,
    base frame), the accelerations from the differences of those velocity vectors; the
    largest excess of each kind is named (with its time and ``arm``'s limit).
    """
    if poses.n_samples < 2:
        return
    t, y = poses.t, np.asarray(poses.y, float)
    dt = np.diff(t)
    linear = np.diff(y[:, :3], axis=0) / dt[:, None]
    step = quat.multiply(y[1:, 3:], quat.conjugate(y[:-1, 3:]))
    step *= np.where(step[:, :1] < 0.0, -1.0, 1.0)  # the short way round
    angular = 2.0 * quat.log(step) / dt[:, None]
    t_mid = 0.5 * (t[1:] + t[:-1]) - t[0]
    checks = [
        ("move", "m/s", linear, t_mid, limits.translation_velocity),
        ("turn", "rad/s", angular, t_mid, limits.rotation_velocity),
    ]
    if poses.n_samples > 2:
        dt2 = np.diff(t_mid)
        t_acc = t[1:-1] - t[0]
        checks += [
            (
                "accelerate",
                "m/s²",
                np.diff(linear, axis=0) / dt2[:, None],
                t_acc,
                limits.translation_acceleration,
            ),
            (
                "accelerate its turn",
                "rad/s²",
                np.diff(angular, axis=0) / dt2[:, None],
                t_acc,
                limits.rotation_acceleration,
            ),
        ]
    for verb, unit, vectors, times, bound in checks:
        size = np.linalg.norm(vectors, axis=1)
        k = int(np.argmax(size))
        if size[k] > bound + tol:
            raise LimitViolation(
                f"the tool would {verb} at {size[k]:.3g} {unit} at t={times[k]:.2f} s, over "
                f"{arm}'s Cartesian limit ({bound:g} {unit}); {_NOTHING_MOVED} (increase tau "
                "to slow the motion down, or run it at a lower speed)"
            )
