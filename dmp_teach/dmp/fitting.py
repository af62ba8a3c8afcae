"""Fitting a DMP's weights to a demonstration (the procedure of :mod:`dmp_teach.dmp.model`).

:func:`fit_fields` smooths and differentiates the demonstration, chooses each joint's
forcing-term scaling, builds the target forcing term (with the rest samples after ``tau``) and
solves for the weights by global least squares or the paper's LWR. It returns the keyword
arguments of the :class:`~dmp_teach.dmp.DMP` constructor, which validates them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.basis import basis_centers_widths, gaussians, least_squares
from dmp_teach.dmp.columns import column_range
from dmp_teach.dmp.parameters import (
    DEFAULT_ALPHA_X,
    DEFAULT_ALPHA_Z,
    DEFAULT_BASES_PER_SECOND,
    DEFAULT_N_BASIS,
    DEFAULT_OVERLAP,
    DEFAULT_SCALE_THRESHOLD,
    DEFAULT_SCALING_SCHEME,
    MAX_ABS_POSITION,
    MAX_N_BASIS,
    SCALING_SCHEMES,
    TAU_RANGE,
    Scaling,
    ScalingScheme,
    validate_gain,
    validate_n_basis,
)
from dmp_teach.dmp.smoothing import DEFAULT_WINDOW, smooth_derivatives
from dmp_teach.dmp.trajectory import RECORDING_LIMITS, Trajectory, grid_samples
from dmp_teach.errors import InvalidParameters, InvalidTrajectory

FloatArray = NDArray[np.float64]
Method = Literal["lstsq", "lwr"]

TAIL = 0.5
"""The fit also asks for ``f = 0`` over ``(tau, (1 + TAIL) tau]`` (rest at the goal)."""
TAIL_FRACTION = 0.1
"""Number of those rest samples relative to the demonstration's samples."""
MIN_SAMPLES = 5
"""Fewest samples a demonstration may have."""


@dataclass(frozen=True)
class FitOptions:
    """The validated options of a fit (meanings: :meth:`dmp_teach.dmp.DMP.fit`)."""

    n_basis: int | None = None
    method: Method = "lstsq"
    alpha_z: float = DEFAULT_ALPHA_Z
    beta_z: float | None = None
    alpha_x: float = DEFAULT_ALPHA_X
    overlap: float = DEFAULT_OVERLAP
    smoothing_window: float = DEFAULT_WINDOW
    scale_threshold: float = DEFAULT_SCALE_THRESHOLD
    regularization: float = 0.0
    scaling: ScalingScheme = DEFAULT_SCALING_SCHEME

    def checked(self) -> FitOptions:
        """The same options with every value checked (``beta_z`` defaulted to ``alpha_z/4``)."""
        if self.method not in ("lstsq", "lwr"):
            raise InvalidParameters(
                f"method must be 'lstsq' or 'lwr', got {self.method!r}", param="method"
            )
        for name in ("overlap", "smoothing_window", "scale_threshold", "regularization"):
            value = getattr(self, name)
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not (ok and math.isfinite(value) and value >= 0) or (
                name == "overlap" and not value > 0
            ):
                raise InvalidParameters(
                    f"{name} must be a finite number >= 0"
                    + (" (and > 0)" if name == "overlap" else "")
                    + f", got {value!r}",
                    param=name,
                )
        if self.scaling not in SCALING_SCHEMES:
            raise InvalidParameters(
                f"scaling must be 'hoffmann2009' or 'paper', got {self.scaling!r}",
                param="scaling",
            )
        alpha_z = validate_gain("alpha_z", self.alpha_z)
        return FitOptions(
            n_basis=None if self.n_basis is None else validate_n_basis(self.n_basis),
            method=self.method,
            alpha_z=alpha_z,
            beta_z=alpha_z / 4.0 if self.beta_z is None else validate_gain("beta_z", self.beta_z),
            alpha_x=validate_gain("alpha_x", self.alpha_x),
            overlap=float(self.overlap),
            smoothing_window=float(self.smoothing_window),
            scale_threshold=float(self.scale_threshold),
            regularization=float(self.regularization),
            scaling=self.scaling,
        )


def choose_scaling(
    y0: FloatArray,
    goal: FloatArray,
    amplitude: FloatArray,
    threshold: float,
    scheme: ScalingScheme = DEFAULT_SCALING_SCHEME,
) -> tuple[tuple[Scaling, ...], FloatArray, FloatArray]:
    """Per joint: ``"hoffmann2009"`` (``s = A``) for every joint, or with ``scheme="paper"``
    the paper's ``s = g - y0`` and the fixed ``s = A`` when ``|g - y0| < threshold A``.

    Returns ``(scaling, s, amplitude)``, ``s`` and ``amplitude`` of shape (n_dims,)
    (``amplitude`` 1 for a joint that does not move at all).
    """
    amplitude = amplitude.copy()
    amplitude[~(amplitude > 1e-12)] = 1.0
    if scheme == "hoffmann2009":
        return ("hoffmann2009",) * y0.shape[0], amplitude.copy(), amplitude
    scaling: list[Scaling] = []
    scale = np.empty(y0.shape[0])
    for j in range(y0.shape[0]):
        span = goal[j] - y0[j]
        if abs(span) >= threshold * amplitude[j] and span != 0.0:
            scaling.append("goal-start")
            scale[j] = span
        else:
            scaling.append("fixed")
            scale[j] = amplitude[j]
    return tuple(scaling), scale, amplitude


def target_forcing(
    t: FloatArray,
    y: FloatArray,
    yd: FloatArray,
    ydd: FloatArray,
    opts: FitOptions,
    hoffmann: NDArray[np.bool_] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Phases and target forcing term, with the rest samples after ``tau`` appended.

    ``f_target = tau² ydd - alpha_z (beta_z (g - y) - tau yd)`` at the demonstration's samples
    (shape (N, n_dims)), then the rest at the goal (``f = 0``) at ``TAIL_FRACTION * N`` phases
    over ``(tau, (1 + TAIL) tau]``; plus ``alpha_z beta_z (g - y0) x`` everywhere for the
    ``hoffmann`` joints (their transformation system subtracts that term). Returns ``x``
    (N + n_tail,) and ``f`` (N + n_tail, n_dims).
    """
    assert opts.beta_z is not None
    tau = float(t[-1] - t[0])
    goal = y[-1]
    f_target = tau * tau * ydd - opts.alpha_z * (opts.beta_z * (goal - y) - tau * yd)
    x = np.exp(-opts.alpha_x * (t - t[0]) / tau)
    # rest after the end: the demonstration continued at rest at its goal for t in
    # (tau, (1 + TAIL) tau], so that the bases near the end are not extrapolated with large
    # weights once the phase decays past the data (f = 0 there, plus the Hoffmann term below)
    n_tail = max(int(TAIL_FRACTION * x.shape[0]), 2)
    x_tail = np.exp(-opts.alpha_x * (1.0 + TAIL * np.arange(1, n_tail + 1) / n_tail))
    x_all = np.concatenate([x, x_tail])
    f_all = np.vstack([f_target, np.zeros((n_tail, y.shape[1]))])
    if hoffmann is not None and np.any(hoffmann):
        offset = opts.alpha_z * opts.beta_z * (goal - y[0]) * hoffmann
        f_all += np.multiply.outer(x_all, offset)
    return x_all, f_all


def solve_weights(
    x: FloatArray,
    f_target: FloatArray,
    scale: FloatArray,
    centers: FloatArray,
    widths: FloatArray,
    opts: FitOptions,
) -> FloatArray:
    """Weights (n_dims, n_basis) fitting ``f_target`` (N, n_dims) at phases ``x`` (N,).

    ``"lstsq"``: ``min_w ||Phi w - f_target / s||²`` (+ ridge); ``"lwr"``: the paper's
    ``w_i = s^T Gamma_i f / s^T Gamma_i s`` with ``s_k = x_k (g - y0)``.
    """
    if opts.method == "lstsq":
        weights = least_squares(x, centers, widths, f_target / scale, opts.regularization)
        return np.asarray(weights).T
    psi = gaussians(x, centers, widths)  # (N, B)
    num = (x[:, None] * f_target).T @ psi  # (D, B)
    den = (x * x) @ psi  # (B,)
    den = np.where(den > 0, den, np.finfo(float).tiny)
    return np.asarray(num / den[None, :] / scale[:, None])


def default_n_basis(traj: Trajectory) -> int:
    """Bases per joint of a fit without ``n_basis``: :data:`DEFAULT_BASES_PER_SECOND` per
    second of ``traj``, at least :data:`DEFAULT_N_BASIS`, and no more than keeps the design
    matrix (``1.5 x`` grid samples ``x n_basis``) within
    ``RECORDING_LIMITS.max_design_entries`` (250 Hz recordings: 5 s 50, 10 s 100, 14 s 140,
    60 s 533, 300 s 106).
    """
    n = math.ceil(DEFAULT_BASES_PER_SECOND * traj.duration - 1e-9)
    cap = int(RECORDING_LIMITS.max_design_entries // (1.5 * max(grid_samples(traj), 1)))
    return max(DEFAULT_N_BASIS, min(n, cap, MAX_N_BASIS))


def fit_fields(traj: Trajectory, opts: FitOptions) -> dict[str, Any]:
    """The DMP constructor's keyword arguments fitted to ``traj`` (shape (N, n_dims)).

    Raises
    ------
    InvalidTrajectory
        Fewer than :data:`MIN_SAMPLES` samples, or a duration outside the accepted ``tau``.
    InvalidParameters
        Bad options (``param`` names the option).
    """
    if traj.n_samples < MIN_SAMPLES:
        raise InvalidTrajectory(
            f"a demonstration needs at least {MIN_SAMPLES} samples, got {traj.n_samples}"
        )
    opts = opts.checked()
    lo, hi = TAU_RANGE
    if not lo <= traj.duration <= hi:
        raise InvalidTrajectory(
            f"the demonstration lasts {traj.duration:.3g} s; a DMP's duration (tau) must be "
            f"{lo:g} … {hi:g} s: check that the timestamps are in seconds"
        )
    peak = float(np.max(np.abs(traj.y)))
    if peak > MAX_ABS_POSITION:
        raise InvalidTrajectory(
            f"positions up to {peak:.3g} are beyond ±{MAX_ABS_POSITION:g}: positions must be "
            "joint angles in rad (or lengths in a unit that keeps them below that)"
        )
    n_basis = default_n_basis(traj) if opts.n_basis is None else opts.n_basis
    centers, widths = basis_centers_widths(n_basis, opts.alpha_x, opts.overlap)
    t_u, y_s, yd, ydd = smooth_derivatives(traj.t, traj.y, opts.smoothing_window)
    y0 = y_s[0].copy()
    goal = y_s[-1].copy()
    low, high = column_range(y_s)
    scaling, scale, amplitude = choose_scaling(
        y0, goal, high - low, opts.scale_threshold, opts.scaling
    )
    hoffmann = np.array([m == "hoffmann2009" for m in scaling])
    x, f_target = target_forcing(t_u, y_s, yd, ydd, opts, hoffmann)
    weights = solve_weights(x, f_target, scale, centers, widths, opts)
    return {
        "tau": float(t_u[-1] - t_u[0]),
        "goal": goal,
        "y0": y0,
        "weights": weights,
        "centers": centers,
        "widths": widths,
        "alpha_z": opts.alpha_z,
        "beta_z": opts.beta_z,
        "alpha_x": opts.alpha_x,
        "joint_names": traj.joint_names,
        "scaling": scaling,
        "amplitude": amplitude,
        "fit_info": {
            "method": opts.method,
            "n_samples": traj.n_samples,
            "overlap": opts.overlap,
            "smoothing_window": opts.smoothing_window,
            "scale_threshold": opts.scale_threshold,
            "regularization": opts.regularization,
            "scaling": opts.scaling,
        },
        "y_range": column_range(traj.y),
    }
