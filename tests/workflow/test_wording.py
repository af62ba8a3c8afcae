"""The operator's words: demonstrations numbered in the order they were made, log lines and
advice in seconds (sample numbers only in the library view), no doubled brackets."""

from __future__ import annotations

import re

from dmp_teach.robot import TaskResult
from dmp_teach.storage import Library
from dmp_teach.ui import library_view
from dmp_teach.workflow import LogLine, TeachingSession
from dmp_teach.workflow.advice import next_step
from tests.workflow.conftest import Recorder, correct_once, demonstrate
from tests.workflow.fakes import FakeRobot, corrective_path, deficient_demo


def test_demonstrations_are_numbered_in_order_not_by_trajectory_id(
    session: TeachingSession, robot: FakeRobot, library: Library
) -> None:
    demonstrate(session, robot)
    first = session.dmp_id
    session.evaluate()  # an evaluation and a correction take trajectory ids in between
    correct_once(session, robot)
    session.start_demonstration()
    robot.lead(deficient_demo())
    session.finish_demonstration()
    second = session.dmp_id
    assert first is not None and second is not None
    names = {d.id: d.name for d in library.list_dmps()}
    cell = robot.cell
    demo_ids = [t.id for t in library.list_trajectories(kind="demonstration")]
    assert len(demo_ids) == 2 and demo_ids[1] > demo_ids[0] + 1  # ids were taken in between
    assert names[first] == f"{cell} demo 1"
    assert names[second] == f"{cell} demo 2"
    assert names[first + 1] == f"{cell} demo 1 · corr 1"
    # the trajectory id is the library's detail, in the DMP's context
    about = library.get_dmp(second).context.description
    assert about == f"fitted to demonstration trajectory {demo_ids[1]}"
    # a trashed demonstration keeps its number: the next one does not reuse it
    library.delete_dmp(second, force=True)
    session.start_demonstration()
    robot.lead(deficient_demo())
    session.finish_demonstration()
    assert library.get_dmp(session.dmp_id).name == f"{cell} demo 3"  # type: ignore[arg-type]


def test_log_lines_and_advice_speak_seconds(
    session: TeachingSession, robot: FakeRobot, library: Library, recorder: Recorder
) -> None:
    demonstrate(session, robot)
    session.evaluate()
    session.reject()
    assert session.evaluation is not None
    path, mark = corrective_path(session.evaluation, 0.5)
    robot.lead(path[: mark + 1])
    session.mark_separation()
    advice = str(next_step(session))
    t_mark = robot.recording().t[mark] - robot.recording().t[0]  # type: ignore[union-attr]
    assert f"Separation marked {t_mark:.2f} s into the correction." in advice, advice
    robot.lead(path[mark + 1 :])
    session.finish_correction()
    lines = [e.text for e in recorder.of(LogLine)]
    for line in lines:
        assert not re.search(r"\bsamples?\b|\bM=|y_d|y_cr", line), line
    assert f"separation marked {t_mark:.2f} s into the correction" in lines
    result = session.correction
    assert result is not None and session.deficient is not None
    kept = session.deficient.t[result.cut_index] - session.deficient.t[0]
    (made,) = [line for line in lines if " made from DMP " in line]
    assert f"kept the first {kept:.2f} s of the executed motion" in made, made
    assert f"your correction from {t_mark:.2f} s into it" in made, made
    # the library view keeps the samples
    panel = library_view.describe(library, session.dmp_id).plain  # type: ignore[arg-type]
    assert f"mark: sample {result.mark_index} (" in panel
    assert f"cut M: sample {result.cut_index} (" in panel


def test_a_task_summary_is_not_put_in_a_second_bracket(
    session: TeachingSession, robot: FakeRobot
) -> None:
    demonstrate(session, robot)
    session.evaluate()
    assert session.state == "awaiting_verdict"
    # the simulation's success summary ends in a bracket of its own
    session.task_result = TaskResult(True, summary="inserted 28 mm deep (peak contact 3 N)")
    session.proposed_success = True
    text = str(next_step(session))
    assert "succeeded: inserted 28 mm deep (peak contact 3 N)." in text, text
    assert "))" not in text
