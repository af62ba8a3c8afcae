"""Sampled joint trajectories: the common currency of recording, fitting and correction.

A :class:`Trajectory` holds timestamps ``t`` with shape ``(n_samples,)`` and joint positions ``y``
with shape ``(n_samples, n_dims)``; optionally velocities ``yd`` and accelerations ``ydd`` of the
same shape as ``y`` (a DMP rollout provides them, a recording does not).
"""

from __future__ import annotations

import math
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

    def select(self, names: Sequence[str]) -> Trajectory:
        """The joints ``names`` (in that order) of this trajectory.

        Raises
        ------
        InvalidTrajectory
            A name that is not a joint of this trajectory, or a name given twice
            (``param="joints"``).
        """
        names = tuple(names)
        missing = [n for n in names if n not in self.joint_names]
        if missing or not names or len(set(names)) != len(names):
            why = f"no joint {missing[0]!r}" if missing else "each joint must be named once"
            raise InvalidTrajectory(
                f"{why}; the joints are {', '.join(self.joint_names)}", param="joints"
            )
        cols = [self.joint_names.index(n) for n in names]
        return Trajectory(
            self.t,
            self.y[:, cols],
            names,
            self.kind,
            None if self.yd is None else self.yd[:, cols],
            None if self.ydd is None else self.ydd[:, cols],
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


# --------------------------------------------------------------------------------------------
# bounds on recordings (docs/limits.md)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RecordingLimits:
    """Bounds that keep the work on one recording small (memory well under 1 GB, seconds).

    The fit resamples a recording onto a uniform grid with its median sample period (see
    :mod:`dmp_teach.dmp.smoothing`), so its cost is set by the **grid samples**
    ``duration / median period + 1``, not by the number of rows: one wrong timestamp (a gap of
    1e6 s at 250 Hz) asks for 2.5e8 grid samples. Every bound is checked before any work.
    The defaults are documented in ``docs/limits.md`` with the measurements behind them.
    """

    min_rate_hz: float = 5.0
    """Lowest median sample rate (a recording at 1 sample per second is not a motion)."""
    max_rate_hz: float = 10_000.0
    """Highest median sample rate (robot controllers stream at 1 kHz; 10x margin)."""
    max_gap_s: float = 1.0
    """Longest time between two consecutive samples."""
    max_duration_s: float = 600.0
    """Longest recording (10 minutes)."""
    max_abs_time_s: float = 1e10
    """Largest timestamp magnitude (Unix times are ~1.8e9 s)."""
    max_abs_position: float = 1e6
    """Largest position magnitude (rad or m; larger values are not joint positions)."""
    max_joints: int = 256
    """Most joints (columns)."""
    max_grid_values: int = 2_000_000
    """Most ``grid samples x joints`` (each array of the fit is 8 bytes times this)."""
    max_grid_samples: int = 250_000
    """Most grid samples (e.g. 16 min at 250 Hz, 4 min at 1 kHz)."""
    max_design_entries: int = 12_000_000
    """Most entries of the fit's design matrix ``1.5 x grid samples x n_basis`` (96 MB)."""


RECORDING_LIMITS = RecordingLimits()
"""The bounds the command line applies unless forced."""


def grid_samples(traj: Trajectory) -> int:
    """Samples of the uniform grid the fit resamples ``traj`` to (``duration / median
    period + 1``, as :func:`dmp_teach.dmp.smoothing.resample_uniform`); a float-safe
    estimate (capped at 2**62) for absurd timestamps."""
    if traj.n_samples < 2:
        return traj.n_samples
    ratio = traj.duration / traj.sample_period
    return int(min(ratio, 2.0**62)) + 1 if math.isfinite(ratio) else 2**62


def check_recording(
    traj: Trajectory,
    *,
    n_basis: int | None = None,
    limits: RecordingLimits = RECORDING_LIMITS,
    force: bool = False,
) -> None:
    """Refuse a recording whose processing would be huge, before any work is done.

    Parameters
    ----------
    traj : Trajectory
        The recording; ``t`` shape (N,), ``y`` shape (N, n_dims).
    n_basis : int, optional
        Basis functions per joint of the fit it is for (bounds the design matrix).
    limits : RecordingLimits
    force : bool
        Skip every check (the caller takes the memory and time it needs).

    Raises
    ------
    InvalidTrajectory
        One line naming the bound, the value found and where (``param="force"``).
    """
    if force:
        return
    problem = _bound_problem(traj, n_basis, limits)
    if problem is not None:
        raise InvalidTrajectory(problem + " (limits: docs/limits.md)", param="force")


def _bound_problem(traj: Trajectory, n_basis: int | None, lim: RecordingLimits) -> str | None:
    """The first bound ``traj`` exceeds, worded for the user, or ``None``."""
    t, y = traj.t, traj.y
    big_t = float(np.max(np.abs(t)))
    if big_t > lim.max_abs_time_s:
        return f"timestamps reach {big_t:.3g} s; at most {lim.max_abs_time_s:.0e} s are accepted"
    big_y = float(np.max(np.abs(y)))
    if big_y > lim.max_abs_position:
        return (
            f"positions reach {big_y:.3g}; joint positions (rad or m) above "
            f"{lim.max_abs_position:.0e} are refused"
        )
    if traj.n_dims > lim.max_joints:
        return f"{traj.n_dims} joints; at most {lim.max_joints} are accepted"
    if traj.n_samples < 2:
        return None
    steps = np.diff(t)
    k = int(np.argmax(steps))
    if steps[k] > lim.max_gap_s:
        return (
            f"{steps[k]:.4g} s pass between samples {k} and {k + 1} (t = {t[k]:.6g} and "
            f"{t[k + 1]:.6g} s); gaps of at most {lim.max_gap_s:g} s are accepted "
            "(a wrong timestamp? are they in seconds?)"
        )
    if traj.duration > lim.max_duration_s:
        return (
            f"the recording lasts {traj.duration:.4g} s; at most {lim.max_duration_s:g} s "
            "are accepted (are the timestamps in seconds?)"
        )
    rate = 1.0 / traj.sample_period
    if not lim.min_rate_hz <= rate <= lim.max_rate_hz:
        return (
            f"the median sample rate is {rate:.4g} Hz; rates from {lim.min_rate_hz:g} to "
            f"{lim.max_rate_hz:g} Hz are accepted (are the timestamps in seconds?)"
        )
    n_grid = grid_samples(traj)
    if n_grid > lim.max_grid_samples or n_grid * traj.n_dims > lim.max_grid_values:
        return (
            f"the recording resamples to {n_grid:.3g} samples x {traj.n_dims} joints "
            f"(duration / median period); at most {lim.max_grid_samples:.3g} samples and "
            f"{lim.max_grid_values:.3g} values are accepted"
        )
    if n_basis is not None and 1.5 * n_grid * n_basis > lim.max_design_entries:
        return (
            f"fitting {n_basis} basis functions to {n_grid:.3g} samples needs a "
            f"{1.5 * n_grid * n_basis:.3g}-entry design matrix; at most "
            f"{lim.max_design_entries:.3g} are accepted (use fewer basis functions)"
        )
    return None
