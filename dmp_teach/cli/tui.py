"""`dmp-teach` with no subcommand: the operator TUI on the simulated cell.

Options (on the root command): ``--scenario A|B`` (default A), ``--db PATH``, ``--viewer``,
``--seed S``, ``--speed F`` (simulation speed, 1.0 = wall clock), ``--lead
operator|keyboard|viewer`` (who moves the arm in lead-through). When stdin or stdout is not a
terminal the TUI cannot run; a clear message says so and the headless demo runs instead
(``dmp-teach demo``).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from typing import Any

from dmp_teach.cli.common import DB_ENV_VAR
from dmp_teach.errors import DmpTeachError

LEADS = ("operator", "keyboard", "viewer")


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add the TUI's options to the root parser; with no subcommand ``func`` runs the TUI."""
    group = root.add_argument_group("operator TUI (no subcommand)")
    group.add_argument(
        "--scenario",
        dest="tui_scenario",
        choices=("A", "B"),
        default="A",
        help="simulated cell: A = inadequate precision (default), B = new obstacle",
    )
    group.add_argument(
        "--db",
        dest="tui_db",
        metavar="PATH",
        default=None,
        help=f"library database file (default: ${DB_ENV_VAR}, else the user data directory)",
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
        "--speed",
        dest="tui_speed",
        type=float,
        default=1.0,
        metavar="F",
        help="simulation speed relative to the wall clock (default 1.0)",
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
    root.set_defaults(func=run)


def _is_terminal() -> bool:
    return sys.stdin.isatty() and sys.stdout.isatty()


def run(args: argparse.Namespace) -> int:
    """Open the TUI (or, without a terminal, run the headless demo)."""
    scenario = getattr(args, "tui_scenario", "A")
    seed = int(getattr(args, "tui_seed", 0))
    if not _is_terminal():
        print(
            "dmp-teach: the operator TUI needs a terminal (stdin and stdout must be a tty); "
            f"running the headless demo instead: dmp-teach demo --scenario {scenario} "
            f"--seed {seed}",
            file=sys.stderr,
        )
        from dmp_teach.cli import main

        argv = ["demo", "--scenario", scenario, "--seed", str(seed)]
        db = getattr(args, "tui_db", None)
        if db is not None:
            argv += ["--db", str(db)]
        return main(argv)
    speed = float(getattr(args, "tui_speed", 1.0))
    if not speed > 0:
        raise DmpTeachError(f"--speed must be a positive factor, got {speed}")
    viewer = bool(getattr(args, "tui_viewer", False))
    if viewer and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise DmpTeachError(
            "--viewer needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set); "
            "run without --viewer, or with X forwarding"
        )
    lead = getattr(args, "tui_lead", None) or ("viewer" if viewer else "operator")
    if lead == "viewer" and not viewer:
        raise DmpTeachError("--lead viewer needs --viewer (the MuJoCo viewer window)")
    app, close = build_app(
        scenario=scenario,
        db=getattr(args, "tui_db", None),
        seed=seed,
        speed=speed,
        viewer=viewer,
        lead=lead,
    )
    try:
        result = app.run()
    finally:
        app.shutdown()
        app.bridge.wait_stopped(10.0)
        close()
    return int(result or 0)


def build_app(
    *,
    scenario: str = "A",
    db: str | os.PathLike[str] | None = None,
    seed: int = 0,
    speed: float = 1.0,
    viewer: bool = False,
    lead: str = "operator",
) -> tuple[Any, Callable[[], None]]:
    """The TUI on the simulated cell: robot, virtual operator, library, resumed session.

    Returns the app and a function that closes what it opened (call it after the app ran).
    """
    from dmp_teach.sim.operator import VirtualOperator
    from dmp_teach.sim.robot import SimRobot
    from dmp_teach.storage import Library
    from dmp_teach.ui import make_app
    from dmp_teach.workflow import TeachingSession

    library = Library(db)
    robot = SimRobot(scenario, seed=seed, realtime_factor=speed)
    operator = VirtualOperator(robot, seed=seed) if lead == "operator" else None
    session = TeachingSession.resume(robot, library, scenario=scenario)
    closers: list[Any] = []
    if viewer:
        try:
            closers.append(_open_viewer(robot, lead=lead == "viewer"))
        except BaseException:
            robot.close()
            library.close()
            raise
    greeting = (
        f"{session.resume_note or f'new session {session.session_id}'} · library {library.path}"
    )
    who = {
        "operator": "the virtual operator leads the arm",
        "keyboard": "you lead the arm with the arrow keys and PgUp/PgDn",
        "viewer": "you lead the arm by dragging it in the MuJoCo viewer",
    }[lead]

    def close() -> None:
        for closer in closers:
            closer.close()
        robot.close()
        library.close()

    app = make_app(
        session,
        robot=robot,
        operator=operator,
        library=library,
        subtitle=f"scenario {scenario} · {who}",
        greeting=greeting,
    )
    return app, close


def _open_viewer(robot: Any, *, lead: bool) -> Any:
    """The robot's MuJoCo viewer (an object with ``close()``); ``lead``: the mouse drag in it
    leads the arm in lead-through (``--lead viewer``), else it only shows the cell."""
    open_viewer = getattr(robot, "open_viewer", None)
    if open_viewer is None:
        raise DmpTeachError(
            "this robot has no MuJoCo viewer; run without --viewer "
            "(the virtual operator or the keyboard lead the arm)"
        )
    return open_viewer(lead=lead)
