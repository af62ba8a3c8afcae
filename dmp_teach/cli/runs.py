"""``dmp-teach demo`` and ``dmp-teach experiment``: the teaching loop headless, in simulation.

* ``demo [--robot sim] [--scenario A|B] [--seed S] [--out DIR] [--db PATH]`` — one whole loop
  with the virtual operator, printing each step (state, the operator's phases, what happened,
  timings); writes the paper-style plots (``joints.png``, ``tool_path.png``) and the storyboard
  (``storyboard.png``) to ``DIR`` (default ``demo-<scenario>``) and stores every record in a
  library in that directory (``DIR/library.sqlite3``; ``--db`` puts them elsewhere), never in
  the user's own library.
* ``experiment --scenario NAME --trials N [--seed S] [--json OUT.json] [--db PATH]`` — the
  paper's experiment: N trials (seeds S, S+1, …), each a new deficient demonstration → DMP →
  evaluation that must fail → corrective demonstration → modified DMP → evaluation. A progress
  bar on stderr, then a summary table next to the paper's result. The records go to a
  temporary library (deleted afterwards) unless ``--db`` is given.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from dmp_teach.cli.common import (
    add_db_option,
    add_robot_options,
    check_output,
    nonneg_int,
    robot_from_args,
    write_text,
)
from dmp_teach.errors import DmpTeachError

#: The library file ``dmp-teach demo`` keeps in its ``--out`` directory (unless ``--db``).
DEMO_LIBRARY = "library.sqlite3"


def paper_result(scenario: str) -> tuple[int, int]:
    """The paper's (successful, attempts) for ``scenario``, from the scenario registry."""
    from dmp_teach.robots.sim import scenario as get_scenario

    paper = get_scenario(scenario).paper
    return paper.successful, paper.attempts


def _paper_line() -> str:
    from dmp_teach.robots.sim import scenarios

    return ", ".join(
        f"{name}: {s.paper.successful} of {s.paper.attempts}" for name, s in scenarios().items()
    )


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

    exp = sub.add_parser(
        "experiment",
        help="the paper's experiment: N correction trials in simulation, with a summary",
        description=(
            "Repeat the paper's trial N times (seeds S..S+N-1) and compare with the paper "
            f"({_paper_line()}). A trial counts as a success when the initial evaluation "
            "failed and the evaluation of the modified DMP succeeded without collision. Records "
            "go to a temporary library unless --db is given."
        ),
    )
    add_robot_options(exp, skip=("speed",))
    exp.add_argument("--trials", type=int, default=50, help="number of trials (default 50)")
    exp.add_argument(
        "--seed", type=nonneg_int, default=0, help="seed of the first trial (default 0)"
    )
    exp.add_argument("--json", type=Path, default=None, metavar="OUT.json", help="write results")
    add_db_option(exp)
    exp.set_defaults(func=run_experiment)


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


# ------------------------------------------------------------------------- experiment


def _progress(done: int, total: int, ok: int, started: float) -> None:
    width = 30
    filled = int(width * done / max(total, 1))
    rate = (time.perf_counter() - started) / max(done, 1)
    bar = "#" * filled + "." * (width - filled)
    text = f"[{bar}] {done}/{total} trials, {ok} successful, {rate:.2f} s/trial"
    if sys.stderr.isatty():
        sys.stderr.write("\r" + text + ("\n" if done == total else ""))
    else:
        sys.stderr.write(text + "\n")
    sys.stderr.flush()


def run_experiment(args: argparse.Namespace) -> int:
    """``dmp-teach experiment``."""
    from dmp_teach.storage import Library
    from dmp_teach.workflow import scripted
    from dmp_teach.workflow.station import open_station

    robot_name, robot_options = robot_from_args(args)
    if "scenario" not in robot_options:
        raise DmpTeachError("choose the scenario to run the experiment in", param="scenario")
    scenario = str(robot_options["scenario"])
    if args.trials < 1:
        raise DmpTeachError(f"--trials must be at least 1, got {args.trials}")
    if args.json is not None:
        check_output(args.json, what="results file")
    tmp: tempfile.TemporaryDirectory[str] | None = None
    if args.db is None:
        tmp = tempfile.TemporaryDirectory(prefix="dmp-teach-experiment-")
        db_path: str | Path = Path(tmp.name) / "experiment.sqlite3"
    else:
        db_path = args.db
    results = []
    started = time.perf_counter()
    interrupted = False
    try:
        with Library.open(db_path) as library:
            _progress(0, args.trials, 0, started)
            for i in range(args.trials):
                seed = args.seed + i
                station = open_station(
                    library,
                    robot=robot_name,
                    robot_options={**robot_options, "seed": seed},
                    operator_seed=seed,
                )
                try:
                    if station.driver is None:
                        raise DmpTeachError(
                            f"the {robot_name} robot has no virtual operator for the experiment",
                            param="robot",
                        )
                    results.append(scripted.run_trial(station.driver, seed=seed))
                finally:
                    station.close()
                _progress(i + 1, args.trials, sum(r.ok for r in results), started)
    except KeyboardInterrupt:
        # Ctrl-C: the finished trials are still a result; report them (exit status 130)
        interrupted = True
        if not results:
            raise
        sys.stderr.write("\n")
        print(
            f"dmp-teach: interrupted after {len(results)} of {args.trials} trials; "
            "the summary covers those",
            file=sys.stderr,
        )
    finally:
        if tmp is not None:
            tmp.cleanup()
    wall = time.perf_counter() - started
    n = len(results)
    n_ok = sum(r.ok for r in results)
    doc = {
        "scenario": scenario,
        "trials": [r.to_json() for r in results],
        "success_rate": n_ok / n,
        "wall_time_s": wall,
        "paper": dict(zip(("successful", "attempts"), paper_result(scenario), strict=True)),
    }
    if args.json is not None:
        write_text(args.json, json.dumps(doc, indent=2) + "\n")
    _summary(scenario, results, wall, args.seed, args.db)
    if args.json is not None:
        print(f"wrote {args.json}")
    if interrupted:
        return 130
    return 0


def _summary(scenario: str, results: list[Any], wall: float, seed: int, db: Any) -> None:
    n = len(results)
    init_failed = sum(not r.initial_success for r in results if r.initial is not None)
    final_ok = sum(r.final_success and not r.collision for r in results)
    collisions = sum(r.collision for r in results)
    errors = [r for r in results if r.error]
    n_ok = sum(r.ok for r in results)
    paper_ok, paper_n = paper_result(scenario)
    ms = [r.modify_ms for r in results if r.modify_ms == r.modify_ms]
    rows = [
        ("initial evaluation failed (as intended)", f"{init_failed}/{n}", f"{paper_n}/{paper_n}"),
        ("final evaluation succeeded, no collision", f"{final_ok}/{n}", f"{paper_ok}/{paper_n}"),
        ("final evaluation collided", f"{collisions}/{n}", "0"),
        ("trials that stopped with an error", f"{len(errors)}/{n}", "-"),
        (
            "success rate (both conditions)",
            f"{100 * n_ok / n:.1f} %",
            f"{100 * paper_ok / paper_n:.0f} %",
        ),
    ]
    if ms:
        rows.append(
            (
                "modify DMP: median / max",
                f"{statistics.median(ms):.1f} / {max(ms):.1f} ms",
                "QP 'well below 1 ms'",
            )
        )
    rows.append(("wall time", f"{wall:.1f} s ({wall / n:.2f} s/trial)", "-"))
    w0 = max(len(r[0]) for r in rows)
    w1 = max(max(len(r[1]) for r in rows), len("this run"))
    print(
        f"\nScenario {scenario}: {n} trials (seeds {seed}..{seed + n - 1})"
        + ("" if db is None else f", library {db}")
    )
    print(f"{'':{w0}}  {'this run':>{w1}}  paper (Karlsson et al. 2017)")
    for label, ours, paper in rows:
        print(f"{label:{w0}}  {ours:>{w1}}  {paper}")
    for r in results:
        if not r.ok:
            why = r.error or (
                "initial evaluation succeeded" if r.initial_success else _task_line(r.final)
            )
            print(f"  seed {r.seed}: not successful — {why}")
