"""Online stepping of a Cartesian DMP: one pose reference per control tick, phase stopping.

The same exact discretisation as :meth:`CartesianDMP.rollout
<dmp_teach.dmp.cartesian_model.CartesianDMP.rollout>` (the joint stepper's,
:mod:`dmp_teach.dmp.stepper`, on the six task coordinates, with the goal filter of
:mod:`dmp_teach.dmp.cartesian` in the input), so that with no phase stopping
``[start, step(), step(), …]`` equals ``rollout(dt).y`` to ~1e-12. Phase stopping slows the
phase and the transformation system by ``1 + alpha_e d²``, ``d`` the pose distance (m)
between the measured pose and the reference.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp.basis import basis_matrix
from dmp_teach.dmp.cartesian_pose import pose_distance, pose_vector
from dmp_teach.dmp.parameters import positive, validate_tau
from dmp_teach.dmp.transform import discretisation
from dmp_teach.errors import InvalidParameters

if TYPE_CHECKING:
    from dmp_teach.dmp.cartesian_model import CartesianDMP

FloatArray = NDArray[np.float64]


class CartesianStepper:
    """Streams a Cartesian DMP's pose reference one tick ``dt`` at a time (e.g. 250 Hz).

    Parameters
    ----------
    dmp : CartesianDMP
    dt : float
        Control period (s).
    goal : array, shape (7,), optional
        A new goal pose (through the goal filter).
    tau : float, optional
    start : array, shape (7,), optional
        The start pose (default the DMP's ``y0``).
    alpha_e : float
        Phase-stopping gain (1/m²); 0 disables it.
    """

    def __init__(
        self,
        dmp: CartesianDMP,
        dt: float = 0.004,
        *,
        goal: ArrayLike | None = None,
        tau: float | None = None,
        alpha_e: float = 0.0,
        start: ArrayLike | None = None,
    ) -> None:
        self.dmp = dmp
        self.dt = positive(dt, "dt")
        self.tau = dmp.tau if tau is None else validate_tau(tau)
        self.task_goal = dmp.resolve_goal(goal)
        self.task_start = dmp.resolve_start(start)
        if not (math.isfinite(alpha_e) and alpha_e >= 0):
            raise InvalidParameters(f"alpha_e must be >= 0, got {alpha_e!r}", param="alpha_e")
        self.alpha_e = float(alpha_e)
        self._ab = dmp.alpha_z * dmp.beta_z
        fitted = dmp.task_fitted_goal
        self._ab_goal = self._ab * fitted
        self._ab_change = self._ab * (self.task_goal - fitted)
        self._phi, self._b0, self._b1 = discretisation(self.dt / self.tau, dmp.alpha_z, dmp.beta_z)
        self.reset()

    def reset(self) -> None:
        """Back to ``t = 0``, the start pose, ``x = 1``."""
        self.k = 0
        self.t = 0.0
        self.theta = 0.0  # elapsed phase time t / tau (slowed by phase stopping)
        self.slowed = False
        self.x = 1.0
        self._y = np.array(self.task_start, dtype=float)
        self._z = np.zeros(6)
        self._u = self._input(0.0)

    def _input(self, theta: float) -> FloatArray:
        """``u = alpha_z beta_z g_f + f(x)`` at phase time ``theta`` (as ``dmp.drive``)."""
        x = math.exp(-self.dmp.alpha_x * theta)
        phi = basis_matrix(np.array([x]), self.dmp.centers, self.dmp.widths)[0]
        u = (self.dmp.weights @ phi) * self.dmp.amplitude + self._ab_goal
        return np.asarray(u + self._ab_change * (1.0 - math.exp(-self.dmp.alpha_g * theta)))

    @property
    def task_y(self) -> FloatArray:
        """Current reference in task coordinates ``[p, e]``, shape (6,)."""
        return self._y.copy()

    @property
    def y(self) -> FloatArray:
        """Current reference pose ``(x, y, z, qw, qx, qy, qz)``, shape (7,):
        ``[p, exp(e / 2) ⊗ q_a]`` (:func:`~dmp_teach.dmp.cartesian_pose.from_chart`, in
        scalar arithmetic: one tick's pose)."""
        px, py, pz, ex, ey, ez = (float(v) for v in self._y)
        vx, vy, vz = 0.5 * ex, 0.5 * ey, 0.5 * ez
        s = math.sqrt(vx * vx + vy * vy + vz * vz)
        k = math.sin(s) / s if s >= 1e-4 else 1.0 - s * s / 6.0
        w1, x1, y1, z1 = math.cos(s), k * vx, k * vy, k * vz
        w2, x2, y2, z2 = (float(v) for v in self.dmp.q_anchor)
        return np.array(
            [
                px,
                py,
                pz,
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ]
        )

    @property
    def done(self) -> bool:
        """Whether the phase has reached the end of the movement (``t / tau >= 1``)."""
        return self.theta >= 1.0 - 1e-12

    def step(self, y_actual: ArrayLike | None = None) -> FloatArray:
        """Advance one tick; the new reference pose, shape (7,).

        Parameters
        ----------
        y_actual : array, shape (7,), optional
            The measured pose; with ``alpha_e > 0`` the phase and the transformation system
            slow by ``1 + alpha_e d²`` (``d``: pose distance to the reference, m).
        """
        slow = 1.0
        if self.alpha_e > 0 and y_actual is not None:
            measured = pose_vector(y_actual, "y_actual")
            d = pose_distance(measured[None, :], self.y, self.dmp.rotation_weight)[0]
            slow = 1.0 + self.alpha_e * float(d * d)
        if slow == 1.0:
            phi, b0, b1 = self._phi, self._b0, self._b1
        else:
            phi, b0, b1 = discretisation(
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
        u_next = self._input(self.theta)
        y, z = self._y, self._z
        y_new = phi[0, 0] * y + phi[0, 1] * z + b0[0] * self._u + b1[0] * u_next
        z_new = phi[1, 0] * y + phi[1, 1] * z + b0[1] * self._u + b1[1] * u_next
        self._y, self._z, self._u = y_new, z_new, u_next
        return self.y
