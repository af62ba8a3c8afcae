"""The operator TUI: :func:`make_app` builds it from injected parts.

Structure
---------
* :class:`TeachApp` (the Textual app) holds the :class:`~dmp_teach.ui.bridge.SessionBridge`
  and starts its loop as a thread worker; the session is touched only by that thread.
* :class:`~dmp_teach.ui.screens.MainScreen` shows the state, the next step, the task check,
  the live trajectory plot and the event log; its keys map 1:1 to workflow triggers and are
  enabled exactly when the worker's last snapshot says ``may_<trigger>()``.
* :class:`~dmp_teach.ui.screens.LibraryScreen` and :class:`~dmp_teach.ui.screens.HelpScreen`.

Threads
-------
UI thread: key handlers, timers, widgets. Session worker thread: every trigger and library
call, in order; it mails snapshots and wakes the UI with one :class:`SessionWoken` message per
batch. Simulation thread(s): owned by the robot (physics, lead-through); the UI reads the
robot's lock-protected recording on a 20 Hz timer for the live plot. The virtual operator runs
in its driver's thread (:class:`~dmp_teach.workflow.operator.OperatorDriver`) and posts its
phases as :class:`~dmp_teach.workflow.events.OperatorPhase` events, which reach the UI thread
as :class:`OperatorMoved` messages; the UI only shows them and stamps the mark.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from textual.app import App
from textual.binding import BindingType
from textual.message import Message
from textual.notifications import Notification, Notify
from textual.screen import Screen
from textual.worker import get_current_worker

from dmp_teach.errors import DmpTeachError
from dmp_teach.robot import Robot, SupportsBackOff, SupportsJog, VirtualOperator
from dmp_teach.storage.protocol import LibraryStore
from dmp_teach.ui import figures, keys
from dmp_teach.ui.arm_watch import watch_arm
from dmp_teach.ui.backoff import BackOffHold
from dmp_teach.ui.bridge import Notice, SessionBridge, Update
from dmp_teach.ui.dialogs import HelpScreen
from dmp_teach.ui.footer import KeyBar
from dmp_teach.ui.host import LiveBuffer, TeachHost
from dmp_teach.ui.screens import NARROW_WIDTH, NEW_SESSION_STATES, MainScreen
from dmp_teach.ui.views import PlotContent, SessionView, make_view
from dmp_teach.workflow import TeachingSession
from dmp_teach.workflow import events as ev
from dmp_teach.workflow.machine import LEAD_THROUGH_STATES
from dmp_teach.workflow.operator import OperatorDriver

R = TypeVar("R")

PLOT_HZ = 20.0
#: the header's columns beside its title: its icon (8) and its clock's space (10)
HEADER_SIDES = 18
#: how long a refusal stays on screen (s)
REFUSAL_S = 6.0


class SessionWoken(Message):
    """The session worker has news in the bridge's mailbox (coalesced)."""


class OperatorMoved(Message):
    """The virtual operator entered a phase (posted from the thread that emitted the event)."""

    def __init__(self, event: ev.OperatorPhase) -> None:
        super().__init__()
        self.event = event


class TeachApp(App[int]):
    """The dmp-teach operator app. Build it with :func:`make_app`."""

    CSS_PATH = "app.tcss"
    TITLE = "dmp-teach"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS: ClassVar[list[BindingType]] = list(keys.bindings(keys.APP_KEYS))

    def __init__(
        self,
        bridge: SessionBridge[TeachingSession, SessionView],
        *,
        robot: Robot,
        operator: VirtualOperator | None = None,
        library: LibraryStore | None = None,
        subtitle: str = "",
        subtitle_narrow: str = "",
        library_label: str = "",
        new_session: Callable[[], TeachingSession] | None = None,
        figures_dir: Path = Path("figures"),
        plot_hz: float = PLOT_HZ,
        greeting: str | None = None,
        on_exit_hook: Callable[[], None] | None = None,
    ) -> None:
        super().__init__()
        self.bridge = bridge
        self.robot = robot
        self.operator = operator
        self.library = library
        self.subtitle_base = subtitle
        #: the subtitle's short form for a narrow terminal ("" : the same)
        self.subtitle_narrow = subtitle_narrow
        self.sub_title = subtitle
        self.library_label = library_label
        self._new_session = new_session
        self.plot_hz = plot_hz
        self.greeting = greeting
        self.view: SessionView | None = None
        self.live = LiveBuffer()
        self.n_updates = 0
        self.n_plot_refreshes = 0
        #: runs the virtual operator on the session (``None`` when a person leads)
        self.operator_driver: OperatorDriver | None = None
        #: the operator's script running now, as the last OperatorPhase event said:
        #: "demonstration" | "correction" | None; and the one that finished last
        self.operator_task: str | None = None
        self.operator_done: str | None = None
        #: the correction's phase as last shown: "leading back", "waiting for the mark", ...
        self.operator_phase: str | None = None
        #: who leads back when the virtual operator corrects: "hand" (its script) or "robot"
        #: (you hold the back-off key; its hand waits off the arm; set by make_app)
        self.operator_back_off = "hand"
        #: every recording sample stamped by the mark key, in order (for logs and tests)
        self.mark_stamps: list[int] = []
        #: the held back-off key (b back, g forward): presses, repeats and the release
        self.back_off_hold = BackOffHold(self)
        self._on_exit_hook = on_exit_hook
        self._shut_down = False
        self._refusal: Notification | None = None  # the refusal toast up now, if any
        #: removes the session listeners the app added (replaced with the session)
        self._unhook_session: list[Callable[[], None]] = []
        #: where the p key saves PNG figures
        self.figures_dir = figures_dir

    # -- lifecycle ------------------------------------------------------------------------
    def get_default_screen(self) -> Screen[Any]:
        return MainScreen()

    def on_mount(self) -> None:
        self.bridge.set_wake(lambda: self.post_message(SessionWoken()))
        self.run_worker(self._run_session, thread=True, name="session", exit_on_error=False)
        self.set_interval(1.0 / self.plot_hz, self._tick, name="plot")
        watch_arm(self)  # a real arm's faults show while idle too
        if self.greeting:
            self.say(self.greeting)

    def _run_session(self) -> None:
        worker = get_current_worker()
        self.bridge.run(lambda: worker.is_cancelled)

    async def action_quit(self) -> None:
        self.shutdown()
        self.exit(0)

    def on_unmount(self) -> None:
        self.shutdown()

    def shutdown(self) -> None:
        """Stop any motion, the virtual operator and the session worker (never blocks long)."""
        if self._shut_down:
            return
        self._shut_down = True
        stop = getattr(self.bridge.session, "request_stop", None)
        if stop is not None:
            with contextlib.suppress(Exception):
                stop()
        if self.operator_driver is not None:
            with contextlib.suppress(Exception):
                self.operator_driver.cancel()  # release a hand waiting for the mark
        self.bridge.stop()
        if self._on_exit_hook is not None:
            with contextlib.suppress(Exception):
                self._on_exit_hook()

    # -- session updates -----------------------------------------------------------------
    def on_session_woken(self, _: SessionWoken) -> None:
        update = self.bridge.take()
        if self.is_running:  # closing: the screens are being removed (Pilot's run_test
            self.apply_update(update)  # closes them while this loop still runs); dropped

    def apply_update(self, update: Update[SessionView]) -> None:
        """Show what the worker mailed (UI thread)."""
        self.n_updates += 1
        main = self.main_screen
        if update.view is not None:
            old = self.view
            self.view = update.view
            if old is None or old.state != update.view.state:
                self._on_state_changed(old, update.view)
            if old is None or old.session_id != update.view.session_id:
                self._show_title(update.view.session_id)
            if main is not None:
                main.show_view(update.view)
        if main is not None:
            for line in update.log:
                main.log_line(line)
        for notice in update.notices:
            self.notify(notice.text, severity=notice.severity, timeout=8)  # type: ignore[arg-type]
        for trigger in update.refused:
            self.refuse(trigger)
        for reply in update.replies:
            reply.on_done(reply.value)
        self.refresh_keys()

    def refresh_keys(self) -> None:
        """The keys valid now: the bindings, and the footer at once (Textual's own refresh of
        the bindings comes a frame later, under load seconds later: a footer that lagged
        behind the state)."""
        self.screen.refresh_bindings()
        for bar in self.screen.query(KeyBar):
            bar.refresh_keys()

    @property
    def main_screen(self) -> MainScreen | None:
        """The :class:`~dmp_teach.ui.screens.MainScreen` (also when covered by another)."""
        for screen in self.screen_stack:
            if isinstance(screen, MainScreen):
                return screen
        return None

    def _on_state_changed(self, old: SessionView | None, new: SessionView) -> None:
        self._drop_refusal()  # it said what to do first in the old state: no longer true
        if new.state in LEAD_THROUGH_STATES and (
            old is None or old.state not in LEAD_THROUGH_STATES
        ):
            self.live.clear()  # a new recording starts (evaluations: see _event_to_mail)
        if new.state not in LEAD_THROUGH_STATES:
            self.operator_done = None
            if self.operator_task is not None and self.operator_driver is not None:
                # lead-through ended early (d, f or abort): release a hand waiting for the mark
                with contextlib.suppress(Exception):
                    self.operator_driver.cancel()
            self.operator_task = None
            self.operator_phase = None

    # -- live plot --------------------------------------------------------------------------
    def _tick(self) -> None:
        view = self.view
        if view is None or not self.is_running:  # closing: no screens to draw on
            return
        changed = False
        if view.lead_through:
            with contextlib.suppress(Exception):
                rec = self.robot.recording()
                if rec is not None and (
                    self.live.trajectory is None or rec.n_samples != self.live.trajectory.n_samples
                ):
                    self.live.trajectory = rec
                    changed = True
        elif view.state == "evaluating":
            changed = self.live.build(tuple(view.joint_names))
        if not changed:
            return
        self.n_plot_refreshes += 1
        main = self.main_screen
        if main is not None:
            main.refresh_plot()

    # -- the virtual operator's phases (UI thread) ---------------------------------------------
    def on_operator_moved(self, message: OperatorMoved) -> None:
        """Show the operator's new phase; say exactly when the hand waits for space."""
        event = message.event
        if event.phase == "done":
            self.operator_task = None
            self.operator_phase = None
            if event.error is not None:
                self.say(f"virtual operator stopped: {event.error}", "error")
            elif not event.stopped:
                self.operator_done = event.task
                trigger = f"finish_{event.task}"
                self.say(f"virtual operator: {event.task} done — {keys.press(trigger)}")
        else:
            self.operator_task = event.task
            self.operator_phase = event.phase if event.task == "correction" else None
            if event.phase == "waiting for the mark" and self.operator_hands_off:
                key = keys.key_display("back_off")
                self.say(
                    f"the operator waits, hands off the arm: hold {key} to let the robot back "
                    "off; let go where the motion was still good"
                )
            elif event.phase == "waiting for the mark":
                key = keys.key_display("mark_separation")
                self.say(f"the operator is waiting: press {key} to mark")
        main = self.main_screen
        if main is not None and self.view is not None:
            main.show_view(self.view)
        self.refresh_keys()  # b is the person's only while the operator's hand waits off the arm

    @property
    def operator_run(self) -> OperatorDriver | None:
        """The driver of the running correction (``.phase`` is its phase now, exactly)."""
        return self.operator_driver if self.operator_task == "correction" else None

    def operator_waiting_for_mark(self) -> bool:
        """The virtual operator's hand waits for the mark key right now (exact, any thread)."""
        return self.operator_driver is not None and self.operator_driver.waiting_for_mark

    @property
    def operator_hands_off(self) -> bool:
        """The virtual operator's correction leaves the way back to the robot (you hold b)."""
        driver = self.operator_run
        return driver is not None and driver.hands_off

    # -- operator commands (UI thread) -------------------------------------------------------
    def fire(self, trigger: str, **kwargs: Any) -> None:
        """Send ``trigger`` to the session worker (refused here when it is not valid now)."""
        view = self.view
        if view is None or not view.may(trigger):
            return
        self.view = replace(view, busy=True)  # no double-fire before the worker answers
        self.refresh_keys()
        driver = self.operator_driver
        if driver is not None and trigger == "start_demonstration":
            # worker thread: start pose, lead-through; the script in the driver's thread
            self.bridge.call(lambda _session: driver.start_demonstration(), None, trigger)
        elif driver is not None and trigger == "reject":
            self.bridge.call(lambda _session: driver.start_correction(), None, trigger)
        else:
            self.bridge.submit(trigger, **kwargs)

    def mark(self) -> None:
        """The separation mark: stamp the robot's newest sample *now*, then tell the worker."""
        sample = int(self.robot.recording_sample())  # first: the stamp is the key press
        view = self.view
        if view is None or "mark_separation" not in view.valid:
            return
        if sample < 0:
            key = keys.key_display("mark_separation")
            self.notify(f"nothing is recorded yet; move the arm a little, then press {key}")
            return
        self.live.mark_sample = sample
        self.mark_stamps.append(sample)
        main = self.main_screen
        if main is not None and self.view is not None:
            main.show_view(self.view)
        driver = self.operator_driver
        if driver is not None and driver.task == "correction" and not driver.press_mark():
            # early (the hand did not wait yet): marked, the last mark wins; it goes on back
            self.say(
                "marked; the virtual operator is still leading back and will wait for "
                f"your {keys.key_display('mark_separation')} where the motion was still good"
            )
        self.bridge.submit("mark_separation", sample=sample)
        main = self.main_screen
        if main is not None:
            main.refresh_plot()

    @property
    def back_off_line(self) -> str:
        """The arm panel's line while backing off: where on the executed motion."""
        robot = self.robot
        status = robot.back_off_status() if isinstance(robot, SupportsBackOff) else None
        if status is None:
            return ""
        way = "back" if status.direction < 0 else "forward"
        return f"robot {way}: {status.t_path:.1f} of {status.duration:.1f} s"

    def release_back_off(self) -> None:
        """The back-off key is up: the worker stops it smoothly and marks where it stopped."""
        view = self.view
        if view is None or not (view.busy or view.may("release_back_off")):
            return

        def done(sample: object) -> None:
            if isinstance(sample, int):
                self.live.mark_sample = sample
                driver = self.operator_run
                if driver is not None and driver.hands_off:
                    driver.press_mark()  # marked: the operator's hand leads the ending now
                main = self.main_screen
                if main is not None:
                    main.refresh_plot()

        self.bridge.call(lambda session: session.release_back_off(), done, "release_back_off")

    def jog(self, dx: float, dy: float, dz: float) -> None:
        """Move the hand target by (dx, dy, dz) m during lead-through."""
        view = self.view
        if view is None or not view.lead_through:
            return
        if self.operator_task is not None:
            self.notify("the virtual operator is leading the arm; wait until it is done")
            return
        if not isinstance(self.robot, SupportsJog):
            self.notify("this robot cannot be jogged from the keyboard")
            return
        try:
            self.robot.jog(dx, dy, dz)
        except DmpTeachError as exc:
            self.notify(str(exc), severity="error")

    def stop_motion(self) -> None:
        """Stop the running evaluation (thread-safe request to the session)."""
        self.bridge.session.request_stop()
        self.say("stop requested: the robot holds its position", "warning")

    def session_call(
        self, fn: Callable[[Any], Any], on_done: Callable[[Any], None], what: str = "request"
    ) -> None:
        """Run ``fn(session)`` in the session worker; ``on_done(result)`` in the UI thread."""
        self.bridge.call(fn, on_done, what)

    def library_call(
        self, fn: Callable[[LibraryStore], R], on_done: Callable[[R], None], what: str = "library"
    ) -> None:
        """Run ``fn(library)`` in a thread worker; ``on_done(result)`` in the UI thread."""

        def work() -> None:
            library = self.library
            if library is None:  # an app built without a library has no library screen
                self.call_from_thread(self.notify, f"{what}: no library is open", severity="error")
                return
            try:
                value = fn(library)
            except DmpTeachError as exc:
                self.call_from_thread(self.notify, f"{what}: {exc}", severity="error")
                return
            except Exception as exc:  # a bug: say so, keep the app alive
                text = f"{what} failed with an internal error ({type(exc).__name__}: {exc})"
                self.call_from_thread(self.notify, text, severity="error")
                return
            self.call_from_thread(on_done, value)

        self.run_worker(work, thread=True, name=what, group="library", exit_on_error=False)

    # -- actions shared by screens -------------------------------------------------------
    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def say(self, text: str, severity: str = "information") -> None:
        """An event-log line (not also a notification: it would cover the log and repeat it)."""
        main = self.main_screen
        if main is not None:
            main.log_line(Notice(text, severity))

    def refuse(self, trigger: str) -> None:
        """A key whose trigger is not valid now: a notification with the workflow's reason."""
        view = self.view
        if view is None:
            return
        if trigger in view.valid:
            text = "One moment: the last step is still running."
        else:
            text = view.refusals.get(trigger) or f"{keys.press(trigger)} is not possible now."
        shown = self._refusal
        if shown is not None and text == shown.message and shown in self._notifications:
            return  # the same toast is still up: repeating the key does not stack them
        self._drop_refusal()
        self._refusal = Notification(text, "not now", "warning", REFUSAL_S)
        self.post_message(Notify(self._refusal))

    def _drop_refusal(self) -> None:
        """Take the refusal toast down (the state it explained has changed)."""
        note, self._refusal = self._refusal, None
        if note is not None and note in self._notifications:
            self._unnotify(note)  # Textual's own removal (what a toast's timeout calls)

    def _show_title(self, session_id: int | None) -> None:
        """The title names the session, its library and the cell, and fits the header's row:
        the first of these that fits: the library's path and the long subtitle; its file
        name and the long subtitle; its file name and the short one; then the short one's
        parts left out from the end, whole (never cut mid-word)."""
        session = f"session {session_id}" if session_id is not None else "session"
        width = self.size.width if self.is_running else 200
        narrow = width < NARROW_WIDTH
        self.title = session if narrow else f"dmp-teach · {session}"
        room = width - HEADER_SIDES - len(self.title) - len(" — ")
        name = Path(self.library_label).name
        short = self.subtitle_narrow or self.subtitle_base
        candidates = [
            [self.library_label, self.subtitle_base],
            [name, self.subtitle_base],
            [name, *short.split(" · ")],
        ]
        if narrow:
            candidates = candidates[2:]
        for parts in candidates:
            parts = [p for p in parts if p]
            if len(" · ".join(parts)) <= room:
                break
        while parts and len(" · ".join(parts)) > room:
            parts.pop()
        self.sub_title = " · ".join(parts)

    def on_resize(self) -> None:
        if self.view is not None:
            self._show_title(self.view.session_id)

    # -- a new session -------------------------------------------------------------------
    def new_session(self) -> None:
        """Start a new teaching session (the old one stays in the library, resumable)."""
        view = self.view
        if view is None:
            return
        if view.busy or view.state not in NEW_SESSION_STATES:
            self.notify(
                "Finish or cancel the current step first; then a new session can start.",
                title="not now",
                severity="warning",
            )
            return
        self.view = replace(view, busy=True)
        self.bridge.call(self._swap_session, self._session_swapped, "new session")

    def _swap_session(self, old: TeachingSession) -> tuple[int, int]:
        # worker thread: the new session gets the same robot, library and options
        new = self._make_session(old)
        for remove in self._unhook_session:
            remove()
        self.bridge.session = new
        self._unhook_session = attach(self, new)
        return old.session_id, new.session_id

    def _make_session(self, old: TeachingSession) -> TeachingSession:
        if self._new_session is not None:
            return self._new_session()
        return TeachingSession(old.robot, old.library, **asdict(old.options))

    def _session_swapped(self, ids: tuple[int, int]) -> None:
        old, new = ids
        self.live.clear()
        self.say(f"new session {new} started; session {old} stays in the library")

    # -- figures ---------------------------------------------------------------------------
    def save_figures(self, plot: PlotContent | None) -> None:
        """Save ``plot`` (what the plot shows) and the session's paper-style figures as PNG
        files in :attr:`figures_dir`; say where when done (the work runs off the UI thread)."""
        self.say("saving the figures as PNG files…")  # at once: drawing them takes seconds
        tool = figures.tool_kinematics(self.robot)
        target = figures.tool_target(self.robot)

        def collect(session: TeachingSession) -> figures.SessionFigures:
            return figures.SessionFigures.of(session)

        def render(data: figures.SessionFigures) -> None:
            self.run_worker(
                lambda: self._write_figures(plot, data, tool, target),
                thread=True,
                name="figures",
                group="figures",
                exit_on_error=False,
            )

        self.bridge.call(collect, render, "save figures")

    def _write_figures(
        self,
        plot: PlotContent | None,
        data: figures.SessionFigures,
        tool: Any,
        target: Any,
    ) -> None:
        try:
            written = figures.write(self.figures_dir, plot, data, tool, target)
        except (DmpTeachError, OSError) as exc:
            self.call_from_thread(self.say, f"figures not saved: {exc}", "error")
            return
        names = ", ".join(p.name for p in written)
        folder = written[0].parent if written else self.figures_dir
        self.call_from_thread(self.say, f"saved {names} in {home_short(folder)}/")


def _event_to_mail(
    bridge: SessionBridge[TeachingSession, SessionView],
    live: LiveBuffer,
    post: Callable[[Message], object],
    event: object,
) -> None:
    """Session listener (runs in the thread that fired the trigger: the worker; the operator's
    phases also from the operator's thread, handed on with the thread-safe ``post``)."""
    if isinstance(event, ev.StateChanged) and event.new == "evaluating":
        live.clear()  # here, before the robot's first tick arrives, not when the UI gets to it
    if isinstance(event, ev.LogLine):
        severity = {"info": "information"}.get(event.level, event.level)
        text = event.text if event.advice is None else keys.words(event.advice)
        bridge.publish(Notice(text, severity))
    elif isinstance(event, ev.ErrorOccurred):
        bridge.notify(Notice(event.message, "error"))
    elif isinstance(event, ev.StateChanged | ev.EvaluationResult | ev.CorrectionResult):
        bridge.publish()
    elif isinstance(event, ev.OperatorPhase):  # from the operator's thread: not the worker's
        post(OperatorMoved(event))


def attach(app: TeachApp, session: TeachingSession) -> list[Callable[[], None]]:
    """Route ``session``'s events to the app's bridge, its robot ticks to the live plot, and
    give it the app's virtual operator (a new driver); returns the functions that undo it."""
    bridge, live, post = app.bridge, app.live, app.post_message
    if app.operator is not None:
        app.operator_driver = OperatorDriver(session, app.operator, back_off=app.operator_back_off)
    return [
        session.add_listener(lambda event: _event_to_mail(bridge, live, post, event)),
        session.add_tick_listener(live.push),
    ]


def home_short(path: object) -> str:
    """A path as a person reads it: ``~`` for the home directory."""
    text = str(path)
    home = str(Path.home())
    return "~" + text[len(home) :] if text.startswith(home + "/") else text


def library_label(library: object) -> str:
    """The library's file for the title (``~`` for the home directory)."""
    path = getattr(library, "path", None)
    return "" if path is None else home_short(path)


def _host(app: TeachApp) -> TeachHost:
    """mypy checks here that the app is what its screens expect."""
    return app


def make_app(
    session: TeachingSession,
    *,
    robot: Robot,
    operator: VirtualOperator | None = None,
    library: LibraryStore,
    subtitle: str = "",
    subtitle_narrow: str = "",
    plot_hz: float = PLOT_HZ,
    greeting: str | None = None,
    on_exit_hook: Callable[[], None] | None = None,
    new_session: Callable[[], TeachingSession] | None = None,
    figures_dir: Path | None = None,
    operator_back_off: str = "hand",
) -> TeachApp:
    """Build the operator TUI from injected parts.

    Parameters
    ----------
    session : dmp_teach.workflow.TeachingSession
        The teaching session; from now on only the app's session worker thread touches it.
    robot : dmp_teach.robot.Robot
        The robot the session drives (read for live plots, the mark's sample and jog).
    operator : dmp_teach.robot.VirtualOperator, optional
        Who leads the arm (the robot's virtual operator, from ``robot.virtual_operator(seed)``;
        run by a :class:`~dmp_teach.workflow.operator.OperatorDriver`). ``None``: the person
        (keyboard jog, or the viewer).
    library : dmp_teach.storage.LibraryStore
        For the library screen; its file is named in the title.
    subtitle, subtitle_narrow : str
        The title's words for the cell and who leads (" · " between parts); the short form
        for a terminal narrower than 110 columns.
    plot_hz : float
        Live-plot refresh rate (>= 10 Hz).
    greeting : str, optional
        First line of the event log (e.g. how the session was resumed).
    new_session : callable, optional
        Makes the session the ``n`` key starts (default: a new one with the same robot,
        library and options).
    figures_dir : path, optional
        Where the ``p`` key saves PNG figures (default: ``figures`` next to the library file).
    operator_back_off : {"hand", "robot"}
        With a virtual operator: who leads back in a correction, its hand (the paper's) or
        the robot while you hold ``b`` (issue 27; on a robot that backs off by itself).
    """
    path = getattr(library, "path", None)
    if figures_dir is None:
        figures_dir = Path(path).parent / "figures" if path is not None else Path("figures")
    bridge: SessionBridge[TeachingSession, SessionView] = SessionBridge(session, make_view)
    app = TeachApp(
        bridge,
        robot=robot,
        operator=operator,
        library=library,
        subtitle=subtitle,
        subtitle_narrow=subtitle_narrow,
        library_label=library_label(library),
        plot_hz=plot_hz,
        greeting=greeting,
        on_exit_hook=on_exit_hook,
        new_session=new_session,
        figures_dir=figures_dir,
    )
    app.operator_back_off = operator_back_off
    app._unhook_session = attach(app, session)
    app._show_title(session.session_id)  # before the worker starts: it may still be read here
    return app
