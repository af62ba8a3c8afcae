"""What trips an operator up (issue 26): one key accepting a failed run, jargon on the
operator's screens, clocks that count what the operator did not see start, a stale preview,
a silent save and a path cut mid-word."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from textual.widgets import Input, RichLog

from dmp_teach.dmp import formulation_ids
from dmp_teach.dmp.parameters import SCALING_SCHEMES
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import TaskResult
from dmp_teach.storage import Library
from dmp_teach.ui import keys, make_app
from dmp_teach.ui.dialogs import ConfirmScreen
from dmp_teach.ui.screens import MainScreen, fold_paths
from dmp_teach.workflow import advice
from tests.ui.conftest import press, screen_text, until
from tests.ui.fakes import FakeDmp, FakeRobot, FakeSession, corrected_library, curves

SIZE = (80, 24)


def _verdict(stopped: bool = False, proposed: bool | None = False) -> FakeSession:
    s = FakeSession("awaiting_verdict")
    s.dmp, s.dmp_id = FakeDmp(), 4
    s.evaluation = curves()["deficient"]
    s.task_result = TaskResult(False, collision=True, summary="hit the top of the case")
    s.proposed_success = proposed
    s.evaluation_stopped = stopped  # type: ignore[attr-defined]
    return s


async def _ready(pilot: Any) -> None:
    app = pilot.app
    await until(pilot, lambda: app.view is not None and app.bridge.idle)
    await pilot.pause()


# -- accepting a run the task check called a failure ------------------------------------------


@pytest.mark.parametrize("stopped", [False, True], ids=["failed", "stopped"])
@pytest.mark.parametrize("answer", ["n", "escape"])
async def test_accepting_a_failed_run_asks_and_no_leaves_the_verdict_open(
    tmp_path: Path, stopped: bool, answer: str
) -> None:
    session = _verdict(stopped=stopped)
    with Library(tmp_path / "lib.db") as lib:
        app = make_app(session, robot=FakeRobot(), library=lib)
        async with app.run_test(size=SIZE) as pilot:
            await _ready(pilot)
            await press(pilot, "a")
            await until(pilot, lambda: isinstance(app.screen, ConfirmScreen), what="the question")
            question = app.screen.question
            if stopped:
                assert "You stopped this run" in question
            else:
                assert "The task check says this run failed: hit the top of the case" in question
            assert "Accept this run as good anyway? DMP 4" in question
            assert "No: the verdict stays open" in question
            await press(pilot, answer)
            await until(pilot, lambda: isinstance(app.screen, MainScreen), what="back")
            await pilot.pause()
            assert "accept" not in session.fired  # the verdict is still pending
            assert app.view.state == "awaiting_verdict"
            await press(pilot, "a")
            await until(pilot, lambda: isinstance(app.screen, ConfirmScreen))
            await press(pilot, "y")
            await until(pilot, lambda: "accept" in session.fired, what="the accept")


async def test_accepting_a_run_the_check_passed_asks_nothing(tmp_path: Path) -> None:
    session = _verdict(proposed=True)
    with Library(tmp_path / "lib.db") as lib:
        app = make_app(session, robot=FakeRobot(), library=lib)
        async with app.run_test(size=SIZE) as pilot:
            await _ready(pilot)
            await press(pilot, "a")
            await until(pilot, lambda: "accept" in session.fired, what="the accept")
            assert isinstance(app.screen, MainScreen)


async def test_the_verdict_prompt_says_what_a_means(tmp_path: Path) -> None:
    assert keys.press("accept") == "press a to accept this run as good"
    session = SimpleNamespace(
        state="awaiting_verdict",
        dmp_id=4,
        has_parent=lambda: False,
        robot=object(),
        proposed_success=False,
        task_result=TaskResult(False, summary="hit the top of the case"),
        evaluation_stopped=False,
    )
    said = keys.words(advice.next_step(session))  # type: ignore[arg-type]
    assert "Press a to accept this run as good, or press r to reject it" in said, said


async def test_state_dmp_and_task_panels_agree_after_an_accept_over_the_check(
    tmp_path: Path,
) -> None:
    """SUCCESSFUL beside '✘ task failed' was a contradiction: the banner, the next step and
    the task panel all say that the operator accepted a run the check called a failure."""
    s = _verdict()
    s.state = "successful"
    with Library(tmp_path / "lib.db") as lib:
        app = make_app(s, robot=FakeRobot(), library=lib)
        async with app.run_test(size=(120, 40)) as pilot:
            await _ready(pilot)
            text = screen_text(app)
            assert "ACCEPTED BY YOU" in text and "SUCCESSFUL" not in text, text
            assert "you accepted this run as good" in text, text
    real = SimpleNamespace(
        state="successful",
        dmp_id=4,
        has_parent=lambda: False,
        robot=object(),
        proposed_success=False,
        evaluation_stopped=False,
    )
    said = advice.next_step(real).render()  # type: ignore[arg-type]
    assert said.startswith("You accepted the run of DMP 4 as good, although the task check")
    assert "does the task" not in said


# -- jargon only in the expert view --------------------------------------------------------------

EXPERT_WORDS = (
    *formulation_ids(),
    *(s for s in SCALING_SCHEMES if s != "paper"),  # ("paper" is a plain word)
    "scaling",
    "formulation",
    "alpha_z",
    "beta_z",
    "alpha_x",
    "lstsq",
    "lwr",
    "osqp",
    "solver",
)


def jargon(text: str) -> list[str]:
    return [w for w in EXPERT_WORDS if re.search(rf"(?<![\w-]){re.escape(w)}(?![\w-])", text)]


async def test_no_screen_shows_expert_parameters_unless_the_expert_view_is_open(
    tmp_path: Path,
) -> None:
    with Library(tmp_path / "lib.db") as lib:
        corrected, _ = corrected_library(lib)
        seen: dict[str, str] = {}
        for name, session in (
            ("idle", FakeSession("idle")),
            ("verdict", _verdict()),
            ("after a correction", FakeSession.after_correction()),
            ("error", FakeSession("error")),
        ):
            if name == "after a correction":
                session.dmp_id = corrected
            app = make_app(session, robot=FakeRobot(), library=lib)
            async with app.run_test(size=(120, 40)) as pilot:
                await _ready(pilot)
                seen[f"main, {name}"] = screen_text(app)
                if name != "after a correction":
                    continue
                await press(pilot, "question_mark")
                await until(pilot, lambda app=app: type(app.screen).__name__ == "HelpScreen")
                await pilot.pause()
                seen["help"] = screen_text(app)
                await press(pilot, "escape")
                await until(pilot, lambda app=app: isinstance(app.screen, MainScreen))
                await press(pilot, "l")
                await until(
                    pilot, lambda app=app: getattr(app.screen, "shown_id", None) == corrected
                )
                await pilot.pause()
                library_text = screen_text(app)
                seen["library"] = library_text
                assert "scenario ?" not in library_text
                await press(pilot, "g")
                await until(pilot, lambda app=app: type(app.screen).__name__ == "EditParamsScreen")
                await pilot.pause()
                seen["editor"] = screen_text(app)
                await press(pilot, "escape")
                await until(pilot, lambda app=app: type(app.screen).__name__ == "LibraryScreen")
                # the parameters panel is refilled from the library (a worker thread): each
                # view is read once the panel's text has changed and the app is idle
                params = app.screen.query_one("#params")
                shown = str(params.content)
                await press(pilot, "v")  # the expert view: one key away
                await until(
                    pilot,
                    lambda app=app, p=params, s=shown: app.screen.expert and str(p.content) != s,
                    what="the expert view",
                )
                await pilot.pause()
                expert, shown = screen_text(app), str(params.content)
                await press(pilot, "v")
                await until(
                    pilot,
                    lambda app=app, p=params, s=shown: (
                        not app.screen.expert and str(p.content) != s
                    ),
                    what="back from the expert view",
                )
                await pilot.pause()
                seen["library, back from the expert view"] = screen_text(app)
        for where, text in seen.items():
            assert not jargon(text), f"{where} shows {jargon(text)}:\n{text}"
        # and the expert view does show them (this test can fail)
        assert {"formulation", "alpha_z", "lstsq"} <= set(jargon(expert)), expert
        assert any(f in expert for f in formulation_ids()), expert


async def test_the_library_says_where_a_dmp_was_taught(tmp_path: Path) -> None:
    from dmp_teach.ui import library_view

    with Library(tmp_path / "lib.db") as lib:
        from dmp_teach.dmp import DMP

        c = curves()
        record = lib.add_dmp(
            DMP.fit_trajectory(c["deficient"]),
            name="scenario-A demo 1",
            origin="demonstration",
            context={"cell": "scenario-A", "robot_model": "yumi-sim-left"},
        )
        text = library_view.describe(lib, record.id).plain
        assert "taught in scenario-A on yumi-sim-left" in text, text
        assert "the motion takes" in text and "end" in text, text


def test_the_library_panel_fits_its_40_columns_in_both_views(tmp_path: Path) -> None:
    from dmp_teach.ui import library_view

    with Library(tmp_path / "lib.db") as lib:
        corrected, edited = corrected_library(lib)
        for dmp_id in (corrected, edited):
            for expert in (False, True):
                text = library_view.describe(lib, dmp_id, expert=expert).plain
                assert max(len(line) for line in text.splitlines()) <= 40, text
        text = library_view.describe(lib, corrected).plain
        assert "kept the first" in text and "marked after" in text, text


# -- times from what the operator saw start ------------------------------------------------------


def _correction_recording(wait: float) -> Trajectory:
    """Still 0.5 s, leads back 3.0 s, then waits ``wait`` s for the mark (250 Hz, 2 joints)."""
    dt = 0.004
    t = np.arange(0.0, 0.5 + 3.0 + wait, dt)
    s = np.clip((t - 0.5) / 3.0, 0.0, 1.0)
    y = np.stack([0.4 * s, -0.2 * s], axis=1)
    y = y + 3e-3 * np.sin(40.0 * t)[:, None]  # a hand's tremor (the virtual operator's: 2.4 mrad)
    return Trajectory(t, y, ("j1", "j2"), "corrective")


@pytest.mark.parametrize("wait", [0.2, 20.0])
def test_a_mark_counts_the_corrective_motion_not_the_wait(wait: float) -> None:
    rec = _correction_recording(wait)
    mark = rec.n_samples - 1  # pressed at the end of the wait
    # 3 s of motion (less what the still threshold cuts off its first and last 10 mrad)
    assert advice.motion_seconds(rec, mark) == pytest.approx(3.0, abs=0.2)
    said = re.fullmatch(
        r"after (\d\.\d\d) s of the corrective motion", advice.marked_after(rec, mark)
    )
    assert said is not None and float(said.group(1)) == pytest.approx(3.0, abs=0.2)
    assert advice.seconds_into(rec, mark) == f"{rec.t[mark]:.2f} s"  # the recording's clock


def test_the_help_lists_start_before_finish() -> None:
    rows = [what for _, what in keys.help_lines(keys.MAIN_KEYS, keys.APP_KEYS)]
    start = next(i for i, w in enumerate(rows) if w.startswith("start a demonstration"))
    finish = next(i for i, w in enumerate(rows) if w.startswith("finish the demonstration"))
    assert start < finish


# -- the goal/tau dialog and saving figures ------------------------------------------------------


async def test_the_editor_never_shows_a_stale_preview(tmp_path: Path) -> None:
    with Library(tmp_path / "lib.db") as lib:
        corrected, _ = corrected_library(lib)
        session = FakeSession.after_correction()
        session.dmp_id = corrected
        app = make_app(session, robot=FakeRobot(), library=lib)
        async with app.run_test(size=SIZE) as pilot:
            await _ready(pilot)
            await press(pilot, "l")
            await until(pilot, lambda: getattr(app.screen, "shown_id", None) == corrected)
            await press(pilot, "g")
            await until(pilot, lambda: type(app.screen).__name__ == "EditParamsScreen")
            await pilot.pause()
            editor = app.screen
            preview = editor.query_one("#edit-preview")
            error = editor.query_one("#edit-error")
            assert "new rollout" in str(preview.render())
            tau = editor.query_one("#tau", Input)
            tau.value = "abc"
            await pilot.pause()
            assert "must be numbers" in str(error.render())
            assert str(preview.render()).strip() == ""  # no preview of an earlier value
            await press(pilot, "enter")  # refused: says so, still no preview
            await pilot.pause()
            assert type(app.screen).__name__ == "EditParamsScreen"
            assert str(preview.render()).strip() == ""
            tau.value = "3.5"
            await pilot.pause()
            assert str(error.render()).strip() == ""
            assert "new rollout (3.50 s)" in str(preview.render())


def test_a_long_path_breaks_only_after_a_slash() -> None:
    path = "/home/operator/.local/share/dmp-teach/figures/session-12/"
    text = f"saved joints.png, tool_path.png in {path}"
    for width in (20, 30, 45):
        folded = fold_paths(text, width)
        assert folded.replace("\n", "") == text
        for piece in folded.split("\n"):
            if "/" in piece:
                assert len(piece.split(" ")[-1]) <= width
        # every break is right after a slash
        assert all(part.endswith("/") for part in folded.split("\n")[:-1] if "/" in part)


async def test_saving_figures_says_so_at_once_and_names_the_folder_whole(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import threading

    from dmp_teach.ui import figures

    folder = tmp_path / "a-rather-long-folder-name" / "figures" / "session-1"
    drawn = threading.Event()

    def slow_write(*args: Any) -> list[Path]:
        assert drawn.wait(60)  # drawing takes seconds: until the test has seen the first line
        return [folder / "plot.png", folder / "joints.png"]

    monkeypatch.setattr(figures, "write", slow_write)
    with Library(tmp_path / "lib.db") as lib:
        app = make_app(FakeSession.after_correction(), robot=FakeRobot(), library=lib)
        async with app.run_test(size=SIZE) as pilot:
            await _ready(pilot)
            await press(pilot, "p")
            await pilot.pause()
            log = app.main_screen.query_one("#log", RichLog)
            lines = [strip.text.rstrip() for strip in log.lines]
            drawn.set()
            assert any("saving the figures" in line for line in lines), lines
            await until(
                pilot,
                lambda: any("saved" in s.text for s in log.lines),
                what="the saved line",
            )
            await pilot.pause()
            lines = [strip.text.rstrip() for strip in log.lines]
    start = next(i for i, line in enumerate(lines) if line.startswith("saved"))
    message = lines[start:]
    original = f"saved plot.png, joints.png in {folder}/"
    joined = ""
    for k, line in enumerate(message):  # each row ends after a whole word or after a slash
        joined += line if not joined or joined.endswith("/") else " " + line
        if k < len(message) - 1:
            assert line.endswith("/") or original.startswith(joined + " "), message
    assert joined == original, message
