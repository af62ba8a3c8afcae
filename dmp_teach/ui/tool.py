"""The tool-path view of the plot: where the tool tip went, seen from the side (y → z); and
the orientation view: the tool's orientation error against the DMP rollout over time.

Forward kinematics runs on the UI's *own* kinematics object (the robot's
:meth:`~dmp_teach.robot.SupportsToolPath.tool_kinematics`, with its own scratch state), never
on the robot's live state, so it cannot race the robot or the virtual operator. Results are
cached per trajectory; a growing live recording only costs the new samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import (
    PoseKinematics,
    Robot,
    SupportsPoseKinematics,
    SupportsToolPath,
    ToolKinematics,
)

FloatArray = NDArray[np.float64]


class ToolProjection:
    """``project(trajectory) -> (y_mm, z_mm)`` of the tool tip, each of shape (N,).

    Parameters
    ----------
    kinematics : dmp_teach.robot.ToolKinematics
        ``positions(q (N, n)) -> (N, 3)`` in m, used from the UI thread only.
    """

    def __init__(self, kinematics: ToolKinematics) -> None:
        self._kin = kinematics
        self._cache: dict[int, tuple[Trajectory, FloatArray]] = {}
        # the last trajectory computed: (its times, its first and last samples, positions)
        self._live: tuple[FloatArray, FloatArray, FloatArray] | None = None

    def positions(self, traj: Trajectory) -> FloatArray:
        """World positions (N, 3) in m of the tool tip along ``traj``."""
        hit = self._cache.get(id(traj))
        if hit is not None and hit[0] is traj:
            return hit[1]
        live = self._live
        if live is not None and self._continues(traj, *live):
            # the same recording, grown: only the new samples need kinematics
            n = live[2].shape[0]
            pos = np.vstack([live[2], self._kin.positions(traj.y[n:])])
        else:
            pos = self._kin.positions(traj.y)
        self._live = (traj.t[[0, -1]].copy(), traj.y[[0, -1]].copy(), pos)
        if len(self._cache) > 32:
            self._cache.clear()
        self._cache[id(traj)] = (traj, pos)
        return pos

    @staticmethod
    def _continues(
        traj: Trajectory, t_ends: FloatArray, y_ends: FloatArray, pos: FloatArray
    ) -> bool:
        """``traj`` begins with the trajectory whose end samples and positions are given."""
        n = pos.shape[0]
        return bool(
            0 < n <= traj.n_samples
            and traj.t[0] == t_ends[0]
            and traj.t[n - 1] == t_ends[1]
            and np.array_equal(traj.y[0], y_ends[0])
            and np.array_equal(traj.y[n - 1], y_ends[1])
        )

    def __call__(self, traj: Trajectory) -> tuple[FloatArray, FloatArray]:
        pos = self.positions(traj)
        return 1e3 * pos[:, 1], 1e3 * pos[:, 2]


def tool_projection(robot: Robot | object) -> ToolProjection | None:
    """The tool-path projection for ``robot``, or ``None`` if it has no tool kinematics."""
    if not isinstance(robot, SupportsToolPath):
        return None
    return ToolProjection(robot.tool_kinematics())


class OrientationError:
    """``project(trajectory) -> (t_s, angle_deg)``: the tool's orientation error over time
    against the DMP rollout's (the plot's *orientation view*, for a Cartesian DMP above all).

    Both orientations are the robot's forward kinematics (its
    :meth:`~dmp_teach.robot.SupportsPoseKinematics.pose_kinematics`, an object of the UI's own)
    of the joint trajectories the plot shows; the error at time ``t`` (from each trajectory's
    start) is the geodesic angle ``2 atan2(|vec(r)|, |w(r)|)``, ``r = q(t) ⊗ q̄_ref(t)``
    (:func:`dmp_teach.dmp.quaternion.angle`), with the rollout's orientation normalized-linearly
    interpolated between its samples and held after its end. Without a rollout the angle is
    against the trajectory's own first orientation (how far the tool has turned).
    """

    def __init__(self, kinematics: PoseKinematics) -> None:
        self._kin = kinematics
        self._reference: tuple[Trajectory, FloatArray, FloatArray] | None = None
        self._cache: dict[int, tuple[Trajectory, FloatArray]] = {}

    def _orientations(self, traj: Trajectory) -> FloatArray:
        hit = self._cache.get(id(traj))
        if hit is not None and hit[0] is traj:
            return hit[1]
        if len(self._cache) > 16:
            self._cache.clear()
        quats = self._kin.poses(traj).y[:, 3:]
        self._cache[id(traj)] = (traj, quats)
        return quats

    def set_reference(self, reference: Trajectory | None) -> None:
        """The rollout (joints, N samples) the errors are measured against, or ``None``."""
        if reference is None:
            self._reference = None
        elif self._reference is None or self._reference[0] is not reference:
            t = reference.t - reference.t[0]
            self._reference = (reference, t, self._orientations(reference))

    def __call__(self, traj: Trajectory) -> tuple[FloatArray, FloatArray]:
        t = traj.t - traj.t[0]
        q = self._orientations(traj)
        if self._reference is None:
            ref = np.broadcast_to(q[0], q.shape)
        else:
            _, t_ref, q_ref = self._reference
            tc = np.clip(t, t_ref[0], t_ref[-1])
            ref = np.column_stack([np.interp(tc, t_ref, q_ref[:, i]) for i in range(4)])
            ref /= np.linalg.norm(ref, axis=1, keepdims=True)
        return t, np.degrees(quat.angle(q, ref))


def orientation_projection(robot: Robot | object) -> OrientationError | None:
    """The orientation view's projection for ``robot``, or ``None`` without pose kinematics."""
    if not isinstance(robot, SupportsPoseKinematics):
        return None
    return OrientationError(robot.pose_kinematics())
