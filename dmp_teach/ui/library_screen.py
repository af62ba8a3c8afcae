"""The library screen (lineage, parameters, select a DMP) and the goal/tau editor."""

from __future__ import annotations

from typing import Any, ClassVar, cast

from rich.text import Text
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen, Screen
from textual.widgets import Button, DataTable, Header, Input, Label, Static

from dmp_teach.ui import keys, library_view
from dmp_teach.ui.footer import KeyBar
from dmp_teach.ui.host import TeachHost

#: below this width the parameters panel goes under the table
NARROW_WIDTH = 110
#: below this height the editor drops its padding (it must fit 24 rows)
SHORT_HEIGHT = 32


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

    def on_resize(self, event: events.Resize) -> None:
        self.set_class(event.size.height < SHORT_HEIGHT, "short")

    def on_input_changed(self, _: Input.Changed) -> None:
        self._preview()

    def _parse(self) -> tuple[float, list[float]] | str:
        """The typed tau and goal, or what is wrong with them (in words)."""
        try:
            tau = float(self.query_one("#tau", Input).value)
            goal = [float(v) for v in self.query_one("#goal", Input).value.split(",") if v.strip()]
        except ValueError:
            return "tau and goal must be numbers (goal: comma-separated)"
        if not tau > 0:
            return "tau must be positive"
        if len(goal) != len(self._goal):
            return f"goal needs {len(self._goal)} values, one per joint (got {len(goal)})"
        return tau, goal

    def _preview(self) -> None:
        """On every input: the edited DMP's new rollout, with a warning when it leaves the
        demonstrated range; or what is wrong with the input, and no preview (an old one would
        describe values that are no longer typed)."""
        preview = self.query_one("#edit-preview", Label)
        error = self.query_one("#edit-error", Label)
        parsed = self._parse()
        if isinstance(parsed, str):
            error.update(parsed)
            preview.update("")
            preview.set_class(False, "warning")
            return
        error.update("")
        if self._dmp is None:
            return
        text, warn = library_view.preview_edit(self._dmp, *parsed)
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
        parsed = self._parse()
        if isinstance(parsed, str):
            self._preview()  # says what is wrong, and no stale preview under it
            return
        self.dismiss(parsed)


class LibraryScreen(Screen[None]):
    """The DMP library: lineage, parameters; edit goal/tau (new version); select to evaluate."""

    BINDINGS: ClassVar[list[BindingType]] = list(keys.bindings(keys.LIBRARY_KEYS))

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[Any] = []
        self._wanted: int | None = None
        #: the DMP whose parameters the side panel shows
        self.shown_id: int | None = None
        #: the side panel shows the expert parameters (formulation, gains, fit, scaling)
        self.expert = False

    @property
    def teach_app(self) -> TeachHost:
        return cast(TeachHost, self.app)

    def compose(self) -> ComposeResult:
        yield Header(show_clock=False, icon="")
        with Horizontal(id="lib-body"):
            yield DataTable(id="dmps", cursor_type="row", zebra_stripes=True)
            with VerticalScroll(id="params-box"):
                yield Static("", id="params")
        yield KeyBar()

    def on_mount(self) -> None:
        table = self.query_one("#dmps", DataTable)
        table.border_title = "DMPs (lineage)"
        self.query_one("#params-box").border_title = "DMP"
        table.add_columns("id", "lineage", "origin", "tau [s]", "created")
        table.focus()
        self.reload()

    def on_resize(self, event: events.Resize) -> None:
        self.set_class(event.size.width < NARROW_WIDTH, "narrow")
        if self.shown_id is not None:  # a smaller terminal may make the parameters scroll
            self.call_after_refresh(self._scroll_hint)

    def reload(self, select_id: int | None = None) -> None:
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
        self._wanted = dmp_id

        def show(text: Text) -> None:
            if self._wanted == dmp_id and self.is_attached:  # the latest row wins
                self.query_one("#params", Static).update(text)
                self.shown_id = dmp_id
                self.call_after_refresh(self._scroll_hint)

        expert = self.expert
        self.teach_app.library_call(
            lambda library: library_view.describe(library, dmp_id, expert=expert), show
        )

    def _scroll_hint(self) -> None:
        """Say under the parameters panel that it scrolls, when it is longer than its box."""
        boxes = self.query("#params-box").results(VerticalScroll)
        box = next(boxes, None)
        if box is None:  # the screen was closed before its refresh (a quick pick)
            return
        more = box.max_scroll_y > 0
        box.border_subtitle = f"{keys.key_display('params_up')}: more" if more else ""
        self.refresh_bindings()  # the scroll keys are shown when there is more

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "select":
            view = self.teach_app.view
            return bool(view is not None and view.may("select_dmp") and self.rows)
        if action == "edit":
            return bool(self.rows)
        if action == "toggle_expert":  # v opens the expert view, or goes back from it
            return bool(self.rows) and bool(parameters and parameters[0]) != self.expert
        if action == "scroll_params":
            box = next(self.query("#params-box").results(VerticalScroll), None)
            return box is not None and box.max_scroll_y > 0
        return True

    def action_toggle_expert(self, on: bool) -> None:
        """v: the expert parameters in the side panel, or back to the operator's view."""
        self.expert = bool(on)
        self.refresh_bindings()
        box = self.query_one("#params-box", VerticalScroll)
        box.border_title = "DMP · expert view" if self.expert else "DMP"
        dmp_id = self.shown_id if self.shown_id is not None else self._selected_id()
        if dmp_id is not None:
            self._show_params(dmp_id)

    def action_back(self) -> None:
        self.dismiss(None)

    def action_scroll_params(self, pages: int) -> None:
        """PgUp/PgDn: scroll the parameters panel (the table keeps the arrow keys)."""
        box = self.query_one("#params-box", VerticalScroll)
        box.scroll_relative(y=pages * max(1, box.scrollable_content_region.height - 1))

    def action_select(self) -> None:
        dmp_id = self._selected_id()
        if dmp_id is None:
            return
        self.teach_app.fire("select_dmp", dmp_id=dmp_id)
        self.dismiss(None)

    def action_edit(self) -> None:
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
