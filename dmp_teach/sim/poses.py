"""Tool poses of the simulated arm: forward kinematics of recordings, inverse kinematics of
Cartesian references (:class:`~dmp_teach.robot.SupportsPoseKinematics`).

The tool is the ``peg_tip`` site (what the insertion is about; the tool path of
:class:`~dmp_teach.robot.SupportsToolPath` is the same point). A pose is
``(x, y, z, qw, qx, qy, qz)``: the site's world position (m) and its orientation as a unit
quaternion, scalar first (MuJoCo's ``mju_mat2Quat``), made sign-continuous along a recording
(:func:`dmp_teach.dmp.quaternion.make_continuous`), the convention of
:mod:`dmp_teach.dmp.cartesian_pose`.

**Inverse kinematics of a reference** (shape ``(N, 7)`` poses to ``(N, 7)`` joints) is the damped
least squares of :mod:`dmp_teach.sim.kinematics`, sample by sample, each sample started from the
previous samples' solutions extrapolated linearly, ``2 q_{k-1} - q_{k-2}`` (the first from the
measured joints ``q_s``):

.. math::

    \\Delta q = J^T (J J^T + \\mu^2 I)^{-1} e + (I - J^+ J)\\,(q_s - q),

iterated until ``|e| < 1e-10`` and the null-space step is below ``1e-10`` (at most
:data:`MAX_ITER` steps), with the joints clipped to their limits at every step. The null-space
pull (gain 1) goes to the posture the motion starts from, so the redundant 7th degree of freedom
stays where the operator taught it instead of drifting with the path, and the joint path is a
smooth function of the pose path (each sample is converged, not one step of a tracking law).

Why this and not a QP (OSQP) with the limits as inequalities: the arm is 7-DOF for a 6-D pose,
the limits are only to be *respected*, not traded against the pose (a reference that needs a
joint at its limit to reach a pose is refused rather than bent), and the solve is a 6×6 system
per step in MuJoCo's own Jacobian (``mj_jacSite``); a QP per sample would add OSQP's tolerance
(about 1e-4 by default) to the joint path, which the acceleration check differentiates twice.

A pose is **reached** when the residual is at most :data:`POSITION_TOL` (m) in position and
:data:`ANGLE_TOL` (rad) in orientation; otherwise :class:`~dmp_teach.errors.UnreachablePose`
names the first unreached sample's time, pose and residual.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.quaternion import make_continuous
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory, UnreachablePose
from dmp_teach.sim.kinematics import Kinematics, quat_to_mat

FloatArray = NDArray[np.float64]

__all__ = ["ANGLE_TOL", "MAX_ITER", "POSE_NAMES", "POSITION_TOL", "ToolPoses"]

POSITION_TOL = 1e-6
"""Largest position residual (m) of a reached pose: 1 µm."""
ANGLE_TOL = 1e-6
"""Largest orientation residual (rad) of a reached pose: 5.7e-5 degrees."""
MAX_ITER = 100
"""Most damped least-squares steps per sample."""
_TOL = 1e-10


class ToolPoses(Kinematics):
    """Forward and inverse kinematics of the tool pose, on its own scratch data (one per thread).

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled scene (arm joints first).
    joint_names : tuple of str
        The arm's joint names, in ``qpos`` order (the columns of a joint reference).
    site : str
        The tool site (default ``"peg_tip"``).
    """

    def __init__(
        self, model: mujoco.MjModel, joint_names: tuple[str, ...], site: str = "peg_tip"
    ) -> None:
        super().__init__(model, len(joint_names))
        self.joint_names = tuple(joint_names)
        self.site = site
        self._sid = model.site(site).id

    def pose_array(self, q: FloatArray) -> FloatArray:
        """Tool poses, shape (N, 7), along joint samples ``q`` (N, 7), sign-continuous."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.empty((q.shape[0], 7))
        quat = np.zeros(4)
        for k in range(q.shape[0]):
            self._set(q[k])
            out[k, :3] = self.data.site_xpos[self._sid]
            mujoco.mju_mat2Quat(quat, self.data.site_xmat[self._sid])
            out[k, 3:] = quat
        out[:, 3:] = make_continuous(out[:, 3:])
        return out

    def pose_of(self, q: FloatArray) -> FloatArray:
        """The tool pose (7,) at the joints ``q`` (7,)."""
        return self.pose_array(np.asarray(q, dtype=float).reshape(1, -1))[0]

    def poses(self, recording: Trajectory) -> Trajectory:
        """The tool poses of a joint ``recording`` (N, 7 joints): same times and kind, the
        columns :data:`POSE_NAMES` (forward kinematics of the measured joints)."""
        if tuple(recording.joint_names) != self.joint_names:
            raise InvalidTrajectory(
                f"a recording of joints {list(recording.joint_names)} is not of this arm "
                f"({list(self.joint_names)}); its tool poses are unknown"
            )
        return Trajectory(recording.t, self.pose_array(recording.y), POSE_NAMES, recording.kind)

    def joint_reference(self, reference: Trajectory, q_start: FloatArray) -> Trajectory:
        """Joints (N, 7) whose tool poses are ``reference``'s (N, 7 poses), from ``q_start``.

        Parameters
        ----------
        reference : Trajectory
            Poses with the columns :data:`POSE_NAMES`, shape ``(N, 7)``.
        q_start : array, shape (7,)
            The joints the motion starts from: the first sample's starting guess and the
            posture of the null-space pull (module docstring).

        Returns
        -------
        Trajectory
            Same times and kind, columns :attr:`joint_names`, no velocities (the reference's
            users differentiate the positions, as for any joint reference without them).

        Raises
        ------
        UnreachablePose
            A pose not reached within :data:`POSITION_TOL` / :data:`ANGLE_TOL` inside the joint
            limits: the first such sample's time, position (mm), orientation and residual.
        """
        if tuple(reference.joint_names) != POSE_NAMES:
            raise InvalidTrajectory(
                f"a Cartesian reference has the columns {','.join(POSE_NAMES)}, "
                f"not {','.join(reference.joint_names)}"
            )
        q_s = np.asarray(q_start, dtype=float).reshape(-1)
        if q_s.shape != (self.n,):
            raise InvalidTrajectory(f"the start needs {self.n} joint positions, got {q_s.size}")
        out = np.empty((reference.n_samples, self.n))
        q = q_previous = np.clip(q_s, self.lower, self.upper)
        for k in range(reference.n_samples):
            pose = reference.y[k]
            target = quat_to_mat(pose[3:] / np.linalg.norm(pose[3:]))
            guess = np.clip(2.0 * q - q_previous, self.lower, self.upper)  # the path's own pace
            q_previous = q
            q, e = self._solve(self._sid, pose[:3], target, guess, q_s, _TOL, MAX_ITER, 1.0, 1e-12)
            if np.linalg.norm(e) >= _TOL:  # not converged: the residual at the joints returned
                e = self._error(self._sid, pose[:3], target, q)
            dp, dr = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if dp > POSITION_TOL or dr > ANGLE_TOL:
                raise UnreachablePose(_unreached(float(reference.t[k]), pose, dp, dr))
            out[k] = q
        return Trajectory(reference.t, out, self.joint_names, reference.kind)


def _unreached(t: float, pose: FloatArray, dp: float, dr: float) -> str:
    """The one line of an unreached pose (module docstring)."""
    x, y, z = 1e3 * pose[:3]
    qw, qx, qy, qz = pose[3:]
    return (
        f"the tool pose at t = {t:.3f} s (position {x:.1f}, {y:.1f}, {z:.1f} mm; orientation "
        f"qw,qx,qy,qz = {qw:.4f}, {qx:.4f}, {qy:.4f}, {qz:.4f}) cannot be reached inside the "
        f"joint limits: residual {1e3 * dp:.3g} mm, {np.degrees(dr):.3g} deg; nothing moved "
        "(move the part or the goal into the arm's workspace)"
    )
