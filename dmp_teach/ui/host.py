"""What the screens need from the app: :class:`TeachHost`, and the live recording buffer.

The screens are typed against this protocol, not against :class:`~dmp_teach.ui.app.TeachApp`,
so that the app may import its screens without the screens importing the app back (no import
cycle). ``TeachApp`` satisfies it; mypy checks that in :mod:`dmp_teach.ui.app`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, Protocol, TypeVar

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import JointState, Robot
from dmp_teach.storage.protocol import LibraryStore
from dmp_teach.ui.views import SessionView

R = TypeVar("R")


class LiveBuffer:
    """The motion in progress, for the live plot (thread-safe).

    During lead-through the UI timer copies the robot's own recording into it; during an
    evaluation the session's tick listener pushes every measured state from the robot's
    control thread (:meth:`push`), and the timer builds the trajectory from them.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._t: list[float] = []
        self._q: list[np.ndarray] = []
        self._dirty = False
        self.trajectory: Trajectory | None = None
        self.mark_sample: int | None = None

    def clear(self) -> None:
        with self._lock:
            self._t, self._q, self._dirty = [], [], False
        self.trajectory = None
        self.mark_sample = None

    def push(self, state: JointState) -> None:
        """Append one measured state (any thread)."""
        with self._lock:
            if self._t and state.t <= self._t[-1]:
                return
            self._t.append(float(state.t))
            self._q.append(np.array(state.q, dtype=float))
            self._dirty = True

    def build(self, joint_names: tuple[str, ...]) -> bool:
        """Rebuild :attr:`trajectory` from pushed states; ``True`` if it changed (UI thread)."""
        with self._lock:
            if not self._dirty or not self._t:
                return False
            t, q = np.asarray(self._t), np.asarray(self._q)
            self._dirty = False
        self.trajectory = Trajectory(t, q, joint_names or (), "evaluation")
        return True


class TeachHost(Protocol):
    """The app as the screens see it (UI thread only)."""

    robot: Robot
    #: the session's last snapshot (``None`` before the worker's first one)
    view: SessionView | None
    live: LiveBuffer
    #: who leads the arm in simulation (``None``: the person)
    operator: Any
    operator_task: Any
    operator_done: str | None
    operator_phase: str | None
    #: where the session's library lives, for the title (``""`` when unknown)
    library_label: str
    #: the held back-off key (:class:`dmp_teach.ui.backoff.BackOffHold`)
    back_off_hold: Any

    @property
    def back_off_line(self) -> str:
        """The arm panel's line while the robot backs off (``""``: none)."""
        ...

    @property
    def operator_hands_off(self) -> bool:
        """The virtual operator's correction leaves the way back to the robot (you hold b)."""
        ...

    def operator_waiting_for_mark(self) -> bool:
        """The virtual operator's hand waits for the mark key right now."""
        ...

    def release_back_off(self) -> None:
        """The back-off key is up: stop smoothly, mark there."""
        ...

    def fire(self, trigger: str, **kwargs: Any) -> None:
        """Send an operator trigger to the session (refused with a notice when not valid)."""

    def refuse(self, trigger: str) -> None:
        """Tell the operator why ``trigger`` cannot be done now and what to do first."""

    def mark(self) -> None:
        """The separation mark, stamped now."""

    def jog(self, dx: float, dy: float, dz: float) -> None:
        """Move the hand target during lead-through (m)."""

    def stop_motion(self) -> None:
        """Stop the running evaluation."""

    def library_call(
        self, fn: Callable[[LibraryStore], R], on_done: Callable[[R], None], what: str = "library"
    ) -> None:
        """Run ``fn(library)`` off the UI thread; ``on_done(result)`` back on it."""

    def session_call(
        self, fn: Callable[[Any], Any], on_done: Callable[[Any], None], what: str = "request"
    ) -> None:
        """Run ``fn(session)`` in the session's worker; ``on_done(result)`` back on the UI
        thread (an engine error becomes a notification instead)."""

    def say(self, text: str, severity: str = "information") -> None:
        """One line in the event log (errors also as a notification)."""

    def save_figures(self, plot: Any) -> None:
        """Save the plot shown (``plot``: its series) and the session's figures as PNG."""

    def new_session(self) -> None:
        """Start a new teaching session (after the operator confirmed)."""
