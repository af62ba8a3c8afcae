"""A Cartesian DMP on franky-sim, through the workflow's one execute path (``plan_on`` with the
Franka's pose kinematics, then ``execute``): tracked within the issue's 1 mm and 0.5 deg, and
the refusals before any motion.

The tracking error is the tool pose of the *recorded joints* (libfranka's model) against the
DMP's rollout interpolated with scipy's ``Slerp``, angles by scipy's rotations; the model itself
is checked against franky-sim's own forward kinematics (its reported ``O_T_EE``, pinocchio) at
rest. franky-sim's lockstep clock follows the driver, so a loaded machine makes the motion slower
to watch, not different (no wall-clock bound).

The driver is opened with ``joint_friction="franky-sim"``: a Franka compensates its own joint
friction (libfranka's torque commands are "without gravity and friction"), franky-sim does not,
and its Coulomb friction alone lags joints 1-4 by 1.1 mrad at the driver's stiffness
(:mod:`dmp_teach.robots.franka.feedforward`, which has the measurements).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from dmp_teach.dmp import CARTESIAN_FORMULATION, Trajectory, fit_cartesian
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.errors import RobotError, UnreachablePose
from dmp_teach.robot import SupportsPoseKinematics
from dmp_teach.robots import open_robot
from dmp_teach.robots.franka import FrankaRobot
from dmp_teach.robots.franka.poses import affine_pose
from dmp_teach.storage import Library
from dmp_teach.workflow.arm import start_move
from dmp_teach.workflow.execution import plan_on
from dmp_teach.workflow.options import SessionOptions
from dmp_teach.workflow.poses import coordinates_for
from dmp_teach.workflow.session import TeachingSession
from dmp_teach.workflow.steps import correct_recordings
from tests.robots.conftest import SimServer

#: the demonstration: a 3 s minimum-jerk move of the tool by SHIFT (m) and a turn of TURN (deg)
#: about a tilted axis, both at once
SHIFT = np.array([0.05, -0.04, 0.03])
TURN = 10.0 * np.array([0.6, 0.0, 0.8])
DURATION = 3.0


@pytest.fixture
def arm(franky_sim: SimServer) -> Iterator[FrankaRobot]:
    robot = open_robot("franka", host=franky_sim.host, speed=1.0)
    assert isinstance(robot, FrankaRobot)
    robot.first_speed = None
    yield robot
    robot.close()


def _demonstration(
    start: np.ndarray, shift: np.ndarray, turn_deg: np.ndarray, duration: float = DURATION
) -> Trajectory:
    """Poses (N, 7) of the move from ``start``: scipy's rotations, scalar first."""
    t = np.arange(0.0, duration + 1e-9, 0.004)
    s = t / duration
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    r0 = Rotation.from_quat(start[3:], scalar_first=True)
    rot = Rotation.from_rotvec(np.radians(turn_deg)[None, :] * blend[:, None]) * r0
    y = np.hstack([start[:3] + shift[None, :] * blend[:, None], rot.as_quat(scalar_first=True)])
    y[:, 3:] *= np.sign(y[:, 3:] @ start[3:])[:, None]
    return Trajectory(t, y, POSE_NAMES, "demonstration")


@dataclass(frozen=True)
class Tracking:
    """The module's one Cartesian execution: its largest errors and where the tool ended."""

    position_mm: float
    angle_deg: float
    start: np.ndarray
    end: np.ndarray
    model_gap_m: float


@pytest.fixture(scope="module")
def tracking(franky_sim: SimServer) -> Tracking:
    """A Cartesian DMP fitted to the demonstration, planned by ``plan_on`` with the Franka's
    pose kinematics (its inverse kinematics and the limit checks) and executed, measured."""
    # franky-sim leaves joint friction to the controller; an arm compensates its own
    robot = open_robot("franka", host=franky_sim.host, speed=1.0, joint_friction="franky-sim")
    assert isinstance(robot, FrankaRobot) and isinstance(robot, SupportsPoseKinematics)
    robot.first_speed = None
    try:
        kinematics = robot.pose_kinematics()
        measured = robot.read_state()
        start = kinematics.pose_of(measured.q)
        reported = affine_pose(robot._read_raw_state().O_T_EE)  # franky-sim's own (pinocchio)
        dmp = fit_cartesian(_demonstration(start, SHIFT, TURN))
        reference = plan_on(robot, dmp, start=measured, kinematics=kinematics)
        poses = dmp.rollout(dt=0.004, start=start)
        recorded = robot.execute(reference)
        end = kinematics.pose_of(robot.read_state().q)
    finally:
        robot.close()
    inside = recorded.t <= poses.t[-1]
    t = recorded.t[inside]
    tool = kinematics.poses(recorded).y[inside]
    p_ref = np.column_stack([np.interp(t, poses.t, poses.y[:, j]) for j in range(3)])
    slerp = Slerp(poses.t, Rotation.from_quat(poses.y[:, 3:], scalar_first=True))
    rotation = Rotation.from_quat(tool[:, 3:], scalar_first=True)
    position_mm = float(1e3 * np.linalg.norm(tool[:, :3] - p_ref, axis=1).max())
    angle_deg = float(np.degrees((rotation * slerp(t).inv()).magnitude()).max())
    print(f"tracking {position_mm:.3f} mm {angle_deg:.3f} deg")
    gap = float(np.linalg.norm(start[:3] - reported[:3]))
    return Tracking(position_mm, angle_deg, start, end, gap)


def test_a_cartesian_dmp_runs_through_the_ik_within_half_a_degree(tracking: Tracking) -> None:
    assert tracking.model_gap_m < 1e-5  # libfranka's model agrees with franky-sim's at rest
    assert tracking.angle_deg <= 0.5
    assert np.linalg.norm(tracking.end[:3] - tracking.start[:3] - SHIFT) < 1e-3  # it moved


def test_a_cartesian_dmp_tracks_within_1_mm(tracking: Tracking) -> None:
    assert tracking.position_mm <= 1.0


def test_cartesian_refusals_move_nothing(arm: FrankaRobot) -> None:
    kinematics = arm.pose_kinematics()
    here = arm.read_state()
    pose = kinematics.pose_of(here.q)
    far = fit_cartesian(_demonstration(pose, np.array([0.9, 0.0, 0.0]), np.zeros(3)))
    with pytest.raises(UnreachablePose, match=r"cannot be reached by the Franka") as exc:
        plan_on(arm, far, start=here, kinematics=kinematics)
    assert "\n" not in str(exc.value) and "nothing moved" in str(exc.value)
    # a reference that starts 50 mm from the arm: the driver's start check
    offset = np.r_[-0.05, 0, 0, 0, 0, 0, 0]  # towards the base, away from the stretched elbow
    away = fit_cartesian(_demonstration(pose + offset, -SHIFT, np.zeros(3)))
    with pytest.raises(RobotError, match=r"rad away from the arm's joints.*nothing was moved"):
        arm.execute(plan_on(arm, away, kinematics=kinematics))
    assert np.max(np.abs(arm.read_state().q - here.q)) < 1e-3


def test_a_session_evaluates_a_cartesian_dmp_after_the_confirmed_move(
    arm: FrankaRobot, tmp_path: Path
) -> None:
    """Issue 23 item 3: a session with ``formulation="cartesian"`` on the Franka: the move to
    the DMP's start is the inverse kinematics of its start pose (not the pose's numbers taken
    for joints), then the one evaluate path (``plan_on`` + ``execute``) runs and records."""
    pose = arm.pose_kinematics().pose_of(arm.read_state().q)
    y0 = pose + np.r_[-0.02, 0.01, 0, 0, 0, 0, 0]  # the taught start: 22 mm from the arm
    dmp = fit_cartesian(_demonstration(y0, np.array([0.0, 0.02, -0.02]), np.zeros(3), 1.0))
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        dmp_id = library.add_dmp(dmp, name="pose", origin="demonstration").id
        session = TeachingSession(arm, library, formulation="cartesian")
        session.select_dmp(dmp_id)
        move = start_move(session)
        assert move is not None and move.distance_rad > 0.01
        # the target's tool pose is the DMP's start (FK of the inverse kinematics)
        reached = arm.pose_kinematics().pose_of(move.target)
        assert np.linalg.norm(reached[:3] - dmp.y0[:3]) < 1e-5
        assert session.evaluate(start_move=move) == "awaiting_verdict"
        assert session.evaluation is not None and session.evaluation_id is not None
        first = arm.pose_kinematics().pose_of(session.evaluation.y[0])
        assert np.linalg.norm(first[:3] - dmp.y0[:3]) < 3e-3  # it ran from the DMP's start


async def test_the_tui_evaluates_a_cartesian_dmp_and_plots_its_orientation_error(
    franky_sim: SimServer, tmp_path: Path
) -> None:
    """Issue 23 item 5 on franky-sim: ``dmp-teach --robot franka --formulation cartesian``:
    pick a Cartesian DMP, confirm the move to its start (the inverse kinematics of its start
    pose), evaluate; the plot shows the tool path, ``t`` the orientation error against the
    rollout (scipy, as tests/ui/test_orientation_view.py), then the verdict."""
    from dmp_teach.cli.tui import build_app
    from dmp_teach.ui.arm import MoveToStartScreen
    from dmp_teach.ui.screens import MainScreen
    from tests.ui.conftest import press, settled, until
    from tests.ui.test_orientation_view import _angles, orientation_view

    probe = open_robot("franka", host=franky_sim.host)
    assert isinstance(probe, FrankaRobot)
    pose = probe.pose_kinematics().pose_of(probe.read_state().q)
    probe.close()
    y0 = pose + np.r_[0.0, -0.015, 0.01, 0, 0, 0, 0]  # the taught start: 18 mm from the arm
    dmp = fit_cartesian(_demonstration(y0, np.array([0.02, 0.015, -0.01]), TURN / 2, 1.0))
    db = tmp_path / "lib.sqlite"
    with Library.open(db, create=True) as library:
        dmp_id = library.add_dmp(dmp, name="pose on franky-sim", origin="demonstration").id
    options = {"host": franky_sim.host, "joint_friction": "franky-sim"}
    app, close = build_app(
        robot="franka", robot_options=options, db=db, new_session=True, formulation="cartesian"
    )
    try:
        async with app.run_test(size=(120, 40)) as pilot:
            await settled(pilot, "idle")
            await press(pilot, "l")
            await until(pilot, lambda: getattr(app.screen, "shown_id", None) == dmp_id)
            await press(pilot, "enter")
            await settled(pilot, "ready")
            await press(pilot, "e")
            await until(pilot, lambda: isinstance(app.screen, MoveToStartScreen), 60, "dialog")
            await press(pilot, "y")
            await until(pilot, lambda: isinstance(app.screen, MainScreen))
            await settled(pilot, "awaiting_verdict", timeout=180)
            views = await orientation_view(pilot, app.screen, app.bridge.session)
            series, reference, evaluation = views
            kinematics = app.robot.pose_kinematics()
            plotted = series["evaluation"].y
            assert np.allclose(plotted, _angles(kinematics, evaluation, reference), atol=1e-3)
            assert 1e-4 < np.max(plotted) < 0.5  # measured, and within the 0.5 deg
            start = kinematics.pose_of(evaluation.y[0])
            assert np.linalg.norm(start[:3] - dmp.y0[:3]) < 3e-3  # it ran from the DMP's start
            await press(pilot, "a")
            await settled(pilot, "successful")
    finally:
        app.shutdown()
        app.bridge.wait_stopped(10.0)
        close()


def _retimed(path: np.ndarray, duration: float) -> np.ndarray:
    """``path`` (M, 7) replayed in ``duration`` s at 250 Hz with a minimum-jerk timing (from rest
    to rest), linear interpolation between its samples."""
    s = np.linspace(0.0, 1.0, round(duration / 0.004) + 1)
    u = (10 * s**3 - 15 * s**4 + 6 * s**5) * (len(path) - 1)
    return np.column_stack([np.interp(u, np.arange(len(path)), path[:, j]) for j in range(7)])


def test_a_cartesian_correction_of_franky_sims_recordings(arm: FrankaRobot) -> None:
    """Issue 23 item 3 on the Franka's kinematics: a Cartesian DMP executed on franky-sim (the
    deficient recording), a corrective recording made on franky-sim too (franky-sim has no
    guiding mode, so the arm is *commanded* along what an operator would lead: back along the
    executed joints to 60 % of the way, then a new ending 20 mm further in y), corrected in
    task space by the one correction step with the Franka's forward kinematics; the corrected
    DMP keeps the retained poses, ends at the corrective ending's pose and runs on franky-sim
    through the inverse kinematics."""
    kinematics = arm.pose_kinematics()
    here = arm.read_state()
    pose = kinematics.pose_of(here.q)
    first = fit_cartesian(_demonstration(pose, np.array([0.03, 0.0, -0.02]), TURN / 2, 1.5))
    deficient = arm.execute(plan_on(arm, first, start=here, kinematics=kinematics))
    # the corrective recording: back along the executed joints, then the new ending
    back_to = int(0.6 * deficient.n_samples)
    back = _retimed(deficient.y[::-1][: deficient.n_samples - back_to], 1.0)
    mark_pose = kinematics.pose_of(back[-1])
    goal_pose = kinematics.pose_of(deficient.y[-1]) + np.r_[0.0, 0.02, 0.0, 0, 0, 0, 0]
    ending = fit_cartesian(_demonstration(mark_pose, goal_pose[:3] - mark_pose[:3], TURN / 4, 1.0))
    ending_joints = kinematics.joint_reference(ending.rollout(dt=0.004), back[-1]).y
    led = np.vstack([back, ending_joints[1:]])
    t = np.arange(len(led)) * 0.004
    corrective = arm.execute(Trajectory(t, led, arm.joint_names, "rollout"))
    mark_time = 1.0  # where the commanded back-off came to rest: the operator's mark
    spec = SessionOptions(formulation="cartesian").correction_spec(
        arm.limits, CARTESIAN_FORMULATION
    )
    coordinates = coordinates_for("cartesian", arm)
    corrected = correct_recordings(deficient, corrective, mark_time, spec, coordinates=coordinates)
    result = corrected.result
    assert result.dmp.joint_names == POSE_NAMES
    # the retained part: the deficient poses up to the blend before the cut are unchanged
    deficient_poses = kinematics.poses(deficient)
    keep = int(np.searchsorted(deficient.t, deficient.t[result.cut_index] - result.blend))
    assert keep > 50
    assert np.allclose(result.merged.y[:keep], deficient_poses.y[:keep], atol=1e-12)
    assert np.allclose(np.linalg.norm(result.merged.y[:, 3:], axis=1), 1.0, atol=1e-9)
    # the corrected DMP ends where the corrective ending did (as recorded on franky-sim)
    recorded_end = kinematics.pose_of(corrective.y[-1])
    assert 1e3 * np.linalg.norm(result.dmp.goal[:3] - recorded_end[:3]) < 1.0
    assert 1e3 * np.linalg.norm(recorded_end[:3] - goal_pose[:3]) < 2.0
    assert 1e3 * np.linalg.norm(result.dmp.goal[:3] - first.goal[:3]) > 15.0  # a new ending
    # and runs on franky-sim from the deficient motion's start, ending at the new goal
    move = arm.plan_move(kinematics.joint_reference(result.dmp.rollout(dt=0.004), here.q).y[0])
    if move is not None:
        arm.move_to(move)
    executed = arm.execute(plan_on(arm, result.dmp, kinematics=kinematics))
    end = kinematics.pose_of(executed.y[-1])
    print(
        f"kept {keep} of {deficient.n_samples} samples; new goal "
        f"{1e3 * np.linalg.norm(result.dmp.goal[:3] - first.goal[:3]):.1f} mm from the old; "
        f"executed end {1e3 * np.linalg.norm(end[:3] - result.dmp.goal[:3]):.3f} mm from it"
    )
    assert 1e3 * np.linalg.norm(end[:3] - result.dmp.goal[:3]) < 1.0
