"""``dmp-teach experiment``: the paper's experiment and its alternatives, in simulation.

``experiment --scenario A|B|C|D|all --method M[,M...]|all
--trials N [--seed S] [--operator-noise ideal|realistic|clumsy|all] [--workers K]
[--executor process|ray [--address ADDR]] [--json OUT.json] [--report DIR]``

N trials per scenario and noise level (seeds S .. S+N-1), run in K worker processes (default:
every core) or as Ray tasks (:mod:`dmp_teach.study.executors`); every method shares each
trial's deficient DMP and corrective recording (:mod:`dmp_teach.study.experiment`). A progress
bar on stderr, then the summary on stdout (success per method with a Wilson 95 % interval, next
to the paper's result). Ctrl-C stops the pending trials and still reports (and writes) what
finished; exit status 130.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dmp_teach.cli.common import (
    check_output,
    formulation_type,
    nonneg_int,
    positive_int,
    write_text,
)
from dmp_teach.study import experiment as ex
from dmp_teach.study.executors import EXECUTORS

if TYPE_CHECKING:
    from dmp_teach.study.executors import TrialExecutor
    from dmp_teach.study.sweep import Sweep


def add_parser(sub: argparse._SubParsersAction, scenario_names: tuple[str, ...]) -> None:
    """Add ``experiment`` to the subcommands."""
    from dmp_teach.robots import sim

    levels, default = tuple(sim.noise_levels()), sim.default_noise()

    exp = sub.add_parser(
        "experiment",
        help="the paper's experiment: N correction trials per method in simulation, a report",
        description=(
            "Repeat the paper's trial N times (seeds S..S+N-1) in the realistic cell (0.5 mm "
            "radial clearance, 1 mm chamfer, stiff position-controlled arm) with a virtual "
            "operator, and compare the paper's correction with its alternatives on the same "
            "trials: " + "; ".join(f"{m}: {t}" for m, t in ex.METHOD_TEXT.items()) + ". A "
            "method succeeds when the deficient DMP failed and the method's DMP inserts the "
            "peg without collision or jam. Success rates carry Wilson 95 % intervals."
        ),
    )
    exp.add_argument(
        "--scenario",
        type=_scenarios(scenario_names),
        default=("all",),
        metavar="S[,S...]|all",
        help=f"cell(s): {', '.join(scenario_names)}, a comma list of them, or all (default all)",
    )
    exp.add_argument(
        "--method",
        type=_methods,
        default=("paper",),
        metavar="M[,M...]|all",
        help=f"which correction method(s) to run: {', '.join(ex.METHODS)}, a comma list of "
        "them, or all (default paper); paper-shifted (named only, with --formulation "
        "cartesian): the paper's DMP with its goal moved by the declared --hole-offset-mm",
    )
    exp.add_argument("--trials", type=int, default=50, help="trials per scenario (default 50)")
    exp.add_argument(
        "--formulation",
        type=formulation_type,
        default=None,
        metavar="NAME",
        help="the formulation of every DMP of every method: 'joint' (default, the paper's) or "
        "'cartesian' (fitted to the tool poses of the recordings, executed through the arm's "
        "inverse kinematics; the method paper-shifted moves its goal by --hole-offset-mm)",
    )
    exp.add_argument(
        "--back-off",
        choices=("hand", "robot"),
        default="hand",
        help="who leads the arm back in every correction: the operator's hand (the paper's, "
        "default) or the robot along the executed motion while the operator holds the key "
        "(issue 27); the effort counts only what the hand led",
    )
    exp.add_argument(
        "--seed", type=nonneg_int, default=0, help="seed of the first trial (default 0)"
    )
    exp.add_argument(
        "--operator-noise",
        dest="noise",
        choices=(*levels, "all"),
        default=default,
        help=f"how imperfect the virtual operator is (default {default}; docs/sim.md)",
    )
    exp.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="worker processes, or a local Ray's CPUs (default: one per core); results do not "
        "depend on it",
    )
    exp.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="process",
        help="where the trials run: worker processes of this machine (default) or Ray tasks "
        "(pip install 'dmp-teach[ray]'); the same results for the same seeds",
    )
    exp.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="with --executor ray: the cluster's head (HOST:PORT, as `ray start --head` "
        "prints, or auto); default: a local Ray for the run (docs/experiment.md)",
    )
    exp.add_argument(
        "--basis",
        type=positive_int,
        default=None,
        metavar="N",
        help="basis functions per joint of every DMP fitted in a trial (default: the fit's)",
    )
    for option, text in ex.CELL_OPTIONS.items():
        exp.add_argument(
            "--" + option.replace("_", "-"),
            dest=option,
            type=_finite,
            default=None,
            metavar="X",
            help=f"{text}; default " + ("0" if option == "mark_delay_s" else "the shipped cell's"),
        )
    exp.add_argument(
        "--sweep",
        default=None,
        metavar="NAME=a:b:step",
        help="run the experiment once per value a, a+step, ... <= b of one of the options above "
        "(NAME: " + ", ".join(o.replace("_", "-") for o in ex.CELL_OPTIONS) + "; e.g. "
        "mark-delay-s=-1:1:0.5), on the same seeds; results.json keeps each value's results "
        "under 'sweep' and the report draws success per method against the value",
    )
    exp.add_argument("--json", type=Path, default=None, metavar="OUT.json", help="write results")
    exp.add_argument(
        "--report",
        type=Path,
        default=None,
        metavar="DIR",
        help="write DIR/report.md, DIR/results.json and the figures",
    )
    exp.set_defaults(
        func=run_experiment, param_flags={"noise": "--operator-noise", "n_basis": "--basis"}
    )


def _finite(text: str) -> float:
    """A finite number (a cell option)."""
    import math

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _cell_options(
    args: argparse.Namespace, sweep: Sweep | None = None, value: float | None = None
) -> dict[str, float]:
    """The cell options given on the command line (``--clearance-mm`` …), with the swept
    option at ``value``."""
    given = {k: getattr(args, k) for k in ex.CELL_OPTIONS if getattr(args, k, None) is not None}
    if sweep is not None and value is not None:
        given[sweep.option] = value
    return given


#: the accepted range of the study's own options: (key, low, high, unit)
_RANGES = (
    ("start_spread_mm", 0.0, 50.0, "mm"),
    ("hole_offset_mm", 0.0, 50.0, "mm"),
    ("mark_delay_s", -5.0, 5.0, "s"),
)


def _experiment_run(
    args: argparse.Namespace,
    trials: list[ex.Trial],
    scenarios: tuple[str, ...],
    methods: tuple[str, ...],
    noises: tuple[str, ...],
    given: dict[str, float],
) -> ex.ExperimentRun:
    """What one run measured, with its cell (the shipped one and the options ``given``)."""
    from dmp_teach.robots import sim

    cell = dict(sim.cell_parameters())
    cell.update({"friction": 0.4, "start_spread_mm": 1.5, "hole_offset_mm": 0.0})
    cell["mark_delay_s"] = 0.0
    cell.update(given)
    if "clearance_mm" in given:
        cell["hole_radius_mm"] = float(str(cell["peg_radius_mm"])) + given["clearance_mm"]
    cell["n_basis"] = args.basis if args.basis is not None else "default (10 per second, >= 50)"
    cell["back_off"] = getattr(args, "back_off", "hand")
    cell["formulation"] = getattr(args, "formulation", None) or "ijspeert2013-goal-scaled"
    levels = sim.noise_levels()
    noise_params = {n: levels[n] for n in noises}
    paper = {}
    for name in scenarios:
        reference = sim.scenario(name).paper
        paper[name] = (reference.successful, reference.attempts)
    return ex.ExperimentRun(trials, scenarios, methods, noises, cell, noise_params, paper)


def _sweep_json(sweep: Sweep, runs: list[tuple[float, ex.ExperimentRun]]) -> dict[str, Any]:
    """``--json`` of a sweep: ``{"sweep": ...}`` (:func:`dmp_teach.study.sweep.sweep_document`)."""
    from dmp_teach.study.sweep import sweep_document

    return {"sweep": sweep_document(sweep, runs)}


def _scenarios(names: tuple[str, ...]) -> Any:
    """``--scenario``: a name, a comma list of names or ``all``."""

    def parse(text: str) -> tuple[str, ...]:
        if text.strip() == "all":
            return ("all",)
        given = [part.strip() for part in text.split(",")]
        for name in given:
            if name not in names:
                raise argparse.ArgumentTypeError(
                    f"invalid choice: {name!r} (choose from {', '.join(names)}, a comma list, "
                    "or all)"
                )
        return tuple(dict.fromkeys(given))

    return parse


def _methods(text: str) -> tuple[str, ...]:
    """``--method``: a name, a comma list or ``all`` (:func:`ex.parse_methods`)."""
    from dmp_teach.errors import InvalidParameters

    try:
        return ex.parse_methods(text)
    except InvalidParameters as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _progress(total: int) -> Any:
    """The progress bar on stderr (rich). Without a terminal (stderr piped or in a file) a bar
    cannot redraw, so the same columns are printed as a plain line at every tenth of the
    trials instead (``_PlainSteps``)."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(file=sys.stderr)
    if not console.is_terminal:
        return _PlainSteps(console, total)
    return Progress(
        TextColumn("[bold]experiment"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("trials"),
        TextColumn("{task.fields[ok]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    )


class _PlainSteps:
    """The progress of a run without a terminal: one line per tenth of the trials (and the
    last), e.g. ``experiment: 40/200 trials, paper ok 37, 0:01:12 elapsed``."""

    def __init__(self, console: Any, total: int) -> None:
        self.console = console
        self.total = total
        self.done = 0
        self.every = max(1, total // 10)
        self.started = time.perf_counter()

    def __enter__(self) -> _PlainSteps:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def add_task(self, _name: str, *, total: int, ok: str) -> int:
        """The one task (the trials)."""
        return 0

    def update(self, _task: int, *, advance: int, ok: str) -> None:
        """``advance`` more trials finished; print a line at every tenth."""
        before, self.done = self.done, self.done + advance
        if self.done // self.every > before // self.every or self.done == self.total:
            elapsed = int(time.perf_counter() - self.started)
            clock = f"{elapsed // 3600}:{elapsed // 60 % 60:02d}:{elapsed % 60:02d}"
            self.console.print(
                f"experiment: {self.done}/{self.total} trials, {ok}, {clock} elapsed",
                highlight=False,
            )


def run_experiment(args: argparse.Namespace) -> int:
    """``dmp-teach experiment``.

    The outputs (``--json``, ``--report``) are refused before any trial runs when they cannot
    be written, and are written together at the end: the report is built in a staging
    directory (:class:`dmp_teach.fsutil.StagedDirectory`) and the JSON file staged beside its
    target (:class:`dmp_teach.fsutil.StagedOutputs`), so a run that fails while writing them
    (or a second Ctrl-C then) leaves both untouched. A first Ctrl-C during the trials stops
    them and reports and writes what finished (exit status 130).
    """
    from dmp_teach.errors import DmpTeachError
    from dmp_teach.fsutil import StagedDirectory, StagedOutputs
    from dmp_teach.robots import sim
    from dmp_teach.study.sweep import parse_sweep, sweep_markdown

    if args.trials < 1:
        raise DmpTeachError(f"--trials must be at least 1, got {args.trials}")
    if args.trials > ex.MAX_TRIALS:
        raise DmpTeachError(
            f"--trials must be at most {ex.MAX_TRIALS} (per scenario and noise level), got "
            f"{args.trials}",
            param="trials",
        )
    if args.json is not None:
        check_output(args.json, what="results file")
    sweep = None if args.sweep is None else parse_sweep(args.sweep)
    if sweep is not None and getattr(args, sweep.option, None) is not None:
        raise DmpTeachError(
            f"--{sweep.name} and --sweep {sweep.name}=... both set it; give one", param="sweep"
        )
    for value in (None,) if sweep is None else sweep.values:
        given = _cell_options(args, sweep, value)
        sim.check_cell(
            {k: v for k, v in given.items() if k in ("clearance_mm", "chamfer_mm", "friction")}
        )
        for key, low, high, unit in _RANGES:
            if not low <= given.get(key, 0.0) <= high:
                flag = "--" + key.replace("_", "-")
                raise DmpTeachError(
                    f"{flag} must be from {low:g} to {high:g} {unit}, got {given[key]:g}",
                    param=key,
                )
    scenarios = sim.scenario_names() if args.scenario == ("all",) else tuple(args.scenario)
    methods = tuple(args.method)
    levels = sim.noise_levels()
    noises = tuple(levels) if args.noise == "all" else (args.noise,)
    stage = None if args.report is None else StagedDirectory(args.report, what="report directory")
    if stage is not None:  # every file the report writes, refused now rather than at the end
        from dmp_teach.study.report import report_files

        names = report_files(scenarios, noises, sweep=None if sweep is None else sweep.name)
        stage.check_names(names)
    executor = _executor(args, args.trials * len(scenarios) * len(noises))
    runs: list[tuple[float, ex.ExperimentRun]] = []
    wall, interrupted = 0.0, False
    # a sweep keeps one set of workers (one Ray) for all its values; a single run's executor
    # starts its own, inside the run's wall time
    with executor if sweep is not None else contextlib.nullcontext():
        for value in (None,) if sweep is None else sweep.values:
            cell_options = _cell_options(args, sweep, value)
            if sweep is not None:
                print(f"\n== {sweep.name} = {value:g} ==")
            try:
                trials, interrupted, seconds = _run(
                    args, executor, scenarios, methods, noises, cell_options
                )
            except KeyboardInterrupt:
                if not runs:  # nothing finished at all
                    raise
                interrupted = True
                break
            wall += seconds
            run = _experiment_run(args, trials, scenarios, methods, noises, cell_options)
            _summary(run, seconds, args.seed)
            runs.append((0.0 if value is None else value, run))
            if interrupted:
                break
    run = runs[-1][1]
    if sweep is not None:
        print()
        for line in sweep_markdown(sweep, runs):
            print(line)
    written: list[Path] = []
    command = "dmp-teach " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    with StagedOutputs() as outputs:
        if args.json is not None:
            doc = _json_document(run) if sweep is None else _sweep_json(sweep, runs)
            written.append(outputs.add(args.json, json.dumps(doc, indent=1) + "\n"))
        if stage is not None and run.trials:
            from dmp_teach.study.report import write_report
            from dmp_teach.study.sweep import write_sweep_report

            with stage:
                if sweep is None:
                    write_report(
                        stage.path,
                        run,
                        command=command,
                        wall_s=wall,
                        interrupted=interrupted,
                        write_text=write_text,
                    )
                else:
                    write_sweep_report(
                        stage.path,
                        sweep,
                        runs,
                        command=command,
                        wall_s=wall,
                        interrupted=interrupted,
                        write_text=write_text,
                    )
            written.extend(stage.written)
        outputs.commit()
    for f in written:
        print(f"wrote {f}")
    return 130 if interrupted else 0


def _executor(args: argparse.Namespace, n_trials: int) -> TrialExecutor:
    """``--executor`` with ``--workers`` (at most one per trial) and ``--address``."""
    from dmp_teach.errors import DmpTeachError
    from dmp_teach.study.executors import open_executor

    if args.address is not None and args.workers is not None:
        raise DmpTeachError(
            "--workers sizes a local Ray; a cluster (--address) runs as many trials at once as "
            "it has CPUs",
            param="workers",
        )
    workers = min(args.workers or os.cpu_count() or 1, n_trials)
    return open_executor(args.executor, workers=workers, address=args.address)


def _run(
    args: argparse.Namespace,
    executor: TrialExecutor,
    scenarios: tuple[str, ...],
    methods: tuple[str, ...],
    noises: tuple[str, ...],
    cell: dict[str, float],
) -> tuple[list[ex.Trial], bool, float]:
    """Run the trials with a progress bar; ``(trials, interrupted, wall seconds)``."""
    specs = ex.specs_for(
        scenarios,
        methods,
        args.trials,
        args.seed,
        noises,
        keep_paths=args.report is not None,
        n_basis=args.basis,
        cell=cell,
        back_off=args.back_off,
        formulation=args.formulation,
    )
    started = time.perf_counter()
    ok_count = [0]
    with _progress(len(specs)) as progress:
        task = progress.add_task("trials", total=len(specs), ok="")

        def done(trial: ex.Trial) -> None:
            ok_count[0] += trial.ok(methods[0])
            progress.update(task, advance=1, ok=f"{methods[0]} ok {ok_count[0]}")

        trials, interrupted = ex.run_trials(specs, executor=executor, on_done=done)
    wall = time.perf_counter() - started
    if interrupted:
        if not trials:
            raise KeyboardInterrupt
        print(
            f"dmp-teach: interrupted after {len(trials)} of {len(specs)} trials; "
            "the summary covers those",
            file=sys.stderr,
        )
    return trials, interrupted, wall


def _json_document(run: ex.ExperimentRun) -> dict[str, Any]:
    """``--json``: one object per (scenario, method, noise), nested by what varies
    (``{"operator_noise": {level: ...}}`` ⊃ ``{"scenarios": {name: ...}}`` ⊃
    ``{"methods": {name: ...}}``; docs/formats.md)."""

    def by_method(noise: str, scenario: str) -> dict[str, Any]:
        docs = {m: run.method_document(scenario, m, noise) for m in run.methods}
        return docs[run.methods[0]] if len(run.methods) == 1 else {"methods": docs}

    def by_scenario(noise: str) -> dict[str, Any]:
        if len(run.scenarios) == 1:
            return by_method(noise, run.scenarios[0])
        return {"scenarios": {s: by_method(noise, s) for s in run.scenarios}}

    if len(run.noises) == 1:
        return by_scenario(run.noises[0])
    return {"operator_noise": {n: by_scenario(n) for n in run.noises}}


def _summary(run: ex.ExperimentRun, wall: float, seed: int) -> None:
    """Per noise level and scenario: a table of the methods (:mod:`dmp_teach.cli.tables`:
    rich on a terminal, plain columns when piped), the paper's result and why the first
    method failed where it did."""
    from dmp_teach.cli.tables import Col, print_table

    columns = [
        Col("  method"),
        Col("success", justify="right"),
        Col("rate", justify="right"),
        Col("Wilson 95 %", justify="right"),
        Col("modify ms (median)", justify="right"),
    ]
    methods = run.methods
    for noise in run.noises:
        for s in run.scenarios:
            mine = run.of(s, noise)
            n = len(mine)
            if not n:
                continue
            paper_ok, paper_n = run.paper[s]
            init_failed = sum(not t.initial_success for t in mine if t.error is None)
            errors = sum(t.error is not None for t in mine)
            print(f"\nScenario {s}: {n} trials (seeds {seed}..{seed + n - 1}), operator {noise}")
            print(f"  initial evaluation failed (as intended): {init_failed}/{n}")
            print(f"  trials that stopped with an error: {errors}/{n}")
            rows = [(f"  {m}", *_method_cells(mine, s, m, noise)) for m in methods]
            print_table(columns, rows)
            if paper_n:
                print(f"  paper (Karlsson et al. 2017): {paper_ok}/{paper_n}")
            else:
                print("  paper (Karlsson et al. 2017): not in the paper")
            for t in mine:
                if not t.ok(methods[0]):
                    o = t.outcomes.get(methods[0])
                    why = t.error or (
                        "initial evaluation succeeded"
                        if t.initial_success
                        else (o.error or o.summary if o is not None else "-")
                    )
                    print(f"    seed {t.seed} ({methods[0]}): not successful — {why}")
    print(f"\nwall time {wall:.1f} s ({wall / max(len(run.trials), 1):.2f} s per trial)")


def _method_cells(
    mine: list[ex.Trial], scenario: str, method: str, noise: str
) -> tuple[str, str, str, str]:
    """The table cells of one method in one scenario at one noise level (``mine``, its
    trials): successes/n, rate, Wilson interval, median modify time."""
    st = ex.summarize(mine, scenario, method, noise)
    low, high = st["ci95"]
    ms = sorted(
        t.outcomes[method].modify_ms
        for t in mine
        if method in t.outcomes and t.outcomes[method].modify_ms == t.outcomes[method].modify_ms
    )
    med = f"{ms[len(ms) // 2]:.1f}" if ms else "-"
    return (
        f"{st['successes']}/{st['n']}",
        f"{100 * st['success_rate']:.1f} %",
        f"{100 * low:.1f}–{100 * high:.1f} %",
        med,
    )
