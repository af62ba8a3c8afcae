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
            raise AssertionError(f"timed out waiting for {what or cond} (state {state!r})")
        await pilot.pause(0.02)


async def settled(pilot: Any, state: str, timeout: float = 30.0) -> None:
    """Wait until the session is in ``state`` and the worker has nothing left to do."""
    app = pilot.app

    def ok() -> bool:
        view = app.view
        return view is not None and view.state == state and not view.busy and app.bridge.idle

    await until(pilot, ok, timeout, f"state {state!r}")
    await pilot.pause(0.05)
    assert app.view.state == state
