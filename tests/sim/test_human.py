"""The operator's noise model and inserting by feel (realistic cell)."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.errors import InvalidParameters
from dmp_teach.sim import SimRobot, human


def test_levels_are_ordered_and_named() -> None:
    ideal, real, clumsy = (human.noise_level(n) for n in ("ideal", "realistic", "clumsy"))
    assert ideal.mark_at_rest and not real.mark_at_rest and not clumsy.mark_at_rest
    for key in ("lateral_m", "speed_spread", "centre_m"):
        assert getattr(ideal, key) < getattr(real, key) < getattr(clumsy, key)
    assert ideal.mark_error_s == 0 < real.mark_error_s < clumsy.mark_error_s
    # ideal is the earlier experiment's operator: 3 mm jitter, ±15 % speed, aim ±1.5 mm
    assert (ideal.lateral_m, ideal.speed_spread, ideal.centre_m) == (0.003, 0.15, 0.0015)
    assert real.lateral_m == pytest.approx(0.010)  # "of the order of 1 cm"
    assert 2 * real.mark_error_s == pytest.approx(0.3)  # early or late by up to 0.3 s
    assert real.centre_m >= 0.0005  # at least the clearance
    assert real.to_json()["name"] == "realistic"
    with pytest.raises(InvalidParameters, match="unknown operator noise level 'sloppy'"):
        human.noise_level("sloppy")


def test_lateral_jitter_is_perpendicular_to_the_path_and_keeps_the_ends() -> None:
    rng = np.random.default_rng(1)
    pts = np.column_stack([np.linspace(0, 0.4, 9), np.zeros(9), np.zeros(9)])  # along x
    out = human.lateral_jitter(rng, pts, 0.01)
    np.testing.assert_array_equal(out[[0, -1]], pts[[0, -1]])
    np.testing.assert_allclose(out[:, 0], pts[:, 0], atol=1e-12)  # nothing along the path
    dev = np.linalg.norm(out[1:-1, 1:], axis=1)
    assert 0.003 < dev.mean() < 0.03 and dev.max() <= 2 * 0.01 * np.sqrt(2) + 1e-12
    assert np.all(human.clipped_normal(rng, 0.15, 1000) <= 0.3)


@pytest.mark.parametrize(("aim_mm", "searches"), [((0.0, 0.0), False), ((2.5, -2.0), True)])
def test_feel_insertion_finds_the_hole(aim_mm: tuple[float, float], searches: bool) -> None:
    robot = SimRobot("A")
    e = robot.hole_entry
    robot.reset(robot.ik_tip(e + np.array([0.02, 0.03, 0.08])))
    robot.start_lead_through()
    rng = np.random.default_rng(0)
    hand = human.FeelInsertion(
        robot,
        robot.time,
        robot.site_position("peg_tip"),
        e[:2] + 1e-3 * np.array(aim_mm),
        case_top=float(e[2]),
        depth=0.030,
        rng=rng,
    )
    robot.set_hand(hand)
    human.run_until_done(robot, hand, limit_s=20.0)
    demo = robot.stop_lead_through()
    tip = robot.site_positions(demo.y[-1:])[0] - e
    assert hand.phase == "hold" and hand.done_at is not None
    assert tip[2] < -0.028 and np.linalg.norm(tip[:2]) < 0.001  # in the hole, 28+ mm deep
    assert (hand.search_s > 0.2) == searches
