"""Sampled joint trajectories: the common currency of recording, fitting and correction.

A :class:`Trajectory` holds timestamps ``t`` with shape ``(n_samples,)`` and joint positions ``y``
with shape ``(n_samples, n_dims)``; optionally velocities ``yd`` and accelerations ``ydd`` of the
same shape as ``y`` (a DMP rollout provides them, a recording does not).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import InvalidTrajectory

TrajectoryKind = Literal[
    "demonstration", "deficient", "corrective", "evaluation", "rollout", "merged"
]
TRAJECTORY_KINDS: tuple[TrajectoryKind, ...] = (
    "demonstration",
    "deficient",
    "corrective",
    "evaluation",
    "rollout",
    "merged",
)

FloatArray = NDArray[np.float64]


def default_joint_names(n_dims: int) -> tuple[str, ...]:
    """Names ``q1 … qn`` for ``n_dims`` unnamed joints."""
    return tuple(f"q{i + 1}" for i in range(n_dims))


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A sampled multi-joint trajectory.

    Parameters
    ----------
    t : array, shape (n_samples,)
        Strictly increasing timestamps in seconds (uniform or not).
    y : array, shape (n_samples, n_dims)
        Joint positions (rad). A 1-D array is taken as one joint.
    joint_names : sequence of str, length n_dims, optional
        Defaults to ``q1 … qn``.
    kind : str
        What the trajectory is: one of :data:`TRAJECTORY_KINDS`.
    yd, ydd : array, shape (n_samples, n_dims), optional
        Velocities and accelerations, when known (e.g. from a DMP rollout).

    Raises
    ------
    InvalidTrajectory
        For NaN/inf, mismatched shapes, non-increasing time, fewer than one sample, or a
        joint-name list of the wrong length or with duplicates.
    """

    t: FloatArray
    y: FloatArray
    joint_names: tuple[str, ...] = field(default=())
    kind: TrajectoryKind = "demonstration"
    yd: FloatArray | None = None
    ydd: FloatArray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        y = np.asarray(self.y, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if t.ndim != 1:
            raise InvalidTrajectory(f"time must be a 1-D array, got shape {t.shape}")
        if y.ndim != 2:
            raise InvalidTrajectory(
                f"positions must have shape (n_samples, n_dims), got shape {y.shape}"
            )
        if y.shape[0] != t.shape[0]:
            raise InvalidTrajectory(
                f"{t.shape[0]} timestamps but {y.shape[0]} position samples; they must match"
            )
        if t.shape[0] < 1 or y.shape[1] < 1:
            raise InvalidTrajectory("a trajectory needs at least one sample of one joint")
        if not np.all(np.isfinite(t)):
            bad = int(np.flatnonzero(~np.isfinite(t))[0])
            raise InvalidTrajectory(f"time is not finite at sample {bad} (t={t[bad]})")
        if not np.all(np.isfinite(y)):
            row, col = np.argwhere(~np.isfinite(y))[0]
            raise InvalidTrajectory(
                f"position is not finite at sample {row}, joint {col + 1} (value {y[row, col]})"
            )
        if t.shape[0] > 1:
            dt = np.diff(t)
            if np.any(dt <= 0):
                k = int(np.flatnonzero(dt <= 0)[0])
                raise InvalidTrajectory(
                    f"time must be strictly increasing; t[{k + 1}]={t[k + 1]:.6g} "
                    f"does not follow t[{k}]={t[k]:.6g}"
                )
        names = tuple(self.joint_names) if self.joint_names else default_joint_names(y.shape[1])
        if len(names) != y.shape[1]:
            raise InvalidTrajectory(
                f"{len(names)} joint names for {y.shape[1]} joints; give one name per column"
            )
        if len(set(names)) != len(names):
            raise InvalidTrajectory(f"joint names must be unique, got {list(names)}")
        if self.kind not in TRAJECTORY_KINDS:
            raise InvalidTrajectory(
                f"unknown trajectory kind {self.kind!r}; use one of {', '.join(TRAJECTORY_KINDS)}"
            )
        for label in ("yd", "ydd"):
            arr = getattr(self, label)
            if arr is not None:
                arr = np.asarray(arr, dtype=float).reshape(y.shape)
                object.__setattr__(self, label, arr)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "joint_names", names)

    @property
    def n_samples(self) -> int:
        """Number of samples ``N``."""
        return int(self.t.shape[0])

    @property
    def n_dims(self) -> int:
        """Number of joints (dimensions)."""
        return int(self.y.shape[1])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` in seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_period(self) -> float:
        """Median sample period in seconds (``nan`` for a single sample)."""
        return float(np.median(np.diff(self.t))) if self.n_samples > 1 else float("nan")

    def nearest_sample(self, time: float) -> int:
        """Index of the sample whose timestamp is nearest ``time``."""
        return int(np.argmin(np.abs(self.t - time)))

    def with_kind(self, kind: TrajectoryKind) -> Trajectory:
        """The same samples, labelled as ``kind``."""
        return Trajectory(self.t, self.y, self.joint_names, kind, self.yd, self.ydd)

    def slice(self, start: int, stop: int | None = None) -> Trajectory:
        """Samples ``start:stop`` (timestamps kept as they are)."""
        sl = np.s_[start:stop]
        return Trajectory(
            self.t[sl],
            self.y[sl],
            self.joint_names,
            self.kind,
            None if self.yd is None else self.yd[sl],
            None if self.ydd is None else self.ydd[sl],
        )

    def check_compatible(self, other: Trajectory, what: str = "trajectories") -> None:
        """Raise :class:`InvalidTrajectory` unless ``other`` has the same joints."""
        if self.n_dims != other.n_dims:
            raise InvalidTrajectory(
                f"{what} have different joint counts ({self.n_dims} vs {other.n_dims})"
            )
        if self.joint_names != other.joint_names:
            raise InvalidTrajectory(
                f"{what} have different joint names ({list(self.joint_names)} vs "
                f"{list(other.joint_names)})"
            )

    @classmethod
    def from_arrays(
        cls,
        t: Sequence[float] | FloatArray,
        y: Sequence[Sequence[float]] | FloatArray,
        joint_names: Sequence[str] = (),
        kind: TrajectoryKind = "demonstration",
    ) -> Trajectory:
        """Build from array-likes (convenience for scripts)."""
        return cls(np.asarray(t, float), np.asarray(y, float), tuple(joint_names), kind)
