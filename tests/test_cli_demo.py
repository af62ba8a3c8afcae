"""`dmp-teach demo`: a demo that fails writes nothing into its output directory."""

from __future__ import annotations

import errno
import shutil
from pathlib import Path
from typing import Any

import pytest

from dmp_teach.cli import main
from dmp_teach.storage import Library


def _tree(root: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(root)): None if p.is_dir() else p.read_bytes()
        for p in sorted(root.rglob("*"))
    }


@pytest.fixture(scope="module")
def first_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The output of one successful demo (its figures small: :func:`_small_figures`), plus a
    file of the user's."""
    out = tmp_path_factory.mktemp("first") / "demo-A"
    with pytest.MonkeyPatch.context() as mp:
        _small_figures(mp)
        assert main(["demo", "--scenario", "A", "--seed", "1", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == [
        "joints.png",
        "storyboard.png",
        "tool_path.png",
    ]
    (out / "notes.txt").write_text("my notes on the demo\n")
    return out


@pytest.fixture
def old_output(first_run: Path, tmp_path: Path) -> Path:
    out = tmp_path / "demo-A"
    shutil.copytree(first_run, out)
    return out


def _small_figures(monkeypatch: pytest.MonkeyPatch) -> None:
    """The demo's figures as 1 x 1 inch pictures, written the same way (``plots.save_figure``:
    the staged directory, temp file, fsync, rename): the runs here meet the same writes
    without drawing ~5 s of full-size figures each (what the figures show is
    ``tests/workflow/test_cli_runs.py``'s)."""
    from dmp_teach.study import scripted
    from dmp_teach.workflow import plots

    def small(path: Any, *_a: object, **_k: object) -> Path:
        return plots.save_figure(plots._pyplot().figure(figsize=(1, 1)), path, dpi=20)

    monkeypatch.setattr(plots, "plot_joints", small)
    monkeypatch.setattr(plots, "plot_tool_path", small)
    monkeypatch.setattr(scripted, "write_storyboard", lambda _s, path, **_k: small(path))


def _fail_in_the_figures(monkeypatch: pytest.MonkeyPatch, error: BaseException) -> None:
    """The second figure fails (after the first one and every record were written)."""
    from dmp_teach.workflow import plots

    def broken(*_a: object, **_k: object) -> None:
        raise error

    monkeypatch.setattr(plots, "plot_tool_path", broken)


@pytest.mark.parametrize("failure", ["disk full", "interrupt", "fsync"])
def test_a_failure_mid_way_leaves_the_old_output(
    old_output: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    failure: str,
) -> None:
    from dmp_teach.errors import OutputNotWritable

    error: BaseException = KeyboardInterrupt()
    status, message = 130, "dmp-teach: interrupted"
    if failure == "disk full":  # as fsutil reports a full disk for the second figure
        error = OutputNotWritable(f"cannot write {tmp_path}/x: the disk is full; nothing written")
        status, message = 2, "the disk is full"
    _small_figures(monkeypatch)
    before = _tree(tmp_path)
    if failure == "fsync":  # the disk fills while the first figure is written
        from dmp_teach import fsutil

        def enospc(_fd: int) -> None:
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(fsutil.os, "fsync", enospc)
        status, message = 2, f"cannot write {old_output / 'joints.png'}: the disk is full"
    else:
        _fail_in_the_figures(monkeypatch, error)
    argv = ["demo", "--scenario", "A", "--seed", "2", "--out", str(old_output)]
    assert main(argv) == status
    err = capsys.readouterr().err
    assert message is not None and message in err and "Traceback" not in err
    assert _tree(tmp_path) == before  # old figures, old library, the user's file; no staging
    with Library.open(old_output / "library.sqlite3", readonly=True) as library:
        assert len(library.list_dmps()) == 2  # the first run's records only


def test_a_loop_that_stops_half_way_says_nothing_was_written(
    old_output: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from dmp_teach.errors import DmpTeachError
    from dmp_teach.workflow.session import TeachingSession

    def refuse(self: object) -> None:
        raise DmpTeachError("the evaluation failed (injected)")

    monkeypatch.setattr(TeachingSession, "evaluate", refuse)
    before = _tree(tmp_path)
    assert main(["demo", "--scenario", "A", "--out", str(old_output)]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("dmp-teach: error: the loop stopped: DmpTeachError: the evaluation")
    assert f"nothing was written to {old_output}" in last and "give --db" in last
    assert _tree(tmp_path) == before


def test_with_db_a_stopped_loop_keeps_its_records_and_says_where(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from dmp_teach.errors import DmpTeachError
    from dmp_teach.workflow.session import TeachingSession

    def refuse(self: object) -> None:
        raise DmpTeachError("the evaluation failed (injected)")

    monkeypatch.setattr(TeachingSession, "evaluate", refuse)
    db, out = tmp_path / "mine.sqlite3", tmp_path / "figs"
    assert main(["demo", "--db", str(db), "--out", str(out)]) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"the records made so far are in library {db}, session 1" in last
    assert not out.exists()  # no figures, not even an empty directory
    with Library.open(db, readonly=True) as library:
        assert [d.origin for d in library.list_dmps()] == ["demonstration"]


def test_a_library_held_open_elsewhere_is_refused_before_any_work(
    old_output: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wal = old_output / "library.sqlite3-wal"
    wal.write_bytes(b"\0" * 32)  # what a program holding the library open leaves
    before = _tree(tmp_path)
    assert main(["demo", "--out", str(old_output)]) == 2
    err = capsys.readouterr().err
    assert "is open in another program" in err and err.count("\n") == 1
    assert _tree(tmp_path) == before


def test_a_library_changed_during_the_run_is_not_replaced(
    old_output: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from dmp_teach.study import scripted

    real = scripted.run_trial
    lib = old_output / "library.sqlite3"

    def another_writer(*a: object, **k: object) -> object:
        result = real(*a, **k)  # type: ignore[arg-type]
        with lib.open("ab") as fh:  # stands for another program's save into the old library
            fh.write(b"\0" * 4096)
        return result

    monkeypatch.setattr(scripted, "run_trial", another_writer)
    _small_figures(monkeypatch)
    before = _tree(old_output)
    assert main(["demo", "--out", str(old_output)]) == 2
    err = capsys.readouterr().err
    assert "was changed by another program during the run; it was not replaced" in err
    after = _tree(old_output)
    assert after.pop("library.sqlite3") == before.pop("library.sqlite3") + b"\0" * 4096
    assert after == before  # the figures too
    assert [p for p in tmp_path.rglob("*") if p.name.endswith(".staging")] == []


def _must_not_open(**_options: Any) -> Any:
    raise AssertionError("the demo opened a robot it cannot lead")


@pytest.mark.parametrize("argv", [["demo"], []], ids=["demo", "tui-without-a-terminal"])
def test_a_robot_without_a_virtual_operator_has_no_demo_and_is_not_opened(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    """``dmp-teach demo --robot ARM`` and ``dmp-teach --robot ARM`` without a terminal (which
    runs the demo) on a robot that has no virtual operator: one line saying so and what to do,
    before the robot is opened (no connection to a real arm); not a complaint about an option
    the user did not give."""
    from dmp_teach import robots
    from dmp_teach.cli import tui

    arm = robots.RobotDriver("arm", "a real arm", "tests.test_cli_demo:_must_not_open")
    robots.register_driver(arm)
    monkeypatch.setattr(tui, "_is_terminal", lambda: False)
    try:
        assert main([*argv, "--robot", "arm"]) == 2
    finally:
        robots.unregister_driver("arm")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dmp-teach: error:"), err
    assert "virtual operator" in err and "the arm robot" in err and "in a terminal" in err, err
    assert "scenario" not in err
    # the simulation has one (the demo's default robot)
    assert robots.driver("sim").virtual_operator and not robots.driver("franka").virtual_operator
