"""The one thread that owns the teaching session, and the mailbox between it and the UI.

The TUI never calls the session directly. Key handlers :meth:`SessionBridge.submit` commands
(a trigger name with its arguments, or a function to run on the session); the bridge's worker
thread (:meth:`SessionBridge.run`, started by the app as a Textual thread worker) executes them
one at a time, in order. After every command, and on every session event, the worker builds a
small immutable :class:`~dmp_teach.ui.views.SessionView` snapshot *in its own thread* and puts
it in a lock-protected mailbox with any new log lines, errors and replies; then it calls
``wake()`` -- at most once until the UI has drained the mailbox (coalescing: a burst of events
becomes one UI update). The UI thread drains with :meth:`SessionBridge.take`.

Engine errors (:class:`~dmp_teach.errors.DmpTeachError`) raised by a command become one
:class:`Notice` for the UI; the worker goes on. A trigger the session refuses
(:class:`~dmp_teach.errors.InvalidTransition`) is mailed by name (``Update.refused``), for the
UI to say why in its own words. Any other exception is a bug: it is reported the
same way (with its type), so the operator's terminal never crashes mid-teaching, and logged.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from dmp_teach.errors import DmpTeachError, InvalidTransition

log = logging.getLogger(__name__)

T = TypeVar("T")
S = TypeVar("S")


@dataclass(frozen=True)
class Notice:
    """A message for the operator. ``severity`` is ``"information"``, ``"warning"`` or
    ``"error"`` (Textual's notification severities)."""

    text: str
    severity: str = "information"


@dataclass(frozen=True)
class Reply:
    """The result of a :meth:`SessionBridge.call`, handed to its ``on_done`` in the UI thread."""

    on_done: Callable[[Any], None]
    value: Any


@dataclass
class Update(Generic[T]):
    """Everything the worker produced since the last :meth:`SessionBridge.take`."""

    view: T | None = None
    log: list[Notice] = field(default_factory=list)
    notices: list[Notice] = field(default_factory=list)
    replies: list[Reply] = field(default_factory=list)
    #: triggers the session refused (the state changed after the UI sent them): the UI says
    #: why in its own words, from the view that comes with them
    refused: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Trigger:
    name: str
    kwargs: dict[str, Any]


@dataclass(frozen=True)
class _Call:
    fn: Callable[[Any], Any]
    on_done: Callable[[Any], None] | None
    what: str


@dataclass(frozen=True)
class _Probe:
    fn: Callable[[Any], object]


_STOP = object()


class SessionBridge(Generic[S, T]):
    """Runs commands on ``session`` in one worker thread and mails snapshots back.

    Parameters
    ----------
    session : object
        The teaching session; only the worker thread touches it once :meth:`run` started.
    make_view : callable(session, busy) -> view
        Builds the immutable snapshot the UI shows; called in the worker thread only.
    """

    def __init__(self, session: S, make_view: Callable[[S, bool], T]) -> None:
        self.session = session
        self._make_view = make_view
        self._queue: queue.Queue[object] = queue.Queue()
        self._lock = threading.Lock()
        self._pending = Update[T]()
        self._woken = False
        self._wake: Callable[[], object] = lambda: None
        self._busy = False
        self._thread: threading.Thread | None = None
        self._stopped = threading.Event()
        self._refused: str | None = None
        self.last_command_s = 0.0
        self._probed: object = None

    # -- UI thread -------------------------------------------------------------------------
    def set_wake(self, wake: Callable[[], object]) -> None:
        """``wake()`` is called (from the worker thread) when the mailbox has news."""
        self._wake = wake

    def submit(self, trigger: str, **kwargs: Any) -> None:
        """Queue ``session.<trigger>(**kwargs)``."""
        self._queue.put(_Trigger(trigger, kwargs))

    def call(
        self,
        fn: Callable[[S], Any],
        on_done: Callable[[Any], None] | None = None,
        what: str = "request",
    ) -> None:
        """Queue ``fn(session)``; its result goes to ``on_done`` (run in the UI thread)."""
        self._queue.put(_Call(fn, on_done, what))

    def refresh_if_changed(self, probe: Callable[[S], object]) -> None:
        """Queue a look at the session: the worker calls ``probe(session)`` and mails a fresh
        snapshot only when its value differs from the last probe's (the busy flag untouched;
        for what can change outside the session, such as a real arm's faults)."""
        self._queue.put(_Probe(probe))

    def take(self) -> Update[T]:
        """Drain the mailbox (UI thread)."""
        with self._lock:
            update, self._pending = self._pending, Update[T]()
            self._woken = False
        return update

    @property
    def idle(self) -> bool:
        """No command is running or queued."""
        return not self._busy and self._queue.empty()

    def stop(self) -> None:
        """Ask the worker to finish after the current command."""
        self._queue.put(_STOP)

    def wait_stopped(self, timeout: float | None = None) -> bool:
        """Wait until :meth:`run` has returned."""
        return self._stopped.wait(timeout)

    # -- worker thread ---------------------------------------------------------------------
    def publish(self, log_line: Notice | None = None) -> None:
        """Mail a fresh snapshot (and ``log_line``); call only from the worker thread."""
        try:
            view = self._make_view(self.session, self._busy)
        except Exception as exc:  # a bug in a view must not kill the worker
            log.exception("building the session view failed")
            view = None
            log_line = Notice(f"internal error while drawing the session: {exc!r}", "error")
        refused, self._refused = self._refused, None
        self._mail(view=view, log_line=log_line, refused=refused)

    def notify(self, notice: Notice) -> None:
        """Mail a notification for the operator (any thread)."""
        self._mail(notice=notice)

    def _mail(
        self,
        *,
        view: T | None = None,
        log_line: Notice | None = None,
        notice: Notice | None = None,
        reply: Reply | None = None,
        refused: str | None = None,
    ) -> None:
        with self._lock:
            if view is not None:
                self._pending.view = view
            if log_line is not None:
                self._pending.log.append(log_line)
            if notice is not None:
                self._pending.notices.append(notice)
            if reply is not None:
                self._pending.replies.append(reply)
            if refused is not None:
                self._pending.refused.append(refused)
            wake = not self._woken
            self._woken = True
        if wake:
            self._wake()

    def run(self, is_cancelled: Callable[[], bool] = lambda: False) -> None:
        """The worker loop: execute queued commands until :meth:`stop` (or cancellation)."""
        self._thread = threading.current_thread()
        try:
            self.publish()
            while not is_cancelled():
                try:
                    item = self._queue.get(timeout=0.1)
                except queue.Empty:
                    continue
                if item is _STOP:
                    break
                if isinstance(item, _Probe):
                    self._probe(item)
                    continue
                self._busy = True
                self.publish()
                started = time.perf_counter()
                try:
                    self._execute(item)
                finally:
                    self.last_command_s = time.perf_counter() - started
                    self._busy = not self._queue.empty()
                    self.publish()
        finally:
            self._stopped.set()

    def _probe(self, item: _Probe) -> None:
        try:
            value = item.fn(self.session)
        except Exception:  # a probe must not kill the worker
            log.exception("a probe of the session failed")
            return
        if value != self._probed:
            self._probed = value
            self.publish()

    def _execute(self, item: object) -> None:
        what = item.name if isinstance(item, _Trigger) else getattr(item, "what", "request")
        try:
            if isinstance(item, _Trigger):
                getattr(self.session, item.name)(**item.kwargs)
            elif isinstance(item, _Call):
                value = item.fn(self.session)
                if item.on_done is not None:
                    self._mail(reply=Reply(item.on_done, value))
        except InvalidTransition as exc:  # the session logs its own refusals
            if isinstance(item, _Trigger):
                self._refused = item.name  # mailed with the next view (its reasons)
            else:
                self._mail(notice=Notice(str(exc), "error"))
        except DmpTeachError as exc:  # one notification
            self._mail(notice=Notice(str(exc), "error"))
        except Exception as exc:  # a bug: report it, keep the operator's session alive
            log.exception("%s failed", what)
            text = f"{what} failed with an internal error ({type(exc).__name__}: {exc})"
            self._mail(notice=Notice(text, "error"), log_line=Notice(text, "error"))
