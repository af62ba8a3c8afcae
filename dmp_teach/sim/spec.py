"""The simulated arm's datasheet: its joints and their limits (what :mod:`dmp_teach.robots.
franka.spec` is for the Franka). :class:`~dmp_teach.sim.robot.SimRobot` reports them as its
:class:`~dmp_teach.robot.JointLimits`; the arm's model file (``yumi_arm.xml``) names the same
joints in the same order.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

JOINT_NAMES: tuple[str, ...] = (
    "yumi_joint_1_l",
    "yumi_joint_2_l",
    "yumi_joint_7_l",
    "yumi_joint_3_l",
    "yumi_joint_4_l",
    "yumi_joint_5_l",
    "yumi_joint_6_l",
)
#: Velocity limits (rad/s): YuMi 180 deg/s for axes 1, 2, 7, 3 and 400 deg/s for 4, 5, 6.
VELOCITY_LIMITS: FloatArray = np.radians([180.0, 180.0, 180.0, 180.0, 400.0, 400.0, 400.0])
#: Acceleration limits (rad/s²). ABB publishes none for YuMi; these are the magnitudes Franka
#: publishes for its 7-joint arm of similar size (7.5-20 rad/s²): 15 for the four proximal axes
#: 1, 2, 7, 3 and 20 for the wrist axes 4, 5, 6. The simulated servo could give more (its
#: torque saturation over the worst-case joint inertia allows >= 67 rad/s² on axes 1 and 2),
#: so the limit, not the physics, is what refuses a too-fast reference. No jerk limit: the
#: simulated 250 Hz servo accepts a reference whose acceleration steps.
ACCELERATION_LIMITS: FloatArray = np.array([15.0, 15.0, 15.0, 15.0, 20.0, 20.0, 20.0])
