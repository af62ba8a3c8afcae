"""The key table and the keys that are not teaching triggers: new session, reset, save PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from dmp_teach.errors import InvalidTransition
from dmp_teach.storage import Library
from dmp_teach.ui import keys, make_app
from dmp_teach.ui.dialogs import ConfirmScreen, loop_text
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow.advice import Advice, refusal
from dmp_teach.workflow.machine import TRIGGERS
from tests.ui.conftest import until
from tests.ui.fakes import FakeRobot, FakeSession
from tests.workflow.fakes import FakeRobot as WorkflowRobot


@pytest.fixture
def library(tmp_path: Path) -> Any:
    lib = Library(tmp_path / "lib.db")
    yield lib
    lib.close()


def test_every_operator_trigger_has_a_key_and_words() -> None:
    for trigger in TRIGGERS:
        key = keys.key_for(trigger)
        assert key is not None, trigger
        assert keys.press(trigger).startswith(f"press {key.display} to "), trigger
    ids = [k.id for k in (*keys.MAIN_KEYS, *keys.APP_KEYS, *keys.LIBRARY_KEYS)]
    assert len(ids) == len(set(ids))  # binding ids are unique


def test_advice_is_worded_from_the_table() -> None:
    advice = Advice.of("DMP 2 is ready: {evaluate} it; or {select_dmp} from the library.")
    assert keys.words(advice) == (
        "DMP 2 is ready: press e to evaluate it; or press l to pick a DMP from the library."
    )
    assert "{" not in loop_text() and "press space to mark the separation" in loop_text()


async def test_a_refused_key_is_a_notification_with_the_reason(library: Any) -> None:
    app = make_app(FakeSession("idle"), robot=FakeRobot(), library=library)
    async with app.run_test(size=(80, 24)) as pilot:
        await until(pilot, lambda: app.view is not None and app.bridge.idle)
        await pilot.press("e")
        await pilot.pause(0.2)
        notes = [n.message for n in app._notifications]
        assert notes == [
            "Nothing to evaluate yet: first press l to pick a DMP or press d to demonstrate"
        ]
        await pilot.press("e")  # the same refusal again while it is shown: not stacked
        await pilot.pause(0.1)
        assert len(app._notifications) == 1


async def test_a_refusal_is_taken_down_when_the_state_changes(tmp_path: Path) -> None:
    """The refusal said what to do first in the old state; once the state changed it is not
    true any more (it stayed up for its 6 s: 'No correction is being recorded' beside DMP 2's
    verdict). Other notices stay."""
    robot = WorkflowRobot()
    with Library(tmp_path / "lib.db") as lib:
        session = TeachingSession(robot, lib)
        app = make_app(session, robot=robot, library=lib)
        async with app.run_test(size=(80, 24), notifications=True) as pilot:
            await until(pilot, lambda: app.view is not None and app.bridge.idle)
            app.notify("an unrelated notice", timeout=30)
            await pilot.press("e")  # refused in idle
            await until(pilot, lambda: len(app._notifications) == 2, what="the refusal")
            await pilot.press("d")  # valid: the state changes to demonstrating
            await until(pilot, lambda: app.view is not None and app.view.state == "demonstrating")
            await pilot.pause(0.1)
            assert [n.message for n in app._notifications] == ["an unrelated notice"]
            await pilot.press("e")  # a refusal in the new state is shown again
            await until(pilot, lambda: len(app._notifications) == 2, what="the new refusal")


async def test_a_refusal_by_the_session_itself_is_worded_like_a_refused_key(
    tmp_path: Path,
) -> None:
    """A trigger the session refuses after the TUI sent it (the state changed in between) is
    said in the same words as a refused key, and the log's line too: the sentence the CLI and
    the scripted paths get (the InvalidTransition message), with the keys named."""
    robot = WorkflowRobot()
    with Library(tmp_path / "lib.db") as lib:
        session = TeachingSession(robot, lib)
        app = make_app(session, robot=robot, library=lib)
        why = refusal("evaluate", "idle")
        async with app.run_test(size=(80, 24)) as pilot:
            await until(pilot, lambda: app.view is not None and app.bridge.idle)
            app.bridge.submit("evaluate")  # past the TUI's own check, as in a race
            await until(pilot, lambda: bool(app._notifications), what="the refusal")
            assert [n.message for n in app._notifications] == [keys.words(why)]
            lines = [strip.text for strip in app.main_screen.query_one("#log").lines]
            assert any(keys.words(why)[:40] in line for line in lines), lines
            assert not any("select dmp" in line for line in lines), lines
        with pytest.raises(InvalidTransition) as info:
            session.evaluate()
        assert (
            str(info.value)
            == str(why)
            == "Nothing to evaluate yet: first select dmp or start demonstration"
        )


async def test_n_asks_then_starts_a_new_session(library: Any) -> None:
    made: list[FakeSession] = []

    def new() -> Any:
        session = FakeSession("idle")
        session.session_id = 2
        made.append(session)
        return session

    first = FakeSession("ready")
    app = make_app(first, robot=FakeRobot(), library=library, new_session=new)
    async with app.run_test(size=(80, 24)) as pilot:
        await until(pilot, lambda: app.view is not None and app.bridge.idle)
        assert app.title == "session 1"
        await pilot.press("n")
        await until(pilot, lambda: isinstance(app.screen, ConfirmScreen))
        await pilot.press("n")  # no: nothing changes
        await pilot.pause(0.1)
        assert made == [] and app.bridge.session is first
        await pilot.press("n")
        await until(pilot, lambda: isinstance(app.screen, ConfirmScreen))
        await pilot.press("y")
        await until(pilot, lambda: app.view is not None and app.view.session_id == 2)
        assert app.bridge.session is made[0] and app.view.state == "idle"
        assert app.title == "session 2"


async def test_x_resets_after_asking(library: Any) -> None:
    session = FakeSession("ready")
    app = make_app(session, robot=FakeRobot(), library=library)
    async with app.run_test(size=(120, 40)) as pilot:
        await until(pilot, lambda: app.view is not None and app.bridge.idle)
        await pilot.press("x")
        await until(pilot, lambda: isinstance(app.screen, ConfirmScreen))
        await pilot.press("y")
        await until(pilot, lambda: session.fired == ["reset"])


async def test_p_saves_the_plot_and_the_correction_figures(library: Any, tmp_path: Path) -> None:
    app = make_app(
        FakeSession.after_correction(),
        robot=FakeRobot(),
        library=library,
        figures_dir=tmp_path / "figs",
    )
    async with app.run_test(size=(120, 40)) as pilot:
        await until(pilot, lambda: app.view is not None and app.bridge.idle)
        await pilot.press("p")
        folder = tmp_path / "figs" / "session-1"
        await until(pilot, lambda: (folder / "joints.png").exists(), timeout=60)
        names = sorted(p.name for p in folder.iterdir())
        assert names[0] == "joints.png" and names[1].startswith("plot-")
        assert len(names) == 2 and all(n.endswith(".png") for n in names)
        for name in names:
            assert (folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        log = app.main_screen.query_one("#log")

        def logged() -> str:  # the log's text without white space (wrapping moves it)
            return "".join("".join(strip.text.split()) for strip in log.lines)

        await until(pilot, lambda: f"in{folder}" in logged(), what="where the files went")
        assert "joints.png" in logged() and "savedplot-" in logged()
