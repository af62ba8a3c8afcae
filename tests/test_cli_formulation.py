"""``--formulation joint|cartesian`` of the commands that run a teaching session: ``demo`` and
the TUI give it to the session (through ``open_station``, the one path to a session); a bad
name is one usage line. The session with the Cartesian formulation itself is run end to end in
tests/workflow/test_execute_formulation.py."""

from __future__ import annotations

from typing import Any

import pytest

from dmp_teach.cli import main, tui
from dmp_teach.dmp import CARTESIAN_FORMULATION
from dmp_teach.workflow import station


class _Opened(Exception):
    """Raised by the stand-in ``open_station`` once it has seen its arguments."""


@pytest.fixture
def seen(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    got: dict[str, Any] = {}

    def open_station(library: Any, **kwargs: Any) -> Any:
        got.update(kwargs)
        raise _Opened

    monkeypatch.setattr(station, "open_station", open_station)
    return got


def test_demo_gives_the_formulation_to_the_session(seen: dict[str, Any], tmp_path: Any) -> None:
    with pytest.raises(_Opened):
        main(["demo", "--formulation", "cartesian", "--out", str(tmp_path / "d")])
    assert seen["formulation"] == CARTESIAN_FORMULATION


def test_the_tui_gives_the_formulation_to_the_session(seen: dict[str, Any], tmp_path: Any) -> None:
    db = tmp_path / "lib.sqlite3"
    with pytest.raises(_Opened):
        tui.build_app(robot_options={"scenario": "A"}, db=db, formulation="cartesian")
    assert seen["formulation"] == "cartesian"


@pytest.mark.parametrize("argv", [["demo"], []])
def test_an_unknown_formulation_is_one_usage_line(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as caught:
        main([*argv, "--formulation", "spline"])
    assert caught.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "unknown DMP formulation 'spline'" in err
