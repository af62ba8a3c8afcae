"""``--back-off robot`` in the study (issue 27): the robot retraces the executed motion while
the virtual operator holds the key, the operator lets go where it *sees* the motion was still
good, the release is the mark, and the effort counts only what the hand led."""

from __future__ import annotations

import numpy as np

from dmp_teach.sim import SimRobot
from dmp_teach.study.metrics import path_length, tip_path
from dmp_teach.study.outcomes import Trial
from dmp_teach.study.trial import EngineSteps, hand_effort, paper_trial


def test_the_robot_backs_off_the_operator_releases_on_sight_and_the_hand_effort_drops() -> None:
    robot = SimRobot("A")
    op = robot.virtual_operator(5000, noise="realistic")
    trial = Trial("A", 5000, "realistic")
    steps = EngineSteps(robot, op, trial, ("paper",), back_off="robot")
    paper_trial(steps)
    assert trial.error is None and trial.initial_success is False
    status = robot.back_off_status()
    corrective, deficient = steps.corrective, steps.deficient
    assert corrective is not None and deficient is not None
    # the release is the mark, where the operator saw the tool still good (one reaction time
    # and a deceleration further back: the true tip there is still good too)
    assert status is not None and status.reason == "released"
    assert op.last["back_off"] == "robot"
    assert trial.mark_sample == op.last["mark_sample"] == status.stop_sample
    tip = robot.site_positions(corrective.y[trial.mark_sample][None, :], "peg_tip")
    assert bool(robot.scenario.still_good(op, tip)[0])
    # the effort: the corrective recording without the robot's part
    a, b = status.start_sample, status.stop_sample
    outcome = trial.outcomes["paper"]
    robot_s = float(corrective.t[b] - corrective.t[a])
    assert robot_s > 2.0
    assert abs(outcome.effort_s - (corrective.duration - robot_s)) < 1e-9
    # after the mark (the release) the hand demonstrates the ending: all of the hand time
    # but the moment before the back-off key went down
    ending = float(corrective.t[-1] - corrective.t[b])
    assert outcome.effort_ending_s == ending
    assert abs(outcome.effort_s - ending - float(corrective.t[a] - corrective.t[0])) < 1e-9


def test_hand_effort_leaves_out_the_robot_span() -> None:
    robot = SimRobot("A")
    q0 = robot.start_configuration()
    q1 = robot.ik_tip(robot.site_position("peg_tip") + np.array([0.0, -0.1, 0.0]))
    t = np.arange(501) / 250.0
    y = q0 + (t / t[-1])[:, None] * (q1 - q0)
    from dmp_teach.dmp.trajectory import Trajectory

    rec = Trajectory(t, y, robot.joint_names, "corrective")
    full_s, full_m = hand_effort(robot, rec, None)
    assert full_s == 2.0 and abs(full_m - path_length(tip_path(robot, y))) < 1e-12
    part_s, part_m = hand_effort(robot, rec, (100, 300))
    assert abs(part_s - 1.2) < 1e-9
    tips = tip_path(robot, y)
    assert abs(part_m - (path_length(tips[:101]) + path_length(tips[300:]))) < 1e-12
    assert part_m < 0.7 * full_m


def test_the_hand_time_after_the_mark_is_the_endings_with_the_hand_back_off() -> None:
    robot = SimRobot("A")
    op = robot.virtual_operator(5001, noise="realistic")
    trial = Trial("A", 5001, "realistic")
    steps = EngineSteps(robot, op, trial, ("paper", "reteach"), back_off="hand", mark_delay_s=0.4)
    paper_trial(steps)
    corrective = steps.corrective
    assert trial.error is None and corrective is not None
    paper = trial.outcomes["paper"]
    mark = trial.operator_mark_sample  # the operator's own press, not the moved one
    assert mark is not None and trial.mark_sample == mark + 100
    assert paper.effort_ending_s == float(corrective.t[-1] - corrective.t[mark])
    # the way back to the mark is the rest of the hand time, and it is led by hand here
    assert paper.effort_s == float(corrective.t[-1] - corrective.t[0])
    assert 1.0 < paper.effort_s - paper.effort_ending_s < paper.effort_s
    assert np.isnan(trial.outcomes["reteach"].effort_ending_s)  # no mark in a new demonstration
