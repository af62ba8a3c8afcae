"""The task check speaks the operator's words: what was hit, in mm and seconds."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.sim.checks import describe_geom, judge_execution
from dmp_teach.sim.scenarios import TaskCheck


@pytest.mark.parametrize(
    ("geom", "target", "words"),
    [
        ("case_A_top_ny", "A", "the top of the case"),
        ("case_A_wall", "A", "the side of the case"),
        ("case_mid_top_px", "left", "the top of the middle case"),
        ("obstacle_mid_head", "left", "the button in the middle case"),
        ("hole_right_floor", "left", "the hole of the right case"),
        ("table", "A", "the table"),
        ("torso", "A", "the robot's body"),
    ],
)
def test_geoms_in_plain_words(geom: str, target: str, words: str) -> None:
    assert describe_geom(geom, target) == words


def _judge(tip_end: list[float], collisions: list[tuple[int, str, str]], **kw: object) -> str:
    """The summary of an execution whose tip rests at ``tip_end`` (hole entry at the origin)."""
    tip = np.tile(np.asarray(tip_end, dtype=float), (100, 1))
    tcp = np.zeros((50, 3))
    result = judge_execution(
        tip,
        np.zeros(3),
        tcp,
        tcp,
        collisions,
        stopped=bool(kw.get("stopped", False)),
        target="A",
        task_check=TaskCheck(min_depth=0.015, max_lateral=0.004, hold_ticks=50),
        rate=250.0,
    )
    return result.summary


def test_summaries_name_what_happened_in_mm_and_seconds() -> None:
    hit = [(650, "peg", "case_A_top_ny"), (700, "peg", "case_A_top_px")]
    text = _judge([0.0, 0.049, 0.0003], hit)
    assert text == (
        "hit the top of the case after 2.6 s; not inserted: the peg ended 49 mm beside the hole"
    )
    assert "0 mm below" not in text and "))" not in text and "case_A" not in text
    assert _judge([0.001, 0.0, 0.012], []) == "not inserted: the peg ended 12 mm above the hole"
    assert _judge([0.001, 0.0, -0.008], []) == (
        "not inserted: the peg went only 8 mm into the hole (15 mm needed)"
    )
    assert _judge([0.02, 0.0, 0.03], []) == (
        "not inserted: the peg ended 20 mm beside the hole, 30 mm above it"
    )
    assert _judge([0.001, 0.0, -0.03], []).startswith("inserted 30 mm deep, 1.0 mm off centre")
    assert _judge([0.001, 0.0, -0.03], [], stopped=True) == "stopped by the operator"
