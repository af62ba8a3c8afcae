"""Task checks of the simulated cell: insertion, collision and stuck detection.

Each check is a plain function of recorded arrays (or of one MuJoCo state), so it can be tested
on hand-placed states and reused on any execution log.

* **Insertion** (:func:`check_insertion`): with ``p`` the peg tip and ``e`` the hole entry
  (centre of the hole at the case top), the depth is ``d = e_z - p_z`` and the lateral offset
  ``r = ||p_xy - e_xy||``. The peg is inserted when ``d >= min_depth`` and ``r <= max_lateral``
  held for the last ``hold_ticks`` control ticks.
* **Collision** (:func:`over_the_limit`): one physical rule for every surface and every
  method, no names. The arm's total contact force (what a Franka's external-force estimate
  sees; :func:`dmp_teach.sim.contact.arm_contact_force`), averaged over ``FORCE_WINDOW`` =
  20 ms, must stay at or below ``FORCE_LIMIT`` = 20 N: the Cartesian force threshold libfranka's
  examples set with ``setCollisionBehavior`` (20 N along x, y and z), above which the arm stops
  with a reflex. The 20 ms mean is the same limit on the impulse: at most 0.4 N s in any 20 ms
  (a stiff contact's 2 ms spike alone does not count, a knock that carries momentum does).
  Touching a surface more gently is contact, not a collision, wherever it is (the case top
  while searching, the hole's wall, the slot's side). The contacts in the windows over the
  limit name what was hit (:func:`contacts` records every arm–world contact; without a force
  record every contact counts as over the limit). :func:`classify_geoms` still tells the
  arm's geoms from the world's (its roles by name remain for :func:`collision_contacts`, a
  diagnostic, not the verdict).
* **Stuck** (:func:`check_stuck`): the reference runs on but the arm does not follow: the
  Cartesian distance between the tcp of the reference and the measured tcp exceeds
  ``threshold`` for at least ``min_ticks`` consecutive ticks.

:func:`judge_execution` combines them into the robot's :class:`~dmp_teach.robot.TaskResult`:
a summary in the operator's words (what was hit, in mm and seconds; :func:`describe_geom`)
and the figures and geometry names in ``details``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.robot import TaskResult
from dmp_teach.sim import contact

if TYPE_CHECKING:
    from dmp_teach.sim.scenarios import TaskCheck

FloatArray = NDArray[np.float64]

#: geom roles
ROLE_NONE = 0  # arm geom, or a geom without contacts
ROLE_ALLOWED = 1  # inside of the target hole
ROLE_COLLISION = 2  # everything else in the world

#: the contact-force limit (N) on every contact, and the window it is averaged over (s)
FORCE_LIMIT = 20.0
FORCE_WINDOW = 0.02
#: Default thresholds (m, ticks at 250 Hz).
MIN_DEPTH = 0.025
MAX_LATERAL = 0.001
HOLD_TICKS = 50
STUCK_THRESHOLD = 0.010
STUCK_TICKS = 50


@dataclass(frozen=True)
class GeomRoles:
    """Per-geom classification of a compiled model.

    Attributes
    ----------
    arm : array of bool, shape (ngeom,)
        Geom belongs to the arm (incl. gripper and peg).
    role : array of int, shape (ngeom,)
        :data:`ROLE_ALLOWED` / :data:`ROLE_COLLISION` for world geoms, :data:`ROLE_NONE` else.
    names : tuple of str
        Geom names (``""`` for unnamed ones).
    """

    arm: NDArray[np.bool_]
    role: NDArray[np.int_]
    names: tuple[str, ...]


def classify_geoms(model: mujoco.MjModel, target_case: str) -> GeomRoles:
    """Classify the geoms of ``model`` for a task whose target hole is in ``target_case``."""
    arm_root = model.body("yumi_link_1_l").id
    names = tuple(model.geom(i).name for i in range(model.ngeom))
    arm = np.zeros(model.ngeom, dtype=bool)
    role = np.zeros(model.ngeom, dtype=int)
    for i in range(model.ngeom):
        body = int(model.geom_bodyid[i])
        is_arm = False
        while body > 0:
            if body == arm_root:
                is_arm = True
                break
            body = int(model.body_parentid[body])
        arm[i] = is_arm
        if not is_arm and (model.geom_contype[i] or model.geom_conaffinity[i]):
            allowed = names[i].startswith(f"hole_{target_case}_")
            role[i] = ROLE_ALLOWED if allowed else ROLE_COLLISION
    return GeomRoles(arm=arm, role=role, names=names)


def collision_contacts(data: mujoco.MjData, roles: GeomRoles) -> list[tuple[str, str]]:
    """Current contacts of arm geoms with collision-role geoms, as ``(arm geom, world geom)``."""
    n = data.ncon
    if n == 0:
        return []
    geom = np.asarray(data.contact.geom)[:n]
    out: list[tuple[str, str]] = []
    for g1, g2 in geom:
        if roles.arm[g1] and roles.role[g2] == ROLE_COLLISION:
            out.append((roles.names[g1], roles.names[g2]))
        elif roles.arm[g2] and roles.role[g1] == ROLE_COLLISION:
            out.append((roles.names[g2], roles.names[g1]))
    return out


def contacts(data: mujoco.MjData, roles: GeomRoles) -> list[tuple[str, str]]:
    """Current contacts of arm geoms with any world geom, as ``(arm geom, world geom)``."""
    n = data.ncon
    if n == 0:
        return []
    geom = np.asarray(data.contact.geom)[:n].tolist()  # Python ints: once per execution tick
    out: list[tuple[str, str]] = []
    for g1, g2 in geom:
        if roles.arm[g1] and not roles.arm[g2]:
            out.append((roles.names[g1], roles.names[g2]))
        elif roles.arm[g2] and not roles.arm[g1]:
            out.append((roles.names[g2], roles.names[g1]))
    return out


def over_the_limit(
    force: FloatArray,
    rate: float,
    *,
    limit: float = FORCE_LIMIT,
    window: float = FORCE_WINDOW,
) -> NDArray[np.bool_]:
    """Ticks (N,) inside a window of ``window`` seconds whose mean contact force exceeds
    ``limit`` (N): ``force`` (N,) per control tick at ``rate`` Hz."""
    force = np.asarray(force, dtype=float)
    w = max(1, round(window * rate))
    if force.shape[0] < w:
        return np.zeros(force.shape[0], dtype=bool)
    mean = np.convolve(force, np.ones(w) / w, mode="valid")  # window k covers k .. k + w - 1
    bad = np.zeros(force.shape[0], dtype=bool)
    for k in np.flatnonzero(mean > limit):
        bad[k : k + w] = True
    return bad


def insertion_state(tip: FloatArray, entry: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Depth ``e_z - p_z`` and lateral offset ``||p_xy - e_xy||`` of peg tips.

    Parameters
    ----------
    tip : array, shape (N, 3) or (3,)
        Peg tip positions.
    entry : array, shape (3,)
        Hole entry (centre of the hole at the case top).

    Returns
    -------
    depth, lateral : arrays, shape (N,)
    """
    tip = np.atleast_2d(np.asarray(tip, dtype=float))
    entry = np.asarray(entry, dtype=float)
    depth = entry[2] - tip[:, 2]
    lateral = np.linalg.norm(tip[:, :2] - entry[:2], axis=1)
    return depth, lateral


def check_insertion(
    tip: FloatArray,
    entry: FloatArray,
    *,
    min_depth: float = MIN_DEPTH,
    max_lateral: float = MAX_LATERAL,
    hold_ticks: int = HOLD_TICKS,
) -> tuple[bool, float, float]:
    """Is the peg inserted (deep enough, centred) for the last ``hold_ticks`` samples?

    Parameters
    ----------
    tip : array, shape (N, 3)
        Peg tip positions at the control ticks.
    entry : array, shape (3,)
        Hole entry.

    Returns
    -------
    inserted : bool
    depth, lateral : float
        Depth and lateral offset at the last sample (m).
    """
    depth, lateral = insertion_state(tip, entry)
    tail = slice(max(0, depth.shape[0] - hold_ticks), None)
    ok = (
        depth.shape[0] >= hold_ticks
        and bool(np.all(depth[tail] >= min_depth))
        and bool(np.all(lateral[tail] <= max_lateral))
    )
    return ok, float(depth[-1]), float(lateral[-1])


def check_stuck(
    reference_tcp: FloatArray,
    measured_tcp: FloatArray,
    *,
    threshold: float = STUCK_THRESHOLD,
    min_ticks: int = STUCK_TICKS,
) -> tuple[bool, int, float]:
    """Did the arm stop following its reference?

    Parameters
    ----------
    reference_tcp, measured_tcp : arrays, shape (N, 3)
        tcp positions of the reference joints (forward kinematics) and of the measured ones.

    Returns
    -------
    stuck : bool
        ``||ref - meas|| > threshold`` for ``min_ticks`` consecutive ticks.
    first_tick : int
        Tick at which the first such run started (``-1`` if none).
    max_error : float
        Largest distance (m).
    """
    err = np.linalg.norm(np.asarray(reference_tcp) - np.asarray(measured_tcp), axis=1)
    over = err > threshold
    run = 0
    for k, flag in enumerate(over):
        run = run + 1 if flag else 0
        if run >= min_ticks:
            return True, k - run + 1, float(err.max())
    return False, -1, float(err.max()) if err.size else 0.0


_SIDES = {"left": "left", "mid": "middle", "right": "right"}


def describe_geom(name: str, target: str) -> str:
    """A world geom in the operator's words: ``"case_A_top_ny"`` → ``"the top of the case"``.

    Parameters
    ----------
    name : str
        Geom name (its role prefix: ``case_<case>_top*``, ``case_<case>_*``,
        ``hole_<case>_*``, ``obstacle_<case>*``, ``table``, ``torso``).
    target : str
        The task's target case; in a cell with one case it is just "the case".
    """

    def which(case: str) -> str:
        if case == target and case not in _SIDES:
            return "the case"
        return f"the {_SIDES.get(case, case)} case"

    parts = name.split("_")
    if parts[0] == "case" and len(parts) >= 3:
        where = "top" if parts[2] == "top" else "side"
        return f"the {where} of {which(parts[1])}"
    if parts[0] == "hole" and len(parts) >= 2:
        return f"the hole of {which(parts[1])}"
    if parts[0] == "fixture":
        return "the wall beside the slot"
    if parts[0] == "obstacle" and len(parts) >= 2:
        return f"the button in {which(parts[1])}"
    return {"table": "the table", "torso": "the robot's body"}.get(name, name.replace("_", " "))


def _not_inserted(depth: float, lateral: float, task_check: TaskCheck) -> str:
    """Why the peg is not in, in mm (never "0 mm below"): beside, above, or not deep enough."""
    mm = 1000.0
    if lateral > task_check.max_lateral:
        text = f"not inserted: the peg ended {lateral * mm:.0f} mm beside the hole"
        if depth < -0.001:
            text += f", {-depth * mm:.0f} mm above it"
        return text
    if depth < 0.0005:
        return f"not inserted: the peg ended {max(-depth, 0.0) * mm:.0f} mm above the hole"
    if depth >= task_check.min_depth:
        return "not inserted: the peg did not stay in the hole until the end"
    return (
        f"not inserted: the peg went only {depth * mm:.0f} mm into the hole "
        f"({task_check.min_depth * mm:.0f} mm needed)"
    )


def judge_execution(
    tip: FloatArray,
    entry: FloatArray,
    reference_tcp: FloatArray,
    measured_tcp: FloatArray,
    collisions: list[tuple[int, str, str]],
    *,
    stopped: bool,
    target: str,
    task_check: TaskCheck,
    rate: float,
    force: FloatArray | None = None,
    axis: FloatArray | None = None,
) -> TaskResult:
    """The verdict on one execution: insertion, tilt, jam, collision, stuck; worded for the
    operator. Success: inserted (depth and lateral offset), the peg's axis within
    ``contact.MAX_TILT_DEG`` of the hole's, no jam (:func:`dmp_teach.sim.contact.check_jam`),
    no contact over the force limit anywhere (:func:`over_the_limit`), not stopped.

    Parameters
    ----------
    tip : array, shape (N, 3)
        Peg tip at every control tick.
    entry : array, shape (3,)
        The target hole's entry.
    reference_tcp, measured_tcp : arrays, shape (K, 3)
        tcp of the reference and the measured tcp, every second tick (for :func:`check_stuck`).
    collisions : list of (tick, arm geom, world geom)
        Contacts seen during the execution; with ``force`` only those in a window over the
        force limit count (:func:`over_the_limit`), without it every one.
    stopped : bool
        The execution was stopped before its end.
    target : str
        The target case (for the words).
    task_check : TaskCheck
        Insertion thresholds.
    rate : float
        Control rate (Hz) of ``tip``'s ticks.
    force : array, shape (N,), optional
        Contact force on the arm per tick (N); without it there is no jam check.
    axis : array, shape (N, 3), optional
        The peg's axis (tcp z) per tick; without it there is no tilt check.
    """

    inserted, depth, lateral = check_insertion(
        tip,
        entry,
        min_depth=task_check.min_depth,
        max_lateral=task_check.max_lateral,
        hold_ticks=task_check.hold_ticks,
    )
    stuck, stuck_tick, max_err = check_stuck(
        reference_tcp, measured_tcp, min_ticks=STUCK_TICKS // 2
    )
    if force is not None and len(force):
        bad = over_the_limit(force, rate)
        collisions = [c for c in collisions if c[0] < len(bad) and bad[c[0]]]
    bodies = sorted({b for _, _, b in collisions})
    first_hit = collisions[0][0] / rate if collisions else None
    tilt = float(contact.tilt_deg(axis[-1:])[0]) if axis is not None and len(axis) else 0.0
    jammed, jam_tick = (False, -1) if force is None else contact.check_jam(force, tip, rate)
    peak = float(np.max(force)) if force is not None and len(force) else 0.0
    w = max(1, round(FORCE_WINDOW * rate))
    peak_mean = (
        float(np.convolve(force, np.ones(w) / w, mode="valid").max())
        if force is not None and len(force) >= w
        else peak
    )
    upright = tilt <= contact.MAX_TILT_DEG
    success = inserted and upright and not jammed and not collisions and not stopped
    if success:
        summary = (
            f"inserted {depth * 1000:.0f} mm deep, {lateral * 1000:.1f} mm off centre "
            f"(peak contact {peak:.0f} N)"
        )
    else:
        parts = []
        if collisions:
            hit = list(dict.fromkeys(describe_geom(b, target) for _, _, b in collisions))
            parts.append(f"hit {' and '.join(hit[:2])} after {first_hit:.1f} s")
            if force is not None and len(force):
                parts[-1] += f" ({peak_mean:.0f} N over 20 ms, {FORCE_LIMIT:.0f} N allowed)"
        if jammed:
            parts.append(f"jammed after {jam_tick / rate:.1f} s (up to {peak:.0f} N)")
        if inserted and not upright:
            parts.append(f"the peg ended tilted {tilt:.1f}° in the hole")
        if stuck:
            parts.append(f"stuck after {2 * stuck_tick / rate:.1f} s")
        if stopped:
            parts.append("stopped by the operator")
        if not inserted:
            parts.append(_not_inserted(depth, lateral, task_check))
        summary = "; ".join(parts)
    return TaskResult(
        success=success,
        collision=bool(collisions),
        stuck=stuck,
        summary=summary,
        details={
            "depth_m": depth,
            "lateral_m": lateral,
            "inserted": inserted,
            "tilt_deg": tilt,
            "peak_force_n": peak,
            "peak_force_20ms_n": peak_mean,
            "force_limit_n": FORCE_LIMIT,
            "jammed": jammed,
            "jam_s": jam_tick / rate if jammed else None,
            "max_tracking_error_m": max_err,
            "collision_geoms": bodies,
            "first_collision_geom": collisions[0][2] if collisions else None,
            "first_hit": describe_geom(collisions[0][2], target) if collisions else None,
            "first_collision_s": first_hit,
            "stopped": stopped,
        },
    )
