"""Snapshot tests of every screen at 80 x 24 and at 160 x 48, on deterministic data only.

The session is a frozen fake with analytic trajectories (``fakes.FakeSession``) and the library
a real one holding DMPs fitted to those trajectories, with the creation time pinned, so no
clock, timing or simulation noise reaches the picture. Update with ``pytest --snapshot-update``
and look at the pictures (``snapshot_report.html``) before committing them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from textual.widgets import Input

from dmp_teach.robot import TaskResult
from dmp_teach.storage import Library
from dmp_teach.ui import library_view, make_app
from tests.ui.fakes import FakeDmp, FakeRobot, FakeSession, corrected_library, curves

SIZES = {"80x24": (80, 24), "160x48": (160, 48)}


@pytest.fixture(params=sorted(SIZES))
def size(request: pytest.FixtureRequest) -> tuple[int, int]:
    return SIZES[request.param]


@pytest.fixture
def library(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Any:
    monkeypatch.setattr(library_view, "when", lambda stamp: "2026-01-02 03:04")
    lib = Library(tmp_path / "lib.db")
    yield lib
    lib.close()


def _app(session: FakeSession, library: Any) -> Any:
    app = make_app(session, robot=FakeRobot(), library=library, subtitle="scenario A · test")
    app.library_label = "~/lib.db"  # the tmp path differs per run
    return app


#: How long (s) a snapshot waits for the state it shows. Generous: a loaded test machine can
#: take seconds for a worker thread's library read; a picture of the state before it would
#: differ from the stored one for no fault of the app.
WAIT_S = 60.0


async def _wait_until(pilot: Any, condition: Callable[[], object]) -> None:
    """Until ``condition()`` holds (at most :data:`WAIT_S`; then the test fails naming it,
    instead of comparing a picture of an earlier state), then until the app is idle.

    "Idle" is ``pilot.pause()``: every widget of the screen has handled its messages and the
    process (all its threads) stopped working -- what a picture of a settled state needs,
    however slow the machine, instead of a fixed 0.1-0.3 s."""
    end = time.monotonic() + WAIT_S
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"the snapshot's state never came: {condition}")
        await pilot.pause()
    await pilot.pause()


async def _settle(pilot: Any) -> None:
    app = pilot.app
    await _wait_until(pilot, lambda: app.view is not None and app.bridge.idle and not app.view.busy)


def _verdict() -> FakeSession:
    """Awaiting the verdict on a failed evaluation (the longest texts of the side panel)."""
    c = curves()
    s = FakeSession("awaiting_verdict")
    s.dmp, s.dmp_id = FakeDmp(), 1
    s.evaluation = c["deficient"]
    s.task_result = TaskResult(
        False, collision=True, summary="the peg hit the top of the case, 49 mm off the hole"
    )
    s.proposed_success = False
    return s


def test_idle_main_screen(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    assert snap_compare(_app(FakeSession("idle"), library), terminal_size=size, run_before=_settle)


def test_main_screen_awaiting_the_verdict(
    snap_compare: Any, library: Any, size: tuple[int, int]
) -> None:
    assert snap_compare(_app(_verdict(), library), terminal_size=size, run_before=_settle)


def test_main_screen_after_a_correction(
    snap_compare: Any, library: Any, size: tuple[int, int]
) -> None:
    """Deficient, corrective and modified curves with the mark and the cut."""
    app = _app(FakeSession.after_correction(), library)
    assert snap_compare(app, terminal_size=size, run_before=_settle)


def test_a_refused_key_says_why(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    app = _app(FakeSession("idle"), library)

    async def refuse(pilot: Any) -> None:
        await _settle(pilot)
        await pilot.press("e")
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=refuse)


def test_help_screen(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    app = _app(FakeSession("idle"), library)

    async def open_help(pilot: Any) -> None:
        await _settle(pilot)
        await pilot.press("question_mark")
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=open_help)


def test_new_session_confirmation(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    app = _app(FakeSession("idle"), library)

    async def ask(pilot: Any) -> None:
        await _settle(pilot)
        await pilot.press("n")
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=ask)


def test_main_screen_correcting(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    """Lead-through after the mark: the arm panel (recording, mark) must be whole at 80 x 24."""
    c = curves()
    s = FakeSession("correcting")
    s.dmp, s.dmp_id = FakeDmp(), 1
    s.evaluation = s.deficient = c["deficient"]
    s.mark_sample, s.mark_time = c["mark"], float(c["corrective"].t[c["mark"]])
    s.task_result = TaskResult(False, collision=True, summary="hit the top of the case after 2.6 s")
    app = _app(s, library)

    async def recorded(pilot: Any) -> None:
        await _settle(pilot)  # (entering lead-through clears the live recording)
        app.live.trajectory = c["corrective"]  # what the arm recorded so far
        app.live.mark_sample = c["mark"]
        app.main_screen.show_view(app.view)
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=recorded)


def test_main_screen_in_error(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    s = FakeSession("error")
    s.dmp, s.dmp_id = FakeDmp(), 1
    assert snap_compare(_app(s, library), terminal_size=size, run_before=_settle)


def test_editor_dialog(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    corrected, _ = corrected_library(library)
    session = FakeSession.after_correction()
    session.dmp_id = corrected
    app = _app(session, library)

    async def open_editor(pilot: Any) -> None:
        await _settle(pilot)
        await pilot.press("l")
        await _wait_until(pilot, lambda: getattr(pilot.app.screen, "shown_id", None) == corrected)
        await pilot.press("g")
        await _wait_until(pilot, lambda: type(pilot.app.screen).__name__ == "EditParamsScreen")
        for field in pilot.app.screen.query(Input):
            field.cursor_blink = False  # the picture must not depend on the blink's phase
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=open_editor)


def test_library_screen(snap_compare: Any, library: Any, size: tuple[int, int]) -> None:
    """The lineage with a correction (mark, cut M, lam: the library's technical detail)."""
    _, edited = corrected_library(library)
    session = FakeSession.after_correction()
    session.dmp_id = edited
    app = _app(session, library)

    async def open_library(pilot: Any) -> None:
        await _settle(pilot)
        await pilot.press("l")
        await _wait_until(
            pilot, lambda: pilot.app.screen.rows and pilot.app.screen.shown_id == edited
        )
        await pilot.pause()

    assert snap_compare(app, terminal_size=size, run_before=open_library)
