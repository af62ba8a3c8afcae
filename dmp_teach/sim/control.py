"""The controller's reference and clock helpers: resampling to 250 Hz, the reference's last
limit check, pacing to the wall clock, and the physics' stability guard."""

from __future__ import annotations

import importlib
import math
import time as _time
from typing import Any, NoReturn

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import LimitViolation, SimulationUnstable
from dmp_teach.robot import JointLimits

FloatArray = NDArray[np.float64]

_WARNING_NAMES = {int(v): k for k, v in mujoco.mjtWarning.__members__.items() if k != "mjNWARNING"}


def _gufunc_solve1() -> Any:
    """numpy's own solver behind ``np.linalg.solve(a, b)`` for one vector ``b`` (LAPACK
    ``gesv``), or ``None`` where this numpy has no such module."""
    try:
        module = importlib.import_module("numpy.linalg._umath_linalg")
    except ImportError:
        return None
    return getattr(module, "solve1", None)


_SOLVE1 = _gufunc_solve1()


def solve(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.linalg.solve(a, b)`` for a non-singular float ``a`` (n, n) and ``b`` (n,): the same
    routine (``gesv``) and so the same values, without the wrapper's checks (type promotion,
    the error state, the singular-matrix error: a singular ``a`` gives NaN, which the
    stability guard then reports); the lead-through calls it 60 times a second."""
    if _SOLVE1 is None:
        return np.asarray(np.linalg.solve(a, b))
    return np.asarray(_SOLVE1(a, b, signature="dd->d"))


def check_stable(data: mujoco.MjData) -> None:
    """Raise :class:`~dmp_teach.errors.SimulationUnstable` on a NaN state or a MuJoCo warning."""
    if not math.isfinite(data.qpos.sum() + data.qvel.sum()):
        raise_unstable(data)
    counts = data.warning.number
    if counts.any():
        raise_unstable(data, _WARNING_NAMES.get(int(np.flatnonzero(counts)[0]), "?"))


def raise_unstable(data: mujoco.MjData, warning: str | None = None) -> NoReturn:
    """Raise :class:`~dmp_teach.errors.SimulationUnstable` (``warning``: MuJoCo's, if any),
    clearing the warning counters so that a reset robot starts clean."""
    what = f"MuJoCo warning {warning}" if warning else "the state diverged (NaN/reset)"
    data.warning.number[:] = 0
    raise SimulationUnstable(
        f"the physics simulation became unstable ({what}) at t={data.time:.3f} s; "
        "reset the robot (the last motion was probably too violent)"
    )


def resample(reference: Trajectory, rate: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reference at ``rate`` Hz: positions, velocities, accelerations, each shape (K, n).

    Linear interpolation of ``reference.y`` on ``t0 + k / rate``; the derivatives are
    ``np.gradient`` of the resampled positions (second order, one-sided at the ends).
    """
    t = reference.t - reference.t[0]
    dt = 1.0 / rate
    k = int(np.floor(t[-1] / dt + 1e-9)) + 1
    tk = np.arange(k) * dt
    y = np.empty((k, reference.n_dims))
    for j in range(reference.n_dims):
        y[:, j] = np.interp(tk, t, reference.y[:, j])
    if k >= 3:
        yd = np.asarray(np.gradient(y, dt, axis=0))
        ydd = np.asarray(np.gradient(yd, dt, axis=0))
    else:
        yd = np.zeros_like(y)
        ydd = np.zeros_like(y)
    return y, yd, ydd


def check_reference(
    q: FloatArray, qd: FloatArray, limits: JointLimits, names: tuple[str, ...], rate: float
) -> None:
    """The controller's own guard on a resampled reference: positions ``q`` and velocities
    ``qd`` (K, n) at ``rate`` Hz inside ``limits`` (velocity with 0.1 % slack).

    Raises
    ------
    LimitViolation
        Naming the joint (``names``), the time in the reference and the value.
    """
    low = q < limits.lower - 1e-9
    high = q > limits.upper + 1e-9
    if np.any(low | high):
        k, j = np.argwhere(low | high)[0]
        raise LimitViolation(
            f"reference leaves the range of {names[j]} at t={k / rate:.2f} s "
            f"({q[k, j]:.3f} rad, range [{limits.lower[j]:.3f}, {limits.upper[j]:.3f}])"
        )
    fast = np.abs(qd) > limits.velocity * 1.001
    if np.any(fast):
        k, j = np.argwhere(fast)[0]
        raise LimitViolation(
            f"reference exceeds the velocity limit of {names[j]} at "
            f"t={k / rate:.2f} s ({abs(qd[k, j]):.2f} > {limits.velocity[j]:.2f} rad/s)"
        )


class Pacer:
    """Sleeps so that simulated time advances at ``factor`` × wall clock (no-op for None)."""

    def __init__(self, factor: float | None, t_sim0: float) -> None:
        self.factor = factor
        self.t_sim0 = t_sim0
        self.t_wall0 = _time.perf_counter()

    def follow(self, factor: float | None, t_sim: float) -> None:
        """Pace at ``factor`` from simulated time ``t_sim`` on (a changed speed: the time
        already run stays as it ran; nothing is caught up or skipped)."""
        if factor != self.factor:
            self.factor = factor
            self.t_sim0 = t_sim
            self.t_wall0 = _time.perf_counter()

    def wait(self, t_sim: float) -> None:
        if self.factor is None:
            return
        due = self.t_wall0 + (t_sim - self.t_sim0) / self.factor
        delay = due - _time.perf_counter()
        if delay > 0.002:
            _time.sleep(delay)
            return
        if delay < -0.5:  # fell behind (slow machine): do not try to catch up in a burst
            self.t_wall0 += -delay
        # No pacing sleep (a fast factor, or behind): still yield, or a thread waiting for the
        # robot's lock (the operator installing a hand script, the UI reading the recording)
        # can wait many ticks while this loop re-takes the lock tick after tick.
        _time.sleep(0)
