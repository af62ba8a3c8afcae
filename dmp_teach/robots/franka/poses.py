"""Tool poses of a Franka arm: forward kinematics of recordings and inverse kinematics of
Cartesian references on libfranka's own model (:class:`~dmp_teach.robot.SupportsPoseKinematics`
of :class:`~dmp_teach.robots.franka.FrankaRobot`).

**The tool frame** is franky's end-effector frame ``EE`` (``O_T_EE`` = the flange ``O_T_F``
composed with ``F_T_EE``, the end effector configured in Desk: the Franka Hand's TCP, 10.34 cm
along the flange's z, by default). A pose is ``(x, y, z, qw, qx, qy, qz)`` of that frame in the
arm's base frame (m; unit quaternion, scalar first, sign-continuous along a recording), the
convention of :mod:`dmp_teach.dmp.cartesian_pose`. ``F_T_EE`` and ``EE_T_K`` are read from the
arm once, when the kinematics object is made; a different tool point is set in Desk (and the
DMP taught again), not in dmp-teach.

**Forward kinematics** is libfranka's ``Model.pose(Frame.EndEffector, q, F_T_EE, EE_T_K)`` of the
measured joints (franky reports the same as ``O_T_EE``).

**Inverse kinematics of a reference** (shape ``(N, 7)`` poses to ``(N, 7)`` joints) is the
damped least squares of :mod:`dmp_teach.sim.poses` on libfranka's base-frame Jacobian
``J = Model.zero_jacobian(Frame.EndEffector, ...)`` (rows ``v``, ``w``), sample by sample, each
started from the previous samples' solutions extrapolated linearly (the first from the measured
joints ``q_s``):

.. math::

    \\Delta q = J^T (J J^T + \\mu^2 I)^{-1} e + (I - J^+ J)\\,(q_s - q),
    \\qquad e = (p^* - p,\\; \\theta \\hat n),
    \\quad q^* \\otimes \\bar q = (\\cos\\tfrac{\\theta}{2}, \\sin\\tfrac{\\theta}{2}\\,\\hat n),

iterated until ``|e| < 1e-10`` and the null-space step is below ``1e-10`` (at most
:data:`MAX_ITER` steps), the joints clipped to the datasheet's position limits at every step;
the null-space pull goes to the posture the motion starts from (the 7th degree of freedom stays
where the operator taught it). The joint reference is then executed like any joint reference
(:meth:`~dmp_teach.robots.franka.FrankaRobot.execute`: the joint position, velocity,
acceleration and 1 kHz jerk checks before any motion, the start gap, the watching).

Why not franky's Cartesian motions (measured on franky-sim, 2026-12-24, this VM, a 3 s
minimum-jerk move of 50, -40, 30 mm and 10°): ``CartesianWaypointMotion`` (one waypoint with
pose and twist every 100 ms; every 4 ms re-plans to rest at each and took 7.6 s instead of 3 s)
left the tool, by libfranka's model of the *measured joints*, up to 5.2 mm and 0.79° from the
reference (franky-sim resolves ``kCartesianPosition`` into a joint PD target without
feed-forward: the joints lag it by about 100 ms; its reported ``O_T_EE`` said 0.82 mm); the
Cartesian impedance tracking motion (3000 N/m, 300 Nm/rad, with twist and acceleration feed-
forward) stayed 4.9 mm and 0.7° away at rest (no integral action). Both miss the issue's 1 mm
and 0.5°; the joint impedance path with this inverse kinematics meets them
(``tests/robots/test_franka_sim_cartesian.py``; figures in docs/robots.md).

A pose is **reached** when the residual is at most
:data:`~dmp_teach.dmp.pose_path.POSITION_TOL` (m) and :data:`~dmp_teach.dmp.pose_path.ANGLE_TOL`
(rad); otherwise :class:`~dmp_teach.errors.UnreachablePose` names the first unreached sample's
time, pose and residual (nothing moves; the sample loop is
:func:`dmp_teach.dmp.pose_path.joints_along`, shared with the simulator).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.pose_path import joints_along
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory
from dmp_teach.robot import JointLimits

FloatArray = NDArray[np.float64]

MAX_ITER = 100
"""Most damped least-squares steps per sample."""
_TOL = 1e-10
_DAMPING = 1e-6  # mu: only against singular configurations
#: how a refusal names what cannot reach a pose
_ARM = "by the Franka inside its joint limits (or lies at a singular configuration)"


def affine_pose(affine: Any) -> FloatArray:
    """``(x, y, z, qw, qx, qy, qz)`` of a franky ``Affine`` (whose quaternion is ``x, y, z, w``)."""
    x, y, z, w = np.asarray(affine.quaternion, float)
    return np.concatenate([np.asarray(affine.translation, float), [w, x, y, z]])


def rotation_error(target: FloatArray, current: FloatArray) -> FloatArray:
    """``theta n`` (3,), base frame, of the rotation from ``current`` to ``target`` (unit
    quaternions (4,), scalar first): ``target ⊗ current̄ = (cos theta/2, sin theta/2 n)``."""
    r = quat.multiply(target, quat.conjugate(current))
    if r[0] < 0.0:
        r = -r
    s = float(np.linalg.norm(r[1:]))
    if s < 1e-15:
        return 2.0 * r[1:]
    return 2.0 * np.arctan2(s, r[0]) * r[1:] / s


class FrankaPoses:
    """Forward and inverse kinematics of the tool pose on libfranka's model.

    Parameters
    ----------
    connect : callable
        ``connect() -> (model, state)``: the arm's ``franky.Model`` and a ``RobotState`` (its
        ``F_T_EE`` and ``EE_T_K``: the configured end effector), called on first use (a session
        makes the object before it needs poses; a stand-in arm without a model never calls it).
    franky : module
        The franky module (for ``Frame``).
    joint_names : tuple of str
        The arm's joint names (the columns of a joint reference).
    limits : JointLimits
        The joints are kept inside ``limits.lower`` and ``limits.upper``.
    """

    def __init__(
        self,
        connect: Callable[[], tuple[Any, Any]],
        franky: Any,
        joint_names: tuple[str, ...],
        limits: JointLimits,
    ) -> None:
        self._connect = connect
        self._franky = franky
        self._model: Any = None
        self._frames_read: tuple[Any, Any] = (None, None)
        self.joint_names = tuple(joint_names)
        self.lower = np.asarray(limits.lower, float)
        self.upper = np.asarray(limits.upper, float)

    def _frames(self) -> tuple[Any, Any, Any, Any]:
        """``(model, Frame.EndEffector, F_T_EE, EE_T_K)``, read from the arm on first use."""
        if self._model is None:
            model, state = self._connect()
            self._frames_read = (state.F_T_EE, state.EE_T_K)
            self._model = model
        f_t_ee, ee_t_k = self._frames_read
        return self._model, self._franky.Frame.EndEffector, f_t_ee, ee_t_k

    def pose_of(self, q: FloatArray) -> FloatArray:
        """The tool pose (7,) at the joints ``q`` (7,)."""
        model, frame, f_t_ee, ee_t_k = self._frames()
        return affine_pose(model.pose(frame, np.asarray(q, float).reshape(7), f_t_ee, ee_t_k))

    def _jacobian(self, q: FloatArray) -> FloatArray:
        model, frame, f_t_ee, ee_t_k = self._frames()
        return np.asarray(model.zero_jacobian(frame, q, f_t_ee, ee_t_k), float)

    def poses(self, recording: Trajectory) -> Trajectory:
        """The tool poses (N, 7) of a joint ``recording`` (N, 7): same times and kind, the
        columns :data:`POSE_NAMES`, sign-continuous quaternions."""
        if tuple(recording.joint_names) != self.joint_names:
            raise InvalidTrajectory(
                f"a recording of joints {list(recording.joint_names)} is not of this arm "
                f"({list(self.joint_names)}); its tool poses are unknown"
            )
        y = np.array([self.pose_of(q) for q in recording.y])
        y[:, 3:] = quat.make_continuous(y[:, 3:])
        return Trajectory(recording.t, y, POSE_NAMES, recording.kind)

    def _error(self, pose: FloatArray, q: FloatArray) -> FloatArray:
        here = self.pose_of(q)
        return np.concatenate([pose[:3] - here[:3], rotation_error(pose[3:], here[3:])])

    def _solve(self, pose: FloatArray, guess: FloatArray, posture: FloatArray) -> FloatArray:
        """Damped least squares (module docstring) from ``guess``; the joints (7,)."""
        q = guess.copy()
        for _ in range(MAX_ITER):
            e = self._error(pose, q)
            jac = self._jacobian(q)
            jjt = jac @ jac.T
            step = jac.T @ np.linalg.solve(jjt + _DAMPING**2 * np.eye(6), e)
            null = posture - q
            null = null - jac.T @ np.linalg.solve(jjt, jac @ null)
            q = np.clip(q + step + null, self.lower, self.upper)
            if np.linalg.norm(e) < _TOL and np.linalg.norm(null) < _TOL:
                break
        return q

    def joint_reference(self, reference: Trajectory, q_start: FloatArray) -> Trajectory:
        """Joints (N, 7) whose tool poses are ``reference``'s (N, 7 poses), from ``q_start``.

        Raises
        ------
        InvalidTrajectory
            Not a pose reference, or ``q_start`` not 7 joints.
        UnreachablePose
            A pose not reached within ``POSITION_TOL`` / ``ANGLE_TOL`` inside the joint
            limits: the first such sample's time, position (mm), orientation and residual.
        """
        limits = (self.lower, self.upper)
        return joints_along(reference, q_start, self.joint_names, limits, self._solve_pose, _ARM)

    def _solve_pose(
        self, pose: FloatArray, guess: FloatArray, posture: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """:data:`~dmp_teach.dmp.pose_path.PoseSolver` on libfranka's model."""
        q = self._solve(pose, guess, posture)
        return q, self._error(pose, q)


class FrankaToolPath:
    """The tool tip's positions along joint samples, for the plot's tool-path view and the
    figures (:class:`~dmp_teach.robot.ToolKinematics`): the position part of ``poses``'s
    forward kinematics (libfranka's model, :class:`FrankaPoses`)."""

    def __init__(self, poses: FrankaPoses) -> None:
        self._poses = poses

    def positions(self, q: FloatArray) -> FloatArray:
        """Base-frame positions (m), shape ``(N, 3)``, of the tool at the joints ``q`` (N, 7)."""
        q = np.asarray(q, float).reshape(-1, 7)
        return np.array([self._poses.pose_of(x)[:3] for x in q]).reshape(-1, 3)
