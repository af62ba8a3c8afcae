"""A DMP whose rollout is no joint reference (a Cartesian DMP: poses) is refused by every front
end that executes, in one line that says why, before anything moves: the session's
``select_dmp`` and ``dmp-teach execute`` share the words
(:func:`dmp_teach.workflow.execution.executable_problem`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import CARTESIAN_FORMULATION, fit_cartesian
from dmp_teach.dmp.parameters import FORMULATION
from dmp_teach.errors import InvalidTransition
from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow.execution import executable_problem
from tests.dmp.cartesian_data import pose_demo
from tests.workflow.fakes import FakeRobot


def _library_with_a_cartesian_dmp(path: Path) -> int:
    recording, _ = pose_demo(duration=2.0)
    with Library.open(path, create=True) as library:
        return library.add_dmp(fit_cartesian(recording), name="pose", origin="demonstration").id


def test_the_problem_names_the_reference_type_before_the_joints() -> None:
    pose = executable_problem(3, CARTESIAN_FORMULATION, ("x", "y"), ("j1", "j2"))
    assert pose is not None and pose.startswith("DMP 3 rolls out pose references")
    assert "inverse kinematics" in pose and "nothing moved" in pose
    joints = executable_problem(3, FORMULATION, ("a", "b"), ("j1", "j2"))
    assert joints is not None and "is for joints ['a', 'b'], not this robot's" in joints
    assert executable_problem(3, FORMULATION, ("j1", "j2"), ("j1", "j2")) is None


def test_the_session_refuses_to_select_a_cartesian_dmp(tmp_path: Path) -> None:
    db = tmp_path / "lib.sqlite3"
    dmp_id = _library_with_a_cartesian_dmp(db)
    robot = FakeRobot()
    with Library.open(db) as library:
        session = TeachingSession(robot, library)
        with pytest.raises(InvalidTransition, match=r"rolls out pose references"):
            session.select_dmp(dmp_id)
        assert session.dmp_id is None and session.state == "idle"


def test_execute_refuses_a_cartesian_dmp_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "lib.sqlite3"
    dmp_id = _library_with_a_cartesian_dmp(db)
    assert main(["execute", str(dmp_id), "--yes", "--db", str(db)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert f"DMP {dmp_id} rolls out pose references" in line and "nothing moved" in line
    with Library.open(db) as library:
        assert library.list_trajectories() == []  # nothing ran, nothing recorded
