"""`dmp-teach` with no subcommand: the operator TUI.

Options (on the root command): ``--robot NAME`` (default ``sim``) with its driver's options
(``--scenario A|B`` for the simulation, ...; :mod:`dmp_teach.robots`), ``--db PATH``,
``--new-session`` (start a new session instead of resuming the library's latest),
``--viewer``, ``--seed S`` (the virtual operator's), ``--speed F`` (the robot's speed factor;
the simulation's clock against the wall clock, default 1.0), ``--lead operator|keyboard|viewer``
(who moves the arm in lead-through), ``--back-off hand|robot`` (with the virtual operator: who
leads back in a correction; ``robot``: you hold ``b``, issue 27). The robot, its virtual
operator and the session are opened by :func:`dmp_teach.workflow.station.open_station`, the
same path ``dmp-teach demo`` takes. When stdin or stdout is not a terminal the TUI cannot run;
a clear message says so and the headless demo runs instead (``dmp-teach demo``, its records in
its own library). When only stderr is not the terminal (``2>file``) the TUI would draw into the
file: a warning on stdout says so (:func:`stderr_warning`) and how to quit.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import textwrap
from collections.abc import Callable
from typing import Any

from dmp_teach.cli.common import (
    DB_HELP,
    SESSION_FORMULATION_HELP,
    add_robot_options,
    formulation_type,
    robot_from_args,
)
from dmp_teach.errors import DmpTeachError, InvalidRecord
from dmp_teach.robots import DEFAULT_ROBOT

LEADS = ("operator", "keyboard", "viewer")


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add the TUI's options to the root parser; with no subcommand ``func`` runs the TUI."""
    add_robot_options(root, dest_prefix="tui_")
    group = root.add_argument_group("operator TUI (no subcommand)")
    group.add_argument(
        "--db",
        dest="tui_db",
        metavar="PATH|URL",
        default=None,
        help=DB_HELP,
    )
    group.add_argument(
        "--new-session",
        dest="tui_new_session",
        action="store_true",
        help="start a new teaching session (default: continue the library's latest)",
    )
    group.add_argument(
        "--seed",
        dest="tui_seed",
        type=int,
        default=0,
        metavar="S",
        help="simulation and virtual operator seed (default 0)",
    )
    group.add_argument(
        "--viewer",
        dest="tui_viewer",
        action="store_true",
        help="open the MuJoCo viewer (needs a display); drag the arm there in lead-through",
    )
    group.add_argument(
        "--lead",
        dest="tui_lead",
        choices=LEADS,
        default=None,
        help=(
            "who moves the arm in lead-through: the scripted virtual operator (default), "
            "you with the keyboard (arrows, PgUp/PgDn), or you in the viewer (default "
            "with --viewer)"
        ),
    )
    group.add_argument(
        "--formulation",
        dest="tui_formulation",
        type=formulation_type,
        default=None,
        metavar="NAME",
        help=SESSION_FORMULATION_HELP,
    )
    group.add_argument(
        "--back-off",
        dest="tui_back_off",
        choices=("hand", "robot"),
        default="hand",
        help=(
            "with the virtual operator: who leads the arm back in a correction, its hand "
            "(default, the paper's) or the robot while you hold b (its hand waits off the arm, "
            "then leads the right ending from where the robot stopped)"
        ),
    )
    flags = dict(root.get_default("param_flags") or {})
    flags.update({"viewer": "--viewer", "lead": "--lead", "seed": "--seed"})
    root.set_defaults(func=run, param_flags=flags)


def _is_terminal() -> bool:
    return sys.stdin.isatty() and sys.stdout.isatty()


def stderr_warning() -> str | None:
    """What to tell a person whose stderr is not the terminal (``2>file``): the TUI draws on
    stderr (Textual), so the terminal would stay blank with no hint; ``None`` when it is.
    Wrapped to the terminal's width (at most 80 columns), never mid-word."""
    try:
        if sys.stderr is not None and sys.stderr.isatty():
            return None
    except (AttributeError, ValueError):  # a closed or odd stream
        pass
    where = getattr(sys.stderr, "name", None)
    with contextlib.suppress(OSError):  # the file it goes to (Linux), rather than "<stderr>"
        where = os.readlink("/proc/self/fd/2")
    named = isinstance(where, str) and not where.startswith("<")
    into = f" (it goes to {where})" if named else ""
    text = (
        f"dmp-teach: stderr is not this terminal{into}, and the TUI draws on stderr: this "
        "screen stays blank. Press q to quit, then start it without redirecting stderr "
        "(2>...); or run the headless demo: dmp-teach demo"
    )
    width = min(shutil.get_terminal_size((80, 24)).columns, 80)
    return textwrap.fill(text, width=width - 1, break_long_words=False, break_on_hyphens=False)


def run(args: argparse.Namespace) -> int:
    """Open the TUI (or, without a terminal, run the headless demo)."""
    robot, options = robot_from_args(args, dest_prefix="tui_")
    seed = int(getattr(args, "tui_seed", 0))
    speed_given = options.get("speed")
    if speed_given is not None and not speed_given > 0:  # refused with or without a terminal
        raise DmpTeachError(
            f"the speed must be a positive factor, got {speed_given}", param="speed"
        )
    if not _is_terminal():
        return _headless_demo(args, robot, options, seed)
    warning = stderr_warning()
    if warning is not None:  # on stdout, the terminal: stderr goes elsewhere
        print(warning, flush=True)
    speed = options.pop("speed", None)  # None: the robot's own default (sim: real time)
    viewer = bool(getattr(args, "tui_viewer", False))
    if viewer and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise DmpTeachError(
            "the viewer needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
            "start without it, or with X forwarding",
            param="viewer",
        )
    lead = getattr(args, "tui_lead", None) or ("viewer" if viewer else "operator")
    if lead == "viewer" and not viewer:
        raise DmpTeachError("--lead viewer needs --viewer (the MuJoCo viewer window)")
    app, close = build_app(
        robot=robot,
        robot_options=options,
        db=getattr(args, "tui_db", None),
        seed=seed,
        speed=speed,
        viewer=viewer,
        lead=lead,
        new_session=bool(getattr(args, "tui_new_session", False)),
        formulation=getattr(args, "tui_formulation", None),
        back_off=str(getattr(args, "tui_back_off", None) or "hand"),
    )
    try:
        result = app.run()
    finally:
        app.shutdown()
        app.bridge.wait_stopped(10.0)
        close()
    return int(result or 0)


def _headless_demo(args: argparse.Namespace, robot: str, options: dict[str, Any], seed: int) -> int:
    """No terminal: say so, and run ``dmp-teach demo`` with the same robot and seed (a robot
    without a virtual operator, a real arm, has no demo: refused in one line)."""
    from dmp_teach.cli import main
    from dmp_teach.cli.demo import require_demo_robot

    require_demo_robot(
        robot,
        before="the operator TUI needs a terminal (stdin and stdout must be a tty) and runs the "
        "headless demo without one; ",
    )

    argv = ["demo"] + ([] if robot == DEFAULT_ROBOT else ["--robot", robot])
    for param, value in options.items():
        if param != "speed":
            argv += ["--" + param.replace("_", "-"), str(value)]
    argv += ["--seed", str(seed)]
    formulation = getattr(args, "tui_formulation", None)
    if formulation is not None:
        argv += ["--formulation", formulation]
    db = getattr(args, "tui_db", None)
    if db is not None:
        argv += ["--db", str(db)]
    print(
        "dmp-teach: the operator TUI needs a terminal (stdin and stdout must be a tty); "
        f"running the headless demo instead: dmp-teach {' '.join(argv)}",
        file=sys.stderr,
    )
    return main(argv)


def build_app(
    *,
    robot: str = "sim",
    robot_options: dict[str, Any] | None = None,
    db: str | os.PathLike[str] | None = None,
    seed: int = 0,
    speed: float | None = None,
    viewer: bool = False,
    lead: str = "operator",
    new_session: bool = False,
    formulation: str | None = None,
    back_off: str = "hand",
) -> tuple[Any, Callable[[], None]]:
    """The TUI: robot (factory), virtual operator, library, resumed (or new) session.

    Opened by :func:`~dmp_teach.workflow.station.open_station`, the headless runs' path.
    Returns the app and a function that closes what it opened (call it after the app ran).
    """
    from dmp_teach.robot import SupportsJog, SupportsViewer
    from dmp_teach.storage import open_library
    from dmp_teach.ui import make_app
    from dmp_teach.workflow.station import open_station

    # hints for the driver; what the command line gave wins (the Franka's --realtime MODE)
    options = {"seed": seed, "speed": speed, "realtime": True, **(robot_options or {})}
    library = open_library(db)
    try:
        station = open_station(
            library,
            robot=robot,
            robot_options=options,
            operator_seed=seed if lead == "operator" else None,
            resume=not new_session,
            formulation=formulation,
        )
    except InvalidRecord as exc:
        library.close()
        if new_session:
            raise
        raise InvalidRecord(
            f"{exc}; start with --new-session to begin a new teaching session (the saved one "
            "stays in the library)",
            param=exc.param,
        ) from exc
    except BaseException:
        library.close()
        raise
    session = station.session
    closers: list[Any] = []
    if viewer:
        try:
            if not isinstance(station.robot, SupportsViewer):
                raise DmpTeachError(f"the {robot} robot has no viewer", param="viewer")
            closers.append(station.robot.open_viewer(lead=lead == "viewer"))
        except BaseException:
            station.close()
            library.close()
            raise
    greeting = session.resume_note or f"new session {session.session_id}"
    if lead == "operator" and station.operator is None:
        # a robot without a virtual operator: the person leads (the keys only where it jogs)
        lead = "keyboard" if isinstance(station.robot, SupportsJog) else "hand"
    who = {
        "operator": "the virtual operator leads the arm",
        "keyboard": "you lead the arm with the arrow keys and PgUp/PgDn",
        "viewer": "you lead the arm by dragging it in the MuJoCo viewer",
        "hand": "you lead the arm by hand",
    }[lead]
    short_who = {
        "operator": "virtual operator",
        "keyboard": "you lead: keys",
        "viewer": "you lead: viewer",
        "hand": "you lead by hand",
    }[lead]

    def close() -> None:
        for closer in closers:
            closer.close()
        station.close()
        library.close()

    app = make_app(
        session,
        robot=station.robot,
        operator=station.operator,
        library=library,
        # the app's title adds the session and the library (and follows a new session)
        subtitle=f"{_cell_title(robot, options)} · {who}",
        subtitle_narrow=f"{_cell_title(robot, options, short=True)} · {short_who}",
        greeting=greeting,
        operator_back_off=back_off,
    )
    return app, close


def _cell_title(robot: str, options: dict[str, Any], short: bool = False) -> str:
    """``scenario A (inadequate precision)`` for the simulation (from the scenario registry;
    ``short``: ``scenario A``); the robot's name otherwise."""
    scenario = options.get("scenario")
    if robot == "sim":
        from dmp_teach.robots.sim import scenario as get_scenario

        found = get_scenario(str(scenario or "A"))
        return f"scenario {found.name}" + ("" if short else f" ({found.title})")
    return f"robot {robot}" + (f", scenario {scenario}" if scenario else "")
