"""Contact forces on the arm, jam detection and the peg's tilt (the realistic cell's checks).

* **Contact force** (:func:`arm_contact_force`): the magnitude of the sum of all contact forces
  between arm geoms (gripper, peg, links) and the world, from MuJoCo's constraint solver
  (``mj_contactForce``, rotated from each contact frame to the world frame), in newtons.
* **Jam** (:func:`check_jam`): the arm presses with more than ``JAM_FORCE`` = 20 N for longer
  than ``JAM_TIME`` = 0.2 s while the peg tip moves less than ``JAM_PROGRESS`` = 1 mm (no
  progress: it neither slides nor goes deeper). 20 N is about twice what the operator's hand
  presses with while searching for the hole (``dmp_teach.sim.human``) and far above what a
  well-aligned peg needs (0 N: it drops in). The servoed arm's static stiffness at the peg tip
  is 3, 5 and 23 N/mm along x, y and z (measured: 10 N on the tip, 2 s of settling; docs/sim.md),
  so a reference ~1 mm into the case top or ~5 mm into a wall jams.
* **Tilt** (:func:`tilt_deg`): the angle between the peg's axis (the tcp frame's z axis) and
  the hole's axis (world -z), in degrees.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

JAM_FORCE = 20.0
JAM_TIME = 0.2
JAM_PROGRESS = 0.001
#: the peg's axis must be within this of the hole's (degrees) for an insertion
MAX_TILT_DEG = 3.0
#: the joint servo's design bandwidth (``yumi_arm.xml``: kp = M ω², kv = 2 M ω, ω = 2π·15 Hz,
#: M the joint-space inertia's diagonal at the nominal posture)
SERVO_BANDWIDTH_HZ = 15.0
#: measured static stiffness of the servoed arm at the peg tip along world x, y, z (N/mm)
TIP_STIFFNESS_N_PER_MM = (3.0, 5.0, 23.0)
PHYSICS_TIMESTEP_MS = 2.0


def arm_contact_force(model: mujoco.MjModel, data: mujoco.MjData, arm: NDArray[np.bool_]) -> float:
    """Magnitude (N) of the summed world-frame contact force between arm and world geoms.

    Parameters
    ----------
    arm : array of bool, shape (ngeom,)
        Which geoms belong to the arm (``checks.classify_geoms(...).arm``).
    """
    n = data.ncon
    if n == 0:
        return 0.0
    f6 = np.zeros(6)
    force = f6[:3]
    total = np.zeros(3)
    con = data.contact
    geoms = con.geom
    arm_1, arm_2 = arm[geoms[:, 0]], arm[geoms[:, 1]]
    on_2 = arm_2.tolist()
    # each contact frame's rows as a matrix, transposed (the same strided views as
    # frames[i].reshape(3, 3).T, so the same products)
    rotations = con.frame.reshape(-1, 3, 3).transpose(0, 2, 1)
    for i in np.flatnonzero(arm_1 != arm_2).tolist():  # the arm against the world, in order
        mujoco.mj_contactForce(model, data, i, f6)
        # the force acts on geom2 from geom1 along the frame; sign it as the world's push on the arm
        world = rotations[i] @ force
        if on_2[i]:
            total += world
        else:
            total -= world  # = total + (-world), exactly
    return math.sqrt(total.dot(total))  # np.linalg.norm's own sum and root, unwrapped


def check_jam(
    force: FloatArray,
    tip: FloatArray,
    rate: float,
    *,
    threshold: float = JAM_FORCE,
    duration: float = JAM_TIME,
    min_progress: float = JAM_PROGRESS,
) -> tuple[bool, int]:
    """Did the peg jam: force above ``threshold`` for ``duration`` without ``min_progress``?

    Parameters
    ----------
    force : array, shape (N,)
        Contact force magnitude per control tick (N).
    tip : array, shape (N, 3)
        Peg-tip positions per tick (m).
    rate : float
        Control rate (Hz).

    Returns
    -------
    jammed : bool
    first_tick : int
        Last tick of the first jammed window (``-1`` if none).
    """
    force = np.asarray(force, dtype=float)
    tip = np.asarray(tip, dtype=float)
    w = max(1, round(duration * rate))
    if force.shape[0] <= w:
        return False, -1
    high = force > threshold
    # run[k]: number of consecutive high ticks ending at k
    run = np.zeros(force.shape[0], dtype=int)
    count = 0
    for k, flag in enumerate(high):
        count = count + 1 if flag else 0
        run[k] = count
    for end in np.flatnonzero(run > w):
        k = int(end)
        moved = np.linalg.norm(tip[k - w : k + 1] - tip[k - w], axis=1).max()
        if moved < min_progress:
            return True, k
    return False, -1


def tilt_deg(axis: FloatArray) -> FloatArray:
    """Angle (degrees) between peg axes ``axis`` (N, 3) (unit, tcp z) and world -z."""
    axis = np.atleast_2d(np.asarray(axis, dtype=float))
    cos = np.clip(-axis[:, 2] / np.linalg.norm(axis, axis=1), -1.0, 1.0)
    return np.asarray(np.degrees(np.arccos(cos)))


def summarize(details: dict[str, Any]) -> str:
    """A short text of the force facts in ``details`` (peak force, jam)."""
    parts = [f"peak contact {details.get('peak_force_n', 0.0):.0f} N"]
    if details.get("jammed"):
        parts.append(f"jammed at t={details.get('jam_s', 0.0):.2f} s")
    return ", ".join(parts)
