r"""The correction of a Cartesian DMP: its junction smoothed in the tangent space at the junction.

A Cartesian DMP's recordings are poses ``(x, y, z, qw, qx, qy, qz)`` (shape ``(N, 7)``); the
correction (:func:`dmp_teach.dmp.correct`, Karlsson et al. 2017) is the joint engine's, with
three changes made by the formulation's geometry (``junction_space = "pose-tangent"``):

1. **The cut** ``M = argmin_k d(y_d[k], y_cr[0])`` uses the pose distance
   ``d = sqrt(||Δp||² + (rho θ)²)`` (:func:`~dmp_teach.dmp.cartesian_pose.pose_distance`,
   ``rho`` = 0.1 m/rad, ``θ`` the geodesic angle); so does the gap ``d_m`` (in m).
2. **The chart**: every step that needs vector coordinates (the mark suggestion's nearest
   samples, the default ``max_gap`` from the deficient motion's extent, the resampling of the
   corrective part, the smoothing QP) works on

   .. math::

       c = [\,p,\; \rho\, 2 \log(q \otimes \bar q_j)\,] \in \mathbb R^6, \qquad
       q = \exp\!\bigl(c_{4:6} / (2 \rho)\bigr) \otimes q_j

   — the tangent space of SO(3) at the **junction's orientation** ``q_j`` (the corrective
   sample at the mark, ``y_cr[0]``), where the log map is an isometry at its base: the
   Euclidean distance of two chart points near the junction is their pose distance to second
   order, and the QP's position and first-difference conditions at the junction are exact on
   the sphere. (The mark suggestion, before the mark is known, uses the chart at the
   deficient motion's last orientation.) Each recording's quaternions are made
   sign-continuous and put on ``q_j``'s hemisphere (the logarithm chooses none), so the chart
   is continuous along them.
3. **Back to poses**: ``y_m`` and ``y_cr`` are mapped back by the exponential, so every
   quaternion of the merged trajectory is unit-norm (to round-off) — the smoothing never leaves
   the sphere. A sample that the QP left unchanged (the start, and every sample more than the
   blend before the cut) is the recorded pose itself, bit for bit, not its image through the
   chart; the retained corrective part is the recorded one unless it had to be resampled. The
   merged trajectory's quaternions are made sign-continuous (a flip to ``-q`` changes no
   orientation).

Joint position and velocity limits do not apply to poses: the correction refuses them for this
junction space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.cartesian_pose import DEFAULT_ROTATION_WEIGHT
from dmp_teach.dmp.trajectory import Trajectory

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PoseTangentChart:
    """The chart ``c = [p, rho 2 log(q ⊗ q̄_j)]`` at ``base`` (``q_j``, shape (4,)).

    Attributes
    ----------
    base : array, shape (4,)
        The unit quaternion at which the tangent space is taken.
    rotation_weight : float
        ``rho`` (m/rad).
    """

    base: FloatArray
    rotation_weight: float = DEFAULT_ROTATION_WEIGHT

    @classmethod
    def at(cls, pose: FloatArray) -> PoseTangentChart:
        """The chart at the orientation of ``pose`` (7,)."""
        q = np.asarray(pose[3:], dtype=float)
        return cls(q / np.linalg.norm(q))

    def coords(self, poses: FloatArray) -> FloatArray:
        """Chart coordinates of poses ``(N, 7)`` -> ``(N, 6)`` (quaternions normalised,
        sign-continuous, on the base's hemisphere where they come nearest it)."""
        q = quat.make_continuous(poses[:, 3:] / np.linalg.norm(poses[:, 3:], axis=1)[:, None])
        dots = q @ self.base
        if dots[int(np.argmax(np.abs(dots)))] < 0:
            q = -q
        e = 2.0 * quat.log(quat.multiply(q, quat.conjugate(self.base)))
        return np.concatenate([poses[:, :3], self.rotation_weight * e], axis=1)

    def poses(self, coords: FloatArray) -> FloatArray:
        """Poses of chart coordinates ``(N, 6)`` -> ``(N, 7)`` (unit quaternions)."""
        q = quat.multiply(quat.exp(coords[:, 3:] / (2.0 * self.rotation_weight)), self.base)
        return np.concatenate([coords[:, :3], q], axis=1)

    def view(self, traj: Trajectory) -> Trajectory:
        """``traj`` (poses) in chart coordinates (columns ``x, y, z, rx, ry, rz``)."""
        return Trajectory(traj.t, self.coords(traj.y), ("x", "y", "z", "rx", "ry", "rz"), traj.kind)


def smoothed_poses(
    chart: PoseTangentChart, y_dr: FloatArray, c_dr: FloatArray, c_m: FloatArray
) -> FloatArray:
    """``y_m`` as poses ``(n, 7)``: the chart's image of the QP's solution ``c_m`` ``(n, 6)``,
    except where it equals the input ``c_dr`` exactly — there the recorded pose ``y_dr``."""
    out = chart.poses(c_m)
    same = np.all(c_m == c_dr, axis=1)
    out[same] = y_dr[same]
    return out


def retained_poses(
    chart: PoseTangentChart,
    corrective: Trajectory,
    mark_index: int,
    t_cr: FloatArray,
    c_cr: FloatArray,
) -> FloatArray:
    """``y_cr`` as poses ``(L, 7)``: the recorded samples from the mark when the retained part
    was not resampled, else the chart's image of the resampled ``c_cr`` with the recorded first
    and last samples."""
    raw = corrective.y[mark_index:]
    if raw.shape[0] == t_cr.shape[0] and np.array_equal(corrective.t[mark_index:], t_cr):
        return np.array(raw)
    out = chart.poses(c_cr)
    out[0], out[-1] = raw[0], raw[-1]
    return out


def continuous_poses(poses: FloatArray) -> FloatArray:
    """``poses`` ``(N, 7)`` with sign-continuous quaternions (the first keeps its sign)."""
    return np.concatenate([poses[:, :3], quat.make_continuous(poses[:, 3:])], axis=1)
