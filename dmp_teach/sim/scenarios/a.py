"""Scenario A, "inadequate precision": put the stop button into the hole of a yellow case.

The case's hole is ~250 mm sideways and ~175 mm down from the start. Operator scripts (tip
heights relative to the case top ``CASE_TOP`` = 70 mm; ``e`` the target hole entry):

* initial (deficient): start → 60 mm above a point 35–50 mm past (or, with probability 1/2,
  short of) the hole → down onto the case top (the hand presses 6 mm into it; the peg rests on
  the case).
* correction: back approximately along the executed motion until the tip is ~90 mm above the
  case, mark, then to 50 mm above where the operator believes the hole is and into it by feel,
  30 mm deep (:meth:`~dmp_teach.sim.operator.VirtualOperator.insert_by_feel`).

Paper: 50 successful corrections of 50 attempts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from dmp_teach.sim.scenarios import CASE_TOP, PaperResult, Scenario, register

if TYPE_CHECKING:
    from dmp_teach.sim.operator import VirtualOperator
    from dmp_teach.sim.robot import HandScript

FloatArray = NDArray[np.float64]


def deficient_demonstration(op: VirtualOperator) -> None:
    """Down onto the case top 35–50 mm past (overshoot) or short of (undershoot) the hole."""
    rng, e = op.rng, op.robot.hole_entry
    over = bool(rng.random() < 0.5)
    miss = rng.uniform(0.035, 0.050) * (-1.0 if over else 1.0)
    land = np.array([e[0] + rng.normal(0, 0.002), e[1] + miss, e[2]])
    p0 = op.tip_now()
    up, down = np.array([0.0, 0.0, 0.06]), np.array([0.0, 0.0, -0.006])
    path = op.plan(np.array([p0, land + up, land + down]), np.array([2.2, 1.2]), delay=0.3)
    op.last = {"variant": "overshoot" if over else "undershoot", "miss_m": float(miss)}
    op.lead(path, hold=0.5)


def still_good(op: VirtualOperator, tips: FloatArray) -> NDArray[np.bool_]:
    """The motion is still good while the tip is more than 90 mm above the case top."""
    return np.asarray(tips[:, 2] > CASE_TOP + 0.09)


def desired_ending(op: VirtualOperator, p1: FloatArray) -> HandScript:
    """From ``p1``: 50 mm above the hole, then into it by feel, 30 mm deep."""
    aim = op.believed_hole()
    above = np.array([aim[0], aim[1], CASE_TOP + 0.05])
    dur = np.array([max(0.8, float(np.linalg.norm(above - p1)) / 0.12)])
    noise = op.noise
    path = op.plan(
        np.array([p1, above]),
        dur,
        jitter=0.0,
        speed_spread=noise.speed_spread,
        tremor_mm=noise.tremor_mm,
    )
    return op.insert_by_feel(path.tip(path.end), aim, depth=0.030, before=path)


SCENARIO = register(
    Scenario(
        name="A",
        title="inadequate precision",
        scene="scene_A.xml",
        target="A",
        start_tip=np.array([0.36, 0.15, 0.217]),
        deficient_demonstration=deficient_demonstration,
        still_good=still_good,
        desired_ending=desired_ending,
        paper=PaperResult(successful=50, attempts=50),
        description=(
            "Place the stop button in the hole of a yellow case; the deficient demonstration "
            "ends 35-50 mm past the hole or short of it."
        ),
    )
)
