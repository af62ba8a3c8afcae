"""The simulated arm's tool poses (:mod:`dmp_teach.sim.poses`): forward kinematics of joint
recordings and inverse kinematics of pose references, checked against an independent solution:
MuJoCo's ``mj_forward`` on a fresh ``MjData`` and scipy's rotations (not the module's own
``mju_mat2Quat`` / rotation-error code)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dmp_teach.dmp import Trajectory
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.errors import UnreachablePose
from dmp_teach.robot import SupportsPoseKinematics
from dmp_teach.robots import open_robot
from dmp_teach.sim.poses import ANGLE_TOL, POSITION_TOL


@pytest.fixture(scope="module")
def robot():  # type: ignore[no-untyped-def]
    opened = open_robot("sim", scenario="A")
    yield opened
    opened.close()


def _independent_poses(model: mujoco.MjModel, q: np.ndarray) -> tuple[np.ndarray, Rotation]:
    """Peg-tip positions (N, 3) and orientations at joints ``q`` (N, 7): ``mj_forward`` on a
    fresh data, the rotation from the site's matrix by scipy."""
    data = mujoco.MjData(model)
    sid = model.site("peg_tip").id
    pos, mats = np.empty((len(q), 3)), np.empty((len(q), 3, 3))
    for k, qk in enumerate(q):
        data.qpos[:7] = qk
        mujoco.mj_forward(model, data)
        pos[k], mats[k] = data.site_xpos[sid], data.site_xmat[sid].reshape(3, 3)
    return pos, Rotation.from_matrix(mats)


def _joint_motion(robot, seconds: float = 1.0) -> Trajectory:  # type: ignore[no-untyped-def]
    """A smooth joint motion (250 Hz) from the scenario's start: 0.15 rad on joints 1, 2, 4."""
    t = np.arange(round(250 * seconds) + 1) / 250.0
    s = 0.5 - 0.5 * np.cos(np.pi * t / seconds)
    q0 = robot.start_configuration()
    q = q0 + np.outer(s, [0.15, -0.1, 0.0, 0.12, 0.0, 0.0, 0.0])
    return Trajectory(t, q, robot.joint_names, "demonstration")


def test_poses_of_a_recording_are_the_peg_tip_frames(robot) -> None:  # type: ignore[no-untyped-def]
    assert isinstance(robot, SupportsPoseKinematics)
    motion = _joint_motion(robot)
    poses = robot.pose_kinematics().poses(motion)
    assert poses.joint_names == POSE_NAMES and poses.kind == "demonstration"
    np.testing.assert_array_equal(poses.t, motion.t)
    pos, rot = _independent_poses(robot.model, motion.y)
    np.testing.assert_allclose(poses.y[:, :3], pos, atol=1e-12)
    angle = (Rotation.from_quat(poses.y[:, 3:], scalar_first=True).inv() * rot).magnitude()
    assert np.max(angle) < 1e-9
    assert np.max(np.abs(np.linalg.norm(poses.y[:, 3:], axis=1) - 1.0)) < 1e-12
    assert np.all(np.sum(poses.y[1:, 3:] * poses.y[:-1, 3:], axis=1) > 0)  # no sign flip


def test_inverse_kinematics_reproduces_the_reference_poses(robot) -> None:  # type: ignore[no-untyped-def]
    """FK (independent) of the IK result is the reference within the stated tolerances, inside
    the joint limits, starting at the measured joints; the redundancy stays near the start."""
    kin = robot.pose_kinematics()
    motion = _joint_motion(robot)
    reference = kin.poses(motion).with_kind("rollout")
    joints = kin.joint_reference(reference, motion.y[0])
    assert joints.joint_names == robot.joint_names and joints.kind == "rollout"
    np.testing.assert_allclose(joints.y[0], motion.y[0], atol=1e-6)
    lim = robot.limits
    assert np.all(joints.y >= lim.lower) and np.all(joints.y <= lim.upper)
    pos, rot = _independent_poses(robot.model, joints.y)
    assert np.max(np.linalg.norm(pos - reference.y[:, :3], axis=1)) <= POSITION_TOL
    target = Rotation.from_quat(reference.y[:, 3:], scalar_first=True)
    assert np.max((target.inv() * rot).magnitude()) <= ANGLE_TOL
    # a smooth path: no jumps between samples beyond what the taught motion itself moves
    assert np.max(np.abs(np.diff(joints.y, axis=0))) < 5 * np.max(np.abs(np.diff(motion.y, axis=0)))


def test_an_unreachable_pose_is_refused_naming_it(robot) -> None:  # type: ignore[no-untyped-def]
    kin = robot.pose_kinematics()
    motion = _joint_motion(robot, seconds=0.2)
    poses = kin.poses(motion)
    y = poses.y.copy()
    y[30:, 0] += 1.5  # 1.5 m further: outside the arm's reach from sample 30 (t = 0.12 s)
    far = Trajectory(poses.t, y, POSE_NAMES, "rollout")
    with pytest.raises(UnreachablePose) as caught:
        kin.joint_reference(far, motion.y[0])
    text = str(caught.value)
    assert "\n" not in text and "t = 0.120 s" in text
    assert f"position {1e3 * y[30, 0]:.1f}" in text and "qw,qx,qy,qz" in text
    assert "residual" in text and "nothing moved" in text
