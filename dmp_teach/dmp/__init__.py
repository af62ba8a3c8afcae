"""DMP numerics: model, fitting, rollout, online stepping and correction interpretation.

Public names (stable): :class:`DMP`, :class:`DMPStepper`, :class:`Trajectory`, :func:`correct`,
:class:`CorrectionResult`, :func:`suggest_mark`, :func:`read_csv`, :func:`write_csv`.
The formulation is documented in :mod:`dmp_teach.dmp.model`, the correction in
:mod:`dmp_teach.dmp.correction`.
"""

from dmp_teach.dmp.model import DMP, FORMAT, FORMAT_VERSION, FORMULATION, DMPStepper
from dmp_teach.dmp.trajectory import TRAJECTORY_KINDS, Trajectory, TrajectoryKind

__all__ = [
    "DMP",
    "FORMAT",
    "FORMAT_VERSION",
    "FORMULATION",
    "TRAJECTORY_KINDS",
    "DMPStepper",
    "Trajectory",
    "TrajectoryKind",
]
