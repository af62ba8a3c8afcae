"""The Franka driver's confirmed moves, error recovery and guiding-mode failure, and the session
around them, with the stand-in franky (:mod:`tests.robots.fake_franky`); the same against
franky-sim in ``test_franka_sim.py``."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import DMP
from dmp_teach.errors import MotionInterrupted, RobotError
from dmp_teach.robot import SupportsMoveToStart, SupportsRecovery
from dmp_teach.robots.franka import FrankaRobot
from dmp_teach.robots.franka import driver as franka_module
from dmp_teach.robots.franka.moves import joint_move_time, move_time
from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession, arm
from tests.robots.fake_franky import FakeArm, FakeFranky


def _robot(host: str = "10.0.0.2", **fake: object) -> tuple[FrankaRobot, FakeArm]:
    franky = FakeFranky(**fake)
    robot = FrankaRobot(host, franky_module=franky, speed=1.0, first_speed=None, clock=franky.clock)
    return robot, franky.arms[0]


def _dmp(q0: np.ndarray, names: tuple[str, ...], amp: float = 0.3) -> DMP:
    """A 2 s minimum-jerk motion of every joint from ``q0`` (250 Hz), fitted."""
    t = np.arange(0.0, 2.0 + 1e-9, 0.004)
    s = (t / 2.0)[:, None]
    y = q0[None, :] + amp * (10 * s**3 - 15 * s**4 + 6 * s**5) * np.linspace(1, 0.5, 7)
    return DMP.fit(t, y, joint_names=names)


@pytest.mark.parametrize("clock", ["the stand-in's", "wall"])
def test_a_stalled_test_machine_is_not_a_lost_connection_on_the_stand_ins_clock(clock: str) -> None:
    """The stand-in's motion thread stops for 1.5 s of wall time 0.5 s into the motion (a
    loaded machine): measured on the stand-in's clock the watchdog sees no gap and the motion
    completes; measured on the wall clock (what a real arm needs) the same stall is a lost
    connection -- so the first case is no accident of timing."""
    franky = FakeFranky(stall_at=(0.5, 1.5))
    kw = {"clock": franky.clock} if clock != "wall" else {}
    robot = FrankaRobot("10.0.0.2", franky_module=franky, speed=1.0, first_speed=None, **kw)
    assert robot.state_timeout == 1.0  # not a loopback address: a real arm's watchdog
    reference = _dmp(robot.read_state().q, robot.joint_names).rollout(dt=0.004)
    if clock == "wall":
        with pytest.raises(
            MotionInterrupted, match=r"no state for 1 s; the last came 0\.(49|50)\d s into"
        ):
            robot.execute(reference)
    else:
        executed = robot.execute(reference)
        assert executed.t[-1] >= reference.t[-1]
        assert robot.last_execution is not None and not robot.last_execution.notes


def test_move_time_matches_the_closed_forms_of_a_jerk_limited_profile() -> None:
    v, a, j = 0.2, 1.5, 750.0
    # long move: cruise at v; each ramp takes v/a + a/j
    assert joint_move_time(2.0, v, a, j) == pytest.approx(2.0 / v + v / a + a / j)
    # tiny move: neither a nor v reached, t = (32 d / j)^(1/3)
    assert joint_move_time(1e-6, v, a, j) == pytest.approx((32e-6 / j) ** (1 / 3), rel=1e-6)
    assert joint_move_time(-0.4, v, a, j) == joint_move_time(0.4, v, a, j)
    # synchronised joints: the slowest one's time
    times = [
        joint_move_time(d, 0.1 * vv, 0.1 * aa, 0.1 * jj)
        for d, vv, aa, jj in ((0.3, 2.0, 15.0, 7500.0), (0.1, 1.0, 5.0, 2000.0))
    ]
    assert move_time(
        np.array([0.3, 0.1]),
        np.array([2.0, 1.0]),
        np.array([15.0, 5.0]),
        np.array([7500.0, 2000.0]),
        0.1,
    ) == max(times)


def test_plan_move_says_how_far_and_how_long_and_move_to_goes_there() -> None:
    robot, _ = _robot()
    assert isinstance(robot, SupportsMoveToStart) and isinstance(robot, SupportsRecovery)
    q0 = robot.read_state().q
    target = q0 + np.array([0.0, 0.1, 0.0, -0.4, 0.0, 0.2, 0.0])
    move = robot.plan_move(target)
    assert move is not None and move.joint == "fr3_joint4"
    assert move.distance_rad == pytest.approx(0.4, abs=1e-9)
    lim = robot.limits  # the stand-in reports no limits of its own: the datasheet's
    assert move.duration_s == pytest.approx(
        move_time(target - q0, lim.velocity, lim.acceleration, lim.jerk, 0.1)  # type: ignore[arg-type]
    )
    robot.move_to(move)
    assert np.allclose(robot.read_state().q, target)
    assert robot.plan_move(target) is None  # there already


def test_after_a_move_the_arm_is_held_until_at_rest_or_the_move_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The stand-in (not franky-sim): a joint 7 whose measured velocity flips between +0.077
    and -0.077 rad/s every cycle, as franky-sim's after a ``JointMotion``, but forever (under
    the driver's hold franky-sim's comes to rest: test_franka_sim.py)."""
    robot, fake = _robot()
    q0 = robot.read_state().q
    move = robot.plan_move(q0 + np.array([0.0, 0.0, 0.0, -0.2, 0.0, 0.0, 0.3]))
    assert move is not None
    robot.move_to(move)
    settling = robot.last_settling
    assert settling is not None and settling.settled
    assert settling.time_s >= franka_module.SETTLE_WINDOW  # the whole window was watched
    assert settling.within(franka_module.AT_POSE, franka_module.SETTLE_SPEED)

    monkeypatch.setattr(franka_module, "SETTLE_WAIT", 0.5)
    robot, fake = _robot(chatter=0.077)
    q0 = robot.read_state().q
    move = robot.plan_move(q0 + np.array([0.0, 0.0, 0.0, -0.2, 0.0, 0.0, 0.3]))
    assert move is not None
    t0 = time.monotonic()
    with pytest.raises(RobotError) as e:
        robot.move_to(move)
    assert time.monotonic() - t0 < 10.0
    (line,) = str(e.value).splitlines()
    assert line.startswith(
        "the arm did not come to rest at the start pose within 0.5 s: joint fr3_joint7 was up "
        "to 0.0 mrad from it and moved at up to 0.077 rad/s in the last 0.1 s (at rest: within "
        "5 mrad and 0.01 rad/s); nothing else was moved; check that nothing touches"
    )
    settling = robot.last_settling
    assert settling is not None and not settling.settled and settling.time_s >= 0.5
    assert np.allclose(fake.q, move.target) and not fake.is_in_control  # held, then stopped


def test_a_confirmed_move_is_refused_when_the_arm_was_moved_since() -> None:
    robot, fake = _robot()
    move = robot.plan_move(robot.read_state().q + 0.3)
    assert move is not None
    fake.q = fake.q + 0.05  # someone pushed the arm (or it was led) after the confirmation
    with pytest.raises(RobotError, match=r"moved 0\.050 rad since .* nothing was moved"):
        robot.move_to(move)
    assert np.allclose(fake.q, move.start + 0.05)


def test_reset_asks_with_distance_and_seconds() -> None:
    robot, _ = _robot()
    asked: list[str] = []
    robot.confirm_motion = lambda text: asked.append(text) or False
    with pytest.raises(RobotError, match="declined; nothing was moved"):
        robot.reset(robot.read_state().q + 0.2)
    (question,) = asked
    assert "largest joint move 0.20 rad, about " in question and question.endswith(" s)")


def test_a_reflex_is_the_arm_fault_until_recovered() -> None:
    robot, fake = _robot(reflex_at=0.2)
    assert robot.arm_fault() is None and robot.arm_status() == "Idle; no errors; no contact"
    q0 = robot.read_state().q
    dmp = _dmp(q0, robot.joint_names)
    with pytest.raises(RobotError, match="joint_reflex"):
        robot.execute(dmp.rollout(dt=0.004, y0=q0))
    robot._status_at = -1e9  # the status is cached for 0.5 s
    assert robot.arm_fault() == "reflex: joint_reflex"
    assert robot.arm_status().startswith("Reflex; errors: joint_reflex")
    assert robot.recover() is True and fake.recoveries == 1
    assert robot.arm_fault() is None
    assert (
        robot.arm_status() == "Idle; no errors; the last motion ended by joint_reflex; no contact"
    )


def test_guiding_mode_on_a_server_without_it_is_named_not_a_timeout(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(franka_module, "COMMAND_TIMEOUT", 0.3)
    robot, _ = _robot(guiding_kills=True)
    t0 = time.monotonic()
    with pytest.raises(RobotError) as e:
        robot.start_lead_through()
    assert time.monotonic() - t0 < 5.0
    text = str(e.value)
    assert text.startswith("guiding mode is not supported by the server at 10.0.0.2")
    assert "\n" not in text and not robot.in_lead_through
    with pytest.raises(RobotError, match="connection to the Franka was closed"):
        robot.read_state()


def test_the_session_moves_to_the_start_only_when_confirmed(tmp_path: Path) -> None:
    robot, fake = _robot()
    q_home = robot.read_state().q
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        record = library.add_dmp(
            _dmp(q_home + 0.1, robot.joint_names), name="d", origin="demonstration"
        )
        session = TeachingSession(robot, library)
        session.select_dmp(record.id)
        move = arm.start_move(session)
        assert move is not None and move.distance_rad == pytest.approx(0.1, abs=1e-5)
        with pytest.raises(RobotError, match="not confirmed that move; nothing was moved"):
            session.evaluate()
        assert session.state == "ready" and np.allclose(fake.q, q_home)
        other = robot.plan_move(q_home + 0.2)
        with pytest.raises(RobotError, match="another start"):
            session.evaluate(start_move=other)
        assert session.state == "ready" and np.allclose(fake.q, q_home)
        session.evaluate(start_move=move)
        assert session.state == "awaiting_verdict"
        assert session.evaluation is not None and np.allclose(
            session.evaluation.y[0], q_home + 0.1, atol=2e-3
        )
        assert fake.recoveries == 0 and robot.arm_fault() is None


def test_recover_arm_refuses_in_words_and_recovers_a_reflex(tmp_path: Path) -> None:
    robot, fake = _robot(reflex_at=0.3)
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        q0 = robot.read_state().q
        record = library.add_dmp(_dmp(q0, robot.joint_names), name="d", origin="demonstration")
        session = TeachingSession(robot, library)
        session.select_dmp(record.id)
        assert "first slowly to its start, once you confirm" in str(session.next_step())
        result = arm.recover_arm(session)
        assert (
            not result.done and str(result.advice) == "the arm reports no error; nothing to recover"
        )
        session.evaluate()  # at the start already: no move to confirm
        assert session.state == "error"
        (saved,) = library.list_trajectories(kind="evaluation")
        assert library.get_trajectory(saved.id).note.startswith("partial: ")
        robot._status_at = -1e9
        step = session.next_step()
        assert str(step).startswith("The arm reports reflex: joint_reflex: recover arm first.")
        assert "recover_arm" in step.triggers
        result = arm.recover_arm(session)
        assert result.done and fake.recoveries == 1 and fake.mode == "Idle"
        assert (
            str(result.advice)
            == "the arm's errors are cleared (reflex: joint_reflex). To go on: abort."
        )
        assert not str(session.next_step()).startswith("The arm reports")
        session.abort()
        # the reflex left the arm part-way: back to the start (confirmed), then it runs again
        session.evaluate(start_move=arm.start_move(session))
        assert session.state == "awaiting_verdict"


def test_recovery_while_the_user_stop_is_pressed_says_release_it(tmp_path: Path) -> None:
    robot, fake = _robot()
    fake.mode = "UserStopped"
    assert robot.arm_fault() == "the user stop is pressed (release it first)"
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        result = arm.recover_arm(TeachingSession(robot, library))
    assert not result.done and fake.recoveries == 0
    assert str(result.advice) == (
        "the arm was not recovered: the user stop is pressed: release it, then recover the arm"
    )


def test_reset_holds_a_real_arm_where_it_is(tmp_path: Path) -> None:
    """Starting over must not move the arm unasked: it moves only when the operator confirmed."""
    robot, fake = _robot()
    q_before = fake.q.copy()
    fake.q = fake.q + 0.3  # somewhere else than home
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        session = TeachingSession(robot, library)
        lines: list[str] = []
        session.add_listener(lambda event: lines.append(getattr(event, "text", "")))
        session.reset()
    assert np.allclose(fake.q, q_before + 0.3) and session.state == "idle"
    assert "reset: the arm holds its position, no DMP chosen" in lines


def test_a_move_that_runs_past_its_time_on_the_arms_clock_is_stopped() -> None:
    """The move's limit (10 s + 3 × its planned time) is counted on the arm's clock: a move the
    stand-in keeps running for 40 s of its time (about 8 s of wall time here) is stopped once
    past the limit, although far less wall time has passed; the arm is stopped and says why."""
    robot, fake = _robot(move_takes=40.0)
    q0 = robot.read_state().q
    move = robot.plan_move(q0 + np.array([0.0, 0.0, 0.0, -0.2, 0.0, 0.0, 0.0]))
    assert move is not None
    limit = 10.0 + 3.0 * move.duration_s
    before = fake.ms
    with pytest.raises(RobotError, match=rf"did not finish within {limit:.0f} s of the arm's time"):
        robot.move_to(move)
    assert limit < (fake.ms - before) / 1000.0 < 40.0  # stopped after the limit, before the end
