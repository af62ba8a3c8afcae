"""Shared helpers of the TUI tests: waiting on the app without fixed sleeps."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

#: The simulation's speed in Pilot tests: far above what it reaches, i.e. "as fast as it can".
FAST = 1000.0


async def until(
    pilot: Any, cond: Callable[[], bool], timeout: float = 30.0, what: str = ""
) -> None:
    """Let the app run until ``cond()`` holds (fails after ``timeout`` s of wall clock)."""
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            app = pilot.app
            state = app.view.state if app.view is not None else None
            raise AssertionError(
                f"timed out waiting for {what or cond} (state {state!r}); "
                f"last events: {_last_events(app)}; notices: {_notices(app)}"
            )
        await pilot.pause(0.02)


def _last_events(app: Any, n: int = 6) -> list[str]:
    """The newest lines of the main screen's event log (what a person would read last)."""
    try:
        log = app.main_screen.query_one("#log")
    except Exception:  # a diagnostic for a failing test, never the failure itself
        return []
    return [strip.text for strip in log.lines[-n:]]


def _notices(app: Any) -> list[str]:
    """The notifications on screen (a refusal's reason is one)."""
    return [str(notice.message) for notice in app._notifications]


async def settled(pilot: Any, state: str, timeout: float = 30.0) -> None:
    """Wait until the session is in ``state`` and the worker has nothing left to do.

    Fails at once, with the session's error, when the session lands in ``error`` instead
    (e.g. a motion stopped by a fault): waiting on would only time out, minutes later."""
    app = pilot.app

    def done() -> bool:
        view = app.view
        return (
            view is not None
            and view.state in (state, "error")
            and not view.busy
            and app.bridge.idle
        )

    await until(pilot, done, timeout, f"state {state!r}")
    if state != "error":
        error = app.bridge.session.last_error
        assert app.view.state == state, f"the session went to 'error' instead of {state!r}: {error}"
    await pilot.pause(0.05)
    assert app.view.state == state


async def press(pilot: Any, *keys: str) -> None:
    """Like ``pilot.press`` (the same key events through the driver), without its wait for the
    whole *process* to go idle -- which never happens while the simulation's physics thread
    runs, so each ``pilot.press`` would stall ~2 s. Waits until the screen handled the keys."""
    import unicodedata

    from textual import events
    from textual.keys import _character_to_key, _get_unicode_name_from_key

    app = pilot.app
    for key in keys:
        name = _character_to_key(key) if len(key) == 1 and not key.isalnum() else key
        try:
            char: str | None = unicodedata.lookup(_get_unicode_name_from_key(name))
        except KeyError:
            char = name if len(name) == 1 else None
        event = events.Key(name, char)
        event.set_sender(app)
        app._driver.send_message(event)
        await pilot.pause(0.01)
    await pilot.pause(0.02)


async def resize(pilot: Any, size: tuple[int, int]) -> None:
    """The terminal resized to ``size`` (as ``pilot.resize_terminal``, without its wait for
    the whole process to go idle, which never comes while the physics thread runs), laid out."""
    from textual import events
    from textual.drivers.headless_driver import HeadlessDriver
    from textual.geometry import Size

    app = pilot.app
    if isinstance(app._driver, HeadlessDriver):
        app._driver._size = Size(*size)
    app.post_message(events.Resize(Size(*size), Size(*size)))
    await until(pilot, lambda: tuple(app.screen.size) == size, what=f"the size {size}")
    await pilot.pause(0.02)


def screen_text(app: Any) -> str:
    """The screen as plain text, one line per terminal row (what a person sees, uncoloured)."""
    import io

    from rich.console import Console

    width, height = app.size
    console = Console(
        width=width, height=height, file=io.StringIO(), record=True, legacy_windows=False
    )
    console.print(
        app.screen._compositor.render_update(full=True, screen_stack=app._background_screens)
    )
    return console.export_text()
