"""The study's per-execution metrics: path length, junction peaks, the retained part's change
(sample by sample, and off the approved path), and one execution's task metrics into a
:class:`~dmp_teach.study.outcomes.MethodOutcome`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import Trajectory
from dmp_teach.study.outcomes import MethodOutcome
from dmp_teach.workflow.junction import distance_to_path

FloatArray = NDArray[np.float64]

#: metrics of the junction are taken within this time of it (s)
JUNCTION_WINDOW = 0.5


def tip_path(robot: Any, q: FloatArray) -> FloatArray:
    """Peg-tip positions (N, 3) along joint samples ``q`` (N, n) (the robot's kinematics)."""
    return np.asarray(robot.site_positions(q, "peg_tip"))


def path_length(tips: FloatArray) -> float:
    """Length (m) of the polyline ``tips`` (N, 3)."""
    return float(np.linalg.norm(np.diff(tips, axis=0), axis=1).sum()) if len(tips) > 1 else 0.0


def junction_peaks(reference: Trajectory, t_junction: float) -> tuple[float, float]:
    """Peak joint acceleration (rad/s²) and jerk (rad/s³) of ``reference`` within
    :data:`JUNCTION_WINDOW` of ``t_junction`` (finite differences on its own samples)."""
    t = reference.t - reference.t[0]
    h = float(np.median(np.diff(t)))
    acc = np.diff(reference.y, n=2, axis=0) / h**2
    jerk = np.diff(reference.y, n=3, axis=0) / h**3
    near_a = np.abs(t[1:-1] - t_junction) <= JUNCTION_WINDOW
    near_j = np.abs(t[1:-2] + h / 2 - t_junction) <= JUNCTION_WINDOW
    a = float(np.abs(acc[near_a]).max()) if near_a.any() else float("nan")
    j = float(np.abs(jerk[near_j]).max()) if near_j.any() else float("nan")
    return a, j


def _retained_samples(deficient: Trajectory, cut: int, before_blend: bool) -> int:
    """The last retained sample index compared by :func:`retained_change_mm`."""
    h = float(np.median(np.diff(deficient.t)))
    return max(1, cut - round(JUNCTION_WINDOW / h)) if before_blend else max(1, cut)


def retained_change_mm(
    robot: Any,
    reference: Trajectory,
    deficient: Trajectory,
    cut: int,
    *,
    before_blend: bool = False,
) -> float:
    """Largest peg-tip distance (mm) between ``reference`` and ``deficient``, sample by
    sample, over the **whole** retained part (the deficient samples up to the cut ``cut``:
    the part the operator approved). With ``before_blend`` only up to
    :data:`JUNCTION_WINDOW` before the cut (the part the default junction blend may not
    change; the junction itself is measured by :func:`junction_peaks`).

    ``reference`` is the method's DMP rolled out from the deficient trajectory's own start
    (so that the start configuration of the evaluation does not count as a change)."""
    return retained_changes_mm(robot, reference, deficient, cut, before_blend=(before_blend,))[0]


def retained_changes_mm(
    robot: Any,
    reference: Trajectory,
    deficient: Trajectory,
    cut: int,
    *,
    before_blend: tuple[bool, ...] = (False, True),
    deficient_tips: FloatArray | None = None,
    reference_tips: FloatArray | None = None,
) -> tuple[float, ...]:
    """:func:`retained_change_mm` for each ``before_blend`` value, the peg-tip paths computed
    once (``deficient_tips``: ``tip_path(robot, deficient.y)``, shape ``(N, 3)``, and
    ``reference_tips``: ``reference``'s up to at least the cut, when already known); the same
    numbers as separate calls (each row's distance is its own)."""
    lasts = [_retained_samples(deficient, cut, b) for b in before_blend]
    ns = [min(last + 1, reference.n_samples, deficient.n_samples) for last in lasts]
    n = max(ns)
    a = tip_path(robot, reference.y[:n]) if reference_tips is None else reference_tips[:n]
    b = tip_path(robot, deficient.y[:n]) if deficient_tips is None else deficient_tips[:n]
    dist = np.linalg.norm(a - b, axis=1)
    return tuple(1e3 * float(dist[:k].max()) for k in ns)


def retained_offpath_mm(
    robot: Any,
    reference: Trajectory,
    deficient: Trajectory,
    cut: int,
    *,
    deficient_tips: FloatArray | None = None,
    reference_tips: FloatArray | None = None,
) -> float:
    """How far (mm) the method's motion leaves the **approved path** over the retained part:
    the largest peg-tip distance from ``reference``'s samples ``0..cut`` to the deficient
    path's polyline over its samples ``0..cut``
    (:func:`~dmp_teach.workflow.junction.distance_to_path`), whatever the
    timing along it. :func:`retained_change_mm` compares sample by sample, so a motion on the
    same path but re-timed (the junction QP's velocity condition makes the blended part early,
    then slow) counts there and not here; a clearance beside the approved path is what this
    one measures. A motion that has run past the retained part's end by sample ``cut`` is off
    it by that much.

    ``reference`` is rolled out from the deficient start, as for :func:`retained_change_mm`;
    ``deficient_tips`` is ``tip_path(robot, deficient.y)`` (N, 3) and ``reference_tips``
    ``reference``'s up to at least the cut, when already known."""
    last = max(1, cut)
    n = min(last + 1, reference.n_samples)
    a = tip_path(robot, reference.y[:n]) if reference_tips is None else reference_tips[:n]
    b = tip_path(robot, deficient.y[: last + 1]) if deficient_tips is None else deficient_tips
    return 1e3 * float(distance_to_path(a, b[: last + 1]).max())


def demonstration_inserted(robot: Any, recording: Trajectory) -> tuple[bool, str]:
    """Did a demonstration (a corrective or a new one) end with the peg in the hole? Its last
    half second held at the task check's depth and lateral offset (the robot's scenario's
    ``task_check``: 25 mm, 1 mm); ``(ok, words)``."""
    check = robot.scenario.task_check
    tips = tip_path(robot, recording.y[-max(1, check.hold_ticks) :])
    e = np.asarray(robot.hole_entry, dtype=float)
    depth = e[2] - tips[:, 2]
    lateral = np.linalg.norm(tips[:, :2] - e[:2], axis=1)
    ok = bool(np.all(depth >= check.min_depth) and np.all(lateral <= check.max_lateral))
    words = f"ended {1e3 * depth[-1]:.0f} mm deep, {1e3 * lateral[-1]:.1f} mm off the hole's axis"
    return ok, words


def execute_into(
    robot: Any, q0: FloatArray, reference: Trajectory, outcome: MethodOutcome
) -> tuple[Trajectory, Any]:
    """Execute ``reference`` from ``q0`` and fill the task metrics of ``outcome``; returns the
    executed motion and the robot's task result."""
    robot.reset(q0)
    executed = robot.execute(reference)
    task = robot.task_result()
    d = task.details
    outcome.final_success = bool(task.success)
    outcome.collision = bool(task.collision)
    outcome.collision_bodies = list(d.get("collision_geoms", []))
    outcome.first_hit = d.get("first_hit")  # the task check's words for the first thing hit
    outcome.depth_mm = 1e3 * float(d.get("depth_m", float("nan")))
    outcome.lateral_mm = 1e3 * float(d.get("lateral_m", float("nan")))
    outcome.tilt_deg = float(d.get("tilt_deg", float("nan")))
    outcome.peak_force_n = float(d.get("peak_force_n", float("nan")))
    outcome.jammed = bool(d.get("jammed", False))
    tips = robot.last_log["tip"]
    outcome.path_length_m = path_length(tips)
    outcome.duration_s = float(reference.t[-1] - reference.t[0])
    outcome.summary = task.summary
    return executed, task
