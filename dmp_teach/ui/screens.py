"""The teaching screen: state, next step, task check, arm, live plot and event log.

Its keys come from :data:`dmp_teach.ui.keys.MAIN_KEYS`; a key is enabled exactly when the
worker's last snapshot says its trigger is valid. A key pressed while it is not valid is
refused with the workflow's reason, worded with the same key table.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import ClassVar, cast

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import BindingType
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Header, RichLog, Static

from dmp_teach.robot import SupportsJog
from dmp_teach.ui import arm as arm_ui
from dmp_teach.ui import keys
from dmp_teach.ui.bridge import Notice
from dmp_teach.ui.dialogs import AcceptScreen, ConfirmScreen
from dmp_teach.ui.footer import KeyBar
from dmp_teach.ui.host import TeachHost
from dmp_teach.ui.library_screen import LibraryScreen
from dmp_teach.ui.plot import TrajectoryPlot
from dmp_teach.ui.tool import OrientationError, orientation_projection, tool_projection
from dmp_teach.ui.views import PlotContent, Projection, SessionView, auto_joint, plot_content
from dmp_teach.workflow.advice import marked_after, motion_seconds

JOG_STEP_M = 0.005
#: below this terminal width the side panel shrinks (the footer wraps when the keys need it)
NARROW_WIDTH = 110
#: below this terminal height the side panels drop their padding
SHORT_HEIGHT = 32
#: states in which a new session may start (no motion, no recording in progress)
NEW_SESSION_STATES = frozenset({"idle", "ready", "awaiting_verdict", "successful", "error"})
#: what the confirmation dialogs ask, by key id
CONFIRM = {
    "reset": "Start over from idle? The current step is left (an unfinished recording is "
    "lost); the library keeps every DMP.",
    "new_session": "Start a new teaching session? This one stays in the library and can be "
    "resumed; the new one starts from idle.",
}


class MainScreen(Screen[None]):
    """State, next step, task check, live plot and event log; the teaching keys."""

    BINDINGS: ClassVar[list[BindingType]] = list(keys.bindings(keys.MAIN_KEYS))

    def __init__(self) -> None:
        super().__init__()
        self.joint: int | None = None
        #: a narrow terminal (< NARROW_WIDTH columns): the side panel is narrower
        self.narrow = False
        self._ready = False
        self._project: Projection | None = None
        self._orientation: OrientationError | None = None
        #: "tool" (the peg tip's path, side view) when the robot has a kinematic model,
        #: "orientation" (the tool's orientation error against the DMP rollout, over time) when
        #: it has pose kinematics, or "joint" (one joint over time)
        self.plot_mode = "joint"
        self._early_log: list[Notice] = []
        #: what the plot shows now (for saving it as a PNG)
        self.shown: PlotContent | None = None

    @property
    def teach_app(self) -> TeachHost:
        return cast(TeachHost, self.app)

    def compose(self) -> ComposeResult:
        yield Header(show_clock=False, icon="")
        with Horizontal(id="body"):
            with Vertical(id="side"):
                yield Static("", id="banner")
                yield Static("", id="next")
                yield Static("", id="dmp", classes="panel")
                yield Static("", id="task", classes="panel")
                yield Static("", id="arm", classes="panel")
            with Vertical(id="center"):
                yield TrajectoryPlot(id="plot")
                # min_width: wrap at the log's own width (the default renders 78 columns wide)
                log = RichLog(id="log", markup=False, wrap=True, max_lines=500, min_width=20)
                log.can_focus = False  # arrows and PgUp/PgDn jog the hand, never scroll
                yield log
        yield KeyBar()

    def on_mount(self) -> None:
        self._project = tool_projection(self.teach_app.robot)
        self._orientation = orientation_projection(self.teach_app.robot)
        if self._project is not None:
            self.plot_mode = "tool"
        self.query_one("#log", RichLog).border_title = "events"
        plot = self.query_one("#plot", TrajectoryPlot)
        plot.border_title = "trajectories"
        self._plot_hint()
        self.query_one("#dmp").border_title = "DMP"
        self.query_one("#task").border_title = "task check"
        self.query_one("#arm").border_title = "arm"
        self._ready = True
        for line in self._early_log:
            self.log_line(line)
        self._early_log.clear()
        view = self.teach_app.view
        if view is not None:
            self.show_view(view)

    def on_resize(self, event: events.Resize) -> None:
        short = event.size.height < SHORT_HEIGHT
        if short != self.has_class("short"):
            self.set_class(short, "short")
            view = self.teach_app.view
            if self._ready and view is not None:
                self.show_view(view)  # the task panel says less in a short terminal
        narrow = event.size.width < NARROW_WIDTH
        if narrow != self.narrow:
            self.narrow = narrow
            self.set_class(narrow, "narrow")
            self.refresh_bindings()
            if self._ready:
                self._plot_hint()

    def _plot_hint(self) -> None:
        """The plot's keys under it, short enough for its border in a narrow terminal."""
        if self.narrow:
            views = "t views · " if self._orientation else "t tool/joints · "
            hint = (views if self._project else "") + "j joint · p save PNG"
        else:
            views = "t: tool / angle / joints · "
            if not self._orientation:
                views = "t: tool path / joints · "
            hint = (views if self._project else "") + "j: next joint"
            hint += " · p: save PNG"
        self.query_one("#plot", TrajectoryPlot).border_subtitle = hint

    # -- drawing ---------------------------------------------------------------------------
    def show_view(self, view: SessionView) -> None:
        if not self._ready:
            return
        banner = self.query_one("#banner", Static)
        banner.update(view.title + ("  …" if view.busy else ""))
        banner.set_classes(f"state-{view.style_class}")
        self.query_one("#next", Static).update(self._next_step(view))
        none = (
            "none yet — fitted when the demonstration ends"
            if view.state in ("demonstrating", "creating_dmp")
            else f"none yet — {keys.press('start_demonstration')}"
        )
        self.query_one("#dmp", Static).update(view.dmp or none)
        task = self.query_one("#task", Static)
        task.update(_task_text(view, short=self.has_class("short")))
        judged = view.state in ("awaiting_verdict", "successful")
        task.border_title = "task check" if judged or view.task is None else "last task check"
        self._show_arm(view)
        self.refresh_plot()

    def _show_arm(self, view: SessionView) -> None:
        arm = self.query_one("#arm", Static)
        arm.update(self._arm_text(view))
        arm.border_title = (
            "arm · lead-through"
            if view.lead_through
            else "arm · executing"
            if view.state == "evaluating"
            else "arm"
        )

    def _next_step(self, view: SessionView) -> str:
        """The session's next step, phrased for the virtual operator when it leads the arm."""
        app = self.teach_app
        p = keys.press
        if view.state == "evaluating":
            return f"{view.next_step} {_cap(p('stop'))}."
        if app.operator is None or not view.lead_through:
            return view.next_step
        if app.operator_done == "demonstration" and view.state == "demonstrating":
            return (
                f"The virtual operator has finished the demonstration: {p('finish_demonstration')}."
            )
        if app.operator_done == "correction" and view.state == "correcting":
            return (
                "The virtual operator has demonstrated the right ending: "
                f"{p('finish_correction')} (the DMP is then modified automatically)."
            )
        if view.state == "demonstrating":
            return "The virtual operator leads the arm through the motion; watch the plot."
        if app.operator_hands_off and view.mark_sample is None:
            return (
                f"The virtual operator waits with its hands off the arm: hold "
                f"{keys.key_display('back_off')} and the robot backs off along the executed "
                "motion; let go where the motion was still good (that is the mark). Then the "
                "operator demonstrates the right ending."
            )
        if app.operator_phase == "waiting for the mark":
            return (
                "The virtual operator is waiting where the motion was still good: "
                f"press {keys.key_display('mark_separation')} now to mark the separation; then it "
                "demonstrates the right ending."
            )
        if app.operator_phase == "leading back" or view.mark_sample is None:
            return (
                "The virtual operator leads the arm back along the faulty path; it stops where "
                f"the motion was still good and waits for you to {p('mark_separation')}."
            )
        mark = app.live.mark_sample if app.live.mark_sample is not None else view.mark_sample
        at = " " + marked_after(app.live.trajectory, mark) if mark is not None else ""
        again = keys.key_display("mark_separation")
        return (
            f"Separation marked{at}. The virtual operator demonstrates the right ending; then "
            f"{p('finish_correction')} (to move the mark: press {again} again)."
        )

    def _arm_text(self, view: SessionView) -> str:
        app = self.teach_app
        # short lines: the side panel is 27 columns wide at 80 x 24; the next-step panel above
        # says which key to press, this one what the arm and the operator are doing
        if view.lead_through:
            rec = app.live.trajectory
            seconds = rec.duration if rec is not None and rec.n_samples > 1 else 0.0
            line = f"recording {seconds:.1f} s"
            if app.live.mark_sample is not None and rec is not None:
                moved = motion_seconds(rec, app.live.mark_sample)
                line += "\nmark after ? s" if moved is None else f"\nmark after {moved:.2f} s"
                line += " of motion"
            if view.state == "backing_off" and app.back_off_line:
                line += "\n" + app.back_off_line
            elif app.operator is None and getattr(app.robot, "viewer_leads", False):
                line += "\nyou lead in the MuJoCo viewer: double-click a link, Ctrl+right-drag"
            elif app.operator is None and isinstance(app.robot, SupportsJog):
                line += "\nyou lead: ←/→ y, ↑/↓ x, PgUp/PgDn z"
            elif app.operator is None:  # a real arm: the task panel has its words for how
                line += "\nyou lead the arm by hand" + (", as above" if view.arm_status else "")
            elif app.operator_task is not None and view.state == "correcting":
                if app.operator_hands_off and app.operator_phase == "waiting for the mark":
                    line += f"\noperator WAITS: hold {keys.key_display('back_off')}"
                elif app.operator_phase == "waiting for the mark":
                    line += f"\noperator WAITS for {keys.key_display('mark_separation')}"
                elif app.operator_phase == "leading back" or (
                    app.operator_phase is None and app.live.mark_sample is None
                ):
                    line += "\noperator: back along the path"
                else:
                    line += "\noperator: the right ending"
            elif app.operator_task is not None:
                line += "\noperator: leading the arm"
            elif app.operator_done is not None:
                line += "\noperator: done"
            return line
        if view.state == "evaluating":
            line = "executing the DMP"
            live, ref = app.live.trajectory, view.curves.reference
            if live is not None and ref is not None and live.n_samples > 1:
                line = f"{live.duration:.1f} s of {ref.duration:.1f} s"
            return line
        return "holding position"

    def refresh_plot(self) -> None:
        app = self.teach_app
        view = app.view
        if view is None or not self._ready:
            return
        live = app.live.trajectory
        joint = self.joint if self.joint is not None else auto_joint(view.curves, live)
        project: Projection | None = self._project if self.plot_mode == "tool" else None
        axes = None
        if self.plot_mode == "orientation" and self._orientation is not None:
            self._orientation.set_reference(view.curves.reference)
            project = self._orientation
            axes = ("tool orientation error vs the DMP rollout [deg]", "s", "time [s]", "[deg]")
        self.shown = shown = plot_content(view, live, app.live.mark_sample, joint, project, axes)
        empty = (
            f"{keys.press('start_demonstration')}: the recording appears here"
            if view.state in ("idle", "ready")
            else "waiting for motion"
        )
        self.query_one("#plot", TrajectoryPlot).set_data(
            shown.series,
            shown.markers,
            title=shown.title,
            empty_message=empty,
            x_unit=shown.x_unit,
            y_decimals=0 if self.plot_mode == "tool" and project is not None else 2,
            min_span=(40.0, 40.0) if project is not None else (1e-9, 1e-3),
        )
        if view.lead_through or view.state == "evaluating":
            self._show_arm(view)

    def log_line(self, line: Notice) -> None:
        if not self._ready:
            self._early_log.append(line)
            return
        style = {"error": "bold red", "warning": "yellow"}.get(line.severity, "")
        log = self.query_one("#log", RichLog)
        width = log.scrollable_content_region.width - 1
        text = fold_paths(line.text, width) if width > 10 else line.text
        log.write(Text(text, style=style))

    # -- keys ------------------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Enabled exactly when valid now; a key not valid now is hidden (``False``): the
        footer lists the keys valid now, the help screen all of them."""
        app = self.teach_app
        view = app.view
        if action == "back_off":  # b/g held: also while backing off (the repeats)
            hold = app.back_off_hold.holding
            # a person leads, or the operator's hand waits off the arm (not while it leads)
            waits = app.operator_hands_off and app.operator_waiting_for_mark()
            person = app.operator is None or waits
            return view is not None and (hold or view.may("back_off")) and person
        if action == "release":
            return view is not None and view.may("release_back_off")
        if action == "mark":
            # the mark is stamped in the key handler, so it may queue behind a busy worker
            return view is not None and "mark_separation" in view.valid
        if view is None:
            return action in ("library", "save_figures", "next_joint", "toggle_view")
        if action == "fire":
            trigger = str(parameters[0])
            if trigger == "reset":
                return view.may(trigger) and view.state != "idle"  # only when it does something
            return view.may(trigger)
        if action == "stop":
            return view.state == "evaluating"
        if action == "jog":  # a person leads a robot that jogs (the operator's hand is busy)
            leads = app.operator is None and isinstance(app.robot, SupportsJog)
            return bool(leads and view.lead_through and not view.busy)
        if action == "recover_arm":
            return bool(view.arm_fault)
        if action == "new_session":
            return not view.busy and view.state in NEW_SESSION_STATES
        if action == "toggle_view":
            return self._project is not None
        return True

    def on_key(self, event: events.Key) -> None:
        """A teaching key pressed while none of its actions is valid: say why (the binding
        itself is disabled, so this handler is the only thing that sees it)."""
        meant = [k for k in keys.MAIN_KEYS if k.key == event.key and k.trigger is not None]
        if not meant or any(self._enabled(k) for k in meant):
            return
        self.teach_app.refuse(str(meant[0].trigger))  # "d": why it cannot start now

    def _enabled(self, key: keys.Key) -> bool:
        name, _, args = key.action.partition("(")
        params = tuple(a.strip(" '\")") for a in args.split(",")) if args else ()
        return bool(self.check_action(name, params))

    def action_fire(self, trigger: str) -> None:
        if trigger == "accept" and self._accept_overrides():
            return
        if trigger in CONFIRM:
            self._confirm(trigger, lambda: self.teach_app.fire(trigger))
            return
        if trigger == "evaluate" and arm_ui.asks_before_moving(self.teach_app.robot):
            arm_ui.evaluate(self)  # a real arm: the operator confirms the move to the start
            return
        self.teach_app.fire(trigger)

    def _accept_overrides(self) -> bool:
        """Accepting a run the task check called a failure, or one the operator stopped,
        asks first (``True``: the question is up; the verdict stays pending until yes)."""
        view = self.teach_app.view
        if view is None or view.proposed_success is not False:
            return False
        question = accept_question(view)
        fire = self.teach_app.fire

        def answered(yes: bool | None) -> None:
            if yes:
                fire("accept")

        self.app.push_screen(AcceptScreen(question), answered)
        return True

    def action_recover_arm(self) -> None:
        arm_ui.recover(self)

    def action_mark(self) -> None:
        self.teach_app.mark()

    def action_back_off(self, direction: int) -> None:
        self.teach_app.back_off_hold.press(int(direction))

    def action_release(self) -> None:
        self.teach_app.back_off_hold.release()

    def action_stop(self) -> None:
        self.teach_app.stop_motion()

    def action_library(self) -> None:
        self.app.push_screen(LibraryScreen())

    def action_new_session(self) -> None:
        self._confirm("new_session", self.teach_app.new_session)

    def action_save_figures(self) -> None:
        self.teach_app.save_figures(self.shown)

    def _confirm(self, what: str, then: Callable[[], None]) -> None:
        def answered(yes: bool | None) -> None:
            if yes:
                then()

        self.app.push_screen(ConfirmScreen(CONFIRM[what]), answered)

    def action_next_joint(self) -> None:
        app = self.teach_app
        view = app.view
        n = len(view.joint_names) if view is not None and view.joint_names else 7
        current = (
            self.joint
            if self.joint is not None
            else auto_joint(view.curves, app.live.trajectory)
            if view is not None
            else 0
        )
        self.joint = (current + 1) % n
        self.plot_mode = "joint"
        self.refresh_plot()

    def action_toggle_view(self) -> None:
        if self._project is None:
            self.teach_app.say("this robot has no kinematic model: only the joint view")
            return
        modes = ["tool"] + (["orientation"] if self._orientation is not None else []) + ["joint"]
        self.plot_mode = modes[(modes.index(self.plot_mode) + 1) % len(modes)]
        self.refresh_plot()

    def action_jog(self, dx: float, dy: float, dz: float) -> None:
        self.teach_app.jog(dx * JOG_STEP_M, dy * JOG_STEP_M, dz * JOG_STEP_M)


def fold_paths(text: str, width: int) -> str:
    """``text`` with each file path longer than ``width`` broken into lines after a ``/``
    (the log wraps at spaces only and would cut a long path mid-word:
    ``…/figures/session- / 1``)."""

    def fold(word: str) -> str:
        if len(word) <= width or "/" not in word:
            return word
        lines = [""]
        for part in re.findall(r"[^/]*/|[^/]+$", word):
            if lines[-1] and len(lines[-1]) + len(part) > width:
                lines.append("")
            lines[-1] += part
        return "\n".join(lines)

    return "".join(fold(word) for word in re.split(r"(\s+)", text))


def accept_question(view: SessionView) -> str:
    """What ``a`` asks before it accepts a run the task check called a failure, or one the
    operator stopped: the facts, what yes does, and that no leaves the verdict open."""
    name = f"DMP {view.dmp_id}" if view.dmp_id is not None else "the DMP"
    if view.stopped:
        fact = "You stopped this run (esc) before it ended."
    else:
        summary = view.task.summary if view.task is not None and view.task.summary else ""
        fact = "The task check says this run failed" + (f": {summary}." if summary else ".")
    reject = keys.key_display("reject")
    return (
        f"{fact}\n\nAccept this run as good anyway? {name} is then kept as doing the task.\n"
        f"No: the verdict stays open ({reject} rejects the run and starts a correction)."
    )


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def _task_text(view: SessionView, short: bool = False) -> Text:
    """The task panel. ``short`` (a terminal under 32 rows): in ``ready`` the last check's
    summary is left out (it judged the run before; the event log has it)."""
    task = view.task
    judged = view.state in ("awaiting_verdict", "successful")
    if task is None and not view.task_check and (judged or view.arm_status):  # a real arm
        text = Text("no task check on this robot: the verdict is yours", style="bold")
        if view.state == "awaiting_verdict":
            text.append("\naccept (a) or reject (r) what you saw the arm do")
        if view.arm_status:
            text.append("\narm: " + view.arm_status)
        fault = arm_ui.fault_text(view)
        return text if fault is None else text + fault
    if task is None:
        return Text("no evaluation yet", style="dim")
    if view.stopped:
        head = Text("✘ stopped by you (esc)", style="bold red")
    elif task.success:
        head = Text("✔ task achieved", style="bold green")
    else:
        head = Text("✘ task failed", style="bold red")
    flags = []
    if task.collision:
        flags.append("collision")
    if task.stuck:
        flags.append("stuck")
    if flags:
        head.append(" (" + ", ".join(flags) + ")", style="red")
    # the next step quotes the summary while awaiting the verdict; during a step that needs
    # the side panel's room (lead-through, execution) the headline is enough
    summary_states = (
        ("successful", "idle", "error") if short else ("ready", "successful", "idle", "error")
    )
    if task.summary and view.state in summary_states:
        head.append("\n" + task.summary)
    if view.overridden:
        head.append("\nyou accepted this run as good", style="bold")
    if view.state == "awaiting_verdict" and view.proposed_success is not None:
        trigger = "accept" if view.proposed_success else "reject"
        head.append(f"\nproposal: {keys.press(trigger)}", style="bold")
    return head
