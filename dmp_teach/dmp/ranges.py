"""Does an edited DMP stay inside what was demonstrated?

A new goal or ``tau`` (the TUI's goal/tau edit, ``library set``) changes the rollout. The
operator should see the new rollout and be warned when it leaves the *demonstrated range*: per
joint the interval ``[min, max]`` of the recording the DMP was fitted to, persisted with the DMP
as ``y_range`` (shape (2, n_dims)). For a DMP stored before ``y_range`` existed the range of its
own unedited rollout is used instead (the DMP reproduces its demonstration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp.model import DMP
from dmp_teach.dmp.trajectory import Trajectory

FloatArray = NDArray[np.float64]

RANGE_TOLERANCE = 1e-3
"""rad: a rollout this close to the demonstrated range still counts as inside it."""


@dataclass(frozen=True)
class RangeExcess:
    """One joint of a rollout that leaves the demonstrated range.

    Attributes
    ----------
    joint : int
        Joint index.
    name : str
        Joint name.
    low, high : float
        The demonstrated range (rad).
    y_min, y_max : float
        The rollout's range (rad).
    excess : float
        How far (rad) the rollout goes beyond ``[low, high]`` (> 0).
    """

    joint: int
    name: str
    low: float
    high: float
    y_min: float
    y_max: float
    excess: float

    def describe(self) -> str:
        """One line, e.g. ``"q3 leaves the demonstrated range [0.10, 0.52] rad by 0.31 rad"``."""
        return (
            f"{self.name} leaves the demonstrated range [{self.low:.3f}, {self.high:.3f}] rad "
            f"by {self.excess:.3f} rad"
        )


def demonstrated_range(dmp: DMP) -> FloatArray:
    """``(2, n_dims)``: the persisted ``y_range``, else the range of the DMP's own rollout."""
    if dmp.y_range is not None:
        return np.asarray(dmp.y_range)
    y = dmp.rollout().y
    return np.vstack([y.min(axis=0), y.max(axis=0)])


def range_excess(
    dmp: DMP,
    rollout: Trajectory | None = None,
    *,
    goal: ArrayLike | None = None,
    tau: float | None = None,
    dt: float = 0.004,
    tolerance: float = RANGE_TOLERANCE,
) -> list[RangeExcess]:
    """The joints whose rollout leaves ``dmp``'s demonstrated range by more than ``tolerance``.

    Parameters
    ----------
    dmp : DMP
        The DMP *before* the edit (its ``y_range`` is the demonstrated range).
    rollout : Trajectory, optional
        The rollout to check, shape (n, n_dims); default ``dmp.rollout(dt, goal=goal,
        tau=tau)``.
    goal, tau
        The edited goal (n_dims,) and tau (s), when ``rollout`` is not given.

    Returns
    -------
    list of RangeExcess
        Empty when the rollout stays inside (to ``tolerance``).
    """
    if rollout is None:
        rollout = dmp.rollout(dt=dt, goal=goal, tau=tau)
    low, high = demonstrated_range(dmp)
    y_min = rollout.y.min(axis=0)
    y_max = rollout.y.max(axis=0)
    excess = np.maximum(low - y_min, y_max - high)
    return [
        RangeExcess(
            joint=int(j),
            name=dmp.joint_names[int(j)],
            low=float(low[j]),
            high=float(high[j]),
            y_min=float(y_min[j]),
            y_max=float(y_max[j]),
            excess=float(excess[j]),
        )
        for j in np.flatnonzero(excess > tolerance)
    ]
