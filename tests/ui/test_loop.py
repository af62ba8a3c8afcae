"""Pilot tests of the whole teaching loop on the real simulation, sped up.

demonstrate (virtual operator) → d → DMP → e → deficient execution → r → the operator leads
back and waits → space (the mark) → the operator demonstrates the right ending → f → modified
DMP → e → success → a. Asserts on states, the records in the library and where the mark landed.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.dmp import DMP, Trajectory
from dmp_teach.errors import RobotError
from dmp_teach.sim.operator import CASE_TOP, VirtualOperator
from dmp_teach.sim.robot import SimRobot
from dmp_teach.storage import Library
from dmp_teach.ui import make_app
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow.advice import motion_seconds
from tests.ui.conftest import FAST, press, settled, until

SIZE = (120, 40)


@pytest.fixture(params=["A"])
def cell(request: pytest.FixtureRequest, tmp_path: Path) -> Any:
    # a param is a scenario or (scenario, seed, operator noise); default seed 3 and the "ideal"
    # operator (the earlier operator's timing, which these tests' waits are written for)
    param = request.param if isinstance(request.param, tuple) else (request.param, 3, "ideal")
    scenario, seed, noise = param
    robot = SimRobot(scenario, seed=seed, realtime_factor=FAST)
    operator = VirtualOperator(robot, seed=seed, noise=noise)
    library = Library(tmp_path / "lib.db")
    yield robot, operator, library
    robot.close()
    library.close()


def _enabled(app: Any) -> dict[str, str]:
    """key -> id of the footer's enabled bindings now (the ids of :mod:`dmp_teach.ui.keys`)."""
    return {
        key: str(active.binding.id)
        for key, active in app.screen.active_bindings.items()
        if active.enabled and active.binding.show
    }


# in the realistic cell (0.5 mm clearance) A's correction fails on seed 3 and succeeds on 4
@pytest.mark.parametrize("cell", [("A", 4, "realistic"), ("B", 3, "realistic")], indirect=True)
async def test_whole_loop_marks_where_the_key_was_pressed(cell: Any) -> None:
    robot, operator, library = cell
    scenario = robot.scenario.name
    session = TeachingSession(robot, library, scenario=scenario)
    app = make_app(session, robot=robot, operator=operator, library=library)
    async with app.run_test(size=SIZE) as pilot:
        await settled(pilot, "idle")
        assert _enabled(app) == {
            "d": "start_demonstration",
            "l": "library",
            "n": "new_session",
            "p": "save_figures",
            "t": "toggle_view",
            "j": "next_joint",
            "q": "quit",
            "question_mark": "help",
        }

        # demonstrate: the virtual operator leads the arm; d again finishes
        await press(pilot, "d")
        await settled(pilot, "demonstrating")
        assert _enabled(app)["d"] == "finish_demonstration"
        await until(pilot, lambda: app.operator_task is None, what="the demonstration script")
        assert app.operator_done == "demonstration"
        await press(pilot, "d")
        await settled(pilot, "ready")
        (dmp1,) = library.list_dmps()
        assert dmp1.origin == "demonstration"
        assert [t.kind for t in library.list_trajectories()] == ["demonstration"]

        # evaluate: the deficient DMP fails the task
        await press(pilot, "e")
        await settled(pilot, "awaiting_verdict")
        assert session.task_result is not None and not session.task_result.success
        assert session.proposed_success is False
        assert {"a", "r"} <= set(_enabled(app))

        # reject: the corrective demonstration; the operator leads back and waits for the mark
        await press(pilot, "r")
        await settled(pilot, "correcting")
        assert "space" in _enabled(app) and "f" not in _enabled(app)  # f needs the mark
        await until(
            pilot, lambda: app.operator_waiting_for_mark(), what="the operator waiting for space"
        )
        await until(pilot, lambda: app.operator_phase == "waiting for the mark", what="the UI")
        assert "press space now" in str(app.main_screen.query_one("#next").render())
        # it waits: the hand stays at the end of its backward motion until the key press
        waiting_from = robot.recording_sample()
        await until(pilot, lambda: robot.recording_sample() > waiting_from + 250, what="1 s")
        assert app.operator_waiting_for_mark() and app.operator_phase == "waiting for the mark"

        # keep the session worker busy, so it handles the mark only later: the stamp must be
        # the sample at the key press, not at the time the worker got round to it
        gate = threading.Event()
        app.bridge.call(lambda _session: gate.wait(10.0), None, "hold")
        await until(pilot, lambda: not app.bridge.idle, what="the worker to be busy")
        before = robot.recording_sample()
        await press(pilot, "space")
        after = robot.recording_sample()
        await until(pilot, lambda: robot.recording_sample() > after + 50, what="more samples")
        gate.set()
        await until(pilot, lambda: session.mark_sample is not None, what="the mark")
        (stamp,) = app.mark_stamps
        assert before <= stamp <= after
        assert session.mark_sample == stamp

        await until(pilot, lambda: not app.operator_waiting_for_mark(), what="the hand to go on")
        await until(pilot, lambda: app.operator_task is None, what="the correction script")
        await settled(pilot, "correcting")
        assert "f" in _enabled(app)
        await press(pilot, "f")
        await settled(pilot, "ready")

        # stored: the corrective recording, the correction (with the stamped mark), DMP 2
        dmps = library.list_dmps()
        assert [d.origin for d in dmps] == ["demonstration", "correction"]
        assert dmps[1].parent_id == dmp1.id
        (correction,) = library.list_corrections()
        assert correction.mark_sample == stamp
        corrective = library.get_trajectory(correction.corrective_id)
        assert corrective.kind == "corrective"
        # where the mark landed: at the end of the backward motion -- A: the peg well above
        # the case; B: back on the right, before the deficient motion was lowered
        y = np.asarray(corrective.y)
        tip = robot.site_positions(y[stamp][None, :], "peg_tip")[0]
        if scenario == "A":
            assert tip[2] > CASE_TOP + 0.05
        else:
            assert tip[1] < -0.14
        assert session.correction is not None
        assert int(session.correction.mark_index) == stamp
        # the plot shows both separation points
        labels = [m.label for m in app.main_screen.query_one("#plot").markers]
        # in seconds of the corrective motion, as the operator saw it (not of the wait)
        moved = motion_seconds(corrective, stamp)
        cut = int(session.correction.cut_index)
        t_cut = session.deficient.t[cut] - session.deficient.t[0]
        assert moved is not None and f"mark after {moved:.2f} s" in labels
        assert f"cut {t_cut:.2f} s" in labels

        # evaluate the modified DMP: success; accept
        await press(pilot, "e")
        await settled(pilot, "awaiting_verdict")
        assert session.task_result is not None and session.task_result.success
        await press(pilot, "a")
        await settled(pilot, "successful")
        assert library.latest_session().state == "successful"
        assert app.n_plot_refreshes > 10
        await press(pilot, "q")


async def test_keys_refused_when_not_valid(cell: Any) -> None:
    robot, operator, library = cell
    session = TeachingSession(robot, library, scenario="A")
    app = make_app(session, robot=robot, operator=operator, library=library)
    submitted: list[str] = []
    real_submit = app.bridge.submit

    def spy(trigger: str, **kwargs: Any) -> None:
        submitted.append(trigger)
        real_submit(trigger, **kwargs)

    app.bridge.submit = spy  # type: ignore[method-assign]
    async with app.run_test(size=SIZE) as pilot:
        await settled(pilot, "idle")
        footer = {k: a.enabled for k, a in app.screen.active_bindings.items()}
        for key in ("e", "a", "r", "space", "f", "u"):
            assert key not in footer, key  # not valid now: not in the footer (it is in ?)
        for key in ("e", "a", "r", "space", "f", "u", "escape"):
            await press(pilot, key)
        await pilot.pause(0.2)
        assert submitted == []
        assert session.state == "idle" and app.view.state == "idle"
        assert library.list_dmps() == []
        assert app.mark_stamps == []
        # while the worker runs something, trigger keys are refused (no double fire)
        gate = threading.Event()
        app.bridge.call(lambda _session: gate.wait(10.0), None, "hold")
        await until(pilot, lambda: app.view.busy, what="the worker to be busy")
        assert "d" not in app.screen.active_bindings  # not while the worker is busy
        await press(pilot, "d")
        gate.set()
        await settled(pilot, "idle")
        assert submitted == [] and session.state == "idle"
        await press(pilot, "d")
        await settled(pilot, "demonstrating")
        assert submitted == []  # with the virtual operator: one call (start pose, then trigger)
        footer = {k: a.enabled for k, a in app.screen.active_bindings.items()}
        assert "e" not in footer and "space" not in footer
        await press(pilot, "escape")  # abort: back to idle, the recording saved as aborted
        await settled(pilot, "idle")
        assert submitted == ["abort"]
        await press(pilot, "q")


async def test_engine_error_is_one_notification(cell: Any) -> None:
    """A DMP beyond the joint limits, selected in the library: e is refused by the engine
    (LimitViolation, before anything moves) with one notification; the app goes on."""
    robot, operator, library = cell
    q0 = robot.read_state().q
    goal = q0.copy()
    goal[1] = robot.limits.upper[1] + 0.4
    t = np.linspace(0.0, 2.0, 201)
    s = (t / 2.0)[:, None]
    y = q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * (goal - q0)
    dmp = DMP.fit_trajectory(Trajectory(t, y, robot.joint_names))
    record = library.add_dmp(dmp, name="too far", origin="import")
    session = TeachingSession(robot, library, scenario="A")
    app = make_app(session, robot=robot, operator=operator, library=library)
    async with app.run_test(size=SIZE) as pilot:
        await settled(pilot, "idle")
        await press(pilot, "l")
        await until(pilot, lambda: getattr(app.screen, "shown_id", None) == record.id)
        await press(pilot, "enter")
        await settled(pilot, "ready")
        assert session.dmp_id == record.id
        executed_before = robot.time
        await press(pilot, "e")
        await settled(pilot, "ready")
        notes = [n.message for n in app._notifications]
        refusals = [n for n in notes if robot.joint_names[1] in n]
        assert len(refusals) == 1, notes
        assert robot.time == executed_before  # nothing moved
        assert library.list_trajectories() == []
        # the app still works: the next key does its job
        await press(pilot, "d")
        await settled(pilot, "demonstrating")
        await press(pilot, "q")


async def test_failure_inside_an_automatic_step_is_one_notification(
    cell: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The robot fails while executing: the session goes to 'error' (it does not raise);
    the operator gets one notification with the reason, and esc (abort) leads back."""
    robot, operator, library = cell
    library.add_dmp(_dmp_near(robot), name="fine", origin="import")
    session = TeachingSession(robot, library, scenario="A")
    app = make_app(session, robot=robot, operator=operator, library=library)

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise RobotError("the emergency stop is pressed; release it and try again")

    async with app.run_test(size=SIZE) as pilot:
        await settled(pilot, "idle")
        await press(pilot, "l")
        await until(pilot, lambda: getattr(app.screen, "shown_id", None) == 1)
        await press(pilot, "enter")
        await settled(pilot, "ready")
        monkeypatch.setattr(robot, "execute", broken)
        await press(pilot, "e")
        await settled(pilot, "error")
        notes = [n.message for n in app._notifications if "emergency stop" in n.message]
        assert len(notes) == 1
        assert "ERROR" in str(app.main_screen.query_one("#banner").render())
        assert {k for k, a in app.screen.active_bindings.items() if a.enabled} >= {"escape"}
        await press(pilot, "escape")
        await settled(pilot, "ready")
        await press(pilot, "q")


def _dmp_near(robot: Any) -> Any:
    q0 = robot.read_state().q
    t = np.linspace(0.0, 1.0, 101)
    s = t[:, None]
    y = q0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * 0.05
    return DMP.fit_trajectory(Trajectory(t, y, robot.joint_names))


async def test_an_early_mark_does_not_release_the_operator(cell: Any) -> None:
    """space while the operator still leads back: the mark is placed (the last one wins), but
    the hand goes on back and waits; the space pressed while it waits moves the mark there."""
    robot, operator, library = cell
    session = TeachingSession(robot, library, scenario="A")
    app = make_app(session, robot=robot, operator=operator, library=library)
    async with app.run_test(size=SIZE) as pilot:
        await settled(pilot, "idle")
        await press(pilot, "d")
        await until(pilot, lambda: app.operator_done == "demonstration", what="the demo")
        await press(pilot, "d")
        await settled(pilot, "ready")
        await press(pilot, "e")
        await settled(pilot, "awaiting_verdict")
        robot.realtime_factor = 0.5  # slow enough to press space during the backward motion,
        # also on a loaded machine (at 2x it failed with load average ~15 on 2 cores)
        await press(pilot, "r")
        await until(pilot, lambda: app.operator_phase == "leading back", what="leading back")
        await until(pilot, lambda: robot.recording_sample() > 20, what="a few samples")
        assert app.operator_run.phase == "leading back"  # >= 3 s of wall clock left
        await press(pilot, "space")
        await until(pilot, lambda: session.mark_sample is not None, what="the early mark")
        early = session.mark_sample
        robot.realtime_factor = FAST  # the rest needs no time to press a key in
        # not released by the early space: it goes on back and waits there
        stamp = robot.recording_sample()
        await until(pilot, lambda: robot.recording_sample() > stamp + 100, what="0.4 s more")
        assert app.operator_run.phase in ("leading back", "waiting for the mark")
        await until(pilot, lambda: app.operator_waiting_for_mark(), what="the hand waiting")
        await until(pilot, lambda: app.operator_phase == "waiting for the mark", what="the UI")
        await press(pilot, "space")
        await until(pilot, lambda: app.operator_task is None, what="the correction script")
        await settled(pilot, "correcting")
        assert len(app.mark_stamps) == 2 and session.mark_sample == app.mark_stamps[1] > early
        await press(pilot, "f")
        await settled(pilot, "ready")
        (correction,) = library.list_corrections()
        assert correction.mark_sample == app.mark_stamps[1]
        await press(pilot, "q")
