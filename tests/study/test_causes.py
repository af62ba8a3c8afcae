"""Why each method failed (the report's "why they failed" table, ``failure_causes``): one
cause per failed trial, the first that applies, named by the first thing hit."""

from __future__ import annotations

import numpy as np

from dmp_teach.sim import SimRobot
from dmp_teach.sim.checks import judge_execution
from dmp_teach.sim.scenarios import TaskCheck
from dmp_teach.study.causes import count_causes, failure_cause
from dmp_teach.study.experiment import ExperimentRun, summarize
from dmp_teach.study.outcomes import MethodOutcome, Trial
from dmp_teach.study.report import markdown
from dmp_teach.study.trial import EngineSteps, paper_trial


def _trial(seed: int, **outcome: object) -> Trial:
    trial = Trial("C", seed, "realistic")
    trial.outcomes["m"] = MethodOutcome("m", **outcome)  # type: ignore[arg-type]
    return trial


def test_one_cause_per_failed_trial_the_first_that_applies() -> None:
    hit = {"collision": True, "first_hit": "the wall beside the slot", "jammed": True}
    assert failure_cause(_trial(1, final_success=True), "m") is None
    assert failure_cause(_trial(2, **hit), "m") == "hit the wall beside the slot"  # not jam
    assert failure_cause(_trial(3, jammed=True), "m") == "jammed in the hole"
    assert failure_cause(_trial(4), "m") == "not inserted"
    refused = "CorrectionError: the corrective sample at the mark is 0.3 from the nearest"
    assert failure_cause(_trial(5, error=refused, **hit), "m") == (
        "the engine refused the correction"
    )
    limit = "LimitViolation: reference exceeds the velocity limit of yumi_joint_2_l"
    assert failure_cause(_trial(6, error=limit), "m") == "the arm's limits refused the motion"
    assert failure_cause(_trial(7, error="RobotError: lost"), "m") == "error (RobotError)"
    broken = _trial(8, final_success=True)
    broken.error = "SimulationUnstable: ..."
    assert failure_cause(broken, "m") == "the trial stopped with an error"
    lucky = _trial(9, final_success=True)
    lucky.initial_success = True  # a trial whose deficient DMP did the task does not count
    assert failure_cause(lucky, "m") == "the deficient DMP did the task"
    assert failure_cause(_trial(10, final_success=True), "other") == "the method did not run"
    # a success that is not counted is a failure with a cause: the causes add up to the
    # failures of the success count
    trials = [_trial(s, **hit) for s in range(3)] + [_trial(3), _trial(4, final_success=True)]
    causes = count_causes(trials, "m")
    assert causes == {"hit the wall beside the slot": 3, "not inserted": 1}
    assert list(causes) == ["hit the wall beside the slot", "not inserted"]  # most first
    stats = summarize(trials, "C", "m", "realistic")
    assert stats["failure_causes"] == causes
    assert sum(causes.values()) == stats["n"] - stats["successes"]


def test_the_task_check_names_the_first_thing_hit_not_the_first_name() -> None:
    tip = np.tile([0.0, 0.049, 0.0003], (100, 1))
    tcp = np.zeros((50, 3))
    hits = [(300, "peg", "table"), (650, "peg", "case_A_top_ny")]  # the table first in time
    result = judge_execution(
        tip,
        np.zeros(3),
        tcp,
        tcp,
        hits,
        stopped=False,
        target="A",
        task_check=TaskCheck(min_depth=0.015, max_lateral=0.004, hold_ticks=50),
        rate=250.0,
    )
    assert result.details["collision_geoms"] == ["case_A_top_ny", "table"]  # sorted
    assert result.details["first_collision_geom"] == "table"
    assert result.details["first_hit"] == "the table"


def test_a_correction_alone_hits_the_slots_wall_and_the_report_says_so() -> None:
    """C, one seed: `ycr-only` (a DMP of the correction after the mark, from the start) runs
    into the wall; the paired trial's `paper` goes through the slot."""
    robot = SimRobot("C")
    try:
        op = robot.virtual_operator(980001, noise="realistic")
        trial = Trial("C", 980001, "realistic")
        paper_trial(EngineSteps(robot, op, trial, ("paper", "ycr-only")))
    finally:
        robot.close()
    assert trial.error is None and not trial.initial_success
    assert trial.ok("paper"), trial.outcomes["paper"].summary
    ycr = trial.outcomes["ycr-only"]
    assert ycr.first_hit == "the wall beside the slot", ycr.summary
    assert ycr.summary.startswith("hit the wall beside the slot")
    assert failure_cause(trial, "ycr-only") == "hit the wall beside the slot"
    run = ExperimentRun(
        trials=[trial],
        scenarios=("C",),
        methods=("paper", "ycr-only"),
        noises=("realistic",),
        cell={},
        noise_params={},
        paper={},
    )
    text = markdown(run, command="dmp-teach experiment", wall_s=1.0, figures=())
    table = text.split("## Why they failed", 1)[1].split("## Failures", 1)[0]
    assert "| realistic | C | paper | 0 | – |" in table
    assert "| realistic | C | ycr-only | 1 | hit the wall beside the slot 1 |" in table
    assert trial.to_json("ycr-only")["first_hit"] == "the wall beside the slot"
