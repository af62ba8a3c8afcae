"""The TUI's keys: one table per screen, from which the footer bindings (with ids), the help
screen and every hint the operator reads ("press e to evaluate") are made.

The workflow never names a key. It speaks *triggers* (``evaluate``, ``mark_separation``, ...):
its next-step advice and refusals are :class:`dmp_teach.workflow.advice.Advice` texts with
``{trigger}`` placeholders, and :func:`word` fills each from this table. A key that fires a
trigger carries the trigger's name; :func:`press` phrases it. Change a key here and the footer,
the help screen and every sentence on screen follow.
"""

from __future__ import annotations

from dataclasses import dataclass

from textual.binding import Binding

from dmp_teach.workflow.advice import Advice


@dataclass(frozen=True)
class Key:
    """One key of a screen.

    Attributes
    ----------
    id : str
        The binding id (for keymaps) and what hints and tests call the key.
    key : str
        Textual's key name (``"d"``, ``"space"``, ``"escape"``, ``"question_mark"``).
    label : str
        The footer's word for it.
    help : str
        The help screen's line.
    action : str
        The Textual action it runs (``"fire('evaluate')"``, ``"library"``).
    trigger : str or None
        The workflow trigger it fires, or names in hints (``l`` opens the library, where a DMP
        is picked: it words ``select_dmp``).
    does : str
        How a hint ends after the key: ``"to evaluate"`` -> "press e to evaluate".
    footer : bool
        Shown in the footer (else only on the help screen).
    shows : str
        How a person sees the key ("esc", "space", "?"); default: the key name.
    """

    id: str
    key: str
    label: str
    help: str
    action: str
    trigger: str | None = None
    does: str = ""
    footer: bool = True
    shows: str = ""
    priority: bool = False

    @property
    def display(self) -> str:
        """The key as printed on screen."""
        return self.shows or self.key

    def binding(self) -> Binding:
        """The Textual binding of this key."""
        return Binding(
            self.key,
            self.action,
            self.label,
            show=self.footer,
            key_display=self.shows or None,
            priority=self.priority,
            id=self.id,
        )


def _fire(
    trigger: str, key: str, label: str, does: str, help: str, shows: str = "", footer: bool = True
) -> Key:
    """A key that fires workflow trigger ``trigger`` (its id is the trigger's name)."""
    return Key(
        trigger, key, label, help, f"fire('{trigger}')", trigger, does, footer=footer, shows=shows
    )


def _jog(id: str, key: str, axis: str, help: str = "") -> Key:
    """A jog key; the footer shows the six as one entry (:data:`dmp_teach.ui.footer.JOG_ENTRY`)."""
    return Key(id, key, f"jog {axis}", help, f"jog({_AXES[axis]})")


_AXES = {
    "-y": "0,-1,0",
    "+y": "0,1,0",
    "+x": "1,0,0",
    "-x": "-1,0,0",
    "+z": "0,0,1",
    "-z": "0,0,-1",
}

#: The teaching screen, in the order of the teaching loop (the help lists them so: start before
#: finish). Two keys share ``d`` (start / finish) and ``esc`` (stop / abort): at most one of
#: each pair is valid at a time; the valid one runs and is the one the footer shows.
MAIN_KEYS: tuple[Key, ...] = (
    _fire(
        "start_demonstration",
        "d",
        "Demonstrate",
        "to demonstrate",
        "start a demonstration: lead the arm through the whole motion",
    ),
    _fire(
        "finish_demonstration",
        "d",
        "Finish demo",
        "to finish the demonstration",
        "finish the demonstration: a DMP is fitted to it",
    ),
    _fire(
        "evaluate",
        "e",
        "Evaluate",
        "to evaluate",
        "the robot executes the DMP; the task check proposes a verdict",
    ),
    _fire(
        "accept",
        "a",
        "Accept",
        "to accept this run as good",
        "accept this run as good: the DMP does the task (asks first when the task check said "
        "the run failed, or you stopped it)",
    ),
    _fire(
        "reject",
        "r",
        "Reject",
        "to reject",
        "the evaluation was deficient: correct it (lead back, mark, right ending)",
    ),
    Key(
        "mark_separation",
        "space",
        "Mark",
        "mark where the motion was still good, now (again: the last mark wins)",
        "mark",
        "mark_separation",
        "to mark the separation",
    ),
    Key(
        "back_off",
        "b",
        "Back off",
        "hold: the robot backs off slowly along the executed motion; let go where it was "
        "still good: the separation mark is where it stops",
        "back_off(-1)",
        "back_off",
        "to let the robot back off (hold it)",
    ),
    Key(
        "forward",
        "g",
        "Forward",
        "hold: the robot moves forward again along the executed motion (after b)",
        "back_off(1)",
        "back_off",
        "to move forward again (hold it)",
    ),
    Key(
        "release_back_off",
        "space",
        "Stop here",
        "",
        "release",
        "release_back_off",
        "to stop the back-off and mark there",
    ),
    _fire(
        "finish_correction",
        "f",
        "Finish corr.",
        "to finish the correction",
        "finish the correction: the DMP is modified automatically",
    ),
    _fire("undo", "u", "Undo", "to go back to the parent DMP", "go back to the parent DMP"),
    Key(
        "stop",
        "escape",
        "Stop",
        "stop the robot now (it holds its position)",
        "stop",
        does="to stop the robot",
        shows="esc",
    ),
    _fire(
        "abort",
        "escape",
        "Abort",
        "to cancel this step",
        "cancel the current step (back to the last safe state)",
        shows="esc",
    ),
    Key(
        "recover_arm",
        "c",
        "Recover",
        "clear the arm's error or reflex (its error recovery; a real arm)",
        "recover_arm",
        "recover_arm",
        "to recover the arm",
    ),
    Key(
        "library",
        "l",
        "Library",
        "the DMP library: lineage, parameters, edit goal/tau, pick a DMP",
        "library",
        "select_dmp",
        "to pick a DMP",
    ),
    Key(
        "save_figures",
        "p",
        "Save PNG",
        "save the plot and the session's figures as PNG files",
        "save_figures",
        does="to save the figures",
    ),
    _fire(
        "reset",
        "x",
        "Reset",
        "to start over",
        "start over from idle (asks first; the library keeps every DMP)",
    ),
    Key(
        "new_session",
        "n",
        "New session",
        "start a new session (asks first; the library keeps every DMP)",
        "new_session",
        does="to start a new session",
    ),
    Key("next_joint", "j", "Joint", "plot the next joint (joint view)", "next_joint"),
    Key(
        "toggle_view",
        "t",
        "View",
        "switch the plot: tool path (side view) / joint over time",
        "toggle_view",
    ),
    # left/right move along the side view's horizontal axis (world y), up/down along x
    _jog("jog_left", "left", "-y", "jog the hand 5 mm: ←/→ along y, ↑/↓ along x, PgUp/PgDn z"),
    _jog("jog_right", "right", "+y"),
    _jog("jog_up", "up", "+x"),
    _jog("jog_down", "down", "-x"),
    _jog("jog_raise", "pageup", "+z"),
    _jog("jog_lower", "pagedown", "-z"),
)

#: Keys of every screen (the app's own bindings).
APP_KEYS: tuple[Key, ...] = (
    Key("quit", "q", "Quit", "quit (the session goes on from the library next time)", "quit"),
    Key("help", "question_mark", "Help", "this help", "help", shows="?"),
)

#: The confirmation of the slow move to a DMP's start before an evaluation (a real arm).
MOVE_KEYS: tuple[Key, ...] = (
    Key(
        "move", "y", "Move", "move the arm slowly to the DMP's start, then evaluate", "answer(True)"
    ),
    Key("cancel", "escape,n", "Cancel", "nothing moves", "answer(False)", shows="esc/n"),
)

#: The library screen.
LIBRARY_KEYS: tuple[Key, ...] = (
    Key("back", "escape", "Back", "back to teaching", "back", shows="esc/l"),
    Key(
        "select",
        "enter",
        "Select",
        "make the highlighted DMP the current one",
        "select",
        "select_dmp",
        shows="⏎",
        priority=True,
    ),
    Key("edit", "g", "Edit goal/tau", "a new version of the DMP with another goal or tau", "edit"),
    Key(
        "expert",
        "v",
        "Expert view",
        "the expert view: the DMP model's own parameters",
        "toggle_expert(True)",
    ),
    Key(
        "operator_view",
        "v",
        "Operator view",
        "back to the operator's view of the DMP",
        "toggle_expert(False)",
    ),
    Key("back_l", "l", "Back", "back to teaching", "back", footer=False),
    Key(
        "params_up",
        "pageup",
        "Scroll",
        "scroll the parameters panel (when it is longer than the screen)",
        "scroll_params(-1)",
        shows="PgUp/PgDn",
        priority=True,
    ),
    Key(
        "params_down",
        "pagedown",
        "Scroll down",
        "",
        "scroll_params(1)",
        footer=False,
        shows="PgDn",
        priority=True,
    ),
)


def bindings(keys: tuple[Key, ...]) -> list[Binding]:
    """The Textual bindings of a table (what a screen's ``BINDINGS`` is set to)."""
    return [key.binding() for key in keys]


def key_for(trigger: str, keys: tuple[Key, ...] = MAIN_KEYS) -> Key | None:
    """The key that fires (or leads to) ``trigger``, if there is one."""
    return next((k for k in keys if k.trigger == trigger), None)


def press(trigger_or_id: str) -> str:
    """How the operator is told to do it: ``"press e to evaluate"``.

    Accepts a trigger or a key id; a trigger without a key is named in words.
    """
    key = key_for(trigger_or_id) or next(
        (k for k in (*MAIN_KEYS, *APP_KEYS) if k.id == trigger_or_id), None
    )
    if key is None:
        return trigger_or_id.replace("_", " ")
    return f"press {key.display} {key.does}".rstrip()


def word(trigger: str) -> str:
    """The words for ``trigger`` in an advice of the workflow (``Advice.render(word)``)."""
    return press(trigger)


def key_display(trigger_or_id: str) -> str:
    """The key of a trigger or key id as printed on screen ("space"), or the trigger's name."""
    tables = (*MAIN_KEYS, *APP_KEYS, *LIBRARY_KEYS)
    key = key_for(trigger_or_id) or next((k for k in tables if k.id == trigger_or_id), None)
    return key.display if key is not None else trigger_or_id.replace("_", " ")


def words(advice: Advice) -> str:
    """An advice of the workflow in the TUI's words: each ``{trigger}`` filled by :func:`word`,
    the first letter a capital."""
    text = advice.render(word)
    return text[:1].upper() + text[1:]


def help_lines(*tables: tuple[Key, ...]) -> list[tuple[str, str]]:
    """(key, what it does) rows for the help screen, one per distinct help line."""
    rows: list[tuple[str, str]] = []
    for table in tables:
        for key in table:
            if not key.help or any(what == key.help for _, what in rows):
                continue
            shown = "arrows, PgUp/PgDn" if key.id == "jog_left" else key.display
            rows.append((shown, key.help))
    return rows
