"""Suggesting the separation mark, and the corrective recording's distance to ``y_d``.

Without a mark, :func:`suggest_mark` proposes the end of the backward motion along ``y_d``:
for every corrective sample the nearest deficient sample index is found (k-d tree); among the
corrective samples within ``max_gap`` of ``y_d``, the one that reached *furthest back* along
``y_d`` (smallest nearest index; of several, the one closest to ``y_d``) is the suggestion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.cartesian_junction import PoseTangentChart
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.columns import column_range
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import CorrectionError, InvalidParameters

FloatArray = NDArray[np.float64]

MAX_GAP_FRACTION = 0.2
"""Default largest accepted distance between ``y_cr[0]`` and ``y_d``, as a fraction of the
deficient trajectory's extent (:func:`default_max_gap`)."""
DEFAULT_MAX_GAP: float | None = None
"""``max_gap=None``: :data:`MAX_GAP_FRACTION` of the deficient trajectory's extent."""
MAX_ABS_VALUE = 1e6
"""Largest ``|y|`` a recording may hold for the correction (as the DMP's ``|goal|``)."""


def trajectory_extent(y: FloatArray) -> float:
    """The diagonal ``||max(y) - min(y)||`` of the box a trajectory (N, n_dims) spans, in the
    recording's own unit (rad for joints, mm or m for a Cartesian recording)."""
    low, high = column_range(y)
    return float(np.linalg.norm(high - low))


def default_max_gap(deficient: Trajectory) -> float:
    """:data:`MAX_GAP_FRACTION` of the deficient trajectory's extent (its own scale: 0.2 rad
    for a motion spanning 1 rad, 20 mm for one spanning 100 mm); a motionless deficient
    recording gets that fraction of ``1e-3 (1 + max |y|)``."""
    extent = trajectory_extent(deficient.y)
    floor = 1e-3 * (1.0 + float(np.max(np.abs(deficient.y))))
    return MAX_GAP_FRACTION * max(extent, floor)


def resolve_max_gap(deficient: Trajectory, max_gap: float | None) -> float:
    """``max_gap`` checked (a positive number), or :func:`default_max_gap` when None."""
    if max_gap is None:
        return default_max_gap(deficient)
    try:
        gap = float(max_gap)
    except (TypeError, ValueError) as exc:
        raise InvalidParameters(
            f"max_gap must be a positive number, got {max_gap!r}", param="max_gap"
        ) from exc
    if not (math.isfinite(gap) and gap > 0):
        raise InvalidParameters(
            f"max_gap must be a positive number, got {max_gap!r}", param="max_gap"
        )
    return gap


def check_pair(deficient: Trajectory, corrective: Trajectory) -> None:
    deficient.check_compatible(corrective, "the deficient and corrective recordings")
    if deficient.n_samples < 3:
        raise CorrectionError(
            f"the deficient recording needs at least 3 samples, got {deficient.n_samples}"
        )
    if corrective.n_samples < 2:
        raise CorrectionError(
            f"the corrective recording needs at least 2 samples, got {corrective.n_samples}"
        )
    for traj, what in ((deficient, "deficient"), (corrective, "corrective")):
        peak = float(np.max(np.abs(traj.y)))
        if peak > MAX_ABS_VALUE:
            raise CorrectionError(
                f"the {what} recording holds values up to {peak:.3g}, beyond ±{MAX_ABS_VALUE:g}: "
                "positions must be joint angles in rad (or lengths in a unit that keeps them "
                "below that)"
            )


@dataclass(frozen=True)
class MarkSuggestion:
    """A *suggested* separation mark (the operator did not give one).

    Attributes
    ----------
    index : int
        Sample index in the corrective recording.
    time : float
        Its timestamp (s, corrective recording's clock).
    deficient_index : int
        The nearest deficient sample (how far back along ``y_d`` the operator went).
    distance : float
        Joint-space distance (rad) between the two.
    reason : str
        One line explaining the suggestion.
    """

    index: int
    time: float
    deficient_index: int
    distance: float
    reason: str


def nearest(y_d: FloatArray, points: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
    from scipy.spatial import cKDTree  # imported when first needed

    dist, idx = cKDTree(y_d).query(points, k=1)
    return np.asarray(dist, float), np.asarray(idx, np.intp)


def never_near_error(
    deficient: Trajectory, corrective: Trajectory, max_gap: float, what: str
) -> CorrectionError:
    """The error for a corrective recording that never comes within ``max_gap`` of ``y_d``:
    where it came closest, the limit relative to the deficient trajectory's extent, and how
    to override the limit (``param="max_gap"``)."""
    dist, idx = nearest(deficient.y, corrective.y)
    k = int(np.argmin(dist))
    near_t = deficient.t[min(int(idx[k]), deficient.n_samples - 1)]
    extent = trajectory_extent(deficient.y)
    share = f"{100 * max_gap / extent:.0f} % of" if extent > 0 else "for"
    return CorrectionError(
        f"{what}: the corrective recording never comes within {max_gap:.3g} ({share} the "
        f"deficient trajectory's extent {extent:.3g}) of the deficient trajectory (closest "
        f"approach {dist[k]:.3g}, at t = {corrective.t[k]:.3f} s of the corrective recording, "
        f"near t = {near_t:.3f} s of the deficient one); lead the arm back along the deficient "
        "motion before demonstrating the new ending, or allow a larger max_gap",
        param="max_gap",
    )


def suggest_mark(
    deficient: Trajectory, corrective: Trajectory, *, max_gap: float | None = DEFAULT_MAX_GAP
) -> MarkSuggestion:
    """Suggest a separation mark: where the backward motion along ``y_d`` ends.

    Parameters
    ----------
    deficient : Trajectory
        ``y_d``, shape (K, n_dims).
    corrective : Trajectory
        ``y_c``, shape (L, n_dims), same joints.
    max_gap : float, optional
        Corrective samples farther than this from ``y_d`` (the recording's unit) are not
        "along" it; default :func:`default_max_gap` (20 % of the deficient trajectory's
        extent).

    Pose recordings (columns ``x, y, z, qw, qx, qy, qz``) are compared in the chart of
    :mod:`dmp_teach.dmp.cartesian_junction` at the deficient motion's last orientation
    (metres; a rotation counts 0.1 m/rad), so that ``q`` and ``-q`` are the same pose.

    Raises
    ------
    CorrectionError
        If no corrective sample (except the last) comes within ``max_gap`` of ``y_d``.
    """
    check_pair(deficient, corrective)
    unit = "rad"
    if deficient.joint_names == POSE_NAMES:
        unit = "m (pose distance)"
        # pose recordings: compared in the tangent chart at the deficient motion's last
        # orientation (position, 0.1 m/rad x rotation vector), where q and -q are one pose
        chart = PoseTangentChart.at(deficient.y[-1])
        deficient, corrective = chart.view(deficient), chart.view(corrective)
    max_gap = resolve_max_gap(deficient, max_gap)
    dist, idx = nearest(deficient.y, corrective.y[:-1])
    near = dist <= max_gap
    if not np.any(near):
        raise never_near_error(deficient, corrective, max_gap, "cannot suggest a mark")
    deepest = int(np.min(idx[near]))
    candidates = np.flatnonzero(near & (idx == deepest))
    k = int(candidates[np.argmin(dist[candidates])])
    return MarkSuggestion(
        index=k,
        time=float(corrective.t[k]),
        deficient_index=deepest,
        distance=float(dist[k]),
        reason=(
            f"suggested mark t = {corrective.t[k]:.3f} s: the backward motion along the deficient "
            f"trajectory ends there (nearest deficient sample t = {deficient.t[deepest]:.3f} s, "
            f"{dist[k]:.3g} {unit} away)"
        ),
    )
