"""Pose recordings as CSV (t,x,y,z,qw,qx,qy,qz) and `dmp-teach fit | rollout | modify
--formulation cartesian`."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.cli.files import load_dmp
from dmp_teach.dmp import CARTESIAN_FORMULATION, CartesianDMP, Trajectory, read_csv, write_csv
from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from tests.dmp.cartesian_data import pose_demo, pose_pair


@pytest.fixture(scope="module")
def pose_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    recording, _ = pose_demo(duration=4.0, noise=5e-5, rotation_noise=3e-4)
    path = tmp_path_factory.mktemp("poses") / "pose.csv"
    write_csv(path, recording)
    return path


def test_fit_and_rollout_a_pose_csv(
    pose_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recording = read_csv(pose_csv)
    assert recording.joint_names == POSE_NAMES
    out = tmp_path / "c.json"
    assert main(["fit", str(pose_csv), "--formulation", "cartesian", "-o", str(out)]) == 0
    assert "Cartesian DMP (cartesian-log-quaternion)" in capsys.readouterr().out
    assert json.loads(out.read_text())["formulation"] == CARTESIAN_FORMULATION
    dmp = load_dmp(out)
    assert isinstance(dmp, CartesianDMP) and dmp.tau == pytest.approx(4.0)
    # fitted as joints, the columns get a note naming --formulation cartesian
    joints = tmp_path / "j.json"
    assert main(["fit", str(pose_csv), "-o", str(joints)]) == 0
    assert "--formulation cartesian fits a Cartesian DMP" in capsys.readouterr().out
    # the same fit as the API's, recording untrimmed (the rest trimming is joint-space)
    from dmp_teach.dmp import fit_cartesian

    assert dmp.to_dict()["weights"] == fit_cartesian(recording).to_dict()["weights"]
    # a rollout to a moved and turned goal, written as a pose CSV
    goal = dmp.goal.copy()
    goal[:3] += [0.01, 0.0, -0.005]
    goal[3:] = quat.multiply(quat.exp(np.array([0.0, 0.0, math.radians(10.0)])), goal[3:])
    text = ",".join(repr(float(v)) for v in goal)
    ro_path = tmp_path / "ro.csv"
    assert main(["rollout", str(out), "-o", str(ro_path), f"--goal={text}"]) == 0
    ro = read_csv(ro_path)
    assert ro.joint_names == POSE_NAMES and ro.n_samples == 1001
    assert np.linalg.norm(ro.y[-1, :3] - goal[:3]) < 1e-4
    assert math.degrees(float(quat.angle(ro.y[-1, 3:], goal[3:]))) < 0.05
    assert np.abs(np.linalg.norm(ro.y[:, 3:], axis=1) - 1).max() < 1e-9


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("columns", r"needs the columns t,x,y,z,qw,qx,qy,qz"),
        ("zero", r"quaternion qw,qx,qy,qz of sample 9 \(t = 0\.036 s\) is zero"),
        ("scaled", r"has norm 1\.1; a pose recording needs unit quaternions"),
    ],
)
def test_bad_pose_files_are_one_line(
    pose_csv: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    edit: str,
    message: str,
) -> None:
    recording = read_csv(pose_csv)
    y = recording.y.copy()
    names = POSE_NAMES
    if edit == "columns":
        names = ("x", "y", "z", "qx", "qy", "qz", "qw")
    elif edit == "zero":
        y[9, 3:] = 0.0
    else:
        y[9, 3:] *= 1.1
    bad = tmp_path / "bad.csv"
    write_csv(bad, Trajectory(recording.t, y, names))
    out = tmp_path / "c.json"
    assert main(["fit", str(bad), "--formulation", "cartesian", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"dmp-teach: error: {bad}")
    assert re.search(message, err)
    assert not out.exists()


def test_rollout_goal_must_be_a_unit_pose(
    pose_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c.json"
    assert main(["fit", str(pose_csv), "--formulation", "cartesian", "-o", str(out)]) == 0
    capsys.readouterr()
    ro = tmp_path / "ro.csv"
    for goal, message in (
        ("0.6,0,0.2", "--goal needs 7 values (a pose x,y,z,qw,qx,qy,qz), got 3"),
        ("0.6,0,0.2,0.5,0.5,0,0", "goal: the quaternion qw,qx,qy,qz has norm 0.707107"),
    ):
        assert main(["rollout", str(out), "-o", str(ro), f"--goal={goal}"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err
    assert not ro.exists()


def test_modify_pose_recordings(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deficient, corrective, mark = pose_pair()
    d_path, c_path = tmp_path / "d.csv", tmp_path / "c.csv"
    write_csv(d_path, deficient)
    write_csv(c_path, corrective)
    out, merged = tmp_path / "new.json", tmp_path / "merged.csv"
    argv = ["modify", "--deficient", str(d_path), "--corrective", str(c_path)]
    argv += [f"--mark-time={mark}", "--formulation", "cartesian", "-o", str(out)]
    assert main([*argv, "--merged-out", str(merged)]) == 0
    printed = capsys.readouterr().out
    assert "m (pose distance)" in printed
    new = load_dmp(out)
    assert isinstance(new, CartesianDMP)
    # without a mark: the suggestion compares poses (the corrective recording's quaternions
    # have the other sign: as raw 7-vectors it would never come near the deficient motion)
    unmarked = ["modify", "--deficient", str(d_path), "--corrective", str(c_path)]
    unmarked += ["--formulation", "cartesian", "-o", str(tmp_path / "suggested.json")]
    assert main(unmarked) == 0
    printed = capsys.readouterr().out
    assert "SUGGESTION" in printed
    assert re.search(r"mark: corrective sample (39\d|4[01]\d) ", printed)
    back = read_csv(merged)
    assert back.joint_names == POSE_NAMES
    assert np.abs(np.linalg.norm(back.y[:, 3:], axis=1) - 1).max() < 1e-9
