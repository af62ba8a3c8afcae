"""The Franka driver and its commands against franky-sim (the real libfranka protocol, loopback).

All tests of this module share one franky-sim (module fixture) and so run one after another
(``--dist loadfile``); the lost-connection test starts its own server and kills it. franky-sim
runs its 1 kHz loop in Python: on a loaded machine its clock runs slower than the wall clock
(the driver follows the arm's clock, so the motion is the same, only slower to watch).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import DMP
from dmp_teach.dmp.retrace import RetracePath
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import DmpTeachError, RobotError
from dmp_teach.robots import open_robot
from dmp_teach.robots.franka import SETTLE_TIME, ExecutionReport, FrankaRobot
from dmp_teach.robots.franka import driver as franka_module
from dmp_teach.storage import Library
from dmp_teach.workflow import check_limits
from dmp_teach.workflow.execution import tracking_error
from tests.robots.conftest import SimServer, franky_sim_server
from tests.robots.faulty_franky import ANOTHER_LOOP, Faults, FaultyFranky

#: the joint displacements of the test motion (rad): every joint moves, none near its limits
MOVE = np.array([0.5, -0.4, 0.4, -0.5, 0.6, 0.4, 0.6])
#: seconds of a minimum-jerk leg that only brings the arm back to where a test found it (peak
#: 0.75 rad/s, 1.5 rad/s^2 for MOVE's 0.6 rad: well within the FR3's limits)
RETURN_TIME = 1.5
#: seconds of the DMP the TUI test evaluates (its first run, at 0.25 speed, takes 4x on the arm)
TUI_MOTION = 0.75


def _min_jerk(
    q0: np.ndarray, q1: np.ndarray, duration: float, names: tuple[str, ...]
) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, 0.004)
    s = (t / duration)[:, None]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    y = q0[None, :] + (q1 - q0)[None, :] * blend
    return Trajectory(t, y, names, "rollout", (q1 - q0)[None, :] * dblend)


def _fit(motion: Trajectory) -> DMP:
    return DMP.fit(motion.t, motion.y, joint_names=motion.joint_names)


def _execute_stored(dmp: DMP, name: str, server: SimServer, db: Path) -> tuple[int, dict[str, Any]]:
    """Store ``dmp`` in the library ``db``, run ``dmp-teach execute`` of it at speed 1 on the
    server's arm; the stored DMP's id and the command's ``--json`` result."""
    with Library.open(db, create=True) as library:
        dmp_id = library.add_dmp(dmp, name=name, origin="demonstration").id
    out = db.with_name("run.json")
    argv = ["execute", str(dmp_id), "--robot", "franka", "--host", server.host]
    argv += ["--speed", "1", "--yes", "--json", str(out), "--db", str(db)]
    assert main(argv) == 0
    result: dict[str, Any] = json.loads(out.read_text())
    return dmp_id, result


def _tracking_bound(reference: Trajectory, report: ExecutionReport) -> float:
    """The issue's 5 mrad, plus what a starved reference thread explains: while no new
    reference comes the arm's controller holds the last one, so the arm lags by about
    speed × gap (on this loaded 2-core VM the thread was starved for up to ~30 ms)."""
    assert reference.yd is not None
    v_peak = float(np.max(np.abs(reference.yd)))
    return 5e-3 + v_peak * max(0.0, report.reference_max_gap_s - 0.005)


@pytest.fixture
def arm(franky_sim: SimServer) -> Iterator[FrankaRobot]:
    """A connection for one test (franky-sim serves one client: the CLI's needs it closed)."""
    robot = open_robot("franka", host=franky_sim.host, speed=1.0)
    assert isinstance(robot, FrankaRobot)
    robot.first_speed = None  # the first-execution rule is tested with the stand-in
    yield robot
    robot.close()


def test_robot_check_json(franky_sim: SimServer, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robot", "check", "--robot", "franka", "--host", franky_sim.host, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["connected"] is True and info["robot"] == "franka-fr3"
    assert info["joints"] == [f"fr3_joint{i}" for i in range(1, 8)]
    assert len(info["q"]) == 7 and info["q"][3] == pytest.approx(-1.57, abs=0.05)  # sim's pose
    assert info["limits"]["acceleration"] == [10.0] * 7 and info["limits"]["jerk"] == [5000.0] * 7
    assert info["control_rate_hz"] == 1000.0 and info["recording_rate_hz"] == 250.0
    assert info["guiding"] is False and info["robot_mode"] == "Idle" and info["errors"] == []


def test_connection_refused_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    t0 = time.monotonic()
    code = main(["robot", "check", "--robot", "franka", "--host", "127.0.0.1", "--json"])
    out, err = capsys.readouterr()
    if code == 0:  # someone runs a franky-sim on 127.0.0.1 by hand: nothing to refuse there
        pytest.skip("a franky-sim listens on 127.0.0.1")
    assert code == 2 and time.monotonic() - t0 < 15
    assert json.loads(out)["connected"] is False
    (line,) = err.strip().splitlines()
    assert "connection refused" in line and "(option --host)" in line


@dataclass(frozen=True)
class RecordedMotion:
    """The 3.5 s test motion as the driver commanded and recorded it on franky-sim."""

    q0: np.ndarray
    reference: Trajectory
    recorded: Trajectory
    report: ExecutionReport


@pytest.fixture(scope="module")
def recorded_motion(franky_sim: SimServer) -> RecordedMotion:
    """The module's one 3.5 s motion of every joint (:data:`MOVE`), commanded at speed 1 and
    recorded, then the arm moved back to where it started (a shorter leg: only the way back).
    Two tests read it: the recording's rate and tracking, and a DMP fitted to it."""
    robot = open_robot("franka", host=franky_sim.host, speed=1.0)
    assert isinstance(robot, FrankaRobot)
    robot.first_speed = None  # the first-execution rule is tested with the stand-in
    try:
        q0 = robot.read_state().q
        reference = _min_jerk(q0, q0 + MOVE, 3.5, robot.joint_names)
        check_limits(reference, robot.limits, start=robot.read_state())
        recorded = robot.execute(reference)
        report = robot.last_execution
        assert report is not None
        robot.execute(_min_jerk(robot.read_state().q, q0, RETURN_TIME, robot.joint_names))
    finally:
        robot.close()
    return RecordedMotion(q0, reference, recorded, report)


def test_commanded_motion_recorded_at_250_hz_without_gaps(recorded_motion: RecordedMotion) -> None:
    q0, reference = recorded_motion.q0, recorded_motion.reference
    recorded, report = recorded_motion.recorded, recorded_motion.report
    assert not report.stopped
    assert np.allclose(np.diff(recorded.t), 0.004)  # a sample every 4 ms on the arm's clock
    # the path and the hold; the driver stops a little later when the machine stalls it
    assert 3.5 + SETTLE_TIME - 0.004 <= recorded.t[-1] <= 3.5 + SETTLE_TIME + 0.1
    # the raw 1 kHz state stream behind it: libfranka keeps the newest packet, so a loaded
    # machine loses some (measured: gaps of 10-91 ms with 7 engineers on 2 cores)
    assert report.raw_max_gap_s < 0.1 and report.arm_rate_hz > 500
    assert np.abs(recorded.y[-1] - (q0 + MOVE)).max() < 5e-3
    assert report.max_tracking_error_rad < _tracking_bound(reference, report)


def test_execute_a_dmp_fitted_from_a_recorded_motion(
    franky_sim: SimServer, recorded_motion: RecordedMotion, tmp_path: Path
) -> None:
    """Issue 14: a 7-joint 3-5 s motion recorded on the arm, fitted, executed at speed 1.0."""
    q0 = recorded_motion.q0  # the arm is back there (the fixture's way back)
    demo = recorded_motion.recorded.with_kind("demonstration")
    dmp = DMP.fit(demo.t, demo.y, joint_names=demo.joint_names)
    assert 3.0 <= dmp.tau <= 5.0
    db = tmp_path / "lib.sqlite"
    dmp_id, result = _execute_stored(dmp, "recorded on franky-sim", franky_sim, db)
    assert result["stopped"] is False and result["speed"] == 1.0
    assert dmp.tau + SETTLE_TIME - 0.008 <= result["duration_s"] <= dmp.tau + SETTLE_TIME + 0.1
    # the target (5 mrad at speed 1.0), plus what a starved reference thread explains
    reference = dmp.rollout(dt=0.004, y0=q0)
    assert reference.yd is not None
    gap = result["arm"]["reference_max_gap_s"]
    bound = 5e-3 + float(np.max(np.abs(reference.yd))) * max(0.0, gap - 0.005)
    assert result["max_tracking_error_rad"] <= bound
    assert result["arm"]["max_tracking_error_rad_1khz"] <= bound
    with Library.open(db) as library:
        saved = library.get_trajectory(result["trajectory_id"])
        assert saved.kind == "evaluation" and saved.dmp_id == dmp_id
        executed = saved.to_trajectory()
    print(json.dumps(result))  # the measured figures, in the test log
    reference = dmp.rollout(dt=0.004, y0=executed.y[0])
    assert tracking_error(reference, executed) == pytest.approx(
        result["max_tracking_error_rad"], abs=2e-3
    )


def test_execute_moves_to_the_start_waits_until_at_rest_then_runs(
    franky_sim: SimServer, arm: FrankaRobot, tmp_path: Path
) -> None:
    """``dmp-teach execute`` of a DMP that starts away from the arm (every joint, joint 7 by
    0.3 rad): the slow move, the hold until the arm is at rest (franky-sim's own hold leaves
    joint 7 chattering at +-0.077 rad/s, which the start check refuses), then the run."""
    q_now = arm.read_state().q
    names = arm.joint_names
    arm.close()
    start = q_now + np.array([0.1, -0.1, 0.1, 0.2, 0.1, 0.1, 0.3])
    motion = _min_jerk(start, start + 0.5 * MOVE, 2.0, names)
    dmp = DMP.fit(motion.t, motion.y, joint_names=names)
    db = tmp_path / "lib.sqlite"
    _, result = _execute_stored(dmp, "away from the arm", franky_sim, db)
    print(json.dumps(result))  # the measured figures (settle_s: arm seconds), in the test log
    assert result["stopped"] is False
    assert franka_module.SETTLE_WINDOW <= result["arm"]["settle_s"] < franka_module.SETTLE_WAIT
    with Library.open(db) as library:
        executed = library.get_trajectory(result["trajectory_id"]).to_trajectory()
    assert np.abs(executed.y[0] - start).max() < franka_module.AT_POSE
    assert np.abs(executed.y[-1] - (start + 0.5 * MOVE)).max() < 5e-3
    again = open_robot("franka", host=franky_sim.host)
    back = again.plan_move(q_now)  # type: ignore[attr-defined]
    assert back is not None
    again.move_to(back)  # type: ignore[attr-defined]
    again.close()  # type: ignore[attr-defined]


def test_a_reference_beyond_the_limits_is_refused_before_motion(
    franky_sim: SimServer, arm: FrankaRobot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = arm.read_state()
    names = arm.joint_names
    arm.close()
    fast = _min_jerk(before.q, before.q + MOVE, 0.25, names)  # 0.6 rad in 0.25 s
    dmp = DMP.fit(fast.t, fast.y, joint_names=fast.joint_names)
    db = tmp_path / "lib.sqlite"
    with Library.open(db, create=True) as library:
        dmp_id = library.add_dmp(dmp, name="too fast", origin="demonstration").id
    argv = ["execute", str(dmp_id), "--robot", "franka", "--host", franky_sim.host]
    argv += ["--speed", "1", "--yes", "--db", str(db)]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "would" in line and "nothing was moved" in line  # position or velocity: the fit
    # of a 0.25 s motion overshoots, so which limit comes first depends on the fit
    again = open_robot("franka", host=franky_sim.host)
    after = again.read_state()
    again.close()  # type: ignore[attr-defined]
    assert np.abs(after.q - before.q).max() < 1e-3
    with Library.open(db) as library:
        assert library.list_trajectories() == []


def test_a_dmp_whose_1_khz_command_jerks_past_the_limit_is_refused_on_franky_sim(
    franky_sim: SimServer, arm: FrankaRobot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tests.robots.test_franka_jerk import _abrupt_dmp

    before = arm.read_state()
    names = arm.joint_names
    arm.close()
    dmp = _abrupt_dmp(before.q, names, 6.4)  # 1600 rad/s³ at 250 Hz, 6400 at the arm's 1 kHz
    db = tmp_path / "lib.sqlite"
    with Library.open(db, create=True) as library:
        dmp_id = library.add_dmp(dmp, name="abrupt start", origin="demonstration").id
    argv = ["execute", str(dmp_id), "--robot", "franka", "--host", franky_sim.host]
    argv += ["--speed", "1", "--yes", "--db", str(db)]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "command at the arm's 1000 Hz would jerk" in line and "nothing was moved" in line
    again = open_robot("franka", host=franky_sim.host)
    after = again.read_state()
    again.close()  # type: ignore[attr-defined]
    assert np.abs(after.q - before.q).max() < 1e-3


def test_lead_through_records_the_measured_joints_and_stamps_marks(arm: FrankaRobot) -> None:
    """franky-sim has no guiding mode: the driver does not send the command to a loopback
    host, and records what the arm measures (it stands still here)."""
    assert not arm.configure_guiding
    arm.start_lead_through()
    deadline = time.monotonic() + 30
    while arm.recording_sample() < 100 and time.monotonic() < deadline:
        time.sleep(0.05)
    mark = arm.recording_sample()
    status = arm.status()
    rec = arm.stop_lead_through()
    assert mark >= 100 and rec.n_samples > mark and np.allclose(np.diff(rec.t), 0.004)
    assert rec.kind == "demonstration" and status["guiding"] is False
    assert np.abs(rec.y - rec.y[0]).max() < 1e-3


def test_server_killed_mid_motion_gives_a_clear_error_and_a_saved_partial_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    with franky_sim_server() as server:
        probe = open_robot("franka", host=server.host, speed=1.0)
        q0 = probe.read_state().q
        names = probe.joint_names
        probe.close()  # type: ignore[attr-defined]
        motion = _min_jerk(q0, q0 + MOVE, 4.0, names)
        dmp = DMP.fit(motion.t, motion.y, joint_names=names)
        db = tmp_path / "lib.sqlite"
        with Library.open(db, create=True) as library:
            dmp_id = library.add_dmp(dmp, name="interrupted", origin="demonstration").id

        # kill the server 1 s (arm time) into the motion: wrap execute to count the states
        original = FrankaRobot.execute

        def execute_and_kill(self: FrankaRobot, reference: Trajectory, **kw: object) -> object:
            ticks = [0]

            def on_tick(_state: object) -> None:
                ticks[0] += 1
                if ticks[0] == 1000:
                    threading.Thread(target=server.kill, daemon=True).start()

            return original(self, reference, stop=kw.get("stop"), on_tick=on_tick)  # type: ignore[arg-type]

        monkeypatch.setattr(FrankaRobot, "execute", execute_and_kill)
        argv = ["execute", str(dmp_id), "--robot", "franka", "--host", server.host]
        argv += ["--speed", "1", "--yes", "--db", str(db)]
        t0 = time.monotonic()
        code = main(argv)
        assert code == 2 and time.monotonic() - t0 < 60
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert "connection to the arm was lost" in line and "saved as trajectory" in line
        with Library.open(db) as library:
            (summary,) = library.list_trajectories(dmp_id=dmp_id)
            saved = library.get_trajectory(summary.id)
        assert saved.kind == "evaluation" and saved.note.startswith("partial:")
        partial = saved.to_trajectory()
        assert 0.9 < partial.t[-1] < 4.0 and np.allclose(np.diff(partial.t), 0.004)


def test_a_move_to_a_pose_takes_the_planned_time_and_reaches_the_pose(arm: FrankaRobot) -> None:
    """franky's own jerk-limited profile (ruckig) against the driver's estimate
    (franka_moves): the arm's clock from the move's start until it is within 1 mrad."""
    q0 = arm.read_state().q
    target = q0 + np.array([0.0, 0.1, 0.0, -0.3, 0.0, 0.1, 0.0])
    move = arm.plan_move(target)
    assert move is not None and move.joint == "fr3_joint4"
    t0 = arm.read_state().t
    arm.move_to(move)
    after = arm.read_state()
    # the profile, then up to ~0.5 s until the arm is within 1 mrad (measured: 9 mrad behind
    # when franky's motion ends, within 0.4 mrad 0.5 s later)
    assert 0.95 * move.duration_s <= after.t - t0 <= move.duration_s + 1.0
    assert np.abs(after.q - target).max() <= 1e-3
    back = arm.plan_move(q0)
    assert back is not None
    arm.move_to(back)


def test_error_recovery_answers_and_the_arm_reports_no_fault(arm: FrankaRobot) -> None:
    """franky-sim never reports errors or reflexes (its robot mode is Idle or Move and every
    error flag is false), so a reflex is tested with the stand-in (test_franka_moves.py)."""
    assert arm.arm_fault() is None
    assert arm.recover() is True
    assert arm.arm_status() == "Idle; no errors; no contact"


def test_guiding_mode_on_franky_sim_is_named_unsupported(monkeypatch: pytest.MonkeyPatch) -> None:
    """franky-sim 1.0.4 has no handler for the guiding-mode command: its server exits
    (``KeyError: 6``); the driver says so in one line instead of a bare timeout."""
    monkeypatch.setattr(franka_module, "COMMAND_TIMEOUT", 3.0)
    with franky_sim_server() as server:
        robot = FrankaRobot(server.host, configure_guiding=True)
        t0 = time.monotonic()
        with pytest.raises(RobotError) as e:
            robot.start_lead_through()
        assert time.monotonic() - t0 < 15.0
        assert str(e.value).startswith(
            f"guiding mode is not supported by the server at {server.host}"
        )
        assert not robot.in_lead_through
        server.process.wait(timeout=10)  # it exited on the command
        assert any("KeyError: 6" in line for line in server.output)


async def test_the_tui_loop_on_franky_sim(franky_sim: SimServer, tmp_path: Path) -> None:
    """Issue 14: the TUI (``dmp-teach --robot franka --host ...``) on franky-sim, except what
    needs hands: pick a DMP, confirm the move to its start, evaluate, the operator's verdict
    (no task check); the lead-throughs say what they ask of the operator (there is nobody to
    lead the simulated arm, so they are cancelled after the robot's back-off, issue 27:
    :func:`_back_off_in_the_tui`)."""
    from dmp_teach.cli.tui import build_app
    from dmp_teach.ui.arm import MoveToStartScreen
    from dmp_teach.ui.screens import MainScreen
    from tests.robots.test_franka_tui import logged, text_of
    from tests.ui.conftest import press, settled, until

    probe = open_robot("franka", host=franky_sim.host)
    q_now = probe.read_state().q
    names = probe.joint_names
    probe.close()  # type: ignore[attr-defined]
    start = q_now + np.array([0.0, 0.0, 0.0, 0.15, 0.0, 0.0, 0.0])
    motion = _min_jerk(start, start + 0.5 * MOVE, TUI_MOTION, names)
    db = tmp_path / "lib.sqlite"
    with Library.open(db, create=True) as library:
        dmp = DMP.fit(motion.t, motion.y, joint_names=names)
        dmp_id = library.add_dmp(dmp, name="for franky-sim", origin="demonstration").id
    app, close = build_app(
        robot="franka", robot_options={"host": franky_sim.host}, db=db, new_session=True
    )
    try:
        async with app.run_test(size=(120, 40)) as pilot:
            await settled(pilot, "idle")
            await press(pilot, "d")  # a demonstration: what the operator would do on the arm
            await settled(pilot, "demonstrating")
            await until(pilot, lambda: "you lead the arm by hand" in text_of(app, "#arm"))
            assert "hold the enabling device and press the two guide buttons" in " ".join(
                line.strip(" │") for line in text_of(app, "#task").splitlines()
            )
            await press(pilot, "escape")  # nobody leads the simulated arm: cancel
            await settled(pilot, "idle")

            await press(pilot, "l")  # the library: pick the stored DMP once its rows are
            # shown (a worker thread reads them; an enter before that selects nothing)
            await until(pilot, lambda: getattr(app.screen, "shown_id", None) == dmp_id)
            await press(pilot, "enter")
            await settled(pilot, "ready")
            assert app.view is not None and app.view.dmp_id == dmp_id
            await press(pilot, "e")
            await until(pilot, lambda: isinstance(app.screen, MoveToStartScreen), 60, "dialog")
            assert "at most 0.15 rad (fr3_joint4)" in app.screen.text.plain
            await press(pilot, "y")
            await until(pilot, lambda: isinstance(app.screen, MainScreen))
            await settled(pilot, "awaiting_verdict", timeout=180)
            report = app.robot.last_execution
            held = report.reference_held_s  # the plan held while the driver's thread was late
            print(f"reference held {held:.3f} s, longest gap {report.reference_max_gap_s:.3f} s")
            assert "no task check on this robot: the verdict is yours" in text_of(app, "#task")
            assert "arm: Idle; no errors; no contact" in text_of(app, "#task")

            await press(pilot, "r")  # reject: the corrective lead-through asks for the hands
            await settled(pilot, "correcting")
            await until(pilot, lambda: "enabling device" in text_of(app, "#task"))
            await _back_off_in_the_tui(app, pilot)
            await press(pilot, "escape")  # cancel the correction: back to the verdict
            await settled(pilot, "awaiting_verdict")
            await press(pilot, "a")
            await settled(pilot, "successful")
            assert "evaluation" in logged(app)
    finally:
        app.shutdown()
        app.bridge.wait_stopped(10.0)
        close()
    with Library.open(db) as library:
        (summary,) = library.list_trajectories(dmp_id=dmp_id, kind="evaluation")
        executed = library.get_trajectory(summary.id).to_trajectory()
    # the first run of a DMP at 0.25 speed: 0.75 s -> 3 s on the arm, plus the settle and the
    # time the plan was held for a late driver thread; recorded on the reference's clock (arm
    # time x 0.25), a sample every 4 ms of it
    on_arm = dmp.tau / 0.25 + held
    assert np.allclose(np.diff(executed.t), 0.004)
    assert 0.25 * (on_arm + SETTLE_TIME) - 0.008 <= executed.t[-1]
    assert executed.t[-1] <= 0.25 * (on_arm + 0.1 + SETTLE_TIME)
    assert np.abs(executed.y[0] - start).max() < 5e-3  # it started at the DMP's start


async def _back_off_in_the_tui(app: Any, pilot: Any) -> None:
    """Issue 27 on franky-sim: ``b`` backs the arm off along the executed joints (the arm
    panel's progress line), ``space`` stops it and marks where it came to rest; then a back-off
    too far from the path and one leaving a joint's range are refused in one line, and the
    arm, at rest since the stop, does not move."""
    from tests.robots.test_franka_tui import logged, text_of
    from tests.ui.conftest import press, settled, until

    session, robot = app.bridge.session, app.robot
    deficient = session.deficient
    # the repeats' gap that means "released": long, so that a loaded machine's slow presses
    # do not release it (the hold's timing is tests/ui/test_backoff.py's; each new back-off
    # starts with the slow creep again); the first gap too: a first repeat later than its
    # 0.75 s released the hold before the arm left the creep (run 2 of the 21:14 series)
    app.back_off_hold.first_gap_s = app.back_off_hold.repeat_gap_s = 5.0
    deadline = time.monotonic() + 120.0  # a guard against a hang, not a timing bound
    shown = False
    q0 = robot.read_state().q
    await press(pilot, "b")
    while np.abs(robot.read_state().q - q0).max() < 0.005:  # rad: in the slow creep
        assert time.monotonic() < deadline, f"the back-off never went: {robot.back_off_status()}"
        await pilot.pause(0.1)
        await press(pilot, "b")  # held: the keyboard's auto-repeat
        shown = shown or "robot back:" in text_of(app, "#arm")  # the progress line
    assert session.state == "backing_off" and shown
    await press(pilot, "space")
    await settled(pilot, "correcting", timeout=60)
    done = robot.back_off_status()
    assert done.reason == "released" and session.mark_sample == done.stop_sample
    assert "back-offstoppedat" in logged(app) and "separationmarked" in logged(app)
    back = robot.recording().y[done.start_sample : done.stop_sample + 1]
    path = RetracePath(deficient)
    assert max(path.nearest(q)[1] for q in back[::10]) < 0.01  # along the executed joints
    nearest = [int(np.argmin(np.abs(deficient.y - q).max(axis=1))) for q in (back[0], back[-1])]
    assert nearest[1] < nearest[0] and np.abs(back[-1] - q0).max() > 0.005  # backwards
    q, t = robot.read_state().q, robot.read_state().t
    beyond = deficient.y.copy()
    beyond[5, 0] = robot.limits.upper[0] + 0.01
    for y, what in ((deficient.y + 0.1, "from the executed motion"), (beyond, "range")):
        with pytest.raises(DmpTeachError, match=what) as refused:
            robot.start_back_off(Trajectory(deficient.t, y, deficient.joint_names))
        assert "\n" not in str(refused.value)
    assert robot.back_off_status() == done  # nothing started
    await until(pilot, lambda: robot.read_state().t > t + 0.3, 30, "0.3 s of the arm's clock")
    assert np.abs(robot.read_state().q - q).max() < 2e-3  # franky-sim's hold chatter: urad


# ---------------------------------------------------------------------- faults franky-sim lacks
@pytest.fixture
def faulty_arm(franky_sim: SimServer) -> Iterator[Callable[..., tuple[FrankaRobot, FaultyFranky]]]:
    """Makes the driver on franky-sim through the fault-injecting layer
    (tests/robots/faulty_franky); afterwards, whatever happened, disconnects it and moves the
    arm back to where the test found it (the module's tests share the arm: their motions
    must not add up to a joint limit)."""
    import franky

    made: list[tuple[FrankaRobot, FaultyFranky]] = []
    found: list[np.ndarray] = []

    def make(**faults: Any) -> tuple[FrankaRobot, FaultyFranky]:
        module = FaultyFranky(franky, Faults(**faults))
        robot = FrankaRobot(franky_sim.host, franky_module=module, speed=1.0, first_speed=None)
        made.append((robot, module))
        found.append(robot.read_state().q)
        return robot, module

    yield make
    for robot, module in made:
        robot.close()
        module.close()
    if found:
        plain = open_robot("franka", host=franky_sim.host)
        try:
            back = plain.plan_move(found[0])  # type: ignore[attr-defined]
            if back is not None:
                plain.move_to(back)  # type: ignore[attr-defined]
        finally:
            plain.close()  # type: ignore[attr-defined]


#: fault -> (what to inject, the cause the one line names, what recovery says then)
MID_MOTION_FAULTS = {
    "reflex": (
        {"reflex_after": 400},
        "the arm stopped the motion: Move command aborted: motion aborted by reflex! "
        '["joint_reflex"]',
        "reflex: joint_reflex",
    ),
    "user stop": (
        {"user_stop_after": 400},
        "the arm stopped the motion: Move command aborted: User Stop pressed!",
        "the user stop is pressed (release it first)",
    ),
    "connection lost": (
        {"lose_after": 400},
        "the connection to the arm was lost (UDP receive: Timeout)",
        "no state: reading the state failed: UDP receive: Timeout",
    ),
}


@pytest.mark.parametrize("fault", list(MID_MOTION_FAULTS))
def test_a_fault_mid_motion_leaves_a_safe_session_and_recovery_works(
    faulty_arm: Callable[..., tuple[FrankaRobot, FaultyFranky]], tmp_path: Path, fault: str
) -> None:
    """franky-sim with injected faults (franky's own exception types, at 400 states = 0.4 s
    of a 1.5 s evaluation): one line, the session in ``error`` with the partial evaluation
    saved, the arm at rest, the fault shown and ``c``'s recovery clearing it (the user stop
    only once released; a lost connection by connecting again), then the next evaluation
    runs."""
    from dmp_teach.workflow import TeachingSession, arm

    inject, cause, shown = MID_MOTION_FAULTS[fault]
    robot, module = faulty_arm(**inject)
    q0 = robot.read_state().q
    dmp = _fit(_min_jerk(q0, q0 + 0.5 * MOVE, 1.5, robot.joint_names))
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        session = TeachingSession(robot, library)
        session.select_dmp(library.add_dmp(dmp, name="f", origin="demonstration").id)
        t0 = time.monotonic()
        session.evaluate()
        assert time.monotonic() - t0 < 30.0  # nothing hangs
        assert session.state == "error" and session.last_error is not None
        (line,) = session.last_error.splitlines()
        assert cause in line and "measured so far were kept" in line
        (saved,) = library.list_trajectories(kind="evaluation")
        partial = library.get_trajectory(saved.id)
        assert partial.note.startswith("partial: ") and 0.3 < partial.to_trajectory().t[-1] < 1.0
        assert arm.arm_fault(session) == shown
        if fault == "user stop":
            refused = arm.recover_arm(session)
            assert not refused.done and "release it, then recover" in refused.advice.text
            module.robots[-1].release_user_stop()
            assert arm.arm_fault(session) is None  # released: nothing left to recover
        else:
            recovery = arm.recover_arm(session)
            assert recovery.done, recovery.advice.text
            assert arm.arm_fault(session) is None
        # stopped, not moving on (by position: franky-sim's own hold of an arm stopped
        # mid-motion reads joint 7 chattering at up to 0.09 rad/s, a few urad each way)
        before = robot.read_state()
        time.sleep(0.3)
        after = robot.read_state()
        assert after.t > before.t and np.abs(after.q - before.q).max() < 2e-3
        session.abort()
        move = robot.plan_move(q0)  # the evaluation starts at q0: move back to it
        if move is not None:
            robot.move_to(move)
        session.evaluate()
        assert session.state == "awaiting_verdict", session.last_error


def test_a_motion_that_cannot_start_and_motions_refused_until_recovery(
    faulty_arm: Callable[..., tuple[FrankaRobot, FaultyFranky]], tmp_path: Path
) -> None:
    """franky-sim with injected faults: a motion refused at its start
    (``InvalidOperationException``, another control loop) gives one line and saves nothing;
    after an idle reflex every motion is refused (``CommandException``) until the recovery."""
    from dmp_teach.workflow import TeachingSession, arm

    robot, module = faulty_arm(refuse_moves=[ANOTHER_LOOP])
    q0 = robot.read_state().q
    dmp = _fit(_min_jerk(q0, q0 + 0.3 * MOVE, 1.0, robot.joint_names))
    with Library.open(tmp_path / "lib.sqlite", create=True) as library:
        session = TeachingSession(robot, library)
        session.select_dmp(library.add_dmp(dmp, name="f", origin="demonstration").id)
        session.evaluate()
        assert session.state == "error" and session.last_error is not None
        (line,) = session.last_error.splitlines()
        assert "the motion could not start: libfranka robot: Cannot perform this operation" in line
        assert library.list_trajectories() == []  # nothing was measured, nothing saved
        assert arm.recover_arm(session).advice.text.startswith("the arm reports no error")
        session.abort()
        module.robots[-1].inject_reflex()  # idle: e.g. the arm was pushed hard
        time.sleep(0.6)  # the driver's status is read at most every 0.5 s
        assert arm.arm_fault(session) == "reflex: joint_reflex"
        session.evaluate()
        assert session.state == "error" and session.last_error is not None
        assert 'command not possible in the current mode ("Reflex")' in session.last_error
        assert arm.recover_arm(session).done and arm.arm_fault(session) is None
        session.abort()
        session.evaluate()
        assert session.state == "awaiting_verdict", session.last_error


def test_execute_reflex_one_line_partial_saved_then_robot_recover(
    franky_sim: SimServer,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The commands with an injected reflex: ``execute`` says it in one line and keeps the
    partial run; ``robot recover`` clears it (the reflex outlives the connection)."""
    import franky

    module = FaultyFranky(franky, Faults(reflex_after=400))
    monkeypatch.setattr(franka_module, "_import_franky", lambda: module)
    probe = open_robot("franka", host=franky_sim.host)
    q0, names = probe.read_state().q, probe.joint_names
    probe.close()  # type: ignore[attr-defined]
    dmp = _fit(_min_jerk(q0, q0 + 0.3 * MOVE, 1.0, names))
    db = tmp_path / "lib.sqlite"
    with Library.open(db, create=True) as library:
        dmp_id = library.add_dmp(dmp, name="reflex", origin="demonstration").id
    argv = ["execute", str(dmp_id), "--robot", "franka", "--host", franky_sim.host]
    assert main([*argv, "--speed", "1", "--yes", "--db", str(db)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "motion aborted by reflex!" in line and "saved as trajectory 1" in line
    assert main(["robot", "check", "--robot", "franka", "--host", franky_sim.host, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["robot_mode"] == "Reflex" and info["errors"] == ["joint_reflex"]
    try:
        assert main(["robot", "recover", "--robot", "franka", "--host", franky_sim.host]) == 0
        assert capsys.readouterr().out.strip() == "franka-fr3: errors cleared"
        assert module.arm.recoveries == 1 and module.arm.mode is None
    finally:
        module.close()  # drops every connection the commands made through it
        # back to where the test found the arm, through franky itself: ``_import_franky`` is
        # still patched here, and a connection made through ``module`` after its close() would
        # stay open in ``module.robots`` (franky-sim serves one client: every later test of
        # this module could not connect)
        plain = FrankaRobot(franky_sim.host, franky_module=franky)
        back = plain.plan_move(q0)
        if back is not None:
            plain.move_to(back)
        plain.close()
    # franky-sim serves one client: it takes the next one (nothing of this test stayed open)
    FrankaRobot(franky_sim.host, franky_module=franky).close()
