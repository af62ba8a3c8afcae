"""Online stepping of a DMP: one reference per control tick, with optional phase stopping."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp.basis import basis_matrix
from dmp_teach.dmp.parameters import positive, validate_vector
from dmp_teach.dmp.transform import discretisation
from dmp_teach.errors import InvalidParameters

if TYPE_CHECKING:
    from dmp_teach.dmp.model import DMP

FloatArray = NDArray[np.float64]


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
    start : array, shape (n_dims,), optional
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
        start: ArrayLike | None = None,
    ) -> None:
        self.dmp = dmp
        self.goal, y0_arr, self.tau = dmp._resolve(goal, y0, tau)
        self.y0 = y0_arr
        self.start = y0_arr if start is None else validate_vector(start, dmp.n_dims, "start")
        self.dt = positive(dt, "dt")
        if not (math.isfinite(alpha_e) and alpha_e >= 0):
            raise InvalidParameters(f"alpha_e must be >= 0, got {alpha_e!r}", param="alpha_e")
        self.alpha_e = float(alpha_e)
        self._scale = dmp._scale(self.goal, y0_arr)
        self._offset = dmp._offset(self.goal, y0_arr)
        self._ab = dmp.alpha_z * dmp.beta_z
        self._phi, self._b0, self._b1 = discretisation(self.dt / self.tau, dmp.alpha_z, dmp.beta_z)
        self.reset()

    def reset(self) -> None:
        """Back to ``t = 0``, ``y = start`` (default ``y0``), ``x = 1``."""
        self.k = 0
        self.t = 0.0
        self.theta = 0.0  # elapsed phase time t / tau (slowed by phase stopping)
        self.slowed = False
        self.x = 1.0
        self._y = np.array(self.start, dtype=float)
        self._z = np.zeros(self.dmp.n_dims)
        self._u = self._input(self.x)

    def _input(self, x: float) -> FloatArray:
        phi = basis_matrix(np.array([x]), self.dmp.centers, self.dmp.widths)[0]
        u = (self.dmp.weights @ phi) * self._scale + self._ab * self.goal
        if self._offset is not None:
            u -= x * self._offset
        return np.asarray(u)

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
        u_next = self._input(self.x)
        y, z = self._y, self._z
        y_new = phi[0, 0] * y + phi[0, 1] * z + b0[0] * self._u + b1[0] * u_next
        z_new = phi[1, 0] * y + phi[1, 1] * z + b0[1] * self._u + b1[1] * u_next
        self._y, self._z, self._u = y_new, z_new, u_next
        return self._y.copy()
