"""Lead-through: the recording follows the hand; jog; realtime thread; determinism."""

from __future__ import annotations

import time

import numpy as np
import pytest

from dmp_teach.errors import RobotError
from dmp_teach.sim import HandPath, SimRobot, VirtualOperator, plan
from dmp_teach.sim.kinematics import DOWN_QUAT


def straight_hand(robot: SimRobot, delta: np.ndarray, duration: float) -> HandPath:
    tip0 = robot.site_position("peg_tip")
    pts = np.array([tip0, tip0 + delta])
    return HandPath(robot.time, pts, np.array([0.0]), np.array([duration]))


def test_recording_follows_the_hand() -> None:
    robot = SimRobot("A")
    robot.start_lead_through()
    assert robot.recording_sample() == 0
    hand = straight_hand(robot, np.array([-0.05, -0.2, -0.1]), 2.0)
    robot.set_hand(hand)
    lags = []
    for _ in range(25):
        robot.advance(0.1)
        lags.append(np.linalg.norm(robot.hand_target()[0] - robot.tcp_pose()[0]))
    rec = robot.stop_lead_through()
    assert rec.kind == "demonstration" and rec.joint_names == robot.joint_names
    assert rec.n_samples == 1 + 625 and rec.sample_period == pytest.approx(0.004)
    assert max(lags) < 0.012  # the soft weld lags a moving hand by a few mm (measured ~6 mm)
    assert lags[-1] < 5e-4  # and converges when the hand stops
    tips = robot.site_positions(rec.y)
    np.testing.assert_allclose(tips[-1], hand.points[-1], atol=5e-4)
    # the recording is the measured motion: starts where the arm was
    np.testing.assert_allclose(tips[0], hand.points[0], atol=1e-4)
    assert robot.recording_sample() == -1 and robot.recording() is None


def test_contacts_block_the_compliant_arm() -> None:
    robot = SimRobot("A")
    robot.reset(robot.ik_tip(robot.hole_entry + np.array([0.0, -0.04, 0.02])))
    robot.start_lead_through()
    robot.set_hand(straight_hand(robot, np.array([0.0, 0.0, -0.04]), 0.8))  # 20 mm into the top
    robot.advance(1.2)
    rec = robot.stop_lead_through()
    tip = robot.site_positions(rec.y[-1:])[0]
    assert robot.hole_entry[2] - 0.003 < tip[2] < robot.hole_entry[2] + 0.002


def test_recording_copy_and_sample_index_while_recording() -> None:
    robot = SimRobot("B")
    robot.start_lead_through()
    robot.advance(0.2)
    assert robot.recording_sample() == 50
    copy = robot.recording()
    assert copy is not None and copy.n_samples == 51
    robot.advance(0.2)
    assert copy.n_samples == 51  # a copy, not a view
    assert robot.stop_lead_through().n_samples == 101


def test_jog_moves_the_hand_and_the_arm_follows() -> None:
    robot = SimRobot("A")
    with pytest.raises(RobotError, match="lead-through"):
        robot.jog(0.01, 0, 0)
    robot.start_lead_through()
    p0 = robot.tcp_pose()[0]
    for _ in range(4):
        robot.jog(0.0, 0.005, -0.0025)
    robot.advance(0.6)
    np.testing.assert_allclose(robot.tcp_pose()[0] - p0, [0.0, 0.02, -0.01], atol=5e-4)
    robot.jog(0.5, 0, 0)  # a huge step is limited to 50 mm from the tcp
    assert np.linalg.norm(robot.hand_target()[0] - robot.tcp_pose()[0]) <= 0.05 + 1e-9
    robot.stop_lead_through()


def test_same_seed_same_recording_bit_identical() -> None:
    def demo(seed: int) -> np.ndarray:
        robot = SimRobot("A", seed=seed)
        op = VirtualOperator(robot, seed=seed)
        robot.reset(op.start_configuration())
        robot.start_lead_through()
        op.demonstrate()
        return robot.stop_lead_through().y

    a, b, c = demo(3), demo(3), demo(4)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert not (a.shape == c.shape and np.array_equal(a, c))


def test_plan_is_human_like_but_reaches_its_goal() -> None:
    rng = np.random.default_rng(0)
    pts = np.array([[0.3, 0.1, 0.2], [0.3, 0.0, 0.15], [0.3, -0.1, 0.1]])
    path = plan(rng, 1.0, pts, np.array([1.0, 1.0]))
    np.testing.assert_allclose(path.tip(1.0), pts[0])
    np.testing.assert_allclose(path.tip(path.end + 1.0), path.points[-1])
    assert np.linalg.norm(path.points[-1] - pts[-1]) < 0.01  # jittered via points
    pos, quat = path(1.5)
    assert pos.shape == (3,) and np.allclose(quat, DOWN_QUAT)
    ts = np.linspace(1.0, path.end, 50)
    batch, _ = path.sample(ts)
    np.testing.assert_allclose(batch[7], path(ts[7])[0])
    speed = np.linalg.norm(np.diff(batch, axis=0), axis=1)
    assert speed[0] < speed[20] and speed[-1] < speed[20]  # bell-shaped speed profile


def test_realtime_mode_runs_the_physics_in_a_thread() -> None:
    """Simulated time passes by itself (nothing here steps it), and never faster than the
    realtime factor; how much slower a busy machine makes it is not this test's business."""
    robot = SimRobot("A", realtime_factor=10.0)
    # the wall clock from before the start: the thread's pacing starts inside
    # start_lead_through, and the new thread may hold the GIL for a switch interval (5 ms)
    # before the start returns (a clock read after it undercounted 4.7 ms, 10.7x "measured")
    t0 = time.perf_counter()
    robot.start_lead_through()
    deadline = t0 + 60.0
    while robot.recording_sample() <= 50 and time.perf_counter() < deadline:
        time.sleep(0.01)  # 50 samples (0.2 s of sim time) on their own: a thread steps it
    assert robot.recording_sample() > 50
    robot.jog(0.0, -0.01, 0.0)
    sim0 = robot.time
    robot.advance(0.5)  # waits for the thread
    assert robot.time >= sim0 + 0.5 - 1e-6
    wall = time.perf_counter() - t0
    rec = robot.stop_lead_through()
    assert rec.duration / wall <= 10.5  # paced: never faster than 10x the wall clock
    assert rec.n_samples > 150


def test_a_changed_realtime_factor_applies_to_the_running_lead_through() -> None:
    """Slowed down mid-run (a test that needs time to press a key, then speeds up again):
    from the change on the thread never runs faster than the new factor."""
    robot = SimRobot("A", realtime_factor=1000.0)
    robot.start_lead_through()
    deadline = time.perf_counter() + 60.0
    while robot.recording_sample() <= 50 and time.perf_counter() < deadline:
        time.sleep(0.01)
    # The thread paces from its first tick after the change (simulated time s_c, wall w_c, w_c
    # after wall_changed): s <= s_c + 2 (w - w_c) + a tick. A starved thread catches up in a
    # burst within that (the pacer allows up to 0.5 s), so the bound is taken from the change,
    # not from sim0 (a loaded machine broke that); sim0 >= s_c - a tick.
    wall_changed = time.perf_counter()
    robot.realtime_factor = 2.0
    time.sleep(0.05)  # the tick under way when the factor changed
    sim0 = robot.time
    time.sleep(0.5)
    sim1, wall1 = robot.time, time.perf_counter()
    robot.stop_lead_through()
    assert sim1 - sim0 <= 2.0 * (wall1 - wall_changed) + 0.01  # at 1000x it would be ~500 s


def test_realtime_correction_waits_for_the_mark() -> None:
    from dmp_teach.dmp import DMP

    robot = SimRobot("A", realtime_factor=None)
    op = VirtualOperator(robot, seed=1)
    robot.reset(op.start_configuration())
    robot.start_lead_through()
    op.demonstrate()
    demo = robot.stop_lead_through()
    dmp = DMP.fit(demo.t, demo.y, joint_names=demo.joint_names)
    executed = robot.execute(dmp.rollout(y0=robot.read_state().q))
    robot.realtime_factor = 40.0
    robot.start_lead_through()
    run = op.correct_async(executed, wait_for_mark=True)
    time.sleep(0.3)  # the backward motion takes ~2 s sim = 0.05 s wall; then the hand waits
    assert not run.done()
    before = robot.recording_sample()
    op.press_mark()
    mark = run.wait(timeout=20)
    assert mark >= before
    rec = robot.stop_lead_through()
    tips = robot.site_positions(rec.y)
    assert tips[-1, 2] < robot.hole_entry[2] - 0.015  # the ending was demonstrated: inserted


def test_correction_run_signals_exactly_when_it_waits_for_the_mark() -> None:
    from dmp_teach.dmp import DMP
    from dmp_teach.sim.operator import PHASES

    robot = SimRobot("B", realtime_factor=None)
    op = VirtualOperator(robot, seed=2)
    robot.reset(op.start_configuration())
    robot.start_lead_through()
    op.demonstrate()
    demo = robot.stop_lead_through()
    dmp = DMP.fit(demo.t, demo.y, joint_names=demo.joint_names)
    robot.reset(op.start_configuration())
    executed = robot.execute(dmp.rollout(y0=robot.read_state().q))
    assert not robot.task_result().success
    robot.realtime_factor = 40.0
    robot.start_lead_through()
    run = op.correct_async(executed, wait_for_mark=True)
    seen = [run.phase]
    assert seen == ["leading back"] and not run.waiting_for_mark.is_set()
    assert run.waiting_for_mark.wait(timeout=30)
    seen.append(run.phase)
    # the hand has arrived at the end of its backward motion and stays there
    arrived = robot.time
    pos0, _ = robot.hand_target()
    tip0 = robot.site_position("peg_tip")
    robot.advance(1.0)  # 1 s of simulated waiting (25 ms wall)
    assert run.phase == "waiting for the mark" and not run.done()
    assert robot.time >= arrived + 1.0 - 1e-6
    pos1, _ = robot.hand_target()
    # the planned hand is at rest (the backward path has ended: exactly its last via point);
    # what moves is only the tremor and the slow drift of its plan, within twice their summed
    # amplitudes (the realistic hand: 2 x (0.1-0.2) mm tremor, 2 x (0.25-0.5) mm drift, so up
    # to 2.8 mm; this seed: bound 2.26 mm, moved 0.81 mm, measured 2026-12-16; a hand that
    # moved on goes ~120 mm)
    path = robot.hand_script
    assert isinstance(path, HandPath)
    np.testing.assert_allclose(path.tip(arrived), path.points[-1], atol=1e-12)
    np.testing.assert_allclose(path.tip(robot.time), path.points[-1], atol=1e-12)
    assert np.linalg.norm(pos1 - pos0) <= 2 * path.tremor[:, 0].sum() <= 3e-3
    assert np.linalg.norm(robot.site_position("peg_tip") - tip0) < 3e-3
    assert tip0[1] <= -0.14  # B: back on the right, before the deficient motion was lowered
    before = robot.recording_sample()
    op.press_mark()
    assert run.wait_phase("demonstrating the ending", timeout=10)
    seen.append(run.phase)
    assert not run.waiting_for_mark.is_set()
    mark = run.wait(timeout=30)
    seen.append(run.phase)
    assert seen == list(PHASES)
    assert mark >= before
    robot.stop_lead_through()


def test_correction_run_without_waiting_skips_that_phase_and_ends_done_on_error() -> None:
    robot = SimRobot("A", realtime_factor=40.0)
    op = VirtualOperator(robot, seed=0)
    traj = robot.recording()
    assert traj is None
    # not in lead-through: the script fails at once; the run still ends in "done", not waiting
    from dmp_teach.dmp import Trajectory

    q = robot.read_state().q
    executed = Trajectory(np.array([0.0, 0.1]), np.vstack([q, q]), robot.joint_names)
    run = op.correct_async(executed, wait_for_mark=True)
    assert run.wait_phase("done", timeout=10)
    assert not run.waiting_for_mark.is_set()
    with pytest.raises(RobotError, match="lead-through"):
        run.wait(timeout=10)
    # without wait_for_mark, the phases go straight from leading back to the ending
    robot.start_lead_through()
    robot.set_hand(None)
    seen: list[str] = []
    executed = Trajectory(
        np.linspace(0, 1, 50),
        np.repeat(robot.read_state().q[None, :], 50, axis=0),
        robot.joint_names,
    )
    run = op.correct_async(executed, wait_for_mark=False)
    while not run.done():
        phase = run.phase
        if not seen or seen[-1] != phase:
            seen.append(phase)
        assert not run.waiting_for_mark.is_set()
        time.sleep(0.002)
    run.wait()
    seen.append(run.phase)
    assert "waiting for the mark" not in seen
    assert seen[-1] == "done" and seen[0] == "leading back"
    robot.stop_lead_through()
