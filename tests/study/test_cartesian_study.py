"""The study with ``--formulation cartesian`` (issue 23 item 6): every DMP of the trial is a
Cartesian DMP fitted to the tool poses of the recordings and executed through the arm's inverse
kinematics; ``paper-shifted`` moves the paper's DMP's goal by the declared part offset."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp import CARTESIAN_FORMULATION
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.errors import InvalidParameters
from dmp_teach.study import experiment as ex
from dmp_teach.study import methods as mt
from dmp_teach.study.outcomes import Trial
from dmp_teach.study.trial import EngineSteps, paper_trial


def test_paper_shifted_is_named_only() -> None:
    assert "paper-shifted" not in mt.parse_methods("all")
    assert mt.parse_methods("paper,paper-shifted") == ("paper", "paper-shifted")


def test_a_cartesian_trial_with_the_part_moved_shifts_the_goal_by_the_offset() -> None:
    robot, op = ex._default_cell("A", 0, "realistic")
    offset = np.array([0.006, -0.008, 0.0])  # 10 mm, declared
    fit = {"formulation": CARTESIAN_FORMULATION}
    trial = Trial("A", 0, "realistic")
    steps = EngineSteps(robot, op, trial, ("paper-shifted",), fit, hole_offset=offset)
    try:
        paper_trial(steps)
        assert steps.dmp is not None and steps.dmp.formulation == CARTESIAN_FORMULATION
        assert steps.dmp.joint_names == POSE_NAMES and steps.deficient is not None
        assert steps.deficient.joint_names == robot.joint_names  # executed: joints, measured
        built = steps.built["paper-shifted"]
        assert built.dmp.formulation == CARTESIAN_FORMULATION and built.goal is not None
        np.testing.assert_allclose(built.goal[:3] - built.dmp.goal[:3], offset, atol=1e-12)
        np.testing.assert_allclose(built.goal[3:], built.dmp.goal[3:], atol=1e-12)
        outcome = trial.outcomes["paper-shifted"]
        assert outcome.error is None, outcome.error
        assert not trial.initial_success and outcome.final_success, outcome.summary
        # the same recordings with a joint DMP: the goal shift is refused, naming the option
        joint = EngineSteps(robot, op, Trial("A", 0, "realistic"), ("paper-shifted",), {})
        joint.dmp = mt.fit_dmp(steps.demonstration, {})  # type: ignore[arg-type]
        joint.deficient, joint.corrective, joint.mark = (
            steps.deficient,
            steps.corrective,
            steps.mark,
        )
        with pytest.raises(InvalidParameters, match="--formulation cartesian"):
            joint._build("paper-shifted")
    finally:
        robot.close()
