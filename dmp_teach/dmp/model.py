r"""The discrete Dynamical Movement Primitive of Karlsson et al. (ICRA 2017).

Formulation (id ``"ijspeert2013-goal-scaled"``)
-----------------------------------------------
One DMP drives ``n_dims`` joints with shared phase ``x``, gains and ``tau``. Per joint:

.. math::

    \tau \dot y &= z \\
    \tau \dot z &= \alpha_z (\beta_z (g - y) - z) + f(x) \\
    f(x) &= \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)} \; x \; s, \qquad
        s = g - y_0 \quad\text{(the paper's scaling; the default is in "Goal changes")} \\
    \psi_i(x) &= \exp\!\left(-\frac{(x - c_i)^2}{2 \sigma_i^2}\right) \\
    \tau \dot x &= -\alpha_x x, \qquad x(0) = 1

Symbols (attribute names in brackets):

``y`` position (rad), ``z = tau * ydot`` scaled velocity, ``x`` phase (1 → 0),
``tau`` [``tau``] the time constant **in seconds: the duration of the movement** — a fitted
DMP has ``tau`` equal to the demonstration's duration, and ``rollout(tau=2 * dmp.tau)`` plays the
same path in twice the time (time scales exactly); ``g`` [``goal``] the attractor (the
demonstration's last smoothed sample), ``y0`` [``y0``] the start, ``w_i`` [``weights``, shape
``(n_dims, n_basis)``], ``c_i`` [``centers``] and ``sigma_i`` [``widths``, standard deviations,
shape ``(n_basis,)``], ``alpha_z`` [``alpha_z``], ``beta_z`` [``beta_z``], ``alpha_x``
[``alpha_x``].

Defaults: ``alpha_z = 25``, ``beta_z = alpha_z / 4`` (critically damped), ``alpha_x = ln 100``
(the phase has decayed to ``x = 0.01`` at ``t = tau``, so the forcing term fades out at the end
of the motion and the spring-damper converges to ``g``).

Bases: ``n_basis`` (default :data:`DEFAULT_BASES_PER_SECOND` = 10 per second of the
demonstration, at least :data:`DEFAULT_N_BASIS` = 50: a 10 s motion gets 100; see
:func:`dmp_teach.dmp.fitting.default_n_basis`) Gaussians with centres **equally spaced in
time** over ``[0, tau]`` and mapped to phase,
``c_i = exp(-alpha_x * i / (n_basis - 1))``, and widths from the neighbour spacing in phase,
``sigma_i = overlap * (c_i - c_{i+1})`` (the last continues the geometric spacing), with
``overlap = 1.0`` (neighbouring bases cross at ``exp(-1/2) ≈ 0.61`` of their peak). Equal
spacing in *time* gives equal temporal resolution along the whole motion, which equal spacing in
phase (dense at the start, sparse at the end) does not.

Fitting (``DMP.fit``): the demonstration ``y_demo(t)`` is smoothed and differentiated by the
Savitzky–Golay differentiator of :mod:`dmp_teach.dmp.smoothing` (non-uniform timestamps are
resampled first), then

.. math::

    f_{target} = \tau^2 \ddot y_{demo} - \alpha_z (\beta_z (g - y_{demo}) - \tau \dot y_{demo})

and the weights solve, per joint, either

* ``method="lstsq"`` (default): the global least-squares problem
  ``min_w || Phi w - f_target / s ||²`` with ``Phi[k, i] = psi_i(x_k) x_k / sum_j psi_j(x_k)``,
  or
* ``method="lwr"``: the paper's locally weighted regression
  ``w_i = s^T Gamma_i f_target / s^T Gamma_i s``, ``s_k = x_k (g - y0)``,
  ``Gamma_i = diag(psi_i(x_k))``.

Both fits also ask for ``f = 0`` on ``TAIL_FRACTION * N`` phase samples over
``(tau, 1.5 tau]`` (the demonstration continued at rest at its goal): without them the bases
nearest the end are fitted only where ``x >= 0.01`` and need large weights, which the rollout
then extrapolates once the phase decays further — the motion would drift away from the goal
after ``t = tau`` (measured: 1.4e-2 rad at ``1.2 tau``) before converging.

Global least squares is the default because it is far more accurate with the same bases
(measured: ~4e-4 rad vs ~3e-2 rad RMSE on a 10 s, 250 Hz joint trajectory with 50 bases; LWR
fits every basis independently and cannot represent the overlap between neighbours).

Goal changes: the scaling scheme (``DMP.scaling``, per joint, persisted)
-------------------------------------------------------------------------
The paper scales the forcing term by ``s = g - y0``. A joint whose demonstration barely moved
but did not return exactly to its start (|g - y0| = 4 mrad over a 23 mrad range) then gets its
forcing term multiplied by 50 when its goal moves by 0.2 rad: measured on 20 random 7-joint,
8 s, 250 Hz demonstrations with three via points, a ±0.2 rad goal shift took the rollout up to
1.4 rad beyond the demonstrated range + 0.5 rad (2026-12-16, this 2-core VM; the same
demonstrations are the test ``tests/dmp/test_goal_scaling.py``). The fit therefore uses, by default
(``scaling="hoffmann2009"``), the goal-change term of **Hoffmann, Pastor, Park and Schaal,
"Biologically-inspired dynamical systems for movement generation: automatic real-time goal
adaptation and obstacle avoidance", ICRA 2009** (also movement_primitives'
``smooth_scaling``):

.. math::

    \tau \dot z = \alpha_z (\beta_z (g - y) - z) - \alpha_z \beta_z (g - y_0)\, x + f(x),
    \qquad f(x) = \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)}\, x\, A

with ``A`` the joint's demonstrated amplitude ``max(y) - min(y)`` fixed at fit time (it only
normalises the weights). The forcing term is never divided by a small ``g - y0``. Why it stays
sane: a goal change ``Δ`` changes the rollout by the response of the critically damped
transformation system to the input ``alpha_z beta_z Δ (1 - x(t))``, which rises monotonically
from 0 to ``alpha_z beta_z Δ``; the system's impulse response is non-negative, so the rollout
moves by between 0 and ``Δ`` at every instant: **a goal shift of 0.2 rad moves every sample by
at most 0.2 rad**, for any demonstration (measured: never beyond the range + 0.5 rad in the 20
demonstrations above; the goal is reached at ``t = tau`` to 6.2e-3 rad, and a joint that returns
to its start needs no special case). The price: the new goal is approached with a lag, to 2.5 %
of the goal's change at ``t = tau`` and 0.25 % at ``1.5 tau`` (measured; the paper's scaling
reaches a shifted goal at ``tau`` more closely because it rescales the whole shape).
Reproduction is unchanged (RMSE 1.1e-4 rad there, movement_primitives 1.5e-3 rad).

``scaling="paper"`` keeps the paper's scheme (below). The choice is stored per joint in
``DMP.scaling`` (``"hoffmann2009"``, ``"goal-start"`` or ``"fixed"``), so a DMP stored with the
paper's scaling rolls out bit-identically after this change.

Goal equal to start with the paper's scaling (``g ≈ y0``)
---------------------------------------------------------
With ``scaling="paper"``, a joint that returns to where it began has ``g - y0 ≈ 0``: its forcing
term would vanish (collapsed shape) or its weights blow up. Such a joint uses a **fixed
scaling** instead: if ``|g - y0| < scale_threshold * A`` (default ``scale_threshold = 0.1``),
``s = A`` (fixed at fit time; ``s = 1`` for a joint that does not move at all) and its
``scaling`` is ``"fixed"``. It keeps its demonstrated shape when the goal or start changes.

Rollout
-------
Once the forcing term ``f(x(t))`` is known along the phase (``x(t) = exp(-alpha_x t / tau)``),
the transformation system is linear and time invariant. Both the batch rollout and the online
stepper use the *same* exact discretisation with a first-order hold on the input
``u = alpha_z beta_z g + f`` (the input is linear between samples):
``[y, z]_{k+1} = Phi [y, z]_k + B0 u_k + B1 u_{k+1}``, with ``Phi, B0, B1`` from the matrix
exponential of the augmented system. The batch rollout evaluates that recurrence for all
samples and joints at once (two first-order recursions in the Schur basis of ``Phi``,
``scipy.signal.lfilter``; no Python loop per sample);
:class:`DMPStepper` evaluates it one 250 Hz tick at a time and equals the batch rollout to
~1e-12.

Phase stopping (stepper only): with ``alpha_e > 0`` and the measured robot position
``y_actual``, each tick uses ``tau_eff = tau * (1 + alpha_e * ||y_actual - y_ref||²)``, i.e. the
classic ``tau * xdot = -alpha_x * x / (1 + alpha_e * ||y_actual - y_ref||²)`` — and the same time
dilation for the transformation system, so the reference waits *on its path* for a lagging
robot instead of relaxing towards the goal with a frozen forcing term.

Starting away from ``y0``: ``y0`` or ``start``
-----------------------------------------------
A robot is rarely exactly at the DMP's start. ``rollout(y0=q)`` *re-plans* the motion from
``q``: ``q`` becomes ``y0`` in the equations (the ``g - y0`` scaling, the Hoffmann term
``alpha_z beta_z (g - y0) x``), so the start offset ``d = q - y0`` is carried along the
motion and fades only with the phase: on ``"hoffmann2009"`` joints it is exactly
``K d x(t)`` plus a start transient ``(c_1 + c_2 t) exp(-omega t)``, with
``omega = alpha_z / (2 tau)`` and ``K = omega² / (omega - alpha_x / tau)²`` = 2.5 for the
default gains (37 % of ``d`` left at ``0.4 tau``, 6 % at ``0.8 tau``): the right thing when
the start moved on purpose. ``rollout(start=q)`` keeps the demonstrated ``y0`` and only
*starts the state* at ``q`` (``y(0) = q``, ``z(0) = 0``): the offset is a perturbation that
the critically damped transformation system removes at its own rate, exactly
``d (1 + omega t) exp(-omega t)`` (the system is linear: this is added to the rollout from
``y0``; 4 % left at ``0.4 tau``, 0.05 % at ``0.8 tau``), so the taught path is followed, in
the robot's coordinates, where it matters later in the motion — what a slightly misplaced
start of the *same* task needs. Its price is an initial acceleration
``alpha_z beta_z d / tau²`` (the re-planned rollout adds none): negligible for the
millimetre offsets of a repeated start, large for a far start on a short motion (0.2 rad on a
1 s motion: 31 rad/s²), which the robot's limit check then refuses. Both are tested against
these closed forms (``tests/dmp/test_start_offset.py``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp._blas import one_blas_thread
from dmp_teach.dmp.basis import basis_centers_widths, basis_matrix
from dmp_teach.dmp.facts import DmpFacts, dmp_facts
from dmp_teach.dmp.fit_info import LazyFitInfo
from dmp_teach.dmp.fitting import MIN_SAMPLES, TAIL, TAIL_FRACTION, FitOptions, Method, fit_fields
from dmp_teach.dmp.parameters import (
    DEFAULT_ALPHA_X,
    DEFAULT_ALPHA_Z,
    DEFAULT_BASES_PER_SECOND,
    DEFAULT_N_BASIS,
    DEFAULT_OVERLAP,
    DEFAULT_SCALE_THRESHOLD,
    DEFAULT_SCALING_SCHEME,
    FORMAT,
    FORMAT_VERSION,
    FORMULATION,
    MAX_N_BASIS,
    SCALINGS,
    Scaling,
    ScalingScheme,
    jsonable,
    parameters_from_document,
    positive,
    validate_parameters,
    validate_tau,
    validate_vector,
)
from dmp_teach.dmp.smoothing import DEFAULT_WINDOW
from dmp_teach.dmp.stepper import DMPStepper
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.dmp.transform import discretisation, linear_recurrence
from dmp_teach.errors import InvalidParameters

__all__ = [
    "DEFAULT_ALPHA_X",
    "DEFAULT_ALPHA_Z",
    "DEFAULT_BASES_PER_SECOND",
    "DEFAULT_N_BASIS",
    "DEFAULT_OVERLAP",
    "DEFAULT_SCALE_THRESHOLD",
    "DMP",
    "FORMAT",
    "FORMAT_VERSION",
    "FORMULATION",
    "MAX_N_BASIS",
    "MIN_SAMPLES",
    "SCALINGS",
    "TAIL",
    "TAIL_FRACTION",
    "DMPStepper",
    "Method",
    "Scaling",
    "basis_centers_widths",
    "basis_matrix",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class DMP:
    """A multi-joint discrete DMP (formulation in the module docstring). Immutable.

    Parameters
    ----------
    tau : float
        Time constant = duration of the movement, s.
    goal, y0 : array, shape (n_dims,)
        Goal ``g`` and start ``y0``.
    weights : array, shape (n_dims, n_basis)
    centers, widths : array, shape (n_basis,)
        Gaussian basis centres ``c_i`` (phase) and standard deviations ``sigma_i``.
    alpha_z, beta_z, alpha_x : float
        Gains.
    joint_names : tuple of str, length n_dims
    scaling : tuple of {"hoffmann2009", "goal-start", "fixed"}, length n_dims
        Forcing-term scaling per joint (see "Goal changes" and "Goal equal to start").
    amplitude : array, shape (n_dims,)
        The fixed scaling ``s`` of ``"hoffmann2009"`` and ``"fixed"`` joints (demonstrated
        amplitude; informative for the others).
    y_range : array, shape (2, n_dims), optional
        The demonstrated range per joint (row 0 the minimum, row 1 the maximum of the
        recording), for :meth:`range_excess`; ``None`` for DMPs stored before it existed.
    fit_info : dict
        How it was fitted (method, samples, RMSE, ...); informative only.
    """

    tau: float
    goal: FloatArray
    y0: FloatArray
    weights: FloatArray
    centers: FloatArray
    widths: FloatArray
    alpha_z: float = DEFAULT_ALPHA_Z
    beta_z: float = DEFAULT_ALPHA_Z / 4.0
    alpha_x: float = DEFAULT_ALPHA_X
    joint_names: tuple[str, ...] = ()
    scaling: tuple[Scaling, ...] = ()
    amplitude: FloatArray = field(default_factory=lambda: np.zeros(0))
    fit_info: Mapping[str, Any] = field(default_factory=dict)
    y_range: FloatArray | None = None

    FORMULATION_ID: ClassVar[str] = FORMULATION
    """The id written by :meth:`to_dict` and required by :meth:`from_dict` (a subclass that
    changes the equations registers itself under its own id)."""

    def __post_init__(self) -> None:
        fields = validate_parameters(
            {name: getattr(self, name) for name in _CONSTRUCTOR_FIELDS if name != "fit_info"}
        )
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "fit_info", dict(self.fit_info))

    # ---------------------------------------------------------------- properties

    @property
    def n_dims(self) -> int:
        """Number of joints."""
        return int(self.weights.shape[0])

    @property
    def n_basis(self) -> int:
        """Number of Gaussian bases per joint."""
        return int(self.weights.shape[1])

    @property
    def formulation(self) -> str:
        """The formulation id (see module docstring)."""
        return self.FORMULATION_ID

    # ---------------------------------------------------------------- fitting

    @classmethod
    def fit(
        cls,
        t: ArrayLike,
        y: ArrayLike,
        *,
        n_basis: int | None = None,
        method: Method = "lstsq",
        joint_names: Sequence[str] = (),
        alpha_z: float = DEFAULT_ALPHA_Z,
        beta_z: float | None = None,
        alpha_x: float = DEFAULT_ALPHA_X,
        overlap: float = DEFAULT_OVERLAP,
        smoothing_window: float = DEFAULT_WINDOW,
        scale_threshold: float = DEFAULT_SCALE_THRESHOLD,
        regularization: float = 0.0,
        compute_rmse: bool = True,
        scaling: ScalingScheme = DEFAULT_SCALING_SCHEME,
    ) -> DMP:
        """Fit a DMP to a demonstration.

        Parameters
        ----------
        t : array, shape (N,)
            Strictly increasing timestamps in seconds (uniform or not), ``N >= 5``.
        y : array, shape (N, n_dims)
            Demonstrated joint positions (a 1-D array is one joint).
        n_basis : int, optional
            Gaussian bases per joint; default :data:`DEFAULT_BASES_PER_SECOND` (10) per
            second of the demonstration, at least 50
            (:func:`~dmp_teach.dmp.fitting.default_n_basis`).
        method : {"lstsq", "lwr"}
            Global least squares (default) or the paper's locally weighted regression.
        joint_names : sequence of str, optional
            Default ``q1 … qn``.
        alpha_z, beta_z, alpha_x : float
            Gains; ``beta_z`` defaults to ``alpha_z / 4``.
        overlap : float
            Basis width relative to the neighbour spacing (default 1.0).
        smoothing_window : float
            Savitzky–Golay window in seconds (default 0.1; 0 disables smoothing).
        scale_threshold : float
            ``|g - y0| < scale_threshold * amplitude`` selects the fixed scaling for a joint.
        regularization : float
            Optional ridge term ``regularization * ||w||²`` (lstsq only, default 0).
        compute_rmse : bool
            Give ``fit_info`` the reproduction RMSE (``"rmse"``), computed by one rollout the
            first time ``fit_info`` is read (not during the fit: it took half its time).
        scaling : {"hoffmann2009", "paper"}
            How the forcing term follows a new goal (module docstring, "Goal changes"):
            Hoffmann et al.'s (default) or the paper's ``s = g - y0``.

        Returns
        -------
        DMP
            ``tau`` is the demonstration's duration; ``fit_info["rmse"]`` the RMSE of the
            rollout at the demonstration's timestamps against the demonstration.

        Raises
        ------
        InvalidTrajectory
            NaN/inf, too few samples, non-increasing time, mismatched shapes or names.
        InvalidParameters
            Bad options.
        """
        traj = Trajectory(
            np.asarray(t, dtype=float), np.asarray(y, dtype=float), tuple(joint_names)
        )
        return cls.fit_trajectory(
            traj,
            n_basis=n_basis,
            method=method,
            alpha_z=alpha_z,
            beta_z=beta_z,
            alpha_x=alpha_x,
            overlap=overlap,
            smoothing_window=smoothing_window,
            scale_threshold=scale_threshold,
            regularization=regularization,
            compute_rmse=compute_rmse,
            scaling=scaling,
        )

    @classmethod
    @one_blas_thread
    def fit_trajectory(
        cls,
        traj: Trajectory,
        *,
        n_basis: int | None = None,
        method: Method = "lstsq",
        alpha_z: float = DEFAULT_ALPHA_Z,
        beta_z: float | None = None,
        alpha_x: float = DEFAULT_ALPHA_X,
        overlap: float = DEFAULT_OVERLAP,
        smoothing_window: float = DEFAULT_WINDOW,
        scale_threshold: float = DEFAULT_SCALE_THRESHOLD,
        regularization: float = 0.0,
        compute_rmse: bool = True,
        scaling: ScalingScheme = DEFAULT_SCALING_SCHEME,
    ) -> DMP:
        """Fit a DMP to a :class:`Trajectory` (joint names taken from it).

        Same options as :meth:`fit` (the procedure: :mod:`dmp_teach.dmp.fitting`);
        ``compute_rmse=False`` skips the reproduction check (one rollout) stored in
        ``fit_info``.
        """
        opts = FitOptions(
            n_basis=n_basis,
            method=method,
            alpha_z=alpha_z,
            beta_z=beta_z,
            alpha_x=alpha_x,
            overlap=overlap,
            smoothing_window=smoothing_window,
            scale_threshold=scale_threshold,
            regularization=regularization,
            scaling=scaling,
        )
        dmp = cls(**fit_fields(traj, opts))
        if compute_rmse:
            # lazy: the reproduction check (one rollout, half the fit's time) runs when
            # fit_info is first read (summary, to_dict, storage), not in every fit
            object.__setattr__(dmp, "fit_info", LazyFitInfo(dmp.fit_info, dmp, traj))
        return dmp

    def reproduction_rmse(self, traj: Trajectory) -> float:
        """RMSE (rad, over all joints and samples) of the rollout against ``traj``.

        The rollout is sampled at ``traj``'s median period and linearly interpolated to its
        timestamps (shifted to start at 0).
        """
        h = traj.sample_period
        ro = self.rollout(dt=h, duration=traj.duration)
        tt = traj.t - traj.t[0]
        if ro.n_samples == tt.shape[0] and np.allclose(ro.t, tt, rtol=0, atol=1e-9 * h):
            yr = ro.y
        else:
            yr = np.column_stack([np.interp(tt, ro.t, ro.y[:, j]) for j in range(self.n_dims)])
        return float(np.sqrt(np.mean((yr - traj.y) ** 2)))

    # ---------------------------------------------------------------- rollout

    def _scale(self, goal: FloatArray, y0: FloatArray) -> FloatArray:
        fixed = np.array([m != "goal-start" for m in self.scaling])
        return np.where(fixed, self.amplitude, goal - y0)

    def _offset(self, goal: FloatArray, y0: FloatArray) -> FloatArray | None:
        """``alpha_z beta_z (g - y0)`` for ``"hoffmann2009"`` joints (0 elsewhere), or None
        when no joint has that scaling (then the rollout's arithmetic is the paper's, bit for
        bit)."""
        hoffmann = np.array([m == "hoffmann2009" for m in self.scaling])
        if not np.any(hoffmann):
            return None
        return np.asarray(self.alpha_z * self.beta_z * (goal - y0) * hoffmann)

    def drive(self, x: FloatArray, goal: FloatArray, y0: FloatArray) -> FloatArray:
        """The input ``u(x) = alpha_z beta_z g + f(x)`` (minus ``alpha_z beta_z (g - y0) x``
        on ``"hoffmann2009"`` joints) of the transformation system, shape (N, n_dims)."""
        u = self.forcing(x, goal, y0)
        u += self.alpha_z * self.beta_z * goal
        offset = self._offset(goal, y0)
        if offset is not None:
            u -= np.multiply.outer(np.atleast_1d(x), offset)
        return u

    def forcing(
        self, x: ArrayLike, goal: ArrayLike | None = None, y0: ArrayLike | None = None
    ) -> FloatArray:
        """Forcing term ``f(x)`` at phases ``x``.

        Parameters
        ----------
        x : array, shape (N,)
            Phase values in (0, 1].
        goal, y0 : array, shape (n_dims,), optional
            Override the DMP's goal / start (changes the ``g - y0`` scaling).

        Returns
        -------
        array, shape (N, n_dims)
        """
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        g = self.goal if goal is None else validate_vector(goal, self.n_dims, "goal")
        s0 = self.y0 if y0 is None else validate_vector(y0, self.n_dims, "y0")
        phi = basis_matrix(xa, self.centers, self.widths)
        return np.asarray((phi @ self.weights.T) * self._scale(g, s0)[None, :])

    def _resolve(
        self, goal: ArrayLike | None, y0: ArrayLike | None, tau: float | None
    ) -> tuple[FloatArray, FloatArray, float]:
        g = self.goal if goal is None else validate_vector(goal, self.n_dims, "goal")
        s0 = self.y0 if y0 is None else validate_vector(y0, self.n_dims, "y0")
        ta = self.tau if tau is None else validate_tau(tau)
        return np.asarray(g), np.asarray(s0), ta

    @one_blas_thread
    def rollout(
        self,
        dt: float = 0.004,
        goal: ArrayLike | None = None,
        y0: ArrayLike | None = None,
        tau: float | None = None,
        *,
        duration: float | None = None,
        start: ArrayLike | None = None,
    ) -> Trajectory:
        """The whole trajectory the DMP generates.

        Parameters
        ----------
        dt : float
            Sample period in seconds (default 0.004 = 250 Hz).
        goal, y0 : array, shape (n_dims,), optional
            A new goal / start (also rescale the forcing term of ``"goal-start"`` joints).
        tau : float, optional
            A new time constant: the motion takes ``tau`` seconds instead of ``self.tau``.
        duration : float, optional
            Length of the rollout in seconds (default: ``tau``). Longer rollouts show the
            convergence to the goal.
        start : array, shape (n_dims,), optional
            Where the motion starts (``y[0]``), default ``y0``: a start that differs from
            ``y0`` is removed by the transformation system at its own rate while ``y0`` keeps
            its role in the equations ("Starting away from y0" in the module docstring).

        Returns
        -------
        Trajectory
            kind ``"rollout"``; ``t = k * dt`` (from 0), ``y``, ``yd``, ``ydd`` of shape
            ``(n, n_dims)`` with ``n = floor(duration / dt + 1e-9) + 1``.
        """
        g, s0, ta = self._resolve(goal, y0, tau)
        dt = positive(dt, "dt")
        n = rollout_samples(ta if duration is None else duration, dt, self.n_dims)
        t = np.arange(n, dtype=float) * dt
        x = np.exp(-self.alpha_x * t / ta)
        u = self.drive(x, g, s0)
        _, b0, b1 = discretisation(dt / ta, self.alpha_z, self.beta_z)
        q = np.empty((n, 2, self.n_dims))
        q[0, 0] = s0 if start is None else validate_vector(start, self.n_dims, "start")
        q[0, 1] = 0.0
        if n > 1:
            q[1:, 0] = b0[0] * u[:-1] + b1[0] * u[1:]
            q[1:, 1] = b0[1] * u[:-1] + b1[1] * u[1:]
        s = linear_recurrence(dt / ta, self.alpha_z, self.beta_z, q)
        y = s[:, 0]
        z = s[:, 1]
        yd = z / ta
        ydd = (u - self.alpha_z * self.beta_z * y - self.alpha_z * z) / (ta * ta)
        return Trajectory(t, np.ascontiguousarray(y), self.joint_names, "rollout", yd, ydd)

    def stepper(
        self,
        dt: float = 0.004,
        goal: ArrayLike | None = None,
        y0: ArrayLike | None = None,
        tau: float | None = None,
        *,
        alpha_e: float = 0.0,
        start: ArrayLike | None = None,
    ) -> DMPStepper:
        """An online stepper (one reference per control tick); see :class:`DMPStepper`."""
        return DMPStepper(self, dt, goal=goal, y0=y0, tau=tau, alpha_e=alpha_e, start=start)

    # ---------------------------------------------------------------- modification

    def with_goal(self, goal: ArrayLike) -> DMP:
        """The same DMP with a new goal ``g`` (shape (n_dims,))."""
        return replace(self, goal=validate_vector(goal, self.n_dims, "goal"))

    def with_tau(self, tau: float) -> DMP:
        """The same DMP with a new time constant (movement duration) ``tau`` in seconds."""
        return replace(self, tau=validate_tau(tau))

    def with_y0(self, y0: ArrayLike) -> DMP:
        """The same DMP with a new start ``y0`` (shape (n_dims,))."""
        return replace(self, y0=validate_vector(y0, self.n_dims, "y0"))

    # ---------------------------------------------------------------- text and files

    def facts(self, *, measure: bool = True) -> DmpFacts:
        """What this DMP is (:class:`~dmp_teach.dmp.facts.DmpFacts`): the one source of every
        description of it (:meth:`summary`, the TUI's panels).

        ``measure=False`` leaves a reproduction RMSE that was not computed yet out (it costs a
        full rollout, :mod:`dmp_teach.dmp.fit_info`) instead of computing it."""
        return dmp_facts(self, measure=measure)

    def summary(self) -> str:
        """Human-readable parameters (the paper's DMP class could display its parameters):
        :meth:`DmpFacts.text <dmp_teach.dmp.facts.DmpFacts.text>` of :meth:`facts`."""
        return self.facts().text()

    def to_dict(self) -> dict[str, Any]:
        """JSON-able, versioned representation (schema in ``docs/formats.md``).

        Floats are stored as Python floats; ``json`` writes them with ``repr`` so a reload
        gives bit-identical parameters and rollouts.
        """
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "formulation": self.FORMULATION_ID,
            "joint_names": list(self.joint_names),
            "tau": float(self.tau),
            "goal": self.goal.tolist(),
            "y0": self.y0.tolist(),
            "alpha_z": float(self.alpha_z),
            "beta_z": float(self.beta_z),
            "alpha_x": float(self.alpha_x),
            "centers": self.centers.tolist(),
            "widths": self.widths.tolist(),
            "weights": self.weights.tolist(),
            "scaling": list(self.scaling),
            "amplitude": self.amplitude.tolist(),
            "fit": jsonable(self.fit_info),
            **({} if self.y_range is None else {"y_range": self.y_range.tolist()}),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DMP:
        """Rebuild a DMP from :meth:`to_dict` output (checked by
        :func:`~dmp_teach.dmp.parameters.parameters_from_document`).

        Raises
        ------
        InvalidParameters
            Naming the missing or invalid field.
        """
        return cls(**parameters_from_document(d, cls.FORMULATION_ID))


MAX_ROLLOUT_VALUES = 50_000_000
"""Most values (samples x joints) one rollout computes (400 MB of float64 per array)."""


def rollout_samples(duration: Any, dt: float, n_dims: int) -> int:
    """Samples ``floor(duration / dt + 1e-9) + 1`` of a rollout, checked before any work.

    Raises :class:`InvalidParameters` when ``duration`` is not a finite number >= 0, when ``dt``
    is longer than a non-zero duration (a single sample), or when the rollout would hold more
    than :data:`MAX_ROLLOUT_VALUES` values.
    """
    try:
        dur = float(duration)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidParameters(f"duration must be seconds, got {duration!r}") from exc
    if not (math.isfinite(dur) and dur >= 0):
        raise InvalidParameters(
            f"duration must be >= 0 seconds, got {duration!r}", param="duration"
        )
    ratio = dur / dt
    if ratio < 1.0 - 1e-9 and dur > 0:
        raise InvalidParameters(
            f"dt = {dt:g} s is longer than the rollout ({dur:g} s): it would be a single "
            "sample; use a smaller dt",
            param="dt",
        )
    if (ratio + 1.0) * max(n_dims, 1) > MAX_ROLLOUT_VALUES:
        raise InvalidParameters(
            f"a rollout of {dur:.4g} s at dt = {dt:.3g} s would have {ratio:.3g} samples x "
            f"{n_dims} joints, more than the limit of {MAX_ROLLOUT_VALUES:.0e} values; use a "
            "larger dt or a shorter duration",
            param="dt",
        )
    return math.floor(ratio + 1e-9) + 1


_CONSTRUCTOR_FIELDS = (
    "tau",
    "goal",
    "y0",
    "weights",
    "centers",
    "widths",
    "alpha_z",
    "beta_z",
    "alpha_x",
    "joint_names",
    "scaling",
    "amplitude",
    "fit_info",
    "y_range",
)
