"""Fixtures for workflow tests: a library in a temp dir, the fake robot, a recording listener."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from dmp_teach.storage import Library
from dmp_teach.workflow import Event, TeachingSession
from tests.workflow.fakes import FakeRobot, corrective_path, deficient_demo


@pytest.fixture
def library(tmp_path: Path) -> Iterator[Library]:
    lib = Library.open(tmp_path / "lib.sqlite")
    yield lib
    lib.close()


@pytest.fixture
def robot() -> FakeRobot:
    return FakeRobot()


class Recorder:
    """Collects a session's events."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def __call__(self, event: Event) -> None:
        self.events.append(event)

    def of(self, cls: type) -> list:
        return [e for e in self.events if isinstance(e, cls)]


@pytest.fixture
def session(robot: FakeRobot, library: Library) -> TeachingSession:
    return TeachingSession(robot, library)


@pytest.fixture
def recorder(session: TeachingSession) -> Recorder:
    rec = Recorder()
    session.add_listener(rec)
    return rec


def demonstrate(session: TeachingSession, robot: FakeRobot) -> None:
    """d, lead the deficient demonstration, d."""
    session.start_demonstration()
    robot.lead(deficient_demo())
    session.finish_demonstration()


def correct_once(session: TeachingSession, robot: FakeRobot, back: float = 0.5) -> int:
    """r, lead back and to the target, space at the mark, f. Returns the mark sample."""
    assert session.evaluation is not None
    session.reject()
    path, mark = corrective_path(session.evaluation, back)
    robot.lead(path[: mark + 1])
    landed = session.mark_separation()
    robot.lead(path[mark + 1 :])
    session.finish_correction()
    return landed
