"""The footer, read off the rendered screen at 80 x 24 and 120 x 40 in every state: every key
valid in that state (whole, never cut), help and quit always, and no key that is not valid
now; the title fits its row.

The keys expected are worked out here from the session's valid triggers and the key table,
not from the footer's own bindings: :func:`expected_footer` is the definition of "valid now"
the footer is checked against. The walk through the states on the real simulation is
``tests/ui/test_layout.py`` (it calls :func:`check_footer` after every step).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dmp_teach.robot import SupportsJog
from dmp_teach.storage import Library
from dmp_teach.ui import keys, make_app
from dmp_teach.ui.footer import GAP, JOG_ENTRY, KeyBar, wrap_entries
from dmp_teach.ui.screens import NEW_SESSION_STATES
from dmp_teach.ui.tool import tool_projection
from tests.ui.conftest import resize, screen_text, until
from tests.ui.fakes import FakeDmp, FakeRobot, FakeSession, curves

SIZES = [(80, 24), (120, 40)]


def entry(key: keys.Key) -> str:
    return f"{key.display} {key.label}"


def expected_footer(app: Any) -> set[str]:
    """Every key valid now, as the footer should word it ("a Accept"), help and quit."""
    view = app.view
    robot = app.robot
    valid: set[str] = set()
    for key in keys.MAIN_KEYS:
        if key.action.startswith("fire("):
            trigger = str(key.trigger)
            ok = view.may(trigger) and not (trigger == "reset" and view.state == "idle")
        elif key.id == "mark_separation":
            ok = "mark_separation" in view.valid
        elif key.id == "stop":
            ok = view.state == "evaluating"
        elif key.id in ("back_off", "forward"):
            ok = view.may("back_off") and app.operator is None
        elif key.id == "release_back_off":
            ok = view.may("release_back_off")
        elif key.id == "recover_arm":
            ok = bool(view.arm_fault)
        elif key.id == "new_session":
            ok = not view.busy and view.state in NEW_SESSION_STATES
        elif key.id == "toggle_view":
            ok = tool_projection(robot) is not None
        elif key.id.startswith("jog_"):
            ok = (
                view.lead_through
                and not view.busy
                and app.operator is None
                and isinstance(robot, SupportsJog)
            )
            if ok:
                valid.add(" ".join(JOG_ENTRY))
            continue
        else:  # library, save_figures, next_joint: always
            ok = True
        if ok:
            valid.add(entry(key))
    return valid | {entry(k) for k in keys.APP_KEYS}


def footer_rows(app: Any) -> list[str]:
    """The footer's rows as drawn on the terminal (plain text)."""
    bar = app.screen.query_one(KeyBar)
    lines = screen_text(app).splitlines()
    region = bar.region
    return [line.rstrip() for line in lines[region.y : region.y + region.height]]


def footer_drawn(app: Any) -> bool:
    """The terminal shows the footer's keys as the footer holds them now, laid out: a change
    of its rows is drawn at the next refresh, so a check right after a state change can see
    the new keys in the old rows (a row short: seen once in ~10 runs of the loop)."""
    bar = app.screen.query_one(KeyBar)
    return footer_rows(app) == [line.rstrip() for line in bar.text_lines()]


def check_footer(app: Any, step: str) -> None:
    """The rendered footer shows exactly the keys valid now, each whole, ``? q`` last."""
    rows = footer_rows(app)
    width = app.size.width
    shown = {part.strip() for row in rows for part in row.split(GAP) if part.strip()}
    want = expected_footer(app)
    problems = []
    if shown != want:
        problems.append(f"missing {sorted(want - shown)}, not valid {sorted(shown - want)}")
    if any(len(row) > width or "…" in row for row in rows):
        problems.append("a row is cut")
    order = [part.strip() for row in rows for part in row.split(GAP) if part.strip()]
    if order[-2:] != ["? Help", "q Quit"]:
        problems.append("help and quit are not last")
    assert not problems, f"{step} at {app.size}: {problems}\n" + "\n".join(rows)


def test_the_rows_break_only_between_keys() -> None:
    entries = [("a", "Accept"), ("n", "New session"), ("p", "Save PNG"), ("q", "Quit")] * 3
    for width in (13, 20, 33, 80):  # (13: the longest entry)
        rows = wrap_entries(entries, width)
        assert [e for row in rows for e in row] == entries  # all of them, in order
        for row in rows:
            assert len(GAP.join(f"{k} {label}" for k, label in row)) <= width
    assert len(wrap_entries(entries, 200)) == 1


class _JogRobot(FakeRobot):
    """A robot the person jogs from the keyboard (the footer then shows the jog keys)."""

    def jog(self, dx: float, dy: float, dz: float) -> None:
        pass


def _session(state: str) -> FakeSession:
    """A frozen session in ``state`` with the triggers a real one has there (the longest
    footers: a DMP with a parent, so undo is valid too)."""
    c = curves()
    s = FakeSession(state)
    s.dmp, s.dmp_id, s.dmp_parent_id = FakeDmp(), 2, 1
    valid = {
        "idle": ("start_demonstration", "select_dmp"),
        "demonstrating": ("finish_demonstration", "abort", "reset"),
        "ready": ("start_demonstration", "evaluate", "undo", "select_dmp", "reset"),
        "evaluating": (),
        "awaiting_verdict": ("accept", "reject", "undo", "abort", "select_dmp", "reset"),
        "correcting": ("mark_separation", "finish_correction", "abort", "reset"),
        "successful": ("start_demonstration", "evaluate", "undo", "select_dmp", "reset"),
        "error": ("abort", "reset"),
    }[state]
    s.valid_triggers = lambda: valid  # type: ignore[method-assign]
    if state in ("awaiting_verdict", "successful"):
        s.evaluation = c["deficient"]
        s.proposed_success = False
    return s


STATES = [
    "idle",
    "demonstrating",
    "ready",
    "evaluating",
    "awaiting_verdict",
    "correcting",
    "successful",
    "error",
]


async def test_the_footer_shows_every_valid_key_in_every_state(tmp_path: Path) -> None:
    """At both sizes: each state's app checked at the first, then resized to the second."""
    with Library(tmp_path / "lib.db") as lib:
        for state in [*STATES, "correcting-by-hand"]:
            name = state.split("-")[0]
            robot = _JogRobot() if state.endswith("by-hand") else FakeRobot()
            app = make_app(_session(name), robot=robot, library=lib, subtitle="scenario A")
            async with app.run_test(size=SIZES[0]) as pilot:
                await until(pilot, lambda app=app: app.view is not None and app.bridge.idle)
                await pilot.pause(0.2)
                for size in SIZES:
                    if size != SIZES[0]:
                        await resize(pilot, size)
                    await until(pilot, lambda app=app: footer_drawn(app), what="the footer")
                    check_footer(app, state)
                    if state == "correcting-by-hand":
                        assert " ".join(JOG_ENTRY) in " ".join(footer_rows(app)), size


async def test_the_title_fits_its_row(tmp_path: Path) -> None:
    """At both sizes (the terminal resized from the first to the second)."""
    long = "scenario A (inadequate precision) · the virtual operator leads the arm"
    with Library(tmp_path / "a-library-with-a-long-name.sqlite3") as lib:
        app = make_app(
            FakeSession("idle"),
            robot=FakeRobot(),
            library=lib,
            subtitle=long,
            subtitle_narrow="scenario A · virtual operator",
        )
        async with app.run_test(size=SIZES[0]) as pilot:
            await until(pilot, lambda: app.view is not None and app.bridge.idle)
            await pilot.pause(0.2)
            for size in SIZES:
                if size != SIZES[0]:
                    await resize(pilot, size)
                header = screen_text(app).splitlines()[0]
                assert "…" not in header, (size, header)
                assert "session 1" in header and "scenario A" in header, (size, header)
                assert "a-library-with-a-long-name.sqlite3" in header, (size, header)


def test_jog_robot_is_a_jog_robot() -> None:
    """(the footer test's hand-led robot must count as one that jogs)"""
    assert isinstance(_JogRobot(), SupportsJog)
