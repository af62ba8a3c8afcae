"""``library set ID --goal-pose`` and ``--goal-shift`` (a moved part) for a Cartesian DMP, and
their one-line refusals; checked against scipy's rotations (an independent composition) and
the new DMP's own rollout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dmp_teach.cli import main
from dmp_teach.dmp import DMP, Trajectory, fit_cartesian
from dmp_teach.storage import Library
from tests.dmp.cartesian_data import pose_demo


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, int]:
    """A library with a Cartesian DMP and a joint DMP."""
    db = tmp_path_factory.mktemp("goal") / "lib.sqlite3"
    recording, _ = pose_demo(duration=2.0)
    t = np.linspace(0.0, 2.0, 501)
    joints = Trajectory(t, np.column_stack([np.sin(t), np.cos(t)]), ("a", "b"))
    with Library.open(db, create=True) as lib:
        pose_id = lib.add_dmp(fit_cartesian(recording), name="pose", origin="demonstration").id
        joint_id = lib.add_dmp(DMP.fit_trajectory(joints), name="j", origin="demonstration").id
    return db, pose_id, joint_id


def _set(db: Path, *args: str) -> int:
    return main(["library", "set", *args, "--db", str(db)])


def _last(db: Path) -> object:
    with Library.open(db) as lib:
        newest = max(s.id for s in lib.list_dmps())
        return lib.get_dmp(newest).to_dmp()


def test_goal_shift_moves_and_turns_the_goal_with_the_part(
    library: tuple[Path, int, int], capsys: pytest.CaptureFixture[str]
) -> None:
    db, pose_id, _ = library
    with Library.open(db) as lib:
        old = lib.get_dmp(pose_id).to_dmp().goal
    assert _set(db, str(pose_id), "--goal-shift", "10,-5,2.5,0,0,20") == 0
    assert "goal" in capsys.readouterr().out
    new = _last(db)
    shift = np.array([0.010, -0.005, 0.0025])
    np.testing.assert_allclose(new.goal[:3], old[:3] + shift, atol=1e-12)
    expected = Rotation.from_rotvec([0, 0, np.radians(20)]) * Rotation.from_quat(
        old[3:], scalar_first=True
    )
    got = Rotation.from_quat(new.goal[3:], scalar_first=True)
    assert (expected.inv() * got).magnitude() < 1e-12
    end = new.rollout(dt=1 / 250, duration=2 * new.tau).y[-1]  # the rollout reaches it
    assert 1e3 * np.linalg.norm(end[:3] - new.goal[:3]) < 0.1
    assert (
        np.degrees((got.inv() * Rotation.from_quat(end[3:], scalar_first=True)).magnitude()) < 0.05
    )
    assert _set(db, str(pose_id), "--goal-shift", "-10,0,0") == 0  # a negative value, 3 numbers
    np.testing.assert_allclose(_last(db).goal[3:], old[3:], atol=1e-12)


def test_goal_pose_sets_the_goal(library: tuple[Path, int, int]) -> None:
    db, pose_id, _ = library
    assert _set(db, str(pose_id), "--goal-pose", "0.5,0.1,0.2,0,1,0,0") == 0
    np.testing.assert_allclose(np.abs(_last(db).goal), [0.5, 0.1, 0.2, 0, 1, 0, 0], atol=1e-12)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--goal-shift", "1,2"), "dx,dy,dz or dx,dy,dz,rx,ry,rz"),
        (("--goal-shift", "1,2,x"), "comma-separated numbers"),
        (("--goal-shift", "1,2,3,nan,0,0"), "finite"),
        (("--goal-pose", "0.5,0.1,0.2,1,0,0"), "7 numbers"),
        (("--goal-pose", "0.5,0.1,0.2,2,0,0,0"), "norm"),
    ],
)
def test_bad_goal_values_are_refused_in_one_line(
    library: tuple[Path, int, int],
    capsys: pytest.CaptureFixture[str],
    args: tuple[str, str],
    words: str,
) -> None:
    db, pose_id, _ = library
    with Library.open(db) as lib:
        before = len(lib.list_dmps())
    assert _set(db, str(pose_id), *args) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert words in line
    with Library.open(db) as lib:
        assert len(lib.list_dmps()) == before  # nothing stored


def test_a_joint_dmp_takes_no_goal_pose(
    library: tuple[Path, int, int], capsys: pytest.CaptureFixture[str]
) -> None:
    db, _, joint_id = library
    assert _set(db, str(joint_id), "--goal-shift", "10,0,0") == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "is for a Cartesian DMP" in line and "--goal" in line
    with pytest.raises(SystemExit):  # one goal at a time: argparse's usage error
        _set(db, str(joint_id), "--goal", "0.1", "--goal-pose", "0,0,0,1,0,0,0")
    assert "not allowed with" in capsys.readouterr().err
