"""DMP numerics: model, fitting, rollout, online stepping and correction interpretation."""

from dmp_teach.dmp.trajectory import TRAJECTORY_KINDS, Trajectory, TrajectoryKind

__all__ = ["TRAJECTORY_KINDS", "Trajectory", "TrajectoryKind"]
