r"""The Cartesian DMP: a tool position and a unit-quaternion orientation.

Formulation id ``"cartesian-log-quaternion"`` (command-line alias ``cartesian``).

A pose ``(x, y, z, qw, qx, qy, qz)`` (position in m, unit quaternion scalar first; see
:mod:`dmp_teach.dmp.cartesian_pose`) is driven by one phase ``x``, shared gains and ``tau``.

Which quaternion DMP, and why
-----------------------------
Ude, Nemec, Petrič and Morimoto ("Orientation in Cartesian space dynamic movement primitives",
ICRA 2014) integrate the orientation as

.. math::

    \tau \dot\eta = \alpha_z (\beta_z\, 2 \log(g \otimes \bar q) - \eta) + f(x), \qquad
    \tau \dot q = \tfrac12\, \eta \otimes q

(``eta`` the scaled angular velocity). Its spring ``2 log(g ⊗ q̄)`` is not the integral of
``eta``: ``d/dt log(g ⊗ q̄)`` equals ``-omega / 2`` only while the rotation axis stays fixed, so
the orientation is a nonlinear system whose fitted forcing term does not reproduce the
demonstration exactly, and near the goal the coupling of the axes makes the error rotate
instead of decaying monotonically. Koutras and Doulgeri ("A correct formulation for the
orientation dynamic movement primitives for robot control in the Cartesian space", CoRL 2020)
show this and write the DMP instead on the logarithm of the orientation relative to a fixed
orientation, where it is exactly linear. **dmp-teach uses that form**: with the anchor
orientation ``q_a`` (stored; the demonstration's last recorded orientation), the task
coordinates are

.. math::

    y = [\,p,\; e\,], \qquad e = 2 \log(q \otimes \bar q_a) \in \mathbb R^3, \qquad
    q = \exp(e / 2) \otimes q_a

(:mod:`dmp_teach.dmp.quaternion`; ``log`` chooses no hemisphere, so the recording's
sign-continuous quaternions give a continuous ``e`` up to 342° of turning from ``q_a``), and
all six coordinates obey the linear transformation system of the joint DMP
(:mod:`dmp_teach.dmp.model`):

.. math::

    \tau \dot y &= z \\
    \tau \dot z &= \alpha_z (\beta_z (g_f(t) - y) - z) + f(x), \qquad
        f(x) = \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)}\, x\, A \\
    \tau \dot x &= -\alpha_x x, \qquad x(0) = 1

Why: (1) it is linear, so it is critically damped in every coordinate — a rollout approaches
its goal monotonically (no oscillation, no overshoot of the spring) and the quaternion
``exp(e/2) ⊗ q_a`` is unit-norm to round-off by construction; (2) the rollout uses the joint
DMP's exact discretisation (:mod:`dmp_teach.dmp.transform`), so the batch rollout and the
online stepper agree to ~1e-12 and the fit reproduces the demonstration as well as the joint
fit does; (3) the correction's smoothing QP and the phase stopping work in the same
coordinates (``e`` near the junction: :mod:`dmp_teach.dmp.cartesian_junction`).

Symbols (attribute names in brackets): ``tau`` [``tau``], the goal pose [``goal``, (7,)],
the start pose [``y0``, (7,)], ``q_a`` [``q_anchor``, (4,)], ``w`` [``weights``, shape
``(6, n_basis)``, rows ``x, y, z, ex, ey, ez``], ``c_i`` [``centers``], ``sigma_i``
[``widths``], ``A`` [``amplitude``, (6,)]: each task coordinate's demonstrated range (m, rad;
1 for a coordinate that does not move), which only normalises the weights; gains ``alpha_z``
[``alpha_z``] = 25, ``beta_z`` [``beta_z``] = ``alpha_z / 4``, ``alpha_x`` [``alpha_x``] =
ln 100, and the goal filter's ``alpha_g`` [``alpha_g``] = ``alpha_z / 2``. The task goal is
``g = [p_g, 2 log(q_g ⊗ q̄_a)]``, the task start ``y_0 = [p_0, 2 log(q_0 ⊗ q̄_a)]``.
Bases, widths and the fit (global least squares, or ``method="lwr"``; the rest samples after
``tau``; the Savitzky–Golay differentiator) are the joint DMP's (:mod:`dmp_teach.dmp.fitting`),
on the task coordinates of the recording.

Goal changes (a moved part): the goal filter
--------------------------------------------
The forcing term is **not** scaled by ``g - y0`` (each coordinate's scale is its fixed ``A``:
the joint DMP's ``"fixed"`` scaling), so a new goal ``g'`` moves the motion only through the
spring. The new goal enters through the first-order goal filter of Ijspeert, Nakanishi,
Hoffmann, Pastor and Schaal (Neural Computation 2013), ``tau ġ_f = alpha_g (g' - g_f)``,
``g_f(0) = g`` the goal the forcing term was fitted with (stored as ``fitted_goal``;
``with_goal(g')`` changes ``goal`` and keeps it, so that ``with_goal(g').rollout()`` is
``rollout(goal=g')``):

.. math::

    g_f(t) = g' - (g' - g)\, e^{-\alpha_g t / \tau}

so that the reference starts with no jump in acceleration. The system is linear: the rollout
to ``g'`` is the rollout to ``g`` plus ``(g' - g) r(t)``, where ``r`` is the response of the
critically damped system to the filtered unit step — it rises monotonically from 0 to 1 (with
the default gains the three poles coincide, ``r(t) = 1 - (1 + s + s^2/2) e^{-s}``,
``s = alpha_z t / (2 tau)``): every sample moves by between 0 and the goal's change, the end
of the motion is the demonstrated one moved rigidly with the part (0.3 % of the change left at
``0.8 tau``), and **the rollout ends at ``t = tau`` within 3.4e-4 of the change** (0.017 mm of
a 50 mm move, 0.01° of a 30° turn). The joint DMP's Hoffmann scaling would bend the whole
path instead and leave 2.5 % of the change at ``tau`` (1.25 mm of 50 mm). A new goal
orientation is taken in the hemisphere nearest the DMP's own goal (the shorter turn).

A start away from ``y0`` (``rollout(start=P)`` or ``rollout(y0=P)``: the same here, since
``y0`` has no role in the equations but the initial state) is removed by the transformation
system at its own rate, ``d (1 + omega t) e^{-omega t}``, ``omega = alpha_z / (2 tau)``, as
the joint DMP's ``start``.

Phase stopping (stepper): ``tau_eff = tau (1 + alpha_e d^2)`` with ``d`` the pose distance
(:func:`~dmp_teach.dmp.cartesian_pose.pose_distance`, m) between the measured pose and the
reference.

Fitting (:func:`fit_cartesian`): the recording's quaternions are normalised and made
sign-continuous, ``q_a`` is its last orientation, the poses are mapped to the task coordinates
and the joint DMP's fitting steps (:mod:`dmp_teach.dmp.fitting`: Savitzky–Golay derivatives,
the target forcing term with the rest samples after ``tau``, global least squares or LWR) run on
those six coordinates with the fixed scale ``A``; ``goal`` and ``y0`` are the smoothed last and
first poses. The primitive is :class:`~dmp_teach.dmp.cartesian_model.CartesianDMP`, its
document :mod:`dmp_teach.dmp.cartesian_document`, its stepper
:mod:`dmp_teach.dmp.cartesian_stepper`, its correction :mod:`dmp_teach.dmp.cartesian_junction`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp._blas import one_blas_thread
from dmp_teach.dmp.basis import basis_centers_widths
from dmp_teach.dmp.cartesian_document import cartesian_problems
from dmp_teach.dmp.cartesian_model import CartesianDMP
from dmp_teach.dmp.cartesian_pose import (
    CARTESIAN_FORMULATION,
    DEFAULT_ROTATION_WEIGHT,
    MAX_CHART_HALF_ANGLE,
    POSE_NAMES,
    chart_half_angle,
    check_pose_columns,
    pose_distance,
    recorded_quaternions,
    to_chart,
)
from dmp_teach.dmp.columns import column_range
from dmp_teach.dmp.fit_info import LazyFitInfo
from dmp_teach.dmp.fitting import (
    MIN_SAMPLES,
    FitOptions,
    Method,
    default_n_basis,
    solve_weights,
    target_forcing,
)
from dmp_teach.dmp.formulations import Formulation, register_formulation
from dmp_teach.dmp.parameters import (
    DEFAULT_ALPHA_X,
    DEFAULT_ALPHA_Z,
    DEFAULT_OVERLAP,
    TAU_RANGE,
    positive,
)
from dmp_teach.dmp.smoothing import DEFAULT_WINDOW, smooth_derivatives
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory


@one_blas_thread
def fit_cartesian(
    traj: Trajectory,
    *,
    n_basis: int | None = None,
    method: Method = "lstsq",
    alpha_z: float = DEFAULT_ALPHA_Z,
    beta_z: float | None = None,
    alpha_x: float = DEFAULT_ALPHA_X,
    alpha_g: float | None = None,
    overlap: float = DEFAULT_OVERLAP,
    smoothing_window: float = DEFAULT_WINDOW,
    regularization: float = 0.0,
    rotation_weight: float = DEFAULT_ROTATION_WEIGHT,
    compute_rmse: bool = True,
) -> CartesianDMP:
    """Fit a Cartesian DMP to a pose recording.

    Parameters
    ----------
    traj : Trajectory
        Columns ``x, y, z, qw, qx, qy, qz`` (m; quaternions of norm within 1e-3 of 1, either
        sign: they are normalised and made sign-continuous first), shape (N, 7), N >= 5.
    n_basis, method, alpha_z, beta_z, alpha_x, overlap, smoothing_window, regularization
        As for :meth:`dmp_teach.dmp.DMP.fit` (default ``n_basis``: 10 per second, >= 50).
    alpha_g : float, optional
        The goal filter's gain, default ``alpha_z / 2``.
    rotation_weight : float
        ``rho`` of the pose distance (m/rad) the DMP keeps for phase stopping.
    compute_rmse : bool
        Give ``fit_info`` the reproduction errors ``"rmse"`` (position, m) and
        ``"rotation_rmse"`` (RMS geodesic angle, rad), computed by one rollout the first time
        ``fit_info`` is read (as the joint DMP's, :mod:`dmp_teach.dmp.fit_info`).

    Returns
    -------
    CartesianDMP
        ``q_anchor`` the last recorded orientation; ``goal`` and ``y0`` the smoothed last and
        first poses; ``tau`` the recording's duration.

    Raises
    ------
    InvalidTrajectory
        Other columns, zero or non-unit quaternions, too few samples, a duration outside
        ``tau``'s range, a recording that turns by a full turn from its last orientation.
    InvalidParameters
        Bad options.
    """
    check_pose_columns(traj.joint_names)
    if traj.n_samples < MIN_SAMPLES:
        raise InvalidTrajectory(
            f"a demonstration needs at least {MIN_SAMPLES} samples, got {traj.n_samples}"
        )
    lo, hi = TAU_RANGE
    if not lo <= traj.duration <= hi:
        raise InvalidTrajectory(
            f"the demonstration lasts {traj.duration:.3g} s; a DMP's duration (tau) must be "
            f"{lo:g} … {hi:g} s: check that the timestamps are in seconds"
        )
    opts = FitOptions(
        n_basis=n_basis,
        method=method,
        alpha_z=alpha_z,
        beta_z=beta_z,
        alpha_x=alpha_x,
        overlap=overlap,
        smoothing_window=smoothing_window,
        regularization=regularization,
    ).checked()
    assert opts.beta_z is not None
    rho = positive(rotation_weight, "rotation_weight")
    a_g = opts.alpha_z / 2.0 if alpha_g is None else positive(alpha_g, "alpha_g")
    q = recorded_quaternions(traj.y[:, 3:], traj.t)
    poses = np.concatenate([traj.y[:, :3], q], axis=1)
    anchor = q[-1].copy()
    turn = chart_half_angle(poses, anchor)
    if float(np.max(turn)) > MAX_CHART_HALF_ANGLE:
        k = int(np.argmax(turn))
        raise InvalidTrajectory(
            f"the orientation at t = {traj.t[k]:.6g} s has turned by "
            f"{math.degrees(2 * turn[k]):.4g}° from the last one (along the recording): a "
            "Cartesian DMP takes motions that turn by less than 342° from their end"
        )
    coords = to_chart(poses, anchor)
    n = default_n_basis(traj) if opts.n_basis is None else opts.n_basis
    centers, widths = basis_centers_widths(n, opts.alpha_x, opts.overlap)
    t_u, y_s, yd, ydd = smooth_derivatives(traj.t, coords, opts.smoothing_window)
    low, high = column_range(y_s)
    amplitude = high - low
    amplitude[~(amplitude > 1e-12)] = 1.0
    x, f_target = target_forcing(t_u, y_s, yd, ydd, opts, None)
    weights = solve_weights(x, f_target, amplitude, centers, widths, opts)
    goal = np.concatenate([y_s[-1, :3], quat.multiply(quat.exp(0.5 * y_s[-1, 3:]), anchor)])
    y0 = np.concatenate([y_s[0, :3], quat.multiply(quat.exp(0.5 * y_s[0, 3:]), anchor)])
    dmp = CartesianDMP(
        tau=float(t_u[-1] - t_u[0]),
        goal=goal,
        y0=y0,
        q_anchor=anchor,
        weights=weights,
        centers=centers,
        widths=widths,
        amplitude=amplitude,
        alpha_z=opts.alpha_z,
        beta_z=opts.beta_z,
        alpha_x=opts.alpha_x,
        alpha_g=a_g,
        rotation_weight=rho,
        fit_info={
            "method": opts.method,
            "n_samples": traj.n_samples,
            "overlap": opts.overlap,
            "smoothing_window": opts.smoothing_window,
            "regularization": opts.regularization,
        },
    )
    if compute_rmse:
        recording = Trajectory(traj.t, poses, POSE_NAMES, traj.kind)
        object.__setattr__(dmp, "fit_info", _LazyPoseFitInfo(dmp.fit_info, dmp, recording))
    return dmp


class _LazyPoseFitInfo(LazyFitInfo):
    """``fit_info`` whose ``"rmse"`` (m) and ``"rotation_rmse"`` (rad) are computed by one
    rollout (:meth:`CartesianDMP.reproduction_error`) on first read."""

    def __init__(self, info: Mapping[str, Any], dmp: CartesianDMP, traj: Trajectory) -> None:
        dict.__init__(self, info)
        self._pose_pending: tuple[CartesianDMP, Trajectory] | None = (dmp, traj)
        self._pending = None

    def _resolve(self) -> None:
        if self._pose_pending is not None:
            dmp, traj = self._pose_pending
            self._pose_pending = None
            with np.errstate(over="ignore", invalid="ignore"):
                rmse, rot = dmp.reproduction_error(traj)
            dict.__setitem__(self, "rmse", rmse if math.isfinite(rmse) else None)
            dict.__setitem__(self, "rotation_rmse", rot if math.isfinite(rot) else None)


FORMULATION_ENTRY = Formulation(
    id=CARTESIAN_FORMULATION,
    fit=fit_cartesian,
    from_dict=CartesianDMP.from_dict,
    check=cartesian_problems,
    description="Cartesian DMP: position + unit quaternion in the log chart of Ude et al. 2014 "
    "as Koutras & Doulgeri 2020 write it",
    distance=pose_distance,
    junction_space="pose-tangent",
    reference="pose",
    array_fields=(
        "goal",
        "y0",
        "fitted_goal",
        "q_anchor",
        "centers",
        "widths",
        "weights",
        "amplitude",
    ),
    alias="cartesian",
)
"""The registry's entry (:mod:`dmp_teach.dmp.formulations`)."""

register_formulation(FORMULATION_ENTRY)

__all__ = ["CARTESIAN_FORMULATION", "FORMULATION_ENTRY", "CartesianDMP", "fit_cartesian"]
