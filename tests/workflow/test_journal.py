"""The recording in progress is kept on disk while it runs: dmp-teach killed in the middle of a
demonstration or a correction (a crash, a closed terminal, a lost ssh connection) keeps what
was led by hand, stored unused with its id told on resume; a finished, aborted or reset
recording leaves no journal behind."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory
from dmp_teach.storage import Library
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow.journal import (
    RECOVERED_NOTE,
    RECOVERED_SOURCE,
    RecordingJournal,
    journal_path,
    read_journal,
)
from tests.workflow.fakes import NAMES, FakeRobot, corrective_path, deficient_demo

ROOT = Path(__file__).resolve().parents[2]


def _recording(n: int) -> Trajectory:
    t = np.arange(n) / 250.0
    y = np.column_stack([np.sin(t + k) / 3.0 for k in range(len(NAMES))])
    return Trajectory(t, y, NAMES, "demonstration")


def _first(full: Trajectory, n: int) -> Trajectory | None:
    """The recording so far: the first ``n`` samples of ``full`` (``None`` before any)."""
    return Trajectory(full.t[:n], full.y[:n], full.joint_names, full.kind) if n else None


def test_the_journal_holds_every_sample_exactly_and_a_cut_line_is_left_out(
    tmp_path: Path,
) -> None:
    full = _recording(300)
    shown = {"n": 0}
    path = tmp_path / "j.csv"
    journal = RecordingJournal(path, lambda: _first(full, shown["n"]))
    assert journal.flush() == 0 and read_journal(path, "demonstration") is None  # nothing yet
    shown["n"] = 120
    assert journal.flush() == 120
    shown["n"] = 300
    assert journal.flush() == 300 and journal.flush() == 300  # only what is new is appended
    kept = read_journal(path, "corrective")
    assert kept is not None and kept.kind == "corrective" and kept.joint_names == NAMES
    assert np.array_equal(kept.t, full.t) and np.array_equal(kept.y, full.y)  # repr: exact
    text = path.read_text()
    assert text.count("\n") == 301  # the header and one line per sample
    path.write_text(text + "1.204,0.5,0.2")  # a line a crash cut short
    cut = read_journal(path, "demonstration")
    assert cut is not None and cut.n_samples == 300
    lines = text.split("\n")
    path.write_text("\n".join([*lines[:101], "1.2,x", *lines[101:]]))  # a damaged line
    damaged = read_journal(path, "demonstration")
    assert damaged is not None and damaged.n_samples == 100  # what came before it
    journal.discard()
    assert not path.exists()


def test_the_journal_thread_keeps_up_with_the_recording(tmp_path: Path) -> None:
    full = _recording(500)
    shown = {"n": 50}
    path = tmp_path / "j.csv"
    journal = RecordingJournal(path, lambda: _first(full, shown["n"]), period_s=0.02).start()
    try:
        for n in (50, 260, 500):
            shown["n"] = n
            deadline = time.monotonic() + 30.0
            while (kept := read_journal(path, "demonstration")) is None or kept.n_samples < n:
                assert time.monotonic() < deadline, f"the journal never reached {n} samples"
                time.sleep(0.02)
            assert kept.n_samples == n
    finally:
        journal.discard()
    assert not path.exists()


def test_a_library_file_keeps_its_journals_beside_it_and_a_server_library_in_the_data_dir(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        assert journal_path(lib, 7) == tmp_path / ".lib.sqlite3.session-7.recording.csv"

    class Server:
        location = "postgresql://cell@db.example/teach"

        @property
        def path(self) -> Path:
            from dmp_teach.errors import StorageError

            raise StorageError("the library is on a server; it has no file")

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    where = journal_path(Server(), 3)
    assert where.parent == tmp_path / "data" / "dmp-teach" / "recordings"
    assert where.name.endswith("-session-3.csv")
    assert journal_path(Server(), 3) == where and journal_path(Server(), 4) != where


def test_finished_aborted_and_reset_recordings_leave_no_journal(tmp_path: Path) -> None:
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        robot = FakeRobot()
        session = TeachingSession(robot, lib)
        path = journal_path(lib, session.session_id)
        session.start_demonstration()
        assert path.exists()  # made when the recording starts
        robot.lead(deficient_demo())
        session.finish_demonstration()
        assert not path.exists()
        session.evaluate()
        session.reject()
        assert path.exists()
        robot.lead(deficient_demo()[:40])
        session.abort()  # the aborted recording is saved as before; its journal goes
        assert not path.exists()
        session.reset()
        session.start_demonstration()
        assert path.exists()
        session.reset()  # nothing recorded: nothing kept, no journal left
        assert not path.exists()


CHILD = textwrap.dedent(
    """
    import os, signal, sys, time
    from dmp_teach.storage import Library
    from dmp_teach.workflow import TeachingSession
    from dmp_teach.workflow.journal import journal_path, read_journal
    from tests.workflow.fakes import FakeRobot, deficient_demo, marked_correction

    path, stage = sys.argv[1], sys.argv[2]
    lib = Library.open(path)
    robot = FakeRobot()
    session = TeachingSession(robot, lib)
    if stage == "demonstration":
        session.start_demonstration()
        led = deficient_demo()[:121]
        robot.lead(led)
    else:
        back, mark = marked_correction(session, robot)
        led = back[: mark + 60]
        robot.lead(back[mark + 1 : mark + 60])
    journal = journal_path(lib, session.session_id)
    deadline = time.monotonic() + 60
    while True:  # until the journal holds every sample led so far (its thread wrote them)
        kept = read_journal(journal, "demonstration")
        if kept is not None and kept.n_samples == len(led):
            break
        if time.monotonic() > deadline:
            sys.exit("the journal never caught up")
        time.sleep(0.05)
    os.write(1, f"LED {len(led)}\\n".encode())
    os.kill(os.getpid(), signal.SIGKILL)  # as a crash, a closed terminal, a lost ssh would
    """
)


def _killed_in(tmp_path: Path, stage: str) -> Path:
    """A child process runs a session on the fake robot, leads the arm in ``stage`` and is
    killed (SIGKILL) once the journal holds what it led; returns the library."""
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    db = tmp_path / "lib.sqlite3"
    done = subprocess.run(
        [sys.executable, str(script), str(db), stage],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == -9, done.stderr
    assert done.stdout.startswith("LED "), done.stdout
    return db


def test_a_demonstration_killed_halfway_is_kept_and_told_on_resume(tmp_path: Path) -> None:
    db = _killed_in(tmp_path, "demonstration")
    led = deficient_demo()[:121]
    with Library.open(db) as lib:
        session = TeachingSession.resume(FakeRobot(), lib)
        assert session.state == "idle"
        note = session.resume_note or ""
        kept = [s for s in lib.list_trajectories() if s.source == RECOVERED_SOURCE]
        assert len(kept) == 1 and kept[0].kind == "demonstration" and kept[0].note == RECOVERED_NOTE
        record = lib.get_trajectory(kept[0].id).to_trajectory()
        assert np.array_equal(record.y, led)  # every sample led by hand, exactly
        assert f"was kept as trajectory {kept[0].id} (1.20 s, up to when it stopped" in note
        assert f"dmp-teach library trajectory {kept[0].id} -o FILE.csv" in note
        assert session.dmp is None  # unfinished: never fitted or used
        assert not journal_path(lib, session.session_id).exists()
    with Library.open(db) as lib:  # a second resume keeps nothing twice
        again = TeachingSession.resume(FakeRobot(), lib)
        assert len([s for s in lib.list_trajectories() if s.source == RECOVERED_SOURCE]) == 1
        assert "kept" not in (again.resume_note or "")


def test_a_correction_killed_after_the_mark_is_kept_and_the_verdict_asked_again(
    tmp_path: Path,
) -> None:
    db = _killed_in(tmp_path, "corrective")
    with Library.open(db) as lib:
        session = TeachingSession.resume(FakeRobot(), lib)
        assert session.state == "awaiting_verdict"
        kept = [s for s in lib.list_trajectories() if s.source == RECOVERED_SOURCE]
        assert len(kept) == 1 and kept[0].kind == "corrective"
        assert kept[0].dmp_id == session.dmp_id  # the DMP it was correcting
        record = lib.get_trajectory(kept[0].id).to_trajectory()
        back, mark = corrective_path(session.evaluation, 0.5)
        assert np.array_equal(record.y, back[: mark + 60])
        note = session.resume_note or ""
        assert note.startswith("the corrective demonstration being recorded when dmp-teach ")
        assert f"kept as trajectory {kept[0].id}" in note and "reject the evaluation again" in note
        assert session.corrective is None and session.mark_sample is None  # not used


def test_without_a_journal_the_unfinished_recording_is_said_lost(tmp_path: Path) -> None:
    db = _killed_in(tmp_path, "demonstration")
    with Library.open(db) as lib:
        latest = lib.latest_session()
        assert latest is not None
        journal_path(lib, latest.id).unlink()  # e.g. a disk that had no room for it
        session = TeachingSession.resume(FakeRobot(), lib)
        assert session.state == "idle"
        assert (session.resume_note or "").startswith(
            "the demonstration being recorded when dmp-teach stopped was lost"
        )
        assert not [s for s in lib.list_trajectories() if s.source == RECOVERED_SOURCE]
