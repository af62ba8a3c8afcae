"""Franka arms' joint names, limits and home pose, from Franka's datasheets.

Two models share the libfranka protocol: the **FR3** (Franka Research 3) and the **Panda**
(Franka Emika Robot). Their joint-space limits, as Franka publishes them ("Robot and interface
specifications", libfranka documentation), per joint 1…7:

========  ====================================================  =====================
model     quantity                                              values
========  ====================================================  =====================
FR3       q min (rad)        -2.7437 -1.7837 -2.9007 -3.0421 -2.8065  0.5445 -3.0159
FR3       q max (rad)         2.7437  1.7837  2.9007 -0.1518  2.8065  4.5169  3.0159
FR3       dq max (rad/s)      2.62    2.62    2.62    2.62    5.26    4.18    5.26
FR3       ddq max (rad/s²)   10      10      10      10      10      10      10
FR3       dddq max (rad/s³) 5000    5000    5000    5000    5000    5000    5000
Panda     q min (rad)        -2.8973 -1.7628 -2.8973 -3.0718 -2.8973 -0.0175 -2.8973
Panda     q max (rad)         2.8973  1.7628  2.8973 -0.0698  2.8973  3.7525  2.8973
Panda     dq max (rad/s)      2.1750  2.1750  2.1750  2.1750  2.6100  2.6100  2.6100
Panda     ddq max (rad/s²)   15       7.5    10      12.5    15      20      20
Panda     dddq max (rad/s³) 7500    3750    5000    6250    7500   10000   10000
========  ====================================================  =====================

The Panda's velocity, acceleration and jerk rows are also what franky 2.0 reports as
``Robot.joint_velocity_limit.max`` etc. (read from a franky-sim connection, 2026-12-16).

Cartesian limits of the tool (libfranka's ``rate_limiting.h``; checked on a Cartesian DMP's
poses before its inverse kinematics, :class:`~dmp_teach.robot.SupportsCartesianLimits`):

========  ===========================  ==========================
model     translation: m/s, m/s²       rotation: rad/s, rad/s²
========  ===========================  ==========================
FR3       3.0, 9.0                     2.5, 17.0
Panda     1.7, 13.0                    2.5, 25.0
========  ===========================  ==========================

franky 2.0 reports the Panda's row (``Robot.translation_velocity_limit.max`` 1.7 etc., read
from a franky-sim connection, 2026-12-25). The
home pose is Franka's "ready" pose ``(0, -π/4, 0, -3π/4, 0, π/2, π/4)``, inside both models'
ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import RobotError
from dmp_teach.robot import CartesianLimits, JointLimits

FloatArray = NDArray[np.float64]

#: Franka's "ready" pose (rad).
HOME_POSE: tuple[float, ...] = (
    0.0,
    -math.pi / 4,
    0.0,
    -3 * math.pi / 4,
    0.0,
    math.pi / 2,
    math.pi / 4,
)


@dataclass(frozen=True)
class FrankaModel:
    """One Franka arm model: its joint names and datasheet limits (7 joints each)."""

    name: str
    joint_prefix: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]
    cartesian: CartesianLimits

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``<prefix>_joint1`` … ``<prefix>_joint7``."""
        return tuple(f"{self.joint_prefix}_joint{i}" for i in range(1, 8))

    def limits(self) -> JointLimits:
        """The datasheet limits as :class:`~dmp_teach.robot.JointLimits` (fresh arrays)."""
        return JointLimits(
            lower=np.array(self.lower),
            upper=np.array(self.upper),
            velocity=np.array(self.velocity),
            acceleration=np.array(self.acceleration),
            jerk=np.array(self.jerk),
        )


MODELS: dict[str, FrankaModel] = {
    "fr3": FrankaModel(
        name="fr3",
        joint_prefix="fr3",
        lower=(-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159),
        upper=(2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159),
        velocity=(2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26),
        acceleration=(10.0,) * 7,
        jerk=(5000.0,) * 7,
        cartesian=CartesianLimits(3.0, 9.0, 2.5, 17.0),
    ),
    "panda": FrankaModel(
        name="panda",
        joint_prefix="panda",
        lower=(-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),
        upper=(2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),
        velocity=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
        acceleration=(15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
        jerk=(7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0),
        cartesian=CartesianLimits(1.7, 13.0, 2.5, 25.0),
    ),
}


def franka_model(name: str) -> FrankaModel:
    """The model called ``name`` (``"fr3"`` or ``"panda"``)."""
    try:
        return MODELS[name.lower()]
    except KeyError:
        raise RobotError(
            f"unknown Franka model {name!r}; choose one of {', '.join(MODELS)}", param="model"
        ) from None
