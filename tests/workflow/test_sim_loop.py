"""The full teaching loop on the real simulation, both scenarios (the paper's trial)."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.storage import Library
from dmp_teach.study.scripted import run_trial
from dmp_teach.workflow import CorrectionResult, EvaluationResult, MarkPlaced
from dmp_teach.workflow.station import open_station
from tests.workflow.conftest import Recorder


@pytest.mark.parametrize(("scenario", "seed"), [("A", 0), ("A", 7), ("B", 3)])
def test_paper_trial(scenario: str, seed: int, library: Library) -> None:
    station = open_station(
        library, robot_options={"scenario": scenario, "seed": seed}, operator_seed=seed
    )
    session = station.session
    assert station.driver is not None
    rec = Recorder()
    session.add_listener(rec)
    result = run_trial(station.driver, seed=seed)
    assert result.error is None
    # the deficient DMP failed the task, the modified one did it without collision
    assert result.initial is not None and not result.initial.success
    assert result.final is not None and result.final.success and not result.final.collision
    assert result.ok and session.state == "successful"
    first, second = result.dmp_ids
    assert [s.dmp.id for s in library.lineage(second)] == [first, second]
    (corr,) = rec.of(CorrectionResult)
    stored = library.get_correction(corr.correction_id)
    (mark,) = rec.of(MarkPlaced)
    assert stored.mark_sample == mark.sample == result.mark_sample
    assert stored.result_dmp_id == second and stored.parent_dmp_id == first
    evaluations = rec.of(EvaluationResult)
    assert stored.deficient_id == evaluations[0].trajectory_id
    assert library.get_trajectory(stored.corrective_id).kind == "corrective"
    # the mark was pressed on the way back along the executed path: y_cr[0] is near y_d[M]
    assert session.correction is not None and session.deficient is not None
    y_d = session.deficient.y
    y_cr0 = session.correction.y_cr[0]
    gap = np.linalg.norm(y_d[session.correction.cut_index] - y_cr0)
    assert gap == pytest.approx(session.correction.gap)
    assert gap < 0.15 and gap < 0.5 * np.linalg.norm(y_d[-1] - y_cr0)
    # measured and reported; how fast the correction is, is bench/bench_dmp.py's (a time bound
    # here failed on a loaded machine: 118 ms beside two busy loops)
    assert result.modify_ms > 0
    names = [e.name for e in library.load_session(session.session_id).events]
    assert names == [
        "created",
        "start_demonstration",
        "finish_demonstration",
        "fitted",
        "evaluate",
        "executed",
        "reject",
        "mark_separation",
        "finish_correction",
        "modified",
        "evaluate",
        "executed",
        "accept",
    ]
    station.close()


def test_repeated_correction_and_undo_on_the_simulation(library: Library) -> None:
    station = open_station(library, robot_options={"scenario": "A", "seed": 4}, operator_seed=4)
    session, operator = station.session, station.operator
    assert station.driver is not None and operator is not None
    result = run_trial(station.driver, seed=4)
    assert result.ok
    first, second = result.dmp_ids
    # correct the corrected DMP once more (the operator demonstrates the ending again)
    session.evaluate()
    session.reject()
    session.mark_separation(operator.correct(session.evaluation))
    session.finish_correction()
    third = session.dmp_id
    assert [s.dmp.id for s in library.lineage(third)] == [first, second, third]  # type: ignore[arg-type]
    assert library.get_dmp(third).name == library.get_dmp(first).name + " · corr 2"  # type: ignore[arg-type]
    session.evaluate()
    assert session.task_result is not None and session.task_result.success
    # undo twice: back to the DMP of the deficient demonstration, which fails again
    session.undo()
    session.undo()
    assert session.dmp_id == first and not session.is_valid("undo")
    session.evaluate()
    assert session.task_result is not None and not session.task_result.success
    station.close()
