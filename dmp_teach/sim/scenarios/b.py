"""Scenario B, "new obstacle": from the right, above an inserted button, to the leftmost case.

Three cases stand on an arc around the robot; a button is already placed in the middle and
right ones. Operator scripts (tip heights; ``OBSTACLE_TOP`` the top of the middle button):

* initial (deficient): taught in the old cell *without* the middle button: start (above the
  placed button at the right) → along the arc of the cases, lowered too early (tip 8–12 mm
  below the top of the middle button where it stands) → 15 mm above the left hole.
* correction: back approximately along the executed motion to before the lowering
  (y ≤ -0.15 m), mark, then over the middle button 16–24 mm higher than before (8–12 mm
  clearance), to 45 mm above the left hole and into it by feel, 30 mm deep.

Paper: 50 successful corrections of 50 attempts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from dmp_teach.sim.scenarios import CASE_TOP, OBSTACLE_TOP, PaperResult, Scenario, register

if TYPE_CHECKING:
    from dmp_teach.sim.operator import VirtualOperator
    from dmp_teach.sim.robot import HandScript

FloatArray = NDArray[np.float64]


def _arc(op: VirtualOperator, y: float, z: float) -> FloatArray:
    """Point at height ``z`` and sideways position ``y`` on the arc of the cases."""
    radius = float(np.linalg.norm(op.robot.case_positions()["mid"][:2]))
    return np.array([np.sqrt(radius**2 - y**2), y, z])


def deficient_demonstration(op: VirtualOperator) -> None:
    """Along the arc, lowered too early: taught with the middle button removed."""
    rng, robot = op.rng, op.robot
    cases = robot.case_positions()
    left, mid = cases["left"], cases["mid"]
    low = OBSTACLE_TOP - rng.uniform(0.008, 0.012)
    p0 = op.tip_now()
    pts = np.array(
        [
            p0,
            _arc(op, -0.17, p0[2] - 0.002),
            _arc(op, mid[1] - 0.05, low),
            _arc(op, mid[1] + 0.05, low - 0.003),
            _arc(op, left[1] - 0.08, CASE_TOP + 0.018),
            [left[0], left[1], CASE_TOP + 0.015],
        ]
    )
    present = robot.obstacle_present
    robot.obstacle_present = False  # taught in the old cell
    try:
        path = op.plan(pts, np.array([0.8, 1.2, 0.9, 1.2, 0.8]), delay=0.3)
        op.last = {"variant": "lowered-too-early", "low_tip_z": float(low)}
        op.lead(path, hold=0.4)
    finally:
        robot.obstacle_present = present


def still_good(op: VirtualOperator, tips: FloatArray) -> NDArray[np.bool_]:
    """The motion is still good on the right, before it was lowered (y <= -0.15 m)."""
    return np.asarray(tips[:, 1] <= -0.15)


def desired_ending(op: VirtualOperator, p1: FloatArray) -> HandScript:
    """From ``p1``: over the middle button with 8-12 mm clearance, into the left hole by feel."""
    cases = op.robot.case_positions()
    mid = cases["mid"]
    high = OBSTACLE_TOP + op.rng.uniform(0.008, 0.012)
    aim = op.believed_hole()
    pts = np.array(
        [
            p1,
            _arc(op, mid[1] - 0.10, high + 0.004),
            _arc(op, mid[1] + 0.05, high),
            [aim[0], aim[1], CASE_TOP + 0.045],
        ]
    )
    op.last["high_tip_z"] = float(high)
    noise = op.noise
    path = op.plan(
        pts,
        np.array([0.9, 1.2, 1.6]),
        overlap=0.25,
        jitter=0.0015,
        speed_spread=noise.speed_spread,
        tremor_mm=noise.tremor_mm,
    )
    return op.insert_by_feel(path.tip(path.end), aim, depth=0.030, before=path)


SCENARIO = register(
    Scenario(
        name="B",
        title="new obstacle",
        scene="scene_B.xml",
        target="left",
        start_tip=np.array([0.2911, -0.2443, 0.147]),
        deficient_demonstration=deficient_demonstration,
        still_good=still_good,
        desired_ending=desired_ending,
        paper=PaperResult(successful=50, attempts=50),
        obstacle="mid",
        description=(
            "Move from the right, above an inserted button, to the leftmost case; the initial "
            "demonstration was taught without the middle button and now hits it."
        ),
    )
)
