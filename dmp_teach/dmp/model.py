r"""The discrete Dynamical Movement Primitive of Karlsson et al. (ICRA 2017).

Formulation (id ``"ijspeert2013-goal-scaled"``)
-----------------------------------------------
One DMP drives ``n_dims`` joints with shared phase ``x``, gains and ``tau``. Per joint:

.. math::

    \tau \dot y &= z \\
    \tau \dot z &= \alpha_z (\beta_z (g - y) - z) + f(x) \\
    f(x) &= \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)} \; x \; s, \qquad
        s = g - y_0 \quad\text{(the paper's scaling)} \\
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

Bases: ``n_basis`` (default :data:`DEFAULT_N_BASIS` = 50, i.e. one basis per 0.2 s of a 10 s
motion) Gaussians with centres **equally spaced in time** over ``[0, tau]`` and mapped to phase,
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

Goal equal to start (``g ≈ y0``)
--------------------------------
A joint that returns to where it began has ``g - y0 ≈ 0``: with the paper's scaling its forcing
term vanishes (collapsed shape) or its weights blow up. Such a joint uses a **fixed scaling**
instead: if ``|g - y0| < scale_threshold * A`` (default ``scale_threshold = 0.1``), where ``A``
is the joint's demonstrated amplitude ``max(y) - min(y)``, then ``s = A`` (fixed at fit time;
``s = 1`` for a joint that does not move at all). The joint's ``scaling`` is then ``"fixed"``
instead of ``"goal-start"``. Such a joint keeps its demonstrated shape when the goal or start
changes (the attractor moves, the forcing term is not rescaled). ``DMP.scaling`` and
``DMP.amplitude`` record the choice per joint.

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
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any, ClassVar, Literal

import numpy as np
import scipy.linalg
import scipy.linalg.blas
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp._blas import one_blas_thread
from dmp_teach.dmp.smoothing import DEFAULT_WINDOW, smooth_derivatives
from dmp_teach.dmp.trajectory import Trajectory, default_joint_names
from dmp_teach.errors import InvalidParameters, InvalidTrajectory

FloatArray = NDArray[np.float64]

FORMAT = "dmp-teach/dmp"
FORMAT_VERSION = 1
FORMULATION = "ijspeert2013-goal-scaled"
"""Formulation id stored in every DMP file (see the module docstring)."""

DEFAULT_ALPHA_Z = 25.0
DEFAULT_ALPHA_X = math.log(100.0)
DEFAULT_N_BASIS = 50
DEFAULT_OVERLAP = 1.0
DEFAULT_SCALE_THRESHOLD = 0.1
TAIL = 0.5
"""The fit also asks for ``f = 0`` over ``(tau, (1 + TAIL) tau]`` (rest at the goal)."""
TAIL_FRACTION = 0.1
"""Number of those rest samples relative to the demonstration's samples."""
MIN_SAMPLES = 5
"""Fewest samples a demonstration may have."""
MAX_N_BASIS = 2000
"""Most Gaussian bases per joint a fit accepts (one per 0.2 s covers a 400 s motion; the
least-squares normal matrix is ``n_basis x n_basis``)."""

Method = Literal["lstsq", "lwr"]
Scaling = Literal["goal-start", "fixed"]
SCALINGS: tuple[Scaling, ...] = ("goal-start", "fixed")


# --------------------------------------------------------------------------------------------
# bases and discretisation
# --------------------------------------------------------------------------------------------


def basis_centers_widths(
    n_basis: int, alpha_x: float = DEFAULT_ALPHA_X, overlap: float = DEFAULT_OVERLAP
) -> tuple[FloatArray, FloatArray]:
    """Centres (equally spaced in time, mapped to phase) and widths of the Gaussian bases.

    Returns
    -------
    centers, widths : array, shape (n_basis,)
        ``c_i = exp(-alpha_x i / (n_basis - 1))``; ``sigma_i = overlap (c_i - c_{i+1})``.
    """
    if n_basis < 1:
        raise InvalidParameters(f"n_basis must be at least 1 (got {n_basis})")
    if not overlap > 0:
        raise InvalidParameters(f"overlap must be positive (got {overlap})")
    if n_basis == 1:
        return np.array([1.0]), np.array([overlap])
    s = np.arange(n_basis) / (n_basis - 1)
    centers = np.exp(-alpha_x * s)
    q = math.exp(-alpha_x / (n_basis - 1))
    spacing = centers * (1.0 - q)
    return centers, overlap * spacing


_CLIP = 300.0


def basis_matrix(x: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    """Normalised, phase-weighted bases ``psi_i(x) x / sum_j psi_j(x)``.

    Parameters
    ----------
    x : array, shape (N,)
        Phase values.
    centers, widths : array, shape (n_basis,)

    Returns
    -------
    array, shape (N, n_basis)
    """
    inv = math.sqrt(0.5) / widths
    d = np.multiply.outer(x, inv)
    d -= centers * inv
    d *= d
    # clip so that no value (nor a product of two in the Gram matrix) is subnormal:
    # subnormals made the fit's matrix products ~3x slower; exp(-300) ~ 5e-131 is negligible
    np.minimum(d, _CLIP, out=d)
    psi = np.exp(np.negative(d, out=d), out=d)
    total = psi.sum(axis=1)
    # far rows (nearest Gaussian below exp(-260)): the clipped entries would distort the
    # ratios there; elsewhere they change the normalised values by < n_basis * exp(-40)
    far = total < math.exp(40.0 - _CLIP)
    if np.any(far):
        # far from every centre all Gaussians underflow; normalise in log space there
        e = (x[far, None] - centers[None, :]) * inv
        logpsi = -e * e
        logpsi -= logpsi.max(axis=1, keepdims=True)
        psi[far] = np.exp(logpsi)
        total[far] = psi[far].sum(axis=1)
    psi *= (x / total)[:, None]
    return psi


def _least_squares(phi: FloatArray, rhs: FloatArray, regularization: float) -> FloatArray:
    """``argmin_w ||phi w - rhs||² + regularization ||w||²`` for all columns of ``rhs``.

    Normal equations on column-equilibrated ``phi`` (unit column norms) solved by Cholesky
    (0.3 ms for 2500 x 50 x 7); falls back to an SVD least-squares solve if the Gram matrix is
    numerically singular (e.g. fewer samples than bases).
    """
    # Gram matrix by a symmetric rank-k update (half the flops of phi.T @ phi)
    upper = scipy.linalg.blas.dsyrk(1.0, phi.T, trans=0)  # phi.T is Fortran-ordered: no copy
    gram_raw = np.triu(upper) + np.triu(upper, 1).T
    norms = np.sqrt(np.diag(gram_raw).copy())
    norms = np.where(norms > 0, norms, 1.0)
    gram = gram_raw / np.outer(norms, norms)
    if regularization > 0:
        gram[np.diag_indices_from(gram)] += regularization / (norms * norms)
    b = (phi.T @ rhs) / norms[:, None]
    try:
        factor = scipy.linalg.cho_factor(gram, check_finite=False)
        v = scipy.linalg.cho_solve(factor, b, check_finite=False)
        ok = bool(np.all(np.isfinite(v))) and float(np.min(np.diag(factor[0]))) > 1e-7
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        if regularization > 0:
            v = scipy.linalg.solve(gram, b, assume_a="sym")
        else:
            v = scipy.linalg.lstsq(phi / norms, rhs, lapack_driver="gelsd", check_finite=False)[0]
    return np.asarray(v / norms[:, None])


def _gaussians(x: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    d = (x[:, None] - centers[None, :]) / widths[None, :]
    return np.asarray(np.exp(-0.5 * d * d))


@lru_cache(maxsize=64)
def _discretisation(
    h_over_tau: float, alpha_z: float, beta_z: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact first-order-hold discretisation of the transformation system.

    The state ``[y, z]`` obeys ``d/dt [y, z] = A [y, z] + b u`` with
    ``A = [[0, 1], [-alpha_z beta_z, -alpha_z]] / tau`` and ``b = [0, 1] / tau``. For ``u``
    linear over a step ``h``: ``s_{k+1} = Phi s_k + B0 u_k + B1 u_{k+1}``.

    Returns
    -------
    Phi : array, shape (2, 2)
    B0, B1 : array, shape (2,)
    """
    m = np.zeros((4, 4))
    m[0, 1] = h_over_tau
    m[1, 0] = -alpha_z * beta_z * h_over_tau
    m[1, 1] = -alpha_z * h_over_tau
    m[1, 2] = h_over_tau
    m[2, 3] = 1.0
    e = scipy.linalg.expm(m)
    phi = e[:2, :2].copy()
    ga = e[:2, 2].copy()
    gb = e[:2, 3].copy()
    for arr in (phi, ga, gb):
        arr.setflags(write=False)
    b1 = gb
    b0 = ga - gb
    b0.setflags(write=False)
    return phi, b0, b1


@lru_cache(maxsize=64)
def _schur(h_over_tau: float, alpha_z: float, beta_z: float) -> tuple[NDArray[np.complex128], ...]:
    """Complex Schur form ``Phi = Z T Z^H`` of the discretised transformation system."""
    phi, _, _ = _discretisation(h_over_tau, alpha_z, beta_z)
    t, z = scipy.linalg.schur(phi, output="complex")
    return np.asarray(t), np.asarray(z)


def _linear_recurrence(
    h_over_tau: float, alpha_z: float, beta_z: float, q: FloatArray
) -> FloatArray:
    """Solve ``s_k = Phi s_{k-1} + q_k`` (``s_0 = q_0``) for all samples and joints at once.

    In the Schur basis (``Phi = Z T Z^H``, ``T`` upper triangular, ``Z`` unitary — well
    conditioned even for the critically damped, non-diagonalisable ``Phi``) the recurrence is
    two stable first-order recursions, evaluated by ``scipy.signal.lfilter`` (compiled, no
    Python loop per sample).

    Parameters
    ----------
    q : array, shape (N, 2, n_dims)

    Returns
    -------
    s : array, shape (N, 2, n_dims)
    """
    t, z = _schur(h_over_tau, alpha_z, beta_z)
    zh = z.conj().T
    c0 = zh[0, 0] * q[:, 0] + zh[0, 1] * q[:, 1]
    c1 = zh[1, 0] * q[:, 0] + zh[1, 1] * q[:, 1]
    e1 = scipy.signal.lfilter([1.0], [1.0, -t[1, 1]], c1, axis=0)
    c0[1:] += t[0, 1] * e1[:-1]
    e0 = scipy.signal.lfilter([1.0], [1.0, -t[0, 0]], c0, axis=0)
    s = np.empty_like(q)
    s[:, 0] = (z[0, 0] * e0 + z[0, 1] * e1).real
    s[:, 1] = (z[1, 0] * e0 + z[1, 1] * e1).real
    return s


# --------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------


def _as_vector(value: ArrayLike, n: int, name: str) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)  # a copy: the DMP freezes it
    except (TypeError, ValueError) as exc:
        raise InvalidParameters(f"{name} must be numbers, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise InvalidParameters(
            f"{name} must have {n} values (one per joint), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidParameters(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _positive(value: Any, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidParameters(f"{name} must be a positive number, got {value!r}") from exc
    if not (math.isfinite(v) and v > 0):
        raise InvalidParameters(f"{name} must be a positive finite number, got {value!r}")
    return v


# --------------------------------------------------------------------------------------------
# the DMP
# --------------------------------------------------------------------------------------------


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
    scaling : tuple of {"goal-start", "fixed"}, length n_dims
        Forcing-term scaling per joint (see "Goal equal to start").
    amplitude : array, shape (n_dims,)
        The fixed scaling ``s`` of ``"fixed"`` joints (demonstrated amplitude; informative for
        the others).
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

    FORMULATION_ID: ClassVar[str] = FORMULATION
    """The id written by :meth:`to_dict` and required by :meth:`from_dict` (a subclass that
    changes the equations registers itself under its own id)."""

    def __post_init__(self) -> None:
        w = np.array(self.weights, dtype=float)
        if w.ndim == 1:
            w = w[None, :]
        if w.ndim != 2 or w.shape[0] < 1 or w.shape[1] < 1:
            raise InvalidParameters(
                f"weights must have shape (n_dims, n_basis), got shape {np.shape(self.weights)}"
            )
        if not np.all(np.isfinite(w)):
            raise InvalidParameters("weights must be finite")
        n_dims, n_basis = w.shape
        c = _as_vector(self.centers, n_basis, "centers")
        s = _as_vector(self.widths, n_basis, "widths")
        if np.any(s <= 0):
            raise InvalidParameters("widths must be positive")
        names = tuple(self.joint_names) if self.joint_names else default_joint_names(n_dims)
        if len(names) != n_dims or len(set(names)) != n_dims:
            raise InvalidParameters(
                f"joint_names must be {n_dims} unique names (one per weight row), got {list(names)}"
            )
        scaling = tuple(self.scaling) if self.scaling else ("goal-start",) * n_dims
        if len(scaling) != n_dims or any(m not in SCALINGS for m in scaling):
            raise InvalidParameters(
                f"scaling must be {n_dims} entries of 'goal-start' or 'fixed', got {list(scaling)}"
            )
        amp = np.array(self.amplitude, dtype=float)
        amp = np.ones(n_dims) if amp.size == 0 else _as_vector(amp, n_dims, "amplitude")
        for i, m in enumerate(scaling):
            if m == "fixed" and not amp[i] > 0:
                raise InvalidParameters(
                    f"amplitude of fixed-scaling joint {names[i]} must be positive, got {amp[i]}"
                )
        object.__setattr__(self, "tau", _positive(self.tau, "tau"))
        for gain in ("alpha_z", "beta_z", "alpha_x"):
            object.__setattr__(self, gain, _positive(getattr(self, gain), gain))
        object.__setattr__(self, "goal", _as_vector(self.goal, n_dims, "goal"))
        object.__setattr__(self, "y0", _as_vector(self.y0, n_dims, "y0"))
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "widths", s)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "scaling", scaling)
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "fit_info", dict(self.fit_info))
        for arr in (self.goal, self.y0, self.weights, self.centers, self.widths, self.amplitude):
            arr.setflags(write=False)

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
        n_basis: int = DEFAULT_N_BASIS,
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
    ) -> DMP:
        """Fit a DMP to a demonstration.

        Parameters
        ----------
        t : array, shape (N,)
            Strictly increasing timestamps in seconds (uniform or not), ``N >= 5``.
        y : array, shape (N, n_dims)
            Demonstrated joint positions (a 1-D array is one joint).
        n_basis : int
            Gaussian bases per joint (default 50).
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
            Also roll the DMP out once to store the reproduction RMSE in ``fit_info``.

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
        )

    @classmethod
    @one_blas_thread
    def fit_trajectory(
        cls,
        traj: Trajectory,
        *,
        n_basis: int = DEFAULT_N_BASIS,
        method: Method = "lstsq",
        alpha_z: float = DEFAULT_ALPHA_Z,
        beta_z: float | None = None,
        alpha_x: float = DEFAULT_ALPHA_X,
        overlap: float = DEFAULT_OVERLAP,
        smoothing_window: float = DEFAULT_WINDOW,
        scale_threshold: float = DEFAULT_SCALE_THRESHOLD,
        regularization: float = 0.0,
        compute_rmse: bool = True,
    ) -> DMP:
        """Fit a DMP to a :class:`Trajectory` (joint names taken from it).

        Same options as :meth:`fit`; ``compute_rmse=False`` skips the reproduction check
        (one rollout) stored in ``fit_info``.
        """
        if traj.n_samples < MIN_SAMPLES:
            raise InvalidTrajectory(
                f"a demonstration needs at least {MIN_SAMPLES} samples, got {traj.n_samples}"
            )
        if method not in ("lstsq", "lwr"):
            raise InvalidParameters(f"method must be 'lstsq' or 'lwr', got {method!r}")
        if isinstance(n_basis, bool) or not isinstance(n_basis, int | np.integer) or n_basis < 1:
            raise InvalidParameters(f"n_basis must be a positive integer, got {n_basis!r}")
        if n_basis > MAX_N_BASIS:
            raise InvalidParameters(
                f"n_basis (--basis) must be at most {MAX_N_BASIS} Gaussians per joint, got "
                f"{n_basis}; the default 50 suits a 10 s motion (about one per 0.2 s)"
            )
        n_basis = int(n_basis)
        alpha_z = _positive(alpha_z, "alpha_z")
        beta_z = alpha_z / 4.0 if beta_z is None else _positive(beta_z, "beta_z")
        alpha_x = _positive(alpha_x, "alpha_x")
        if not (math.isfinite(smoothing_window) and smoothing_window >= 0):
            raise InvalidParameters(
                f"smoothing_window must be >= 0 seconds, got {smoothing_window!r}"
            )
        if not (math.isfinite(scale_threshold) and scale_threshold >= 0):
            raise InvalidParameters(f"scale_threshold must be >= 0, got {scale_threshold!r}")
        if not (math.isfinite(regularization) and regularization >= 0):
            raise InvalidParameters(f"regularization must be >= 0, got {regularization!r}")
        centers, widths = basis_centers_widths(n_basis, alpha_x, overlap)

        t_u, y_s, yd, ydd = smooth_derivatives(traj.t, traj.y, smoothing_window)
        tau = float(t_u[-1] - t_u[0])
        y0 = y_s[0].copy()
        goal = y_s[-1].copy()
        amplitude = np.ptp(y_s, axis=0)
        scaling: list[Scaling] = []
        scale = np.empty(traj.n_dims)
        for j in range(traj.n_dims):
            span = goal[j] - y0[j]
            if abs(span) >= scale_threshold * amplitude[j] and span != 0.0:
                scaling.append("goal-start")
                scale[j] = span
            else:
                scaling.append("fixed")
                if not amplitude[j] > 1e-12:
                    amplitude[j] = 1.0
                scale[j] = amplitude[j]
        f_target = tau * tau * ydd - alpha_z * (beta_z * (goal - y_s) - tau * yd)
        x = np.exp(-alpha_x * (t_u - t_u[0]) / tau)
        # rest after the end: f = 0 for t in (tau, (1 + TAIL) tau], so that the bases near the
        # end are not extrapolated with large weights once the phase decays past the data
        n_tail = max(int(TAIL_FRACTION * x.shape[0]), 2)
        x_tail = np.exp(-alpha_x * (1.0 + TAIL * np.arange(1, n_tail + 1) / n_tail))
        x = np.concatenate([x, x_tail])
        f_target = np.vstack([f_target, np.zeros((n_tail, traj.n_dims))])

        if method == "lstsq":
            phi = basis_matrix(x, centers, widths)
            w = _least_squares(phi, f_target / scale, regularization)
            weights = np.asarray(w).T
        else:
            psi = _gaussians(x, centers, widths)  # (N, B)
            num = (x[:, None] * f_target).T @ psi  # (D, B)
            den = (x * x) @ psi  # (B,)
            den = np.where(den > 0, den, np.finfo(float).tiny)
            weights = num / den[None, :] / scale[:, None]

        dmp = cls(
            tau=tau,
            goal=goal,
            y0=y0,
            weights=weights,
            centers=centers,
            widths=widths,
            alpha_z=alpha_z,
            beta_z=beta_z,
            alpha_x=alpha_x,
            joint_names=traj.joint_names,
            scaling=tuple(scaling),
            amplitude=amplitude,
            fit_info={
                "method": method,
                "n_samples": traj.n_samples,
                "overlap": overlap,
                "smoothing_window": smoothing_window,
                "scale_threshold": scale_threshold,
                "regularization": regularization,
            },
        )
        if compute_rmse:
            with np.errstate(over="ignore", invalid="ignore"):
                rmse = dmp.reproduction_rmse(traj)
            if not math.isfinite(rmse):
                peak = float(np.max(np.abs(traj.y)))
                raise InvalidTrajectory(
                    f"the fitted DMP does not reproduce the demonstration (RMSE not finite; "
                    f"positions up to {peak:.3g}): positions must be joint angles in rad"
                )
            object.__setattr__(dmp, "fit_info", {**dmp.fit_info, "rmse": rmse})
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
        fixed = np.array([m == "fixed" for m in self.scaling])
        return np.where(fixed, self.amplitude, goal - y0)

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
        g = self.goal if goal is None else _as_vector(goal, self.n_dims, "goal")
        s0 = self.y0 if y0 is None else _as_vector(y0, self.n_dims, "y0")
        phi = basis_matrix(xa, self.centers, self.widths)
        return np.asarray((phi @ self.weights.T) * self._scale(g, s0)[None, :])

    def _resolve(
        self, goal: ArrayLike | None, y0: ArrayLike | None, tau: float | None
    ) -> tuple[FloatArray, FloatArray, float]:
        g = self.goal if goal is None else _as_vector(goal, self.n_dims, "goal")
        s0 = self.y0 if y0 is None else _as_vector(y0, self.n_dims, "y0")
        ta = self.tau if tau is None else _positive(tau, "tau")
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

        Returns
        -------
        Trajectory
            kind ``"rollout"``; ``t = k * dt`` (from 0), ``y``, ``yd``, ``ydd`` of shape
            ``(n, n_dims)`` with ``n = floor(duration / dt + 1e-9) + 1``.
        """
        g, s0, ta = self._resolve(goal, y0, tau)
        dt = _positive(dt, "dt")
        dur = ta if duration is None else float(duration)
        if not (math.isfinite(dur) and dur >= 0):
            raise InvalidParameters(f"duration must be >= 0 seconds, got {duration!r}")
        n = math.floor(dur / dt + 1e-9) + 1
        if n < 2 and dur > 0:
            raise InvalidParameters(
                f"dt = {dt:g} s is longer than the rollout ({dur:g} s): it would be a single "
                "sample; use a smaller dt"
            )
        if n > 50_000_000 // max(self.n_dims, 1):
            raise InvalidParameters(
                f"rollout of {n} samples ({dur:g} s at dt = {dt:g} s) is too long; use a larger "
                "dt or a shorter duration / tau"
            )
        t = np.arange(n, dtype=float) * dt
        x = np.exp(-self.alpha_x * t / ta)
        u = self.forcing(x, g, s0)
        u += self.alpha_z * self.beta_z * g
        _, b0, b1 = _discretisation(dt / ta, self.alpha_z, self.beta_z)
        q = np.empty((n, 2, self.n_dims))
        q[0, 0] = s0
        q[0, 1] = 0.0
        if n > 1:
            q[1:, 0] = b0[0] * u[:-1] + b1[0] * u[1:]
            q[1:, 1] = b0[1] * u[:-1] + b1[1] * u[1:]
        s = _linear_recurrence(dt / ta, self.alpha_z, self.beta_z, q)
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
    ) -> DMPStepper:
        """An online stepper (one reference per control tick); see :class:`DMPStepper`."""
        return DMPStepper(self, dt, goal=goal, y0=y0, tau=tau, alpha_e=alpha_e)

    # ---------------------------------------------------------------- modification

    def with_goal(self, goal: ArrayLike) -> DMP:
        """The same DMP with a new goal ``g`` (shape (n_dims,))."""
        return replace(self, goal=_as_vector(goal, self.n_dims, "goal"))

    def with_tau(self, tau: float) -> DMP:
        """The same DMP with a new time constant (movement duration) ``tau`` in seconds."""
        return replace(self, tau=_positive(tau, "tau"))

    def with_y0(self, y0: ArrayLike) -> DMP:
        """The same DMP with a new start ``y0`` (shape (n_dims,))."""
        return replace(self, y0=_as_vector(y0, self.n_dims, "y0"))

    # ---------------------------------------------------------------- text and files

    def summary(self) -> str:
        """Human-readable parameters (the paper's DMP class could display its parameters)."""
        info = dict(self.fit_info)
        lines = [
            f"DMP ({self.formulation}): {self.n_dims} joints, "
            f"{self.n_basis} Gaussian bases per joint",
            f"  tau     = {self.tau:.6g} s (movement duration)",
            f"  gains   : alpha_z = {self.alpha_z:.6g}, beta_z = {self.beta_z:.6g}, "
            f"alpha_x = {self.alpha_x:.6g} (phase at t = tau: {math.exp(-self.alpha_x):.3g})",
        ]
        if info:
            parts = [f"method {info.get('method', '?')}"]
            if "n_samples" in info:
                parts.append(f"{info['n_samples']} samples")
            if "rmse" in info:
                parts.append(f"reproduction RMSE {float(info['rmse']):.3g} rad")
            lines.append("  fit     : " + ", ".join(parts))
        width = max(len(n) for n in self.joint_names)
        lines.append(
            f"  {'joint':<{width}}  {'y0':>10}  {'goal':>10}  {'g - y0':>10}  scaling"
            f"     {'|w| max':>9}"
        )
        for j, name in enumerate(self.joint_names):
            sc = self.scaling[j]
            sc_txt = sc if sc == "goal-start" else f"fixed (s = {self.amplitude[j]:.4g})"
            lines.append(
                f"  {name:<{width}}  {self.y0[j]:>10.5f}  {self.goal[j]:>10.5f}  "
                f"{self.goal[j] - self.y0[j]:>10.5f}  {sc_txt:<10}  "
                f"{np.max(np.abs(self.weights[j])):>9.4g}"
            )
        return "\n".join(lines)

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
            "fit": _jsonable(self.fit_info),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> DMP:
        """Rebuild a DMP from :meth:`to_dict` output.

        Raises
        ------
        InvalidParameters
            Naming the missing or invalid field.
        """
        if not isinstance(d, Mapping):
            raise InvalidParameters(f"a DMP must be a JSON object, got {type(d).__name__}")
        if d.get("format") != FORMAT:
            raise InvalidParameters(
                f"field 'format' must be {FORMAT!r}, got {d.get('format')!r} (not a DMP file?)"
            )
        version = d.get("version")
        if not isinstance(version, int) or isinstance(version, bool):
            raise InvalidParameters(f"field 'version' must be an integer, got {version!r}")
        if version > FORMAT_VERSION:
            raise InvalidParameters(
                f"field 'version' is {version}, newer than this dmp-teach reads "
                f"({FORMAT_VERSION}); upgrade dmp-teach"
            )
        if version < 1:
            raise InvalidParameters(f"field 'version' must be >= 1, got {version}")
        if d.get("formulation") != cls.FORMULATION_ID:
            raise InvalidParameters(
                f"field 'formulation' must be {cls.FORMULATION_ID!r}, got {d.get('formulation')!r}",
                param="formulation",
            )

        def get(name: str) -> Any:
            if name not in d:
                raise InvalidParameters(f"field {name!r} is missing")
            return d[name]

        def arr(name: str, ndim: int) -> FloatArray:
            value = get(name)
            try:
                a = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise InvalidParameters(f"field {name!r} must be numbers") from exc
            if a.ndim != ndim or a.size == 0:
                raise InvalidParameters(
                    f"field {name!r} must be a {ndim}-D array of numbers, got shape {a.shape}"
                )
            if not np.all(np.isfinite(a)):
                raise InvalidParameters(f"field {name!r} contains NaN or infinity")
            return a

        def num(name: str) -> float:
            value = get(name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InvalidParameters(f"field {name!r} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise InvalidParameters(f"field {name!r} must be positive, got {value!r}")
            return float(value)

        weights = arr("weights", 2)
        n_dims, n_basis = weights.shape
        fields: dict[str, Any] = {"weights": weights}
        for name in ("goal", "y0", "amplitude"):
            a = arr(name, 1)
            if a.shape != (n_dims,):
                raise InvalidParameters(
                    f"field {name!r} must have {n_dims} values (one per weight row), "
                    f"got {a.shape[0]}"
                )
            fields[name] = a
        for name in ("centers", "widths"):
            a = arr(name, 1)
            if a.shape != (n_basis,):
                raise InvalidParameters(
                    f"field {name!r} must have {n_basis} values (one per weight column), "
                    f"got {a.shape[0]}"
                )
            fields[name] = a
        if np.any(fields["widths"] <= 0):
            raise InvalidParameters("field 'widths' must be positive")
        for name in ("tau", "alpha_z", "beta_z", "alpha_x"):
            fields[name] = num(name)
        names = get("joint_names")
        if (
            not isinstance(names, list)
            or len(names) != n_dims
            or not all(isinstance(n, str) and n for n in names)
            or len(set(names)) != n_dims
        ):
            raise InvalidParameters(
                f"field 'joint_names' must be {n_dims} unique non-empty strings, got {names!r}"
            )
        scaling = get("scaling")
        if (
            not isinstance(scaling, list)
            or len(scaling) != n_dims
            or any(s not in SCALINGS for s in scaling)
        ):
            raise InvalidParameters(
                f"field 'scaling' must be {n_dims} entries of 'goal-start' or 'fixed', "
                f"got {scaling!r}"
            )
        for j, s in enumerate(scaling):
            if s == "fixed" and not fields["amplitude"][j] > 0:
                raise InvalidParameters(
                    f"field 'amplitude' must be positive for fixed-scaling joint {names[j]}"
                )
        fit = d.get("fit", {})
        if not isinstance(fit, Mapping):
            raise InvalidParameters("field 'fit' must be an object")
        return cls(joint_names=tuple(names), scaling=tuple(scaling), fit_info=dict(fit), **fields)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


# --------------------------------------------------------------------------------------------
# online stepping
# --------------------------------------------------------------------------------------------


class DMPStepper:
    """Streams a DMP's reference one control tick at a time (e.g. 250 Hz).

    ``stepper.y`` is the current reference (``y0`` at ``t = 0``); each :meth:`step` advances one
    tick ``dt`` with the same exact discretisation as :meth:`DMP.rollout`, so that with no phase
    stopping ``[y0, step(), step(), …]`` equals ``rollout(dt).y`` to ~1e-12.

    Parameters
    ----------
    dmp : DMP
    dt : float
        Control period in seconds.
    goal, y0 : array, shape (n_dims,), optional
    tau : float, optional
        As for :meth:`DMP.rollout`.
    alpha_e : float
        Phase-stopping gain (1/rad²); 0 disables phase stopping.
    """

    def __init__(
        self,
        dmp: DMP,
        dt: float = 0.004,
        *,
        goal: ArrayLike | None = None,
        y0: ArrayLike | None = None,
        tau: float | None = None,
        alpha_e: float = 0.0,
    ) -> None:
        self.dmp = dmp
        self.goal, y0_arr, self.tau = dmp._resolve(goal, y0, tau)
        self.y0 = y0_arr
        self.dt = _positive(dt, "dt")
        if not (math.isfinite(alpha_e) and alpha_e >= 0):
            raise InvalidParameters(f"alpha_e must be >= 0, got {alpha_e!r}")
        self.alpha_e = float(alpha_e)
        self._scale = dmp._scale(self.goal, y0_arr)
        self._ab = dmp.alpha_z * dmp.beta_z
        self._phi, self._b0, self._b1 = _discretisation(self.dt / self.tau, dmp.alpha_z, dmp.beta_z)
        self.reset()

    def reset(self) -> None:
        """Back to ``t = 0``, ``y = y0``, ``x = 1``."""
        self.k = 0
        self.t = 0.0
        self.theta = 0.0  # elapsed phase time t / tau (slowed by phase stopping)
        self.slowed = False
        self.x = 1.0
        self._y = self.y0.copy()
        self._z = np.zeros(self.dmp.n_dims)
        self._u = self._input(self.x)

    def _input(self, x: float) -> FloatArray:
        phi = basis_matrix(np.array([x]), self.dmp.centers, self.dmp.widths)[0]
        return np.asarray((self.dmp.weights @ phi) * self._scale + self._ab * self.goal)

    @property
    def y(self) -> FloatArray:
        """Current reference position, shape (n_dims,)."""
        return self._y.copy()

    @property
    def yd(self) -> FloatArray:
        """Current reference velocity, shape (n_dims,)."""
        return self._z / self.tau

    @property
    def ydd(self) -> FloatArray:
        """Current reference acceleration, shape (n_dims,)."""
        az = self.dmp.alpha_z
        return np.asarray((self._u - self._ab * self._y - az * self._z) / (self.tau * self.tau))

    @property
    def done(self) -> bool:
        """Whether the phase has reached the end of the movement (``t / tau >= 1``)."""
        return self.theta >= 1.0 - 1e-12

    def step(self, y_actual: ArrayLike | None = None) -> FloatArray:
        """Advance one tick and return the new reference position, shape (n_dims,).

        Parameters
        ----------
        y_actual : array, shape (n_dims,), optional
            Measured robot position at this tick; with ``alpha_e > 0`` the phase (and the
            transformation system) slow by ``1 + alpha_e * ||y_actual - y||²``.
        """
        slow = 1.0
        if self.alpha_e > 0 and y_actual is not None:
            e = np.asarray(y_actual, dtype=float).reshape(self.dmp.n_dims) - self._y
            slow = 1.0 + self.alpha_e * float(e @ e)
        if slow == 1.0:
            phi, b0, b1 = self._phi, self._b0, self._b1
        else:
            phi, b0, b1 = _discretisation(
                self.dt / (self.tau * slow), self.dmp.alpha_z, self.dmp.beta_z
            )
            self.slowed = True
        self.k += 1
        self.t = self.k * self.dt
        if self.slowed:
            self.theta += self.dt / (self.tau * slow)
        else:
            self.theta = self.t / self.tau
        self.x = math.exp(-self.dmp.alpha_x * self.theta)
        u_next = self._input(self.x)
        y, z = self._y, self._z
        y_new = phi[0, 0] * y + phi[0, 1] * z + b0[0] * self._u + b1[0] * u_next
        z_new = phi[1, 0] * y + phi[1, 1] * z + b0[1] * self._u + b1[1] * u_next
        self._y, self._z, self._u = y_new, z_new, u_next
        return self._y.copy()
