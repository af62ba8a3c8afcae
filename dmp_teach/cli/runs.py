"""``dmp-teach demo`` and ``dmp-teach experiment``: the teaching loop headless, in simulation.

* ``demo [--robot sim] [--scenario A|B] [--seed S] [--out DIR] [--db PATH]`` — one whole loop
  with the virtual operator, printing each step (state, the operator's phases, what happened,
  timings); writes the paper-style plots (``joints.png``, ``tool_path.png``) and the storyboard
  (``storyboard.png``) to ``DIR`` (default ``demo-<scenario>``) and stores every record in a
  library in that directory (``DIR/library.sqlite3``; ``--db`` puts them elsewhere), never in
  the user's own library.
* ``experiment`` — the paper's experiment and its alternatives (:mod:`dmp_teach.cli.experiment`,
  registered here).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from dmp_teach.cli.common import (
    add_robot_options,
    nonneg_int,
    robot_from_args,
)
from dmp_teach.errors import DmpTeachError

#: The library file ``dmp-teach demo`` keeps in its ``--out`` directory (unless ``--db``).
DEMO_LIBRARY = "library.sqlite3"


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add ``demo`` and ``experiment``."""
    demo = sub.add_parser(
        "demo",
        help="the whole teaching loop in simulation with the virtual operator, step by step",
        description=(
            "Run the paper's teaching loop once in the simulated cell: the virtual operator "
            "teaches a deliberately deficient motion, the DMP is evaluated and rejected, the "
            "operator demonstrates a correction, the modified DMP is evaluated. Prints every "
            "step; writes trajectory plots and a storyboard; stores everything in a library in "
            "the output directory (or in --db)."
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
    demo.set_defaults(func=run_demo)

    from dmp_teach.cli import experiment
    from dmp_teach.robots.sim import scenario_names

    experiment.add_parser(sub, scenario_names())


# ------------------------------------------------------------------------------- demo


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
    from dmp_teach.storage import Library
    from dmp_teach.workflow.scripted import run_trial, write_figures
    from dmp_teach.workflow.station import open_station

    robot_name, robot_options = robot_from_args(args)
    scenario = str(robot_options.setdefault("scenario", "A"))
    robot_options["seed"] = args.seed
    out = args.out if args.out is not None else Path(f"demo-{scenario}")
    if args.db is None:  # the demo's own library lives in the output directory
        _make_out_dir(out)
    db = args.db if args.db is not None else out / DEMO_LIBRARY
    with Library.open(db) as library:  # a bad --db is refused before anything is created
        _make_out_dir(out)
        print(f"dmp-teach demo: scenario {scenario}, seed {args.seed}, library {library.path}")
        t0 = time.perf_counter()
        station = open_station(
            library, robot=robot_name, robot_options=robot_options, operator_seed=args.seed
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
            _report_demo(result, time.perf_counter() - t0, library, session.session_id)
            if session.correction is not None:
                files = write_figures(
                    session,
                    out,
                    title=f"Scenario {scenario}, seed {args.seed}",
                    on_warning=lambda text: print(f"dmp-teach demo: {text}", file=sys.stderr),
                )
                for f in files:
                    print(f"wrote {f}")
        finally:
            station.close()
    return 0 if result.ok else 1


def _report_demo(result: Any, total: float, library: Any, session_id: int) -> None:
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
    print(f"records: DMPs {result.dmp_ids} (library {library.path}, session {session_id})")


def _make_out_dir(out: Path) -> None:
    """Create the figure directory ``out`` or say in one line why it cannot be."""
    from dmp_teach.errors import OutputNotWritable

    if out.exists() and not out.is_dir():
        raise OutputNotWritable(f"--out {out} is a file, not a directory; give a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputNotWritable(
            f"cannot create the figure directory {out}: {exc.strerror or exc}"
        ) from None
    if not os.access(out, os.W_OK):
        raise OutputNotWritable(f"cannot write figures to {out}: the directory is not writable")


def _task_line(task: Any) -> str:
    if task is None:
        return "(not evaluated)"
    flags = [w for w, on in (("collision", task.collision), ("stuck", task.stuck)) if on]
    head = "success" if task.success else "failure"
    return f"{head}{' (' + ', '.join(flags) + ')' if flags else ''}: {task.summary}"
