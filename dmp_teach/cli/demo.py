"""``dmp-teach demo``: the whole teaching loop once, headless, in simulation.

``demo [--robot sim] [--scenario A|B] [--seed S] [--out DIR] [--db PATH]`` — one whole loop
with the virtual operator, printing each step (state, the operator's phases, what happened,
timings); writes the paper-style plots (``joints.png``, ``tool_path.png``) and the storyboard
(``storyboard.png``) to ``DIR`` (default ``demo-<scenario>``) and stores every record in a
library in that directory (``DIR/library.sqlite3``; ``--db`` puts them elsewhere), never in
the user's own library.

A failed demo writes nothing into ``DIR``. The directory is built aside
(:class:`dmp_teach.fsutil.StagedDirectory`) and put in place only when the loop ran to its
end: its files replace their old versions each atomically, and the user's other files in
``DIR`` are left alone. The demo's own library is part of that output: it is copied into the
staging directory, the run's records go into the copy, and the copy replaces the old library
only with the figures — a demo that fails (an error half-way, Ctrl-C, a full disk) leaves the
old library byte for byte, and says so. With ``--db`` the records go into that library as
they are made (each save is one committed transaction, as in the TUI): a failure then keeps
the records made so far, and the message names the library and session.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dmp_teach.cli.common import (
    SESSION_FORMULATION_HELP,
    add_robot_options,
    formulation_type,
    nonneg_int,
    robot_from_args,
)
from dmp_teach.errors import DmpTeachError, OutputNotWritable

if TYPE_CHECKING:
    from dmp_teach.storage import LibraryStore

#: The library file ``dmp-teach demo`` keeps in its ``--out`` directory (unless ``--db``).
DEMO_LIBRARY = "library.sqlite3"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``demo`` to the subcommands."""
    demo = sub.add_parser(
        "demo",
        help="the whole teaching loop in simulation with the virtual operator, step by step",
        description=(
            "Run the paper's teaching loop once in the simulated cell: the virtual operator "
            "teaches a deliberately deficient motion, the DMP is evaluated and rejected, the "
            "operator demonstrates a correction, the modified DMP is evaluated. Prints every "
            "step; writes trajectory plots and a storyboard; stores everything in a library in "
            "the output directory (or in --db). A demo that fails writes nothing to the output "
            "directory."
        ),
    )
    add_robot_options(demo, skip=("speed",))
    demo.add_argument(
        "--seed", type=nonneg_int, default=0, help="virtual operator seed (default 0)"
    )
    demo.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"directory for the figures and the demo's library {DEMO_LIBRARY} "
        "(default demo-<SCENARIO>)",
    )
    demo.add_argument(
        "--db",
        metavar="PATH",
        default=None,
        help=f"library database file for the records (default: OUT/{DEMO_LIBRARY})",
    )
    demo.add_argument(
        "--formulation",
        type=formulation_type,
        default=None,
        metavar="NAME",
        help=SESSION_FORMULATION_HELP,
    )
    demo.set_defaults(func=run_demo)


def require_demo_robot(robot_name: str, *, before: str = "") -> None:
    """Refuse, before it is opened (no connection to a real arm), a robot the demo cannot run
    on: one without a virtual operator to lead it (``RobotDriver.virtual_operator``).
    ``before`` starts the message (why the demo was to run)."""
    from dmp_teach.robots import driver

    if not driver(robot_name).virtual_operator:
        raise DmpTeachError(
            f"{before}the demo needs a robot with a virtual operator to lead it (the "
            f"simulation, --robot sim); the {robot_name} robot has none: run dmp-teach "
            f"--robot {robot_name} in a terminal and lead the arm yourself",
            param="robot",
        )


class DemoFailed(DmpTeachError):
    """The loop stopped half-way; the message says what was (not) written."""


def _printer(t0: float) -> Any:
    from dmp_teach.workflow import LogLine, OperatorPhase, StateChanged

    def on_event(event: Any) -> None:
        stamp = f"[{time.perf_counter() - t0:7.2f} s]"
        if isinstance(event, StateChanged):
            if event.old != event.new:
                print(f"{stamp} state {event.old} -> {event.new}  ({event.trigger})", flush=True)
        elif isinstance(event, OperatorPhase):
            print(f"{stamp} virtual operator: {event.task}, {event.phase}", flush=True)
        elif isinstance(event, LogLine):
            prefix = "" if event.level == "info" else f"{event.level.upper()}: "
            print(f"{' ' * len(stamp)} {prefix}{event.text}", flush=True)

    return on_event


def run_demo(args: argparse.Namespace) -> int:
    """``dmp-teach demo``."""
    from dmp_teach.fsutil import StagedDirectory
    from dmp_teach.storage import open_library

    robot_name, robot_options = robot_from_args(args)
    require_demo_robot(robot_name)
    scenario = str(robot_options.setdefault("scenario", "A"))
    robot_options["seed"] = args.seed
    out = args.out if args.out is not None else Path(f"demo-{scenario}")
    stage = StagedDirectory(out, what="demo output directory")  # refused before any work
    library = open_library(args.db) if args.db is not None else None  # so is a bad --db
    try:
        with stage:
            own = None if library is not None else _OwnLibrary(out / DEMO_LIBRARY, stage)
            if own is not None:
                library = open_library(own.staged)
            assert library is not None
            shown = library.location if own is None else str(own.final)
            print(f"dmp-teach demo: scenario {scenario}, seed {args.seed}, library {shown}")
            try:
                result = _run_loop(args, library, robot_name, robot_options, stage, shown, own)
            finally:
                library.close()  # the staged library is complete (no -wal) before it moves
            if own is not None:
                own.check_unchanged()
    finally:
        if library is not None:
            library.close()
    for f in stage.written:
        if f.name != DEMO_LIBRARY:
            print(f"wrote {f}")
    return 0 if result.ok else 1


def _run_loop(
    args: argparse.Namespace,
    library: LibraryStore,
    robot_name: str,
    robot_options: dict[str, Any],
    stage: Any,
    shown: str,
    own: _OwnLibrary | None,
) -> Any:
    """The trial on a station over ``library``; figures into the staging directory. Raises
    :class:`DemoFailed` when the loop stopped half-way (after printing what it did)."""
    from dmp_teach.study.scripted import run_trial, write_figures
    from dmp_teach.workflow.station import open_station

    scenario = robot_options["scenario"]
    t0 = time.perf_counter()
    station = open_station(
        library,
        robot=robot_name,
        robot_options=robot_options,
        operator_seed=args.seed,
        formulation=getattr(args, "formulation", None),
    )
    session = station.session
    try:
        if station.driver is None:
            raise DmpTeachError(
                f"the {robot_name} robot has no virtual operator to run the demo with",
                param="robot",
            )
        session.add_listener(_printer(t0))

        def on_step(title: str) -> None:
            print(f"\n== {title}", flush=True)

        result = run_trial(station.driver, seed=args.seed, on_step=on_step)
        _report_demo(result, time.perf_counter() - t0, shown, session.session_id)
        if result.error:
            kept = (
                f"the records made so far are in library {shown}, session {session.session_id}"
                if own is None
                else "the run's records went with it (give --db to keep a failed run's records)"
            )
            raise DemoFailed(
                f"the loop stopped: {result.error}; nothing was written to {stage.target} "
                f"(its files are unchanged); {kept}"
            )
        if session.correction is not None:
            write_figures(
                session,
                stage.path,
                title=f"Scenario {scenario}, seed {args.seed}",
                on_warning=lambda text: print(f"dmp-teach demo: {text}", file=sys.stderr),
            )
    finally:
        station.close()
    return result


class _OwnLibrary:
    """The demo's library in its output directory, staged with the figures.

    The old library (if any) is copied byte for byte into the staging directory; the copy is
    what the run writes into, and it replaces the old file only with the other outputs. A
    library whose last changes are still in its ``-wal`` file (open in another program, or
    that program was killed) cannot be copied that way and is refused before any work; one
    that changes during the run (another program saved into it) is not replaced.
    """

    def __init__(self, final: Path, stage: Any) -> None:
        self.final = stage.final(stage.path / final.name)
        self.staged = stage.path / final.name
        self._before: tuple[int, int, int] | None = None
        if not (self.final.exists() or self.final.is_symlink()):
            return
        self._refuse_live()
        from dmp_teach.fsutil import check_output_path

        check_output_path(self.final, what="demo library")  # a link, a read-only file
        self._before = self._signature()
        try:
            shutil.copyfile(self.final, self.staged)
        except OSError as exc:
            raise OutputNotWritable(
                f"cannot copy the demo library {self.final} to add this run's records: "
                f"{exc.strerror or exc}; nothing was written"
            ) from None

    def _signature(self) -> tuple[int, int, int]:
        st = os.stat(self.final)
        return (st.st_ino, st.st_size, st.st_mtime_ns)

    def _refuse_live(self) -> None:
        wal = Path(f"{self.final}-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise OutputNotWritable(
                f"the demo library {self.final} is open in another program (its last changes "
                f"are still in {wal.name}): close that program, or give another --out; "
                "nothing was written"
            )

    def check_unchanged(self) -> None:
        """Refuse to replace a library another program changed (or holds open) since it was
        copied."""
        now = self._signature() if self.final.exists() else None
        if now != self._before:
            raise OutputNotWritable(
                f"the demo library {self.final} was changed by another program during the run; "
                "it was not replaced and nothing was written to its directory (run the demo "
                "again)"
            )
        if now is not None:
            self._refuse_live()


def _report_demo(result: Any, total: float, library_path: str, session_id: int) -> None:
    print()
    if result.error:
        print(f"dmp-teach demo: the loop stopped: {result.error}", file=sys.stderr)
    verdict = "SUCCESS" if result.ok else "NOT successful"
    print(
        f"result: {verdict} — initial evaluation: "
        f"{_task_line(result.initial)}; after correction: {_task_line(result.final)}"
    )
    print(
        "timings: "
        + ", ".join(f"{k} {v:.2f} s" for k, v in result.wall_s.items())
        + f", modify DMP {result.modify_ms:.1f} ms; total {total:.1f} s"
    )
    print(f"records: DMPs {result.dmp_ids} (library {library_path}, session {session_id})")


def _task_line(task: Any) -> str:
    if task is None:
        return "(not evaluated)"
    flags = [w for w, on in (("collision", task.collision), ("stuck", task.stuck)) if on]
    head = "success" if task.success else "failure"
    return f"{head}{' (' + ', '.join(flags) + ')' if flags else ''}: {task.summary}"
