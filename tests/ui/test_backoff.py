"""Pilot test of the back-off key (issue 27) on the realtime simulation at 80 x 24: after r,
``b`` backs the robot off (the arm panel says where on the executed motion), ``space`` stops it
at once and marks there; held ``b`` (repeats) goes on, and the end of the repeats is the
release (:mod:`dmp_teach.ui.backoff`)."""

from __future__ import annotations

from pathlib import Path

from dmp_teach.sim.robot import SimRobot
from dmp_teach.storage import Library
from dmp_teach.ui import make_app
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow.operator import OperatorDriver
from tests.ui.conftest import FAST, press, screen_text, settled, until


async def test_b_backs_off_and_its_release_is_the_mark(tmp_path: Path) -> None:
    robot = SimRobot("A", realtime_factor=FAST)
    library = Library(tmp_path / "lib.db")
    session = TeachingSession(robot, library, scenario="A")
    OperatorDriver(session, robot.virtual_operator(seed=4)).demonstrate()
    session.finish_demonstration()
    session.evaluate()
    app = make_app(session, robot=robot, operator=None, library=library)
    async with app.run_test(size=(80, 24)) as pilot:
        await settled(pilot, "awaiting_verdict")
        await press(pilot, "r")
        await settled(pilot, "correcting")
        assert "Back off" in screen_text(app)  # the footer's hint
        robot.realtime_factor = 2.0  # slow enough to see it move and stop it mid-way
        await press(pilot, "b")
        await settled(pilot, "backing_off")
        await until(pilot, lambda: "robot back:" in screen_text(app), 10, "the progress line")
        # while the robot backs off: the state in words, and the plot of the correction (the
        # deficient run, and the corrective recording that the back-off begins), not the
        # rollout and the evaluation of the step before
        text = screen_text(app)
        assert "BACKING OFF" in text and "BACKING_OFF" not in text, text
        assert "deficient" in text and "corrective" in text and "DMP rollout" not in text, text
        await press(pilot, "space")
        await settled(pilot, "correcting")
        first = robot.back_off_status()
        assert first is not None and first.reason == "released" and first.t_path > 0.5
        assert session.mark_sample == first.stop_sample == app.live.mark_sample
        assert "back-off stopped at" in screen_text(app) or "mark after" in screen_text(app)
        # held: repeats keep it going; when they stop, the release
        hold = app.back_off_hold
        hold.first_gap_s, hold.repeat_gap_s = 0.3, 0.2
        for _ in range(4):
            await press(pilot, "b")
        await until(pilot, lambda: not hold.holding, 10, "the release")
        await settled(pilot, "correcting")
        second = robot.back_off_status()
        assert second is not None and second.stop_sample > first.stop_sample
        assert second.t_path < first.t_path and session.mark_sample == second.stop_sample
    robot.close()
    library.close()


def test_every_state_has_a_title_in_words() -> None:
    from dmp_teach.ui.views import STATE_TITLES
    from dmp_teach.workflow.machine import STATES

    for state in STATES:
        title, style = STATE_TITLES[state]
        assert "_" not in title and title == title.upper() and style, (state, title)
