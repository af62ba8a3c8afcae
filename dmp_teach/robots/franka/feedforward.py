"""The torque feed-forward of an execution on a Franka: what the impedance controller would
otherwise have to take from the tracking error.

franky's joint impedance motion commands ``tau = K (q_r - q) + D (dq_r - dq) + tau_ff`` (plus
Coriolis; gravity is the arm's). With ``tau_ff = 0`` every torque the motion needs comes from a
tracking error: ``e ~ tau / K``. :class:`Feedforward` supplies two known parts of it from the
reference, sample by sample:

Inertia, always (an arm without a model: none)
    ``tau_ff = M(q_r) ddq_r``, ``M`` (7, 7) libfranka's mass matrix with the load set on the
    arm. Measured on franky-sim (the 3 s Cartesian motion of
    ``tests/robots/test_franka_sim_cartesian.py``, 2026-12-25): the tool's largest error
    1.12 -> 1.01-1.03 mm.
Joint friction, only when asked for (``--joint-friction franky-sim``)
    ``tau_ff += f_c tanh(dq_r / eps) + f_v dq_r`` per joint (:class:`JointFriction`). A Franka
    compensates its own joint friction: libfranka's torque commands are "without gravity and
    friction" (``franka::Torques``), so on an arm this stays off. franky-sim adds gravity but
    not friction to the commands, and its MuJoCo joints have Coulomb friction (``frictionloss``
    1.137 Nm on joints 1-4) and viscous damping: at ``K = 1000`` Nm/rad the Coulomb friction
    alone is 1.1 mrad of lag on each of joints 1-4. :func:`franky_sim_friction` reads those
    values from franky-sim's own model. Measured on the same motion: 1.01-1.03 -> 0.78 mm (0.09°),
    also beside two busy loops (franky-sim's lockstep clock). ``eps`` is franky's own default
    (:data:`FRICTION_SMOOTHING`), taken because it is the documented value, not picked by the
    result: a first trial with 0.01 rad/s had given 0.47 mm, then 0.03 was measured and kept.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import RobotError

FloatArray = NDArray[np.float64]

#: The joint friction models the opener's ``joint_friction=`` takes (``--joint-friction``).
FRICTION_CHOICES = ("none", "franky-sim")
#: Velocity (rad/s) over which the Coulomb term turns from ``-f_c`` to ``+f_c`` (``tanh``):
#: franky's own default for its friction compensation (``FrictionCompensationParams``).
FRICTION_SMOOTHING = 0.03


@dataclass(frozen=True)
class JointFriction:
    """Per-joint friction: Coulomb ``coulomb`` (Nm) and viscous ``viscous`` (Nm s/rad), each
    shape ``(7,)``; ``torque(dq) = coulomb tanh(dq / smoothing) + viscous dq``."""

    coulomb: FloatArray
    viscous: FloatArray
    smoothing: float = FRICTION_SMOOTHING

    def torque(self, dq: FloatArray) -> FloatArray:
        """The friction torque (Nm, shape ``(7,)``) at the joint velocities ``dq`` (7,)."""
        dq = np.asarray(dq, float)
        return self.coulomb * np.tanh(dq / self.smoothing) + self.viscous * dq


@dataclass(frozen=True)
class Feedforward:
    """``torque(q, dq, ddq) = M(q) ddq + friction.torque(dq)`` (module docstring), for the
    reference ``(q, dq, ddq)``, each shape ``(7,)``; a part that is ``None`` adds nothing."""

    inertia: Callable[[FloatArray], FloatArray] | None = None
    friction: JointFriction | None = None

    def torque(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        tau = np.zeros(len(q))
        if self.inertia is not None:
            tau += np.asarray(self.inertia(q), float) @ np.asarray(ddq, float)
        if self.friction is not None:
            tau += self.friction.torque(dq)
        return tau


def friction_model(name: str | None) -> JointFriction | None:
    """The friction model ``name`` of :data:`FRICTION_CHOICES` (``None``: ``"none"``).

    Raises
    ------
    RobotError
        An unknown name (``param="joint_friction"``), or ``franky-sim`` without franky-sim
        installed.
    """
    if name is None or name == "none":
        return None
    if name == "franky-sim":
        return franky_sim_friction()
    raise RobotError(
        f"joint friction must be one of {', '.join(FRICTION_CHOICES)}, got {name!r}",
        param="joint_friction",
    )


def franky_sim_friction() -> JointFriction:
    """franky-sim's joint friction: ``frictionloss`` and ``damping`` of ``fr3_joint1`` …
    ``fr3_joint7`` in its MuJoCo model (``franky_sim/assets/fr3.xml``; a joint without its own
    value takes the ``fr3`` default class's)."""
    try:
        import franky_sim
    except ImportError:
        raise RobotError(
            "joint friction 'franky-sim' reads franky-sim's model, but franky-sim is not "
            "installed (pip install franky-sim)",
            param="joint_friction",
        ) from None
    root = ET.parse(Path(franky_sim.__file__).parent / "assets" / "fr3.xml").getroot()
    default = root.find(".//default[@class='fr3']/joint")
    base = {} if default is None else default.attrib
    joints = {j.get("name"): j.attrib for j in root.iter("joint")}

    def value(j: int, key: str) -> float:
        return float(joints[f"fr3_joint{j}"].get(key, base.get(key, "0")))

    coulomb = np.array([value(j, "frictionloss") for j in range(1, 8)])
    viscous = np.array([value(j, "damping") for j in range(1, 8)])
    return JointFriction(coulomb, viscous)
