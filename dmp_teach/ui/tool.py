"""The tool-path view of the plot: where the tool tip went, seen from the side (y → z).

Forward kinematics runs on the UI's *own* kinematics object (the robot's
:meth:`~dmp_teach.robot.SupportsToolPath.tool_kinematics`, with its own scratch state), never
on the robot's live state, so it cannot race the robot or the virtual operator. Results are
cached per trajectory; a growing live recording only costs the new samples.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import Robot, SupportsToolPath, ToolKinematics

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
