"""The Cartesian DMP's primitive: rollout, goal and tau changes, its document and texts.

The formulation (equations, symbols, the choice of Koutras and Doulgeri's log chart and the
goal filter) is documented in :mod:`dmp_teach.dmp.cartesian`; the fit is
:func:`dmp_teach.dmp.cartesian.fit_cartesian`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp._blas import one_blas_thread
from dmp_teach.dmp.basis import basis_matrix
from dmp_teach.dmp.cartesian_document import from_document, validated_fields
from dmp_teach.dmp.cartesian_pose import (
    CARTESIAN_FORMULATION,
    DEFAULT_ROTATION_WEIGHT,
    POSE_NAMES,
    aligned,
    pose_distance,
    pose_vector,
    to_chart,
)
from dmp_teach.dmp.cartesian_stepper import CartesianStepper
from dmp_teach.dmp.facts import DmpFacts, FitFacts, JointFacts
from dmp_teach.dmp.model import rollout_samples
from dmp_teach.dmp.parameters import (
    DEFAULT_ALPHA_X,
    DEFAULT_ALPHA_Z,
    FORMAT,
    FORMAT_VERSION,
    jsonable,
    positive,
    validate_tau,
)
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.dmp.transform import discretisation, linear_recurrence

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CartesianDMP:
    """A Cartesian DMP (formulation in the module docstring). Immutable.

    Parameters
    ----------
    tau : float
        Time constant = duration of the movement, s.
    goal, y0 : array, shape (7,)
        Goal and start poses ``(x, y, z, qw, qx, qy, qz)`` (m; unit quaternion).
    q_anchor : array, shape (4,)
        ``q_a``, the orientation the chart's logarithm is taken at.
    weights : array, shape (6, n_basis)
        Rows ``x, y, z, ex, ey, ez``.
    centers, widths : array, shape (n_basis,)
    alpha_z, beta_z, alpha_x, alpha_g : float
        Gains (``alpha_g``: the goal filter's).
    amplitude : array, shape (6,)
        The fixed scale ``A`` of each task coordinate.
    rotation_weight : float
        ``rho`` of the pose distance (m/rad), for phase stopping.
    fit_info : dict
        How it was fitted; informative only.
    fitted_goal : array, shape (7,), optional
        The goal pose the forcing term was fitted with, where the goal filter starts (default
        ``goal``; :meth:`with_goal` keeps it, so that ``with_goal(g).rollout()`` equals
        ``rollout(goal=g)``).
    """

    tau: float
    goal: FloatArray
    y0: FloatArray
    q_anchor: FloatArray
    weights: FloatArray
    centers: FloatArray
    widths: FloatArray
    amplitude: FloatArray
    alpha_z: float = DEFAULT_ALPHA_Z
    beta_z: float = DEFAULT_ALPHA_Z / 4.0
    alpha_x: float = DEFAULT_ALPHA_X
    alpha_g: float = DEFAULT_ALPHA_Z / 2.0
    rotation_weight: float = DEFAULT_ROTATION_WEIGHT
    fit_info: Mapping[str, Any] = field(default_factory=dict)
    fitted_goal: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.fitted_goal is None:
            object.__setattr__(self, "fitted_goal", self.goal)

        for name, value in validated_fields(self).items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "fit_info", dict(self.fit_info))
        object.__setattr__(self, "_task_goal", self.task_coordinates(self.goal))
        fitted = self.goal if self.fitted_goal is None else self.fitted_goal
        object.__setattr__(self, "_task_fitted", self.task_coordinates(fitted))
        object.__setattr__(self, "_task_y0", self.task_coordinates(self.y0))

    # ---------------------------------------------------------------- what it is

    formulation = CARTESIAN_FORMULATION

    @property
    def n_dims(self) -> int:
        """Columns of a rollout: 7 (the pose)."""
        return 7

    @property
    def n_basis(self) -> int:
        """Gaussian bases per task coordinate."""
        return int(self.weights.shape[1])

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The pose's column names, :data:`~dmp_teach.dmp.cartesian_pose.POSE_NAMES`."""
        return POSE_NAMES

    @property
    def task_goal(self) -> FloatArray:
        """``g = [p_g, 2 log(q_g ⊗ q̄_a)]``, shape (6,)."""
        return np.array(self._task_goal)  # type: ignore[attr-defined]

    @property
    def task_fitted_goal(self) -> FloatArray:
        """The fitted goal's task coordinates (where the goal filter starts), shape (6,)."""
        return np.array(self._task_fitted)  # type: ignore[attr-defined]

    def task_coordinates(self, poses: ArrayLike) -> FloatArray:
        """The chart ``[p, 2 log(q ⊗ q̄_a)]`` of poses ``(7,)`` or ``(N, 7)`` -> ``(6,)`` /
        ``(N, 6)`` (the quaternions' signs as given)."""
        arr = np.asarray(poses, dtype=float)
        coords = to_chart(np.atleast_2d(arr), self.q_anchor)
        return coords[0] if arr.ndim == 1 else coords

    def poses(
        self, coords: FloatArray, coords_d: FloatArray, coords_dd: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Poses and their first and second time derivatives ``(N, 7)`` of task coordinates
        and theirs ``(N, 6)`` (:func:`~dmp_teach.dmp.quaternion.exp_derivatives`)."""
        e, ed, edd = (0.5 * a[:, 3:] for a in (coords, coords_d, coords_dd))
        q, qd, qdd = quat.exp_derivatives(e, ed, edd)
        anchor = self.q_anchor
        return (
            np.concatenate([coords[:, :3], quat.multiply(q, anchor)], axis=1),
            np.concatenate([coords_d[:, :3], quat.multiply(qd, anchor)], axis=1),
            np.concatenate([coords_dd[:, :3], quat.multiply(qdd, anchor)], axis=1),
        )

    # ---------------------------------------------------------------- rollout

    def forcing(self, x: ArrayLike) -> FloatArray:
        """``f(x)`` at phases ``x`` (N,): shape (N, 6)."""
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        return np.asarray(
            (basis_matrix(xa, self.centers, self.widths) @ self.weights.T) * self.amplitude
        )

    def resolve_goal(self, goal: ArrayLike | None) -> FloatArray:
        """The task goal of a new goal pose (7,) (its quaternion on the hemisphere nearest
        the DMP's goal), or the DMP's own; shape (6,)."""
        if goal is None:
            return self.task_goal
        pose = pose_vector(goal, "goal")
        pose[3:] = aligned(pose[3:], self.goal[3:])
        return self.task_coordinates(pose)

    def resolve_start(self, start: ArrayLike | None, name: str = "start") -> FloatArray:
        """The task coordinates of a start pose (7,) (its quaternion on the hemisphere nearest
        ``y0``'s), or of ``y0``; shape (6,)."""
        if start is None:
            return np.array(self._task_y0)  # type: ignore[attr-defined]
        pose = pose_vector(start, name)
        pose[3:] = aligned(pose[3:], self.y0[3:])
        return self.task_coordinates(pose)

    def drive(self, theta: FloatArray, goal: FloatArray) -> FloatArray:
        """The input ``u = alpha_z beta_z g_f + f(x)`` at phase times ``theta = t / tau``
        (N,) for the task goal ``goal`` (6,): shape (N, 6); the goal filter ``g_f`` runs from
        the fitted goal to ``goal``."""
        x = np.exp(-self.alpha_x * theta)
        u = self.forcing(x)
        g0 = self.task_fitted_goal
        ab = self.alpha_z * self.beta_z
        u += ab * g0
        change = goal - g0
        if np.any(change != 0.0):
            u += ab * np.multiply.outer(1.0 - np.exp(-self.alpha_g * theta), change)
        return u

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
        """The whole pose trajectory the DMP generates.

        Parameters
        ----------
        dt : float
            Sample period in seconds (default 0.004 = 250 Hz).
        goal : array, shape (7,), optional
            A new goal pose (through the goal filter, module docstring).
        y0, start : array, shape (7,), optional
            Where the motion starts (the same for this formulation; ``start`` wins).
        tau : float, optional
            A new duration (s): the same path in ``tau`` seconds.
        duration : float, optional
            Length of the rollout (s), default ``tau``.

        Returns
        -------
        Trajectory
            kind ``"rollout"``, columns ``x, y, z, qw, qx, qy, qz``; ``y``, ``yd``, ``ydd``
            of shape ``(n, 7)`` (the quaternion's own derivatives), ``t = k dt``,
            ``n = floor(duration / dt + 1e-9) + 1``.
        """
        ta = self.tau if tau is None else validate_tau(tau)
        dt = positive(dt, "dt")
        g = self.resolve_goal(goal)
        s0 = self.resolve_start(
            start if start is not None else y0, "start" if start is not None else "y0"
        )
        n = rollout_samples(ta if duration is None else duration, dt, 6)
        theta = np.arange(n, dtype=float) * (dt / ta)
        u = self.drive(theta, g)
        _, b0, b1 = discretisation(dt / ta, self.alpha_z, self.beta_z)
        q = np.empty((n, 2, 6))
        q[0, 0] = s0
        q[0, 1] = 0.0
        if n > 1:
            q[1:, 0] = b0[0] * u[:-1] + b1[0] * u[1:]
            q[1:, 1] = b0[1] * u[:-1] + b1[1] * u[1:]
        s = linear_recurrence(dt / ta, self.alpha_z, self.beta_z, q)
        y, z = s[:, 0], s[:, 1]
        yd = z / ta
        ydd = (u - self.alpha_z * self.beta_z * y - self.alpha_z * z) / (ta * ta)
        pose, pose_d, pose_dd = self.poses(y, yd, ydd)
        t = np.arange(n, dtype=float) * dt
        return Trajectory(t, pose, POSE_NAMES, "rollout", pose_d, pose_dd)

    def stepper(
        self,
        dt: float = 0.004,
        goal: ArrayLike | None = None,
        y0: ArrayLike | None = None,
        tau: float | None = None,
        *,
        alpha_e: float = 0.0,
        start: ArrayLike | None = None,
    ) -> CartesianStepper:
        """An online stepper (:class:`~dmp_teach.dmp.cartesian_stepper.CartesianStepper`)."""
        return CartesianStepper(
            self, dt, goal=goal, tau=tau, alpha_e=alpha_e, start=start if start is not None else y0
        )

    def reproduction_error(self, traj: Trajectory) -> tuple[float, float]:
        """``(position RMSE in m, RMS geodesic angle in rad)`` of the rollout against the pose
        recording ``traj`` (N, 7), sampled at its median period and interpolated (in the
        chart) to its timestamps."""
        h = traj.sample_period
        ro = self.rollout(dt=h, duration=traj.duration)
        tt = traj.t - traj.t[0]
        coords = self.task_coordinates(ro.y)
        if ro.n_samples != tt.shape[0] or not np.allclose(ro.t, tt, rtol=0, atol=1e-9 * h):
            coords = np.column_stack([np.interp(tt, ro.t, coords[:, j]) for j in range(6)])
        from dmp_teach.dmp.cartesian_pose import from_chart

        poses = from_chart(coords, self.q_anchor)
        dp = poses[:, :3] - traj.y[:, :3]
        theta = quat.angle(poses[:, 3:], traj.y[:, 3:])
        return float(np.sqrt(np.mean(np.sum(dp * dp, axis=1)))), float(
            np.sqrt(np.mean(theta * theta))
        )

    # ---------------------------------------------------------------- modification

    def with_goal(self, goal: ArrayLike) -> CartesianDMP:
        """The same DMP with a new goal pose (7,) (quaternion normalised, on the hemisphere
        nearest the old goal)."""
        pose = pose_vector(goal, "goal")
        pose[3:] = aligned(pose[3:], self.goal[3:])
        return replace(self, goal=pose)

    def with_tau(self, tau: float) -> CartesianDMP:
        """The same DMP with a new duration ``tau`` (s)."""
        return replace(self, tau=validate_tau(tau))

    def with_y0(self, y0: ArrayLike) -> CartesianDMP:
        """The same DMP with a new start pose (7,)."""
        pose = pose_vector(y0, "y0")
        pose[3:] = aligned(pose[3:], self.y0[3:])
        return replace(self, y0=pose)

    # ---------------------------------------------------------------- text and files

    def facts(self, *, measure: bool = True) -> DmpFacts:
        """What this DMP is: one :class:`JointFacts` per pose column (weights only on the
        position rows; the orientation's are on ``ex, ey, ez``, not on quaternion columns).
        ``measure=False`` leaves a reproduction error not computed yet out."""
        raw = self.fit_info
        # dict.items on the mapping itself: the lazy fit info's own reads would run the rollout
        info = dict(raw) if measure or not isinstance(raw, dict) else dict(dict.items(raw))
        fit = None
        if info:
            rmse = info.get("rmse")
            fit = FitFacts(
                method=str(info.get("method", "?")),
                n_samples=None if info.get("n_samples") is None else int(info["n_samples"]),
                rmse=None if rmse is None else float(rmse),
            )
        joints = tuple(
            JointFacts(
                name=name,
                y0=float(self.y0[j]),
                goal=float(self.goal[j]),
                scaling="fixed" if j < 3 else "",
                amplitude=float(self.amplitude[j]) if j < 3 else None,
                max_weight=float(np.max(np.abs(self.weights[j]))) if j < 3 else None,
            )
            for j, name in enumerate(POSE_NAMES)
        )
        return DmpFacts(
            formulation=self.formulation,
            tau=float(self.tau),
            n_basis=self.n_basis,
            joints=joints,
            alpha_z=float(self.alpha_z),
            beta_z=float(self.beta_z),
            alpha_x=float(self.alpha_x),
            fit=fit,
        )

    def summary(self) -> str:
        """Human-readable parameters: start and goal poses, the motion, gains, the fit."""
        p0, pg = self.y0[:3], self.goal[:3]
        turn = float(np.degrees(quat.angle(self.y0[3:], self.goal[3:])))
        lines = [
            f"Cartesian DMP ({self.formulation}): position + unit quaternion, "
            f"{self.n_basis} Gaussian bases per task coordinate (x, y, z, ex, ey, ez)",
            f"  tau     = {self.tau:.6g} s (movement duration)",
            f"  gains   : alpha_z = {self.alpha_z:.6g}, beta_z = {self.beta_z:.6g}, "
            f"alpha_x = {self.alpha_x:.6g}, goal filter alpha_g = {self.alpha_g:.6g}",
        ]
        info = self.fit_info
        if info:
            parts = [f"method {info.get('method', '?')}"]
            if info.get("n_samples") is not None:
                parts.append(f"{info['n_samples']} samples")
            if info.get("rmse") is not None:
                parts.append(f"reproduction RMSE {1e3 * float(info['rmse']):.3g} mm")
            if info.get("rotation_rmse") is not None:
                parts.append(f"{math.degrees(float(info['rotation_rmse'])):.3g} deg")
            lines.append("  fit     : " + ", ".join(parts))
        for what, pose in (("start", self.y0), ("goal", self.goal)):
            lines.append(
                f"  {what:<7} : p = ({', '.join(f'{v:.5f}' for v in pose[:3])}) m, "
                f"q = ({', '.join(f'{v:.5f}' for v in pose[3:])})"
            )
        lines.append(
            f"  motion  : {1e3 * float(np.linalg.norm(pg - p0)):.4g} mm, turning "
            f"{turn:.4g} deg (start to goal)"
        )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The document (``docs/formats.md``): floats as Python floats, so a reload rolls
        out bit-identically."""
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "formulation": CARTESIAN_FORMULATION,
            "tau": float(self.tau),
            "goal": self.goal.tolist(),
            "y0": self.y0.tolist(),
            "q_anchor": self.q_anchor.tolist(),
            "alpha_z": float(self.alpha_z),
            "beta_z": float(self.beta_z),
            "alpha_x": float(self.alpha_x),
            "alpha_g": float(self.alpha_g),
            "centers": self.centers.tolist(),
            "widths": self.widths.tolist(),
            "weights": self.weights.tolist(),
            "amplitude": self.amplitude.tolist(),
            "fitted_goal": np.asarray(self.fitted_goal).tolist(),
            "rotation_weight": float(self.rotation_weight),
            "fit": jsonable(self.fit_info),
        }

    @classmethod
    def from_dict(cls, document: Mapping[str, Any]) -> CartesianDMP:
        """The DMP of a document (:func:`~dmp_teach.dmp.cartesian_document.cartesian_problems`
        lists every problem; raises :class:`InvalidParameters` naming them)."""
        return from_document(cls, document)

    def distance(self, points: FloatArray, point: FloatArray) -> FloatArray:
        """:func:`~dmp_teach.dmp.cartesian_pose.pose_distance` with this DMP's ``rho``."""
        return pose_distance(points, point, self.rotation_weight)


__all__ = ["CARTESIAN_FORMULATION", "CartesianDMP"]
