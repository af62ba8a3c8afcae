"""The screens of the operator TUI: main (teaching), library, help, and the goal/tau editor."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen, Screen
from textual.widgets import Button, DataTable, Footer, Header, Input, Label, RichLog, Static

from dmp_teach.ui.bridge import Notice
from dmp_teach.ui.plot import TrajectoryPlot
from dmp_teach.ui.views import SessionView, auto_joint, plot_content

if TYPE_CHECKING:
    from dmp_teach.ui.app import TeachApp

# action -> workflow trigger (the footer's keys are exactly these triggers)
TRIGGER_ACTIONS: dict[str, str] = {
    "start_demonstration": "start_demonstration",
    "finish_demonstration": "finish_demonstration",
    "evaluate": "evaluate",
    "accept": "accept",
    "reject": "reject",
    "mark": "mark_separation",
    "finish_correction": "finish_correction",
    "undo": "undo",
    "abort": "abort",
}

JOG_STEP_M = 0.005
#: below this terminal width the side panel shrinks and the footer hides keys not valid now
NARROW_WIDTH = 110
JOG_ACTIONS = ("jog",)

KEY_MAP: tuple[tuple[str, str, str], ...] = (
    ("d", "start/finish_demonstration", "start a demonstration; d again finishes it"),
    ("e", "evaluate", "the robot executes the current DMP (task check proposes a verdict)"),
    ("a", "accept", "the evaluation was good: the DMP is successful"),
    ("r", "reject", "the evaluation was deficient: start the corrective demonstration"),
    ("space", "mark_separation", "mark the separation point now (the last mark wins)"),
    ("f", "finish_correction", "finish the correction: the DMP is modified automatically"),
    ("u", "undo", "go back to the parent DMP"),
    ("escape", "abort", "cancel the current step (back to the last safe state)"),
    ("l", "-", "the DMP library: lineage, parameters, goal/tau edit, select"),
    ("j", "-", "plot the next joint (joint view)"),
    ("t", "-", "switch the plot: tool path (side view) / joint over time"),
    ("arrows, PgUp/PgDn", "-", "jog the hand 5 mm: left/right y, up/down x, PgUp/PgDn z"),
    ("?", "-", "this help"),
    ("q", "-", "quit (the session continues from the library next time)"),
)


class MainScreen(Screen[None]):
    """State, next step, task check, live plot and event log; the teaching keys."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("d", "finish_demonstration", "Finish demo"),
        Binding("d", "start_demonstration", "Demonstrate"),
        Binding("e", "evaluate", "Evaluate"),
        Binding("a", "accept", "Accept"),
        Binding("r", "reject", "Reject"),
        Binding("space", "mark", "Mark", key_display="space"),
        Binding("f", "finish_correction", "Finish corr."),
        Binding("u", "undo", "Undo"),
        Binding("escape", "stop", "Stop", key_display="esc"),
        Binding("escape", "abort", "Abort", key_display="esc"),
        Binding("l", "library", "Library"),
        Binding("j", "next_joint", "Joint", show=False),
        Binding("t", "toggle_view", "Tool/joint view", show=False),
        # left/right move along the side view's horizontal axis (world y), up/down along x
        Binding("left", "jog(0,-1,0)", "jog -y", show=False),
        Binding("right", "jog(0,1,0)", "jog +y", show=False),
        Binding("up", "jog(1,0,0)", "jog +x", show=False),
        Binding("down", "jog(-1,0,0)", "jog -x", show=False),
        Binding("pageup", "jog(0,0,1)", "jog +z", show=False),
        Binding("pagedown", "jog(0,0,-1)", "jog -z", show=False),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.joint: int | None = None
        #: the terminal is too narrow for every key: the footer shows only the valid ones
        self.narrow = False
        self._ready = False
        self._project: Any = None
        #: "tool" (the peg tip's path, side view) when the robot has a kinematic model, or
        #: "joint" (one joint over time)
        self.plot_mode = "joint"
        self._early_log: list[Notice] = []

    @property
    def teach_app(self) -> TeachApp:
        return self.app  # type: ignore[return-value]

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
                log = RichLog(id="log", markup=False, wrap=True, max_lines=500)
                log.can_focus = False  # arrows and PgUp/PgDn jog the hand, never scroll
                yield log
        yield Footer()

    def on_mount(self) -> None:
        from dmp_teach.ui.tool import tool_projection

        self._project = tool_projection(self.teach_app.robot)
        if self._project is not None:
            self.plot_mode = "tool"
        self.query_one("#log", RichLog).border_title = "events"
        plot = self.query_one("#plot", TrajectoryPlot)
        plot.border_title = "trajectories"
        plot.border_subtitle = (
            "t: tool path / joints · j: next joint" if self._project else "j: next joint"
        )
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
        narrow = event.size.width < NARROW_WIDTH
        if narrow != self.narrow:
            self.narrow = narrow
            self.set_class(narrow, "narrow")
            self.refresh_bindings()

    # -- drawing ---------------------------------------------------------------------------
    def show_view(self, view: SessionView) -> None:
        if not self._ready:
            return
        banner = self.query_one("#banner", Static)
        banner.update(view.title + ("  …" if view.busy else ""))
        banner.set_classes(f"state-{view.style_class}")
        self.query_one("#next", Static).update(self._next_step(view))
        self.query_one("#dmp", Static).update(view.dmp or "none yet — press d to demonstrate")
        self.query_one("#task", Static).update(_task_text(view))
        self.query_one("#arm", Static).update(self._arm_text(view))
        self.refresh_plot()

    def _next_step(self, view: SessionView) -> str:
        """The session's next step, phrased for the virtual operator when it leads the arm."""
        app = self.teach_app
        if view.state == "evaluating":
            return f"{view.next_step} Press esc to stop the robot."
        if app.operator is None or not view.lead_through:
            return view.next_step
        if app.operator_done == "demonstration" and view.state == "demonstrating":
            return "The virtual operator has finished the demonstration: press d to finish it."
        if app.operator_done == "correction" and view.state == "correcting":
            return (
                "The virtual operator has demonstrated the right ending: press f to finish the "
                "correction (the DMP is then modified automatically)."
            )
        if view.state == "demonstrating":
            return "The virtual operator leads the arm through the motion; watch the plot."
        if app.operator_phase == "waiting for the mark":
            return (
                "The virtual operator is waiting where the motion was still good: press space "
                "now to mark the separation; then it demonstrates the right ending."
            )
        if app.operator_phase == "leading back":
            return (
                "The virtual operator leads the arm back along the faulty path; it stops where "
                "the motion was still good and waits. Press space when it says it is waiting."
            )
        if app.operator_phase == "demonstrating the ending" and view.mark_sample is not None:
            return (
                f"Separation marked at sample {view.mark_sample}. The virtual operator "
                "demonstrates the right ending; press f when it says it is done (space again "
                "moves the mark)."
            )
        if view.mark_sample is None and app.live.mark_sample is None:
            return (
                "The virtual operator leads the arm back along the faulty path and stops where "
                "the motion was still good. Press space there to mark the separation (it waits "
                "for you)."
            )
        return view.next_step

    def _arm_text(self, view: SessionView) -> str:
        app = self.teach_app
        if view.lead_through:
            rec = app.live.trajectory
            n = rec.n_samples if rec is not None else 0
            line = f"lead-through, compliant arm\nrecording: {n} samples"
            if app.live.mark_sample is not None:
                line += f"\nmark at sample {app.live.mark_sample}"
            if app.operator is None and getattr(app.robot, "viewer_leads", False):
                line += "\nyou lead in the MuJoCo viewer: double-click a link, Ctrl+right-drag"
            elif app.operator is None:
                line += "\nyou lead: ←/→ y, ↑/↓ x, PgUp/PgDn z"
            elif app.operator_task is not None and view.state == "correcting":
                if app.operator_phase == "waiting for the mark":
                    line += "\nvirtual operator: WAITING — press space to mark"
                elif app.operator_phase == "leading back" or (
                    app.operator_phase is None and app.live.mark_sample is None
                ):
                    line += (
                        "\nvirtual operator: back along the faulty path; it waits there "
                        "for your space"
                    )
                else:
                    line += "\nvirtual operator: demonstrating the right ending"
            elif app.operator_task is not None:
                line += "\nvirtual operator: leading the arm"
            elif app.operator_done is not None:
                key = "d" if app.operator_done == "demonstration" else "f"
                line += f"\nvirtual operator: done, press {key}"
            return line
        if view.state == "evaluating":
            line = "executing the DMP (250 Hz)"
            live, ref = app.live.trajectory, view.curves.reference
            if live is not None and ref is not None and live.n_samples > 1:
                line += f"\n{live.duration:.1f} s of {ref.duration:.1f} s · esc stops"
            return line
        return "holding position"

    def refresh_plot(self) -> None:
        app = self.teach_app
        view = app.view
        if view is None or not self._ready:
            return
        live = app.live.trajectory
        joint = self.joint if self.joint is not None else auto_joint(view.curves, live)
        tool = self.plot_mode == "tool" and self._project is not None
        project = self._project if tool else None
        series, markers, title = plot_content(view, live, app.live.mark_sample, joint, project)

        empty = (
            "press d and lead the arm: the recording appears here"
            if view.state in ("idle", "ready")
            else "waiting for motion"
        )
        self.query_one("#plot", TrajectoryPlot).set_data(
            series,
            markers,
            title=title,
            empty_message=empty,
            x_unit="mm" if tool else "s",
            y_decimals=0 if tool else 2,
            min_span=(40.0, 40.0) if tool else (1e-9, 1e-3),
        )
        if view.lead_through or view.state == "evaluating":
            self.query_one("#arm", Static).update(self._arm_text(view))

    def log_line(self, line: Notice) -> None:
        if not self._ready:
            self._early_log.append(line)
            return
        style = {"error": "bold red", "warning": "yellow"}.get(line.severity, "")
        self.query_one("#log", RichLog).write(Text(line.text, style=style))

    # -- keys ------------------------------------------------------------------------------
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        view = self.teach_app.view
        # keys not valid now are greyed out; in a narrow terminal they are hidden instead
        off = False if self.narrow else None
        if action == "mark":
            # the mark is stamped in the key handler, so it may queue behind a busy worker
            return True if view is not None and "mark_separation" in view.valid else off
        if action in TRIGGER_ACTIONS:
            ok = view is not None and view.may(TRIGGER_ACTIONS[action])
            if action == "finish_demonstration":
                return ok  # hidden unless valid: "d" then means "start"
            return True if ok else off
        if action == "stop":
            return view is not None and view.state == "evaluating"
        if action == "jog":
            return bool(view is not None and view.lead_through and not view.busy)
        return True

    def _fire(self, trigger: str, **kwargs: Any) -> None:
        self.teach_app.fire(trigger, **kwargs)

    def action_start_demonstration(self) -> None:
        self._fire("start_demonstration")

    def action_finish_demonstration(self) -> None:
        self._fire("finish_demonstration")

    def action_evaluate(self) -> None:
        self._fire("evaluate")

    def action_accept(self) -> None:
        self._fire("accept")

    def action_reject(self) -> None:
        self._fire("reject")

    def action_mark(self) -> None:
        self.teach_app.mark()

    def action_finish_correction(self) -> None:
        self._fire("finish_correction")

    def action_undo(self) -> None:
        self._fire("undo")

    def action_stop(self) -> None:
        self.teach_app.stop_motion()

    def action_abort(self) -> None:
        self._fire("abort")

    def action_library(self) -> None:
        self.app.push_screen(LibraryScreen())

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
            self.app.notify("this robot has no kinematic model: only the joint view")
            return
        self.plot_mode = "joint" if self.plot_mode == "tool" else "tool"
        self.refresh_plot()

    def action_jog(self, dx: float, dy: float, dz: float) -> None:
        self.teach_app.jog(dx * JOG_STEP_M, dy * JOG_STEP_M, dz * JOG_STEP_M)


def _task_text(view: SessionView) -> Text:
    task = view.task
    if task is None:
        return Text("no evaluation yet", style="dim")
    if task.success:
        head = Text("✔ task achieved", style="bold green")
    else:
        head = Text("✘ task failed", style="bold red")
    flags = []
    if task.collision:
        flags.append("collision")
    if task.stuck:
        flags.append("stuck")
    if flags:
        head.append("  (" + ", ".join(flags) + ")", style="red")
    if task.summary:
        head.append("\n" + task.summary)
    if view.state not in ("awaiting_verdict", "successful"):
        head.append("\n(the last evaluation, before the current step)", style="dim")
    if view.state == "awaiting_verdict" and view.proposed_success is not None:
        proposal = "accept (a)" if view.proposed_success else "reject (r)"
        head.append(f"\nproposal: {proposal}", style="bold")
    return head


class HelpScreen(ModalScreen[None]):
    """The key map and the teaching loop in a few lines."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "dismiss_help", "Close", key_display="esc"),
        Binding("question_mark", "dismiss_help", "Close", key_display="?", show=False),
        Binding("q", "dismiss_help", "Close", show=False),
    ]

    def compose(self) -> ComposeResult:
        table = Text()
        for key, _trigger, what in KEY_MAP:
            table.append(f"{key:>18}  ", style="bold yellow")
            table.append(f"{what}\n")
        loop = (
            "The teaching loop (Karlsson et al., ICRA 2017):\n"
            "  1. d  lead the arm through the task, d again: a DMP is fitted automatically.\n"
            "  2. e  the robot executes the DMP; the task check proposes a verdict.\n"
            "  3. a  accept if it did the task - or r  reject: the corrective demonstration\n"
            "     starts. Lead the arm BACK along the faulty path; press space where the\n"
            "     motion was still good; then lead the right ending; f finishes.\n"
            "     The DMP is modified automatically (keep y_d up to the cut M, smooth the\n"
            "     junction, append y_cr, refit).\n"
            "  4. e  evaluate the modified DMP, and so on. u goes back to the parent DMP.\n\n"
            "In the simulation the virtual operator leads the arm; during a correction it\n"
            "waits at the end of its backward motion until you press space (the log and the\n"
            "arm panel say 'the operator is waiting: press space to mark')."
        )
        with Vertical(id="help-box"):
            yield Label("dmp-teach — help", id="help-title")
            with VerticalScroll():
                yield Static(table, id="help-keys")
                yield Static(loop, id="help-loop")
            yield Label("esc closes", id="help-hint")
        yield Footer()

    def action_dismiss_help(self) -> None:
        self.dismiss(None)


class EditParamsScreen(ModalScreen[tuple[float, list[float]] | None]):
    """Edit a DMP's tau and goal; the result (a new version) is made by the caller."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def __init__(
        self, dmp_label: str, tau: float, goal: list[float], dmp: object | None = None
    ) -> None:
        super().__init__()
        self._label = dmp_label
        self._tau = tau
        self._goal = goal
        self._dmp = dmp  # for the preview of the new rollout (range warning)

    def compose(self) -> ComposeResult:
        with Vertical(id="edit-box"):
            yield Label(f"New version of {self._label}", id="edit-title")
            yield Label("tau (s, > 0)")
            yield Input(f"{self._tau:.4g}", id="tau")
            yield Label("goal (rad, comma-separated, one per joint)")
            yield Input(", ".join(f"{g:.4f}" for g in self._goal), id="goal")
            yield Label("", id="edit-error")
            yield Label("", id="edit-preview")
            with Horizontal(id="edit-buttons"):
                yield Button("Save new version", variant="primary", id="save")
                yield Button("Cancel", id="cancel")

    def on_mount(self) -> None:
        self._preview()

    def on_input_changed(self, _: Input.Changed) -> None:
        self._preview()

    def _preview(self) -> None:
        """Show the edited DMP's new rollout and warn when it leaves the demonstrated range."""
        from dmp_teach.ui import library_view

        if self._dmp is None:
            return
        try:
            tau = float(self.query_one("#tau", Input).value)
            goal = [float(v) for v in self.query_one("#goal", Input).value.split(",") if v.strip()]
        except ValueError:
            return
        if len(goal) != len(self._goal) or not tau > 0:
            return
        text, warn = library_view.preview_edit(self._dmp, tau, goal)
        preview = self.query_one("#edit-preview", Label)
        preview.update(text)
        preview.set_class(warn, "warning")

    def on_input_submitted(self, _: Input.Submitted) -> None:
        self._save()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "save":
            self._save()
        else:
            self.dismiss(None)

    def action_cancel(self) -> None:
        self.dismiss(None)

    def _save(self) -> None:
        error = self.query_one("#edit-error", Label)
        try:
            tau = float(self.query_one("#tau", Input).value)
            goal = [float(v) for v in self.query_one("#goal", Input).value.split(",") if v.strip()]
        except ValueError:
            error.update("tau and goal must be numbers (goal: comma-separated)")
            return
        if not tau > 0:
            error.update("tau must be positive")
            return
        if len(goal) != len(self._goal):
            error.update(f"goal needs {len(self._goal)} values, one per joint (got {len(goal)})")
            return
        self.dismiss((tau, goal))


class LibraryScreen(Screen[None]):
    """The DMP library: lineage, parameters; edit goal/tau (new version); select to evaluate."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "back", "Back", key_display="esc"),
        Binding("enter", "select", "Select", priority=True),
        Binding("g", "edit", "Edit goal/tau"),
        Binding("l", "back", "Back", show=False),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[Any] = []
        self._wanted: int | None = None
        #: the DMP whose parameters the side panel shows
        self.shown_id: int | None = None

    @property
    def teach_app(self) -> TeachApp:
        return self.app  # type: ignore[return-value]

    def compose(self) -> ComposeResult:
        yield Header(show_clock=False, icon="")
        with Horizontal(id="lib-body"):
            yield DataTable(id="dmps", cursor_type="row", zebra_stripes=True)
            yield Static("", id="params")
        yield Footer()

    def on_mount(self) -> None:
        table = self.query_one("#dmps", DataTable)
        table.border_title = "DMPs (lineage)"
        self.query_one("#params").border_title = "parameters"
        table.add_columns("id", "lineage", "origin", "tau [s]", "created")
        table.focus()
        self.reload()

    def reload(self, select_id: int | None = None) -> None:
        from dmp_teach.ui import library_view

        self.teach_app.library_call(
            library_view.list_rows, lambda rows: self._show_rows(rows, select_id)
        )

    def _show_rows(self, rows: list[Any], select_id: int | None) -> None:
        self.rows = rows
        table = self.query_one("#dmps", DataTable)
        table.clear()
        current = self.teach_app.view.dmp_id if self.teach_app.view is not None else None
        for row in rows:
            mark = "▶ " if row.id == current else "  "
            table.add_row(
                str(row.id),
                mark + row.lineage,
                row.origin,
                f"{row.tau:.2f}",
                row.created,
                key=str(row.id),
            )
        if not rows:
            self.query_one("#params", Static).update(
                "The library is empty.\nGo back (esc) and press d to demonstrate a motion."
            )
            return
        target = select_id if select_id is not None else current
        index = next((i for i, r in enumerate(rows) if r.id == target), 0)
        table.move_cursor(row=index)
        self._show_params(rows[index].id)

    def _selected_id(self) -> int | None:
        table = self.query_one("#dmps", DataTable)
        if not self.rows or table.cursor_row < 0 or table.cursor_row >= len(self.rows):
            return None
        return int(self.rows[table.cursor_row].id)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if event.row_key is not None and event.row_key.value is not None:
            self._show_params(int(event.row_key.value))

    def _show_params(self, dmp_id: int) -> None:
        from dmp_teach.ui import library_view

        self._wanted = dmp_id

        def show(text: Text) -> None:
            if self._wanted == dmp_id:  # the latest highlighted row wins
                self.query_one("#params", Static).update(text)
                self.shown_id = dmp_id

        self.teach_app.library_call(lambda library: library_view.describe(library, dmp_id), show)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "select":
            view = self.teach_app.view
            return True if view is not None and view.may("select_dmp") and self.rows else None
        if action == "edit":
            return True if self.rows else None
        return True

    def action_back(self) -> None:
        self.dismiss(None)

    def action_select(self) -> None:
        dmp_id = self._selected_id()
        if dmp_id is None:
            return
        self.teach_app.fire("select_dmp", dmp_id=dmp_id)
        self.dismiss(None)

    def action_edit(self) -> None:
        from dmp_teach.ui import library_view

        dmp_id = self._selected_id()
        if dmp_id is None:
            return

        def open_editor(info: tuple[str, float, list[float], object]) -> None:
            label, tau, goal, dmp = info
            self.app.push_screen(EditParamsScreen(label, tau, goal, dmp), saved)

        def saved(result: tuple[float, list[float]] | None) -> None:
            if result is None:
                return
            tau, goal = result
            self.teach_app.library_call(
                lambda library: library_view.new_version(library, dmp_id, tau, goal),
                self._edited,
                "edit goal/tau",
            )

        self.teach_app.library_call(
            lambda library: (
                *library_view.edit_info(library, dmp_id),
                library_view.edit_dmp(library, dmp_id),
            ),
            open_editor,
        )

    def _edited(self, new_id: int) -> None:
        self.teach_app.say(f"saved DMP {new_id}: a new version with the edited goal/tau")
        self.reload(select_id=new_id)
