"""How far a correction's junction moved the motion the operator approved, at the tool.

The paper's junction QP ends the retained part where the corrective recording begins
(``y_m[M] = y_cr[1]``): whatever the operator's lead-back missed the executed path by at the
mark, the QP bends into the approved part. The study found that bend behind most of the paper's
failures where the approved part passes close to an obstacle (docs/experiment.md, "Against the
targets"); the session reports it after every correction, in millimetres at the tool.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from dmp_teach.robot import SupportsToolPath
from dmp_teach.workflow.poses import is_pose_formulation

if TYPE_CHECKING:
    from dmp_teach.dmp.correction import CorrectionResult

FloatArray = NDArray[np.float64]


def distance_to_path(points: FloatArray, path: FloatArray) -> FloatArray:
    """Distance (m) of each of ``points`` (P, 3) to the polyline ``path`` (Q, 3).

    The nearest vertex of ``path`` is found with a k-d tree; the distance is then taken to the
    two segments meeting there (``min_s |p - (a + s (b - a))|``, ``0 <= s <= 1``), which is the
    polyline's distance wherever the path is sampled densely against its curvature (recordings:
    a few millimetres between samples). Shape ``(P,)``."""
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=float)
    q = np.asarray(path, dtype=float)
    _, k = cKDTree(q).query(p)
    best = np.linalg.norm(p - q[k], axis=1)
    for lo in (k - 1, k):  # the segment before the nearest vertex, and the one after it
        ok = (lo >= 0) & (lo + 1 < len(q))
        a = q[np.clip(lo, 0, len(q) - 1)]
        ab = q[np.clip(lo + 1, 0, len(q) - 1)] - a
        ap = p - a
        length2 = np.einsum("ij,ij->i", ab, ab)
        s = np.clip(np.einsum("ij,ij->i", ap, ab) / np.where(length2 > 0, length2, 1.0), 0, 1)
        d = np.linalg.norm(ap - s[:, None] * ab, axis=1)
        best = np.where(ok, np.minimum(best, d), best)
    return best


def kept_motion_moved_mm(
    result: CorrectionResult, robot: object, formulation: str | None
) -> float | None:
    """The largest tool distance (mm) of the smoothed retained part ``result.y_m`` (M + 1, n)
    from the path of the retained deficient part ``result.y_dr`` (M + 1, n), nearest point
    (:func:`distance_to_path`): how far the junction moved the approved motion off its path.

    Tool positions: a pose formulation's own first three coordinates (``x, y, z``); a joint
    formulation's through the robot's tool kinematics (:class:`~dmp_teach.robot.SupportsToolPath`).
    ``None`` for a joint DMP on a robot without them."""
    y_dr = np.asarray(result.y_dr, dtype=float)
    y_m = np.asarray(result.y_m, dtype=float)
    if is_pose_formulation(formulation):
        kept, moved = y_dr[:, :3], y_m[:, :3]
    elif isinstance(robot, SupportsToolPath):
        kinematics = robot.tool_kinematics()
        kept, moved = kinematics.positions(y_dr), kinematics.positions(y_m)
    else:
        return None
    return 1e3 * float(distance_to_path(moved, kept).max())
