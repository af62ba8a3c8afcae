"""Suggesting the separation mark, and the corrective recording's distance to ``y_d``.

Without a mark, :func:`suggest_mark` proposes the end of the backward motion along ``y_d``:
for every corrective sample the nearest deficient sample index is found (k-d tree); among the
corrective samples within ``max_gap`` of ``y_d``, the one that reached *furthest back* along
``y_d`` (smallest nearest index; of several, the one closest to ``y_d``) is the suggestion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import CorrectionError

FloatArray = NDArray[np.float64]

DEFAULT_MAX_GAP = 0.2
"""rad: largest joint-space distance between ``y_cr[0]`` and ``y_d`` that is accepted."""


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
    dist, idx = cKDTree(y_d).query(points, k=1)
    return np.asarray(dist, float), np.asarray(idx, np.intp)


def never_near_error(
    deficient: Trajectory, corrective: Trajectory, max_gap: float, what: str
) -> CorrectionError:
    dist, idx = nearest(deficient.y, corrective.y)
    k = int(np.argmin(dist))
    return CorrectionError(
        f"{what}: the corrective recording never comes within {max_gap:.3g} rad of the deficient "
        f"trajectory (closest approach {dist[k]:.3g} rad, at t = {corrective.t[k]:.3f} s of the "
        f"corrective recording, near t = {deficient.t[idx[k]]:.3f} s of the deficient one); lead "
        "the arm back along the deficient motion before demonstrating the new ending"
    )


def suggest_mark(
    deficient: Trajectory, corrective: Trajectory, *, max_gap: float = DEFAULT_MAX_GAP
) -> MarkSuggestion:
    """Suggest a separation mark: where the backward motion along ``y_d`` ends.

    Parameters
    ----------
    deficient : Trajectory
        ``y_d``, shape (K, n_dims).
    corrective : Trajectory
        ``y_c``, shape (L, n_dims), same joints.
    max_gap : float
        Corrective samples farther than this (rad) from ``y_d`` are not "along" it.

    Raises
    ------
    CorrectionError
        If no corrective sample (except the last) comes within ``max_gap`` of ``y_d``.
    """
    check_pair(deficient, corrective)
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
            f"{dist[k]:.3g} rad away)"
        ),
    )
