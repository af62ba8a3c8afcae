"""Forward and inverse kinematics of the simulated arm (MuJoCo, on a scratch ``MjData``).

Inverse kinematics is damped least squares on the 6-D pose error of the ``tcp`` site,

.. math::

    \\Delta q = J^T (J J^T + \\mu^2 I)^{-1} e + (I - J^+ J)\\, k_n (q_n - q),

with ``e = [p* - p, \\omega]`` (``\\omega`` the rotation vector of ``R* R^T``), ``J`` the 6×7
site Jacobian (``mj_jacSite``), ``mu`` the damping and a null-space pull towards a nominal
posture ``q_n`` (the arm is redundant: 7 joints for a 6-D pose). Used only for start
configurations and tests; the operator plans in Cartesian space and the compliant arm follows.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import RobotError
from dmp_teach.sim.hand import DOWN_QUAT

FloatArray = NDArray[np.float64]

__all__ = ["DOWN_QUAT", "Kinematics", "quat_to_mat", "rotation_error"]


def quat_to_mat(quat: FloatArray) -> FloatArray:
    """Rotation matrix, shape (3, 3), of a unit quaternion ``(w, x, y, z)``."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def rotation_error(target: FloatArray, current: FloatArray) -> FloatArray:
    """Rotation vector, shape (3,), of ``target @ current.T`` (both shape (3, 3))."""
    r = target @ current.T
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, r.ravel())
    vel = np.zeros(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


class Kinematics:
    """FK/IK of one compiled model on its own scratch data (not thread-safe; one per thread).

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled scene (arm joints are the first ``n_joints`` qpos entries).
    n_joints : int
        Number of arm joints (7).
    """

    def __init__(self, model: mujoco.MjModel, n_joints: int = 7) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.n = n_joints
        self.tcp = model.site("tcp").id
        self.tip = model.site("peg_tip").id
        self.lower = model.jnt_range[:n_joints, 0].copy()
        self.upper = model.jnt_range[:n_joints, 1].copy()

    def _set(self, q: FloatArray) -> None:
        self.data.qpos[: self.n] = q
        mujoco.mj_kinematics(self.model, self.data)

    def site_pose(self, q: FloatArray, site: str = "tcp") -> tuple[FloatArray, FloatArray]:
        """World position (3,) and rotation matrix (3, 3) of ``site`` at joints ``q`` (7,)."""
        self._set(np.asarray(q, dtype=float))
        sid = self.model.site(site).id
        return self.data.site_xpos[sid].copy(), self.data.site_xmat[sid].reshape(3, 3).copy()

    def positions(self, q: FloatArray, site: str = "tcp") -> FloatArray:
        """World positions, shape (N, 3), of ``site`` along joint samples ``q`` (N, 7)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        sid = self.model.site(site).id
        out = np.empty((q.shape[0], 3))
        model, data, n = self.model, self.data, self.n
        qpos, xpos = data.qpos, data.site_xpos  # _set per sample, the arrays looked up once
        for k in range(q.shape[0]):
            qpos[:n] = q[k]
            mujoco.mj_kinematics(model, data)
            out[k] = xpos[sid]
        return out

    def ik(
        self,
        pos: FloatArray,
        quat: FloatArray = DOWN_QUAT,
        q_init: FloatArray | None = None,
        q_nominal: FloatArray | None = None,
        *,
        site: str = "tcp",
        tol: float = 1e-5,
        max_iter: int = 300,
    ) -> FloatArray:
        """Joint positions (7,) putting ``site`` at ``pos`` (3,) with orientation ``quat`` (4,).

        Raises
        ------
        RobotError
            If the pose is not reached within ``tol`` (m / rad) inside the joint limits.
        """
        sid = self.model.site(site).id
        target_r = quat_to_mat(np.asarray(quat, dtype=float))
        q = np.array(q_init if q_init is not None else self.model.qpos0[: self.n], dtype=float)
        q_n = q.copy() if q_nominal is None else np.asarray(q_nominal, dtype=float)
        q, e = self._solve(sid, np.asarray(pos, dtype=float), target_r, q, q_n, tol, max_iter)
        err_norm = float(np.linalg.norm(e))
        if err_norm >= tol:
            raise RobotError(
                f"inverse kinematics did not reach the pose at {np.round(pos, 4).tolist()} "
                f"(remaining error {err_norm:.2g}); choose a pose inside the arm's workspace"
            )
        return q

    def _solve(
        self,
        sid: int,
        pos: FloatArray,
        target_r: FloatArray,
        q: FloatArray,
        q_n: FloatArray,
        tol: float,
        max_iter: int,
        null_gain: float = 0.5,
        fine_damping: float = 1e-8,
    ) -> tuple[FloatArray, FloatArray]:
        """The damped least-squares iteration of the module docstring from ``q`` (7,), with the
        null-space pull ``k_n = null_gain`` towards ``q_n`` (7,) and ``mu^2 = 1e-4`` while
        ``|e| > 1e-3``, ``fine_damping`` after (near zero: a Newton step, and an exact
        projector onto the null space); returns the joints (7,) and
        the 6-D error ``e`` (3 m, 3 rad) of the last step's start (at the returned joints when
        it converged). Stops when ``|e|`` and the null-space step are
        both below ``tol``, or after ``max_iter`` steps; joints clipped to their limits."""
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        e = np.full(6, np.inf)
        for _ in range(max_iter):
            e = self._error(sid, pos, target_r, q)
            err_norm = float(np.linalg.norm(e))
            mujoco.mj_comPos(self.model, self.data)
            mujoco.mj_jacSite(self.model, self.data, jacp, jacr, sid)
            jac = np.vstack([jacp[:, : self.n], jacr[:, : self.n]])
            mu2 = 1e-4 if err_norm > 1e-3 else fine_damping
            jjt = jac @ jac.T + mu2 * np.eye(6)
            null = np.eye(self.n) - jac.T @ np.linalg.solve(jjt, jac)
            dq_null = null @ (null_gain * (q_n - q))
            null_norm = float(np.linalg.norm(dq_null))
            if err_norm < tol and null_norm < tol:
                break
            dq = jac.T @ np.linalg.solve(jjt, e) + dq_null
            step = float(np.max(np.abs(dq)))
            if step > 0.2:
                dq *= 0.2 / step
            q = np.clip(q + dq, self.lower, self.upper)
        return q, e

    def _error(self, sid: int, pos: FloatArray, target_r: FloatArray, q: FloatArray) -> FloatArray:
        """The 6-D pose error ``e = [p* - p, omega]`` (m, rad) of site ``sid`` at joints ``q``."""
        self._set(q)
        return np.concatenate(
            [
                pos - self.data.site_xpos[sid],
                rotation_error(target_r, self.data.site_xmat[sid].reshape(3, 3)),
            ]
        )
