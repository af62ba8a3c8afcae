"""Every screen complete at 80 x 24 and at 120 x 40: the whole teaching loop on the real
simulation (the virtual operator leads), and after every step each panel of the main screen,
the library, the editor, the help and the confirmation lies whole inside the terminal and
inside its container (no border cut, nothing clipped), a panel longer than its box says
that it scrolls, and the rendered footer shows every key valid in that step, help and quit
(:func:`tests.ui.test_footer.check_footer`). One run of the loop checks both sizes: after
every step the terminal is resized to the other size and the step is checked again (the
simulation of the loop, not its pictures, is what takes the time).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textual.widget import Widget

from dmp_teach.sim.operator import VirtualOperator
from dmp_teach.sim.robot import SimRobot
from dmp_teach.storage import Library
from dmp_teach.ui import make_app
from dmp_teach.ui.screens import MainScreen
from dmp_teach.workflow import TeachingSession
from tests.ui.conftest import FAST, press, resize, screen_text, settled, until
from tests.ui.test_footer import check_footer, footer_drawn

MAIN_PANELS = ("#banner", "#next", "#dmp", "#task", "#arm", "#plot", "#log")
SIZES = ((80, 24), (120, 40))


def other(app: Any) -> tuple[int, int]:
    """The size of :data:`SIZES` that the terminal does not have now."""
    return SIZES[1] if tuple(app.size) == SIZES[0] else SIZES[0]


def cut_widgets(app: Any, selectors: tuple[str, ...]) -> list[str]:
    """The widgets of ``selectors`` on the current screen that are not shown whole."""
    screen = app.screen
    problems = []
    for selector in selectors:
        widget: Widget = screen.query_one(selector)
        try:
            geometry = screen.find_widget(widget)
        except Exception:  # not in the visible map at all
            problems.append(f"{selector} not on screen")
            continue
        if not geometry.clip.contains_region(geometry.region):
            problems.append(f"{selector} cut: {geometry.region} outside {geometry.clip}")
    return problems


def check_main_at(app: Any, step: str) -> None:
    screen = app.screen
    assert isinstance(screen, MainScreen), step
    problems = cut_widgets(app, MAIN_PANELS)
    side = screen.query_one("#side")
    if side.max_scroll_y > 0:
        problems.append(f"the side panels need {side.max_scroll_y} rows more than there are")
    plot = screen.query_one("#plot")
    subtitle = str(plot.border_subtitle or "")
    if len(subtitle) > plot.size.width - 4:
        problems.append(f"the plot's hint is cut: {subtitle!r}")
    assert not problems, f"{step} at {app.size}: {problems}\n{screen_text(app)}"
    check_footer(app, step)


async def check_main(pilot: Any, step: str) -> None:
    """:func:`check_main_at` at this size, then at the other one (each once the footer's
    keys of now are drawn: what they are is then checked by :func:`check_footer`)."""
    await until(pilot, lambda: footer_drawn(pilot.app), what=f"the footer drawn ({step})")
    check_main_at(pilot.app, step)
    await resize(pilot, other(pilot.app))
    await until(pilot, lambda: footer_drawn(pilot.app), what=f"the footer drawn ({step})")
    check_main_at(pilot.app, step)


async def check_whole(pilot: Any, selectors: tuple[str, ...], what: str) -> None:
    """The widgets of ``selectors`` shown whole at this size, then at the other one."""
    app = pilot.app
    for turn in range(2):
        if turn:
            await resize(pilot, other(app))
        problems = cut_widgets(app, selectors)
        assert not problems, f"{what} at {app.size}: {problems}\n{screen_text(app)}"


async def check_dialog(pilot: Any, key: str, selectors: tuple[str, ...], what: str) -> None:
    """Open a dialog with ``key``, check that its ``selectors`` are shown whole, close it."""
    await press(pilot, key)
    await pilot.pause(0.3)
    await check_whole(pilot, selectors, what)
    await press(pilot, "escape")


async def test_every_step_of_the_loop_is_complete(tmp_path: Path) -> None:
    robot = SimRobot("A", seed=2, realtime_factor=FAST)
    operator = VirtualOperator(robot, seed=2)
    library = Library(tmp_path / "lib.db")
    session = TeachingSession(robot, library, scenario="A")
    # the live plot at 5 Hz, not 20: as fast as it can, the simulation otherwise spends most
    # of its time waiting for the redraws of a plot whose pictures no check here looks at
    app = make_app(session, robot=robot, operator=operator, library=library, plot_hz=5.0)
    try:
        async with app.run_test(size=SIZES[0]) as pilot:
            await settled(pilot, "idle")
            await check_main(pilot, "idle")
            await press(pilot, "e")  # refused: the notification must not break the layout
            await check_main(pilot, "idle, e refused")
            await press(pilot, "d")
            await settled(pilot, "demonstrating")
            await check_main(pilot, "demonstrating")
            await until(pilot, lambda: app.operator_done == "demonstration", what="the demo")
            await check_main(pilot, "demonstration done")
            await press(pilot, "d")
            await settled(pilot, "ready")
            await check_main(pilot, "ready")
            await press(pilot, "e")
            await settled(pilot, "awaiting_verdict", timeout=60)
            await check_main(pilot, "awaiting the verdict")
            await press(pilot, "r")
            await settled(pilot, "correcting")
            await check_main(pilot, "correcting, leading back")
            await until(pilot, app.operator_waiting_for_mark, what="the operator waits")
            await pilot.pause(0.1)
            await check_main(pilot, "correcting, waiting for the mark")
            await press(pilot, "space")
            await until(pilot, lambda: app.view.mark_sample is not None, what="the mark")
            await check_main(pilot, "correcting, marked")
            await until(
                pilot, lambda: app.operator_done == "correction", timeout=90, what="the ending"
            )
            await check_main(pilot, "correction done")
            await press(pilot, "f")
            await settled(pilot, "ready", timeout=60)
            await check_main(pilot, "ready after the correction")
            await press(pilot, "e")
            await settled(pilot, "awaiting_verdict", timeout=60)
            await check_main(pilot, "awaiting the second verdict")
            await press(pilot, "a" if app.view.proposed_success else "r")
            await until(pilot, lambda: not app.view.busy and app.bridge.idle, what="verdict")
            await check_main(pilot, f"after the verdict ({app.view.state})")

            await press(pilot, "l")
            await until(pilot, lambda: getattr(app.screen, "shown_id", None) is not None)
            await pilot.pause(0.3)
            for turn in range(2):
                if turn:
                    await resize(pilot, other(app))
                problems = cut_widgets(app, ("#dmps", "#params-box"))
                box = app.screen.query_one("#params-box")
                if box.max_scroll_y > 0 and "more" not in str(box.border_subtitle):
                    problems.append("the parameters scroll but do not say so")
                assert not problems, f"library at {app.size}: {problems}\n{screen_text(app)}"
                if box.max_scroll_y > 0:  # PgDn shows the rest
                    await press(pilot, "pagedown")
                    await pilot.pause(0.2)
                    assert box.scroll_y > 0
                    if not turn:  # back to the top for the other size
                        await press(pilot, "pageup")
                        await until(pilot, lambda box=box: box.scroll_y == 0, what="the top")
            await press(pilot, "g")
            await until(pilot, lambda: type(app.screen).__name__ == "EditParamsScreen")
            await pilot.pause(0.3)
            await check_whole(pilot, ("#edit-box", "#edit-preview", "#edit-buttons"), "editor")
            await press(pilot, "escape")
            await pilot.pause(0.1)
            await press(pilot, "escape")
            await until(pilot, lambda: isinstance(app.screen, MainScreen))

            await check_dialog(pilot, "question_mark", ("#help-box", "#help-hint"), "help")
            await until(pilot, lambda: isinstance(app.screen, MainScreen))
            await check_dialog(pilot, "n", ("#confirm-box", "#confirm-buttons"), "confirmation")
    finally:
        robot.close()
        library.close()
