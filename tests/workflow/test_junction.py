"""After a correction the session says how far the junction moved the approved motion off
its path at the tool (``workflow.junction``): checked against an independent computation, and
the lead-back by hand against the robot's back-off (which retraces the executed path)."""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dmp_teach.sim import SimRobot
from dmp_teach.storage import Library
from dmp_teach.workflow import LogLine, TeachingSession
from dmp_teach.workflow.junction import kept_motion_moved_mm
from dmp_teach.workflow.operator import OperatorDriver
from tests.workflow.fakes import FakeRobot

MOVED = re.compile(r"the junction moved the kept motion up to (\d+\.\d) mm off the executed path")


class _ToolIsTheFirstThreeJoints:
    def positions(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float)[:, :3]


class _RobotWithATool(FakeRobot):
    def tool_kinematics(self) -> _ToolIsTheFirstThreeJoints:
        return _ToolIsTheFirstThreeJoints()

    def tool_target(self) -> None:
        return None


def _line_and_bump(height: float) -> SimpleNamespace:
    k = np.arange(400)
    y_dr = np.column_stack([0.001 * k, np.zeros(400), np.zeros(400), np.full(400, 0.3)])
    y_m = y_dr.copy()
    y_m[:, 1] = height * np.exp(-0.5 * ((k - 390) / 8.0) ** 2)  # bent near the end (the cut)
    return SimpleNamespace(y_dr=y_dr, y_m=y_m)


def test_the_moved_distance_is_the_bend_off_the_kept_path() -> None:
    result = _line_and_bump(0.012)
    assert kept_motion_moved_mm(result, _RobotWithATool(), None) == pytest.approx(12.0, abs=1e-9)
    # a pose DMP's own coordinates are the tool's: no kinematics needed
    assert kept_motion_moved_mm(result, FakeRobot(), "cartesian") == pytest.approx(12.0, abs=1e-9)
    # a joint DMP on a robot without a tool path: nothing to say
    assert kept_motion_moved_mm(result, FakeRobot(), None) is None
    # moving along the path (a re-timing) is not off it
    along = SimpleNamespace(y_dr=result.y_dr, y_m=result.y_dr[::-1].copy())
    assert kept_motion_moved_mm(along, _RobotWithATool(), None) < 1e-9


def _corrected(tmp_path: Path, *, back_off: bool) -> tuple[SimRobot, TeachingSession, list[str]]:
    robot = SimRobot("C")
    op = robot.virtual_operator(seed=980012, noise="realistic")
    library = Library(tmp_path / f"lib-{back_off}.db")
    session = TeachingSession(robot, library, scenario="C")
    lines: list[str] = []
    session.add_listener(lambda e: lines.append(e.text) if isinstance(e, LogLine) else None)
    driver = OperatorDriver(session, op)
    driver.demonstrate()
    session.finish_demonstration()
    session.evaluate()
    assert session.state == "awaiting_verdict"
    driver.correct(back_off=back_off)
    session.finish_correction()
    assert session.state == "ready" and session.correction is not None
    library.close()
    return robot, session, lines


def _independent_mm(robot: SimRobot, result: object) -> float:
    """The largest distance of y_m's tool points to y_dr's tool path, each segment sampled
    densely (no k-d tree)."""
    kept = robot.tool_kinematics().positions(np.asarray(result.y_dr))  # type: ignore[attr-defined]
    moved = robot.tool_kinematics().positions(np.asarray(result.y_m))  # type: ignore[attr-defined]
    s = np.linspace(0.0, 1.0, 50)[:, None]
    dense = np.vstack([a + s * (b - a) for a, b in itertools.pairwise(kept)])
    near = [np.linalg.norm(dense - p, axis=1).min() for p in moved]
    return 1e3 * float(max(near))


def test_the_session_reports_the_junctions_bend_by_hand_and_with_the_robot_back_off(
    tmp_path: Path,
) -> None:
    said = {}
    for back_off in (False, True):
        robot, session, lines = _corrected(tmp_path, back_off=back_off)
        (line,) = [m for m in map(MOVED.search, lines) if m]
        said[back_off] = float(line.group(1))
        assert said[back_off] == pytest.approx(_independent_mm(robot, session.correction), abs=0.15)
    # the hand led back beside the executed path and the junction bent the kept part to it;
    # the robot retraced the executed joints: less to bend (on this seed 3.4 and 1.4 mm; over
    # the study's 100 trials of C, medians 11.5 and 2.2 mm: docs/experiment.md)
    assert said[False] > said[True] > 0.0, said
