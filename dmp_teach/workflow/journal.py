"""The recording in progress, kept on disk while the operator leads the arm: a crash, a closed
terminal (SIGHUP) or a lost ssh connection in the middle of a demonstration or a correction
no longer loses the hand work.

While lead-through records, a thread appends the new samples of ``robot.recording()`` to a
journal file every :data:`JOURNAL_PERIOD_S` (one CSV line per sample, ``t`` and one column
per joint, ``repr`` floats: exact; flushed and fsynced). Once the finished (or aborted)
recording is committed to the library the journal is removed. When a session resumes in a
lead-through state and no finished recording was committed, the journal's samples are stored
as an *unfinished* recording (``source = "recovered"``; never fitted or used by the workflow)
and the operator is told its id; ``dmp-teach library trajectory ID -o FILE.csv`` writes it
out for ``dmp-teach fit``. At most the last :data:`JOURNAL_PERIOD_S` of a recording is lost.

Where: beside a library file (``.<file>.session-<id>.recording.csv``); for a library on a
server, in the user data directory (``dmp-teach/recordings/<hash of the URL>-session-<id>.csv``).
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dmp_teach.dmp import Trajectory
from dmp_teach.errors import DmpTeachError
from dmp_teach.storage.protocol import LibraryStore

#: how often the journal takes the new samples of the recording (s): what a crash may lose
JOURNAL_PERIOD_S = 0.5
#: the ``source`` of a recording kept from a journal (the workflow's own are ``"workflow"``)
RECOVERED_SOURCE = "recovered"
#: its note
RECOVERED_NOTE = "unfinished: dmp-teach stopped while it was being recorded"


def journal_path(library: LibraryStore, session_id: int) -> Path:
    """The journal file of session ``session_id`` of ``library``."""
    try:
        file = Path(getattr(library, "path"))  # noqa: B009  (a library on a server raises)
    except (DmpTeachError, AttributeError):  # a library on a server has no file
        import platformdirs

        digest = hashlib.sha256(str(library.location).encode()).hexdigest()[:16]
        folder = Path(platformdirs.user_data_dir("dmp-teach")) / "recordings"
        return folder / f"{digest}-session-{session_id}.csv"
    return file.with_name(f".{file.name}.session-{session_id}.recording.csv")


class RecordingJournal:
    """Appends the samples of ``read()`` (the recording so far, or ``None``) to ``path``.

    :meth:`flush` takes what is new once; :meth:`start` does it every ``period_s`` in a
    daemon thread; :meth:`discard` stops and removes the file (the recording is committed).
    """

    def __init__(
        self,
        path: Path,
        read: Callable[[], Trajectory | None],
        period_s: float = JOURNAL_PERIOD_S,
    ) -> None:
        self.path = path
        self._read = read
        self._period_s = period_s
        self._written = 0
        self._header = False  # written with the first samples (their joint names)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        #: the last error of the journal's thread (it goes on), ``None`` if there was none
        self.last_error: str | None = None
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = path.open("w", encoding="utf-8")  # a new recording: truncate

    def start(self) -> RecordingJournal:
        """Journal every ``period_s`` until :meth:`discard`; returns ``self``."""
        self._thread = threading.Thread(target=self._run, name="recording-journal", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self._period_s):
            try:
                self.flush()
            except Exception as exc:  # the teaching goes on without it
                # a sample half-appended by the recorder shows next time; a full disk may clear
                self.last_error = f"{type(exc).__name__}: {exc}"

    def flush(self) -> int:
        """Append the samples recorded since the last flush and fsync; the samples journalled."""
        with self._lock:
            if self._file.closed:
                return self._written
            recording = self._read()
            if recording is None or recording.n_samples <= self._written:
                return self._written
            if not self._header:
                self._file.write(",".join(["t", *recording.joint_names]) + "\n")
                self._header = True
            rows = np.column_stack([recording.t, recording.y])[self._written :]
            self._file.write("".join(",".join(map(repr, map(float, r))) + "\n" for r in rows))
            self._file.flush()
            os.fsync(self._file.fileno())
            self._written = recording.n_samples
            return self._written

    def discard(self) -> None:
        """Stop journalling and remove the file (the recording is in the library, or gone by
        the operator's choice)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=10)
        with self._lock:
            self._file.close()
        self.path.unlink(missing_ok=True)


def start_journal(
    library: LibraryStore,
    session_id: int,
    read: Callable[[], Trajectory | None],
    warn: Callable[[str], None],
) -> RecordingJournal | None:
    """A started journal of session ``session_id``'s recording, or ``None`` (with ``warn``
    told why) when its file cannot be made: the recording goes on, only unjournalled."""
    path = journal_path(library, session_id)
    try:
        return RecordingJournal(path, read).start()
    except OSError as exc:
        warn(
            f"the recording is not kept on disk while it runs ({path}: {exc.strerror or exc}); "
            "if dmp-teach stopped before it is finished it would be lost"
        )
        return None


def read_journal(path: Path, kind: str) -> Trajectory | None:
    """The recording in journal ``path`` as a trajectory of ``kind`` (``None``: no journal,
    or fewer than two whole samples). A line a crash cut short, and anything after it, is
    left out."""
    try:
        lines = path.read_text(encoding="utf-8").split("\n")
    except (FileNotFoundError, UnicodeDecodeError):
        return None
    if not lines or not lines[0].startswith("t,"):
        return None
    names = lines[0].split(",")[1:]
    rows: list[list[float]] = []
    for line in lines[1:-1]:  # the text after the last newline is not a whole line
        fields = line.split(",")
        if len(fields) != 1 + len(names):
            break
        try:
            rows.append([float(v) for v in fields])
        except ValueError:
            break
    if len(rows) < 2:
        return None
    data = np.asarray(rows)
    return Trajectory(data[:, 0], data[:, 1:], tuple(names), kind)  # type: ignore[arg-type]
