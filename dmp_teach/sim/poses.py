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
names the first unreached sample's time, pose and residual (the sample loop is
:func:`dmp_teach.dmp.pose_path.joints_along`, shared with the Franka's model).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.pose_path import ANGLE_TOL, POSITION_TOL, joints_along
from dmp_teach.dmp.quaternion import make_continuous
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory
from dmp_teach.sim.kinematics import Kinematics, quat_to_mat

FloatArray = NDArray[np.float64]

__all__ = ["ANGLE_TOL", "MAX_ITER", "POSE_NAMES", "POSITION_TOL", "ToolPoses"]

MAX_ITER = 100
"""Most damped least-squares steps per sample."""
_TOL = 1e-10
_ARM = "inside the joint limits"  # how a refusal names what cannot reach a pose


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
        limits = (self.lower, self.upper)
        return joints_along(reference, q_start, self.joint_names, limits, self._solve_pose, _ARM)

    def _solve_pose(
        self, pose: FloatArray, guess: FloatArray, posture: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """:data:`~dmp_teach.dmp.pose_path.PoseSolver` on the MuJoCo model (module docstring)."""
        target = quat_to_mat(pose[3:])
        q, e = self._solve(self._sid, pose[:3], target, guess, posture, _TOL, MAX_ITER, 1.0, 1e-12)
        if np.linalg.norm(e) >= _TOL:  # not converged: the residual at the joints returned
            e = self._error(self._sid, pose[:3], target, q)
        return q, e
