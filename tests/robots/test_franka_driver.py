"""The Franka driver against a stand-in franky (fast, no server): what franky-sim cannot do.

franky-sim has no reflexes, no user stop and no guiding mode (its server drops the connection
on the guiding command), so these paths are tested here through the driver with
:mod:`tests.robots.fake_franky`; everything franky-sim can do is tested against it in
``test_franka_sim.py``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import MotionInterrupted, RobotError
from dmp_teach.robots.franka import FrankaRobot
from dmp_teach.robots.franka import driver as franka_module
from dmp_teach.robots.franka.spec import HOME_POSE, MODELS
from dmp_teach.robots.streaming import StateRecorder, StreamPlan
from tests.robots.fake_franky import FakeArm, FakeFranky


def _robot(host: str = "127.0.0.1", **kw: object) -> tuple[FrankaRobot, FakeFranky]:
    fake = FakeFranky(**{k: v for k, v in kw.items() if k in _FAKE_KEYS})
    robot_kw = {k: v for k, v in kw.items() if k not in _FAKE_KEYS}
    robot = FrankaRobot(host, franky_module=fake, clock=fake.clock, **robot_kw)  # type: ignore[arg-type]
    return robot, fake


_FAKE_KEYS = {"reflex_at", "user_stop_at", "hang_commands", "refuse", "tick_s", "q0"}


def _bump(q0: np.ndarray, duration: float = 1.0, amp: float = 0.2) -> Trajectory:
    """A 250 Hz there-and-back bump on every joint from ``q0`` (rest at both ends)."""
    t = np.arange(0.0, duration + 1e-9, 0.004)
    s = t / duration
    shape = np.sin(np.pi * (10 * s**3 - 15 * s**4 + 6 * s**5)) ** 2
    y = q0[None, :] + amp * shape[:, None] * np.linspace(1.0, 0.4, 7)[None, :]
    return Trajectory(t, y, MODELS["fr3"].joint_names, "rollout", np.gradient(y, t, axis=0))


def test_spec_limits_and_home_pose() -> None:
    fr3 = MODELS["fr3"].limits()
    assert MODELS["fr3"].joint_names == tuple(f"fr3_joint{i}" for i in range(1, 8))
    assert np.allclose(fr3.velocity, [2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26])
    assert np.allclose(fr3.acceleration, 10.0) and np.allclose(fr3.jerk, 5000.0)
    panda = MODELS["panda"].limits()
    assert np.allclose(panda.acceleration, [15, 7.5, 10, 12.5, 15, 20, 20])
    assert np.allclose(panda.jerk, [7500, 3750, 5000, 6250, 7500, 10000, 10000])
    home = np.array(HOME_POSE)
    for lim in (fr3, panda):
        assert np.all(lim.lower < home) and np.all(home < lim.upper)


def test_loopback_means_simulator_no_realtime_no_guiding_command() -> None:
    robot, fake = _robot("127.0.0.1")
    assert fake.realtime_configs == ["ignore"] and not robot.configure_guiding
    robot.start_lead_through()
    robot.stop_lead_through()
    assert fake.arms[0].guiding_calls == []
    real, fake_real = _robot("10.0.0.2")
    assert fake_real.realtime_configs == ["enforce"] and real.configure_guiding


def test_lead_through_switches_guiding_mode_and_stamps_marks_at_250_hz() -> None:
    robot, fake = _robot("10.0.0.2")
    robot.start_lead_through()
    assert fake.arms[0].guiding_calls == [([True] * 6, True)]
    assert robot.in_lead_through
    deadline = time.monotonic() + 10.0
    while robot.recording_sample() < 50 and time.monotonic() < deadline:
        time.sleep(0.01)
    mark = robot.recording_sample()
    partial = robot.recording()
    assert partial is not None and mark >= 50
    # the mark is the newest 250 Hz sample: the recording so far ends at it (or one later)
    assert mark <= partial.n_samples - 1 <= mark + 1
    rec = robot.stop_lead_through()
    assert rec.kind == "demonstration" and rec.n_samples > mark
    assert np.allclose(np.diff(rec.t), 0.004)
    # locked again after the recording: the guide buttons move the arm only while recording
    assert fake.arms[0].guiding_calls == [([True] * 6, True), ([False] * 6, False)]
    assert robot.recording_sample() == -1 and robot.recording() is None


def test_connection_refused_is_one_line() -> None:
    with pytest.raises(RobotError, match="connection refused") as e:
        _robot("127.0.0.1", refuse=True)
    assert "\n" not in str(e.value) and e.value.param == "host"


def test_every_command_wait_has_a_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(franka_module, "COMMAND_TIMEOUT", 0.3)
    robot, _ = _robot("10.0.0.2", hang_commands=True)
    t0 = time.monotonic()
    with pytest.raises(RobotError, match=r"no answer within 0\.3 s"):
        robot.start_lead_through()
    with pytest.raises(RobotError, match=r"no answer within 0\.3 s"):
        robot.recover()
    assert time.monotonic() - t0 < 3.0
    assert not robot.in_lead_through


def test_execute_tracks_and_records_at_250_hz_first_run_slow() -> None:
    robot, _ = _robot(tick_s=0.001)  # about the real arm's clock
    ref = _bump(robot.read_state().q)
    assert robot.speed_for(ref) == 0.25  # first execution of this reference: slow
    out = robot.execute(ref)
    report = robot.last_execution
    assert report is not None and report.speed == 0.25 and not report.stopped
    # 1 s at 0.25 -> 4 s on the arm, plus the 0.4 s hold; the recording is on the
    # reference's clock (arm time x 0.25), a sample every 4 ms of it
    planned = 4.0 + franka_module.SETTLE_TIME
    assert planned - 0.004 <= report.duration_s <= planned + 0.1
    assert 0.25 * planned - 0.004 <= out.t[-1] <= 0.25 * (planned + 0.1)
    assert np.allclose(np.diff(out.t), 0.004)
    assert np.abs(out.y[-1] - ref.y[-1]).max() < 0.02 and np.abs(out.y[0] - ref.y[0]).max() < 1e-6
    mid = np.interp(0.5, out.t, out.y[:, 0])  # the path at the DMP's timing
    assert mid == pytest.approx(np.interp(0.5, ref.t, ref.y[:, 0]), abs=0.02)
    # the fake holds each published reference exactly, so it is behind the plan only by the
    # driver's own lag (a loaded machine: 0.024 rad beside two busy loops): at most the peak
    # speed times the longest publishing gap; the real tracking figure is franky-sim's
    assert ref.yd is not None
    v_peak = 0.25 * float(np.max(np.abs(ref.yd)))  # on the arm, at speed 0.25
    lag = report.reference_max_gap_s + 0.002  # plus the publish-to-cycle step
    assert report.max_tracking_error_rad <= v_peak * lag + 1e-9
    assert robot.speed_for(ref) == 1.0  # executed once: full speed from now on


def test_reflex_mid_motion_keeps_the_partial_recording() -> None:
    robot, _ = _robot(reflex_at=0.5, speed=1.0)
    ref = _bump(robot.read_state().q, duration=2.0)
    with pytest.raises(MotionInterrupted, match="joint_reflex") as e:
        robot.execute(ref)
    rec = e.value.recording
    # a first run (speed 0.25): 0.5 s on the arm is 0.125 s of the reference's clock
    assert isinstance(rec, Trajectory) and 0.25 * 0.4 < rec.t[-1] < 0.25 * 0.7
    assert e.value.recoverable and "error recovery" in str(e.value)
    assert robot.recover() is True


def test_user_stop_ends_the_motion_with_a_message() -> None:
    robot, _ = _robot(user_stop_at=0.3, speed=1.0)
    ref = _bump(robot.read_state().q, duration=2.0)
    with pytest.raises(MotionInterrupted, match="user stop or safety") as e:
        robot.execute(ref)
    assert isinstance(e.value.recording, Trajectory)


def test_stop_event_stops_smoothly_along_the_path() -> None:
    robot, _ = _robot(speed=1.0, first_speed=None, tick_s=0.001)
    ref = _bump(robot.read_state().q, duration=2.0, amp=0.4)
    stop = threading.Event()
    at_stop: list[float] = []

    def on_tick(state: object) -> None:  # stop when the arm moves fast (arm time, speed)
        speed = float(np.max(np.abs(state.qd)))  # type: ignore[attr-defined]
        if not at_stop and speed > 0.3:
            at_stop.extend([state.t, speed])  # type: ignore[attr-defined]
            stop.set()

    out = robot.execute(ref, stop=stop, on_tick=on_tick)
    report = robot.last_execution
    assert report is not None and report.stopped and at_stop
    t_stop = at_stop[0] - robot._t0
    assert out.t[-1] < 2.0  # ended before the path's end
    # joint speeds over 20 ms windows (the fake holds each published reference: steps)
    speed = np.abs(np.diff(out.y[::5], axis=0)) / np.diff(out.t[::5])[:, None]
    t_mid = out.t[::5][:-1]
    assert np.max(speed[-10:]) < 1e-3  # at rest at the end
    t_rest = float(t_mid[np.flatnonzero(np.max(speed, axis=1) > 1e-3)[-1]])
    # decelerated within half the FR3's 10 rad/s² (the stop's budget), not in one jump
    assert t_rest - t_stop >= 0.9 * at_stop[1] / (0.5 * 10.0)


def test_reference_far_from_the_arm_is_refused_before_moving() -> None:
    robot, fake = _robot(speed=1.0)
    ref = _bump(robot.read_state().q + 0.05)
    with pytest.raises(RobotError, match=r"starts 0\.0500 rad away"):
        robot.execute(ref)
    assert fake.arms[0]._thread is None  # no motion was started


def test_stream_plan_blends_the_start_and_stops_within_the_budget() -> None:
    ref = _bump(np.zeros(7), duration=1.0)
    start = np.full(7, 0.003)
    plan = StreamPlan(ref, 0.5, np.full(7, 10.0), start)
    assert plan.duration == pytest.approx(2.0)
    q, _ = plan.reference_at(0.0)
    assert np.allclose(q, start)  # the first command is where the arm is
    q, _ = plan.reference_at(plan.BLEND)
    assert np.allclose(q, plan.spline(plan.BLEND))
    plan.request_stop(1.0)
    taus = [plan.tau(1.0 + u)[0] for u in np.linspace(0, plan.stop_time + 0.5, 200)]
    assert np.all(np.diff(taus) >= -1e-12)
    assert taus[-1] == pytest.approx(1.0 + plan.stop_time / 2)
    assert plan.tau(5.0)[1] == 0.0 and plan.finished(1.0 + plan.stop_time + 0.4, 0.4)


def test_recorder_resamples_and_reports_gaps() -> None:
    rec = StateRecorder()
    for ms in [*range(0, 100), *range(120, 200)]:  # a 20 ms hole
        rec.add(ms / 1000.0, np.full(7, ms / 1000.0), np.zeros(7))
    rec.add(0.05, np.zeros(7), np.zeros(7))  # out of order: ignored
    res = rec.resampled(250.0)
    assert res is not None
    assert np.allclose(np.diff(res.t), 0.004) and res.t[-1] == pytest.approx(0.196)
    assert np.allclose(res.q[:, 0], res.t)  # linear in time: interpolation is exact
    assert res.raw_max_gap_s == pytest.approx(0.021) and res.raw_samples == 180


def test_arm_status_line_and_the_task_panel_without_a_task_check() -> None:
    """Issue 14: no task check on a real arm; the task panel says so and shows the arm's word."""
    from dmp_teach.robot import SupportsArmStatus, SupportsTaskCheck
    from dmp_teach.ui.screens import _task_text
    from dmp_teach.ui.views import SessionView

    robot, _ = _robot()
    assert isinstance(robot, SupportsArmStatus) and not isinstance(robot, SupportsTaskCheck)
    line = robot.arm_status()
    assert line == "Idle; no errors; no contact"
    view = SessionView(
        state="awaiting_verdict", next_step="", valid=frozenset(), task_check=False, arm_status=line
    )
    text = _task_text(view).plain
    assert "no task check on this robot: the verdict is yours" in text
    assert "accept (a) or reject (r)" in text and "arm: Idle; no errors" in text
    robot.start_lead_through()
    assert "hold the enabling device" in robot.arm_status()
    robot.stop_lead_through()


def _hand(delta: np.ndarray, duration: float) -> Callable[[float], np.ndarray]:
    """An operator's hand: a minimum-jerk move by ``delta`` (7,) over ``duration`` s, then still."""

    def at(t: float) -> np.ndarray:
        s = min(max(t / duration, 0.0), 1.0)
        return delta * (10 * s**3 - 15 * s**4 + 6 * s**5)

    return at


#: The recording against :func:`_served_at_250_hz`: a state served to another call (the
#: status read) is not in the driver's recording, so the two interpolate across 1 or 2 ms: at
#: most a (2 ms)² / 8 = 4.5e-7 rad with the hands' accelerations up to 0.9 rad/s².
SERVED_TOL = 1e-6


def _served_at_250_hz(fake: FakeArm, t0: float, t: np.ndarray) -> np.ndarray:
    """The states the stand-in served, linearly interpolated at ``t0 + t`` (the recording's
    grid): what the driver must have recorded from the measured joints."""
    t_raw = np.array([s[0] for s in fake.served])
    q_raw = np.array([s[1] for s in fake.served])
    return np.column_stack([np.interp(t0 + t, t_raw, q_raw[:, j]) for j in range(7)])


def _wait_sample(robot: FrankaRobot, sample: int) -> None:
    deadline = time.monotonic() + 20.0
    while robot.recording_sample() < sample and time.monotonic() < deadline:
        time.sleep(0.005)
    assert robot.recording_sample() >= sample


def test_guiding_mode_around_a_demonstration_and_a_correction_in_a_session(
    tmp_path: Path,
) -> None:
    """The stand-in franky (not franky-sim: its server exits on the guiding command, and no
    hand moves an arm in CI) whose "hand" moves the joints while guiding mode is unlocked:
    the session's demonstration and correction switch guiding on and lock it after; each
    recording is the measured joints at 250 Hz; the mark is the robot's sample at the press."""
    from dmp_teach.storage import Library
    from dmp_teach.workflow import TeachingSession, arm

    delta = np.array([0.3, -0.2, 0.25, 0.3, 0.2, 0.3, 0.35])
    fake_module = FakeFranky(hand=_hand(delta, 1.5), tick_s=0.0002)
    robot = FrankaRobot(
        "10.0.0.2", franky_module=fake_module, speed=1.0, first_speed=None, clock=fake_module.clock
    )
    fake = fake_module.arms[0]
    on, off = ([True] * 6, True), ([False] * 6, False)
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        session = TeachingSession(robot, library)
        q_on = robot.read_state().q
        session.start_demonstration()
        assert fake.guiding_calls == [on] and robot.status()["guiding"] is True
        _wait_sample(robot, 500)  # 2 s of arm time: the hand's 1.5 s move and a rest
        session.finish_demonstration()
        assert fake.guiding_calls == [on, off] and robot.status()["guiding"] is False
        demo = session.demonstration
        assert demo is not None and np.allclose(np.diff(demo.t), 0.004)
        t0 = fake.served[0][0]  # the driver's first state (read just after unlocking)
        assert np.abs(demo.y - _served_at_250_hz(fake, t0, demo.t)).max() < SERVED_TOL
        assert np.abs(demo.y[-1] - (q_on + delta)).max() < 1e-9
        assert session.state == "ready"  # the DMP was fitted from it

        move = arm.start_move(session)  # the arm stands at the demonstration's end
        assert move is not None
        session.evaluate(start_move=move)
        assert session.state == "awaiting_verdict", session.last_error
        fake.served.clear()
        fake.cfg.hand = _hand(np.where(np.arange(7) % 2 == 0, 0.1, -0.1), 1.0)
        session.reject()  # the corrective lead-through
        assert fake.guiding_calls == [on, off, on]
        _wait_sample(robot, 150)
        before = robot.recording_sample()
        mark = session.mark_separation()
        after = robot.recording_sample()
        assert before <= mark <= after  # the newest measured state's sample at the press
        recording = robot.recording()
        assert recording is not None and session.mark_time == recording.t[mark]
        _wait_sample(robot, mark + 100)
        session.finish_correction()
        assert fake.guiding_calls == [on, off, on, off]
        corrective = session.corrective
        assert corrective is not None and np.allclose(np.diff(corrective.t), 0.004)
        t0 = fake.served[0][0]
        assert np.abs(corrective.y - _served_at_250_hz(fake, t0, corrective.t)).max() < SERVED_TOL
        (saved,) = library.list_trajectories(kind="corrective")
        assert library.get_trajectory(saved.id).to_trajectory().n_samples == corrective.n_samples


def test_a_connection_lost_during_lead_through_shows_at_once_and_the_recording_is_kept() -> None:
    """The stand-in franky (not franky-sim): the arm stops answering mid-recording; the arm
    panel's line says so while still in lead-through, and stopping keeps what was recorded."""
    robot, fake = _robot("10.0.0.2")
    robot.start_lead_through()
    deadline = time.monotonic() + 10.0
    while robot.recording_sample() < 50 and time.monotonic() < deadline:
        time.sleep(0.01)
    fake.arms[0].dead = True  # no more states: franky raises NetworkException
    deadline = time.monotonic() + 10.0
    while robot.lead_fault() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    line = robot.arm_status()
    assert line.startswith("the connection to the arm was lost: UDP receive: Timeout")
    assert line.endswith("stop the recording: it is kept")
    with pytest.raises(MotionInterrupted, match="recorded were kept") as e:
        robot.stop_lead_through()
    rec = e.value.recording
    assert isinstance(rec, Trajectory) and rec.n_samples > 50
    assert fake.arms[0].guiding_calls == [([True] * 6, True)]  # nothing sent once lost
