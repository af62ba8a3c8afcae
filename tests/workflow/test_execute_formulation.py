"""A DMP whose rollout is tool poses (the Cartesian DMP) on the robots that execute it.

* The words, for every front end (:func:`dmp_teach.workflow.execution.executable_problem`):
  a robot without inverse kinematics (the fake) refuses it in one line before anything moves.
* On the simulation, ``dmp-teach execute`` runs it through the arm's inverse kinematics; the
  joint reference is checked against the joint limits before any motion; a pose out of reach
  is refused naming it; nothing moves, nothing is recorded.
* The session fits a Cartesian DMP to the tool poses of a lead-through (the paper's loop with
  ``formulation="cartesian"``) and corrects it; ``library recompute`` redoes both.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import CARTESIAN_FORMULATION, Trajectory, fit_cartesian
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.parameters import FORMULATION
from dmp_teach.dmp.rest import trim_rest
from dmp_teach.errors import InvalidTransition
from dmp_teach.robots import open_robot
from dmp_teach.storage import Library, open_library
from dmp_teach.study.scripted import run_trial
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow.execution import executable_problem
from dmp_teach.workflow.recompute import recompute
from dmp_teach.workflow.station import open_station
from tests.dmp.cartesian_data import pose_demo
from tests.workflow.fakes import FakeRobot


def _store(path: Path, recording: Trajectory) -> int:
    with Library.open(path, create=True) as library:
        return library.add_dmp(fit_cartesian(recording), name="pose", origin="demonstration").id


def _reachable_poses() -> tuple[Trajectory, np.ndarray]:
    """Tool poses (250 Hz, 1.2 s) of a smooth joint motion from Scenario A's start, and the
    joints it starts from."""
    robot = open_robot("sim", scenario="A")
    try:
        q0 = robot.start_configuration()
        t = np.arange(301) / 250.0
        s = 0.5 - 0.5 * np.cos(np.pi * t / 1.2)
        q = q0 + np.outer(s, [0.2, -0.1, 0.0, 0.15, 0.0, 0.1, 0.0])
        joints = Trajectory(t, q, robot.joint_names, "demonstration")
        return robot.pose_kinematics().poses(joints), q0
    finally:
        robot.close()


def test_the_problem_names_the_reference_type_before_the_joints() -> None:
    pose = executable_problem(3, CARTESIAN_FORMULATION, POSE_NAMES, ("j1", "j2"))
    assert pose is not None and pose.startswith("DMP 3 rolls out pose references")
    assert "no inverse kinematics" in pose and "nothing moved" in pose
    assert (
        executable_problem(3, CARTESIAN_FORMULATION, POSE_NAMES, ("j1",), pose_kinematics=True)
        is None
    )
    joints = executable_problem(3, FORMULATION, ("a", "b"), ("j1", "j2"))
    assert joints is not None and "is for joints ['a', 'b'], not this robot's" in joints
    assert executable_problem(3, FORMULATION, ("j1", "j2"), ("j1", "j2")) is None


def test_a_robot_without_inverse_kinematics_refuses_a_cartesian_dmp(tmp_path: Path) -> None:
    db = tmp_path / "lib.sqlite3"
    dmp_id = _store(db, pose_demo(duration=2.0)[0])
    with Library.open(db) as library:
        session = TeachingSession(FakeRobot(), library)
        with pytest.raises(InvalidTransition, match=r"rolls out pose references"):
            session.select_dmp(dmp_id)
        assert session.dmp_id is None and session.state == "idle"


def _execute(db: Path, dmp_id: int, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["execute", str(dmp_id), "--yes", "--speed", "1", "--db", str(db)])
    out, err = capsys.readouterr()
    return code, out, err.strip()


def test_execute_runs_a_cartesian_dmp_through_inverse_kinematics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    poses, _ = _reachable_poses()
    db = tmp_path / "lib.sqlite3"
    dmp_id = _store(db, poses)
    code, out, err = _execute(db, dmp_id, capsys)
    assert code == 0, err
    result = json.loads(out)
    with Library.open(db) as library:
        executed = library.get_trajectory(result["trajectory_id"]).to_trajectory()
        dmp = library.get_dmp(dmp_id).to_dmp()
    robot = open_robot("sim", scenario="A")
    try:  # the arm's tool, measured, follows the DMP's pose rollout
        tool = robot.pose_kinematics().poses(executed)
    finally:
        robot.close()
    rollout = dmp.rollout(dt=1 / 250)
    n = min(rollout.n_samples, tool.n_samples)
    error_mm = 1e3 * np.linalg.norm(tool.y[:n, :3] - rollout.y[:n, :3], axis=1)
    assert np.max(error_mm) < 2.0  # the stiff servo's lag at 0.2 m/s
    assert 1e3 * np.linalg.norm(tool.y[-1, :3] - dmp.goal[:3]) < 0.5  # at rest on the goal


def test_execute_checks_the_joint_limits_and_the_reach_before_any_motion(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    poses, _ = _reachable_poses()
    db = tmp_path / "lib.sqlite3"
    fast = _store(db, poses)
    with Library.open(db) as library:  # the same motion in 0.12 s: over the joint limits
        quick = fit_cartesian(poses).with_tau(0.12)
        fast = library.add_dmp(quick, name="fast", origin="manual_edit").id
        far = fit_cartesian(pose_demo(duration=2.0)[0])  # 0.4 m along x at 0.3 m height
        far = library.add_dmp(
            far.with_goal(np.r_[far.goal[:3] + np.array([1.5, 0, 0]), far.goal[3:]]),
            name="far",
            origin="manual_edit",
        ).id
    code, _, err = _execute(db, fast, capsys)
    assert code == 2 and "\n" not in err and "nothing was moved" in err
    assert "joint yumi_joint" in err and "over its limit" in err  # on the joint reference
    code, _, err = _execute(db, far, capsys)
    assert code == 2 and "\n" not in err, err
    assert "cannot be reached" in err and "residual" in err and "nothing moved" in err
    with Library.open(db) as library:
        assert library.list_trajectories() == []  # nothing ran, nothing recorded


def test_a_session_teaches_and_corrects_a_cartesian_dmp(tmp_path: Path) -> None:
    """The paper's loop on the simulation with ``formulation="cartesian"``: the DMPs are
    Cartesian, fitted to the tool poses of the lead-through, and the corrected one inserts
    the peg (seed 0: it does with the joint DMP too)."""
    library = open_library(tmp_path / "lib.sqlite3")
    station = open_station(
        library, robot_options={"scenario": "A", "seed": 0}, formulation="cartesian"
    )
    try:
        assert station.driver is not None
        result = run_trial(station.driver, seed=0)
        assert result.error is None, result.error
        assert result.initial is not None and not result.initial.success
        assert result.final is not None and result.final.success, result.final.summary
        first, corrected = (library.get_dmp(i) for i in result.dmp_ids)
        assert first.parameters.formulation == CARTESIAN_FORMULATION
        assert corrected.parameters.formulation == CARTESIAN_FORMULATION
        assert corrected.parent_id == first.id and first.context.joint_names == POSE_NAMES
        demo = library.get_trajectory(first.context.fit["trajectory_id"]).to_trajectory()
        kept, _ = trim_rest(demo)  # the rest is trimmed on the recorded joints
        tool = station.robot.pose_kinematics().poses(kept)  # type: ignore[attr-defined]
        y0 = first.to_dmp().y0  # the smoothed first pose of what was fitted
        assert 1e3 * np.linalg.norm(y0[:3] - tool.y[0, :3]) < 0.5
        # library recompute redoes both on the tool poses of the stored joint recordings
        sim = lambda: open_robot("sim", scenario="A")  # noqa: E731
        for record in (first, corrected):
            redone = recompute(library, record.id, robot=sim)
            assert redone.same, redone
        assert "forward kinematics" in str(recompute(library, corrected.id).reason)
    finally:
        station.close()
        library.close()
