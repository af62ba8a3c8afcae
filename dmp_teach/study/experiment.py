"""The paper's experiment, made to discriminate: the method against its alternatives.

One *trial* (scenario, seed, operator-noise level) is the paper's step list (Sec. V) on the
engine and the simulated cell, and every method that can share it does:

1. the virtual operator teaches the deliberately deficient demonstration → a DMP (every fit and
   correction of the study goes through the use-case layer, :mod:`dmp_teach.workflow.steps`);
2. the DMP is executed from a start near the scenario's (the deficient trajectory ``y_d``;
   it must fail the task);
3. the operator leads the arm back approximately along ``y_d``, presses the mark and
   demonstrates the desired ending (the corrective recording ``y_c``);
4. each method makes a new DMP from what it is given, and each new DMP is executed from the
   same start configuration:

   * ``paper``: :func:`dmp_teach.dmp.correct` (cut at the sample of ``y_d`` nearest the mark,
     the junction QP, refit) with its defaults;
   * ``no-smoothing``: the same cut with ``lam = 0`` (``y_dr`` kept as it is, ``y_cr``
     appended);
   * ``goal-only``: the deficient DMP with its goal set to the end of ``y_c`` (what
     ``library set --goal`` does);
   * ``append``: the whole ``y_d`` followed by the whole ``y_c`` on one clock, refitted;
   * ``reteach``: a complete new demonstration of the desired motion from the start, fitted
     (the operator's effort is that demonstration instead of the correction).

Every execution starts from a configuration drawn near the scenario's start (1.5 mm std
at the tool, the operator's ``start_configuration``) and rolls the DMP out with
``start=`` that configuration: the DMP keeps its own ``y0`` and the offset is removed by its
transformation system (4 % of it left at 40 % of the motion; "Starting away from y0" in
:mod:`dmp_teach.dmp.model`). Until 2026-12-16 the DMP was re-planned from there (``y0=``),
which carries the offset through the contact phase (docs/experiment.md).

``reteach`` draws from the operator's random stream after everything the others use, so a
seed gives the same results for a method whatever ``--method`` selects.

A method succeeds in a trial when the deficient execution failed and the method's execution
succeeded (inserted, axis within 3°, no collision, no jam). Success rates carry a Wilson 95 %
score interval (:func:`wilson`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from contextlib import closing
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import DmpTeachError, InvalidParameters
from dmp_teach.study.causes import count_causes
from dmp_teach.study.executors import ProcessExecutor, TrialExecutor
from dmp_teach.study.methods import (
    BUILDERS,
    METHOD_TEXT,
    METHODS,
    MethodBuilder,
    MethodDMP,
    parse_methods,
)
from dmp_teach.study.metrics import JUNCTION_WINDOW, junction_peaks, retained_change_mm
from dmp_teach.study.outcomes import MethodOutcome, Trial
from dmp_teach.study.trial import EngineSteps, paper_trial

__all__ = [
    "BUILDERS",
    "JUNCTION_WINDOW",
    "METHODS",
    "METHOD_TEXT",
    "ExperimentRun",
    "MethodBuilder",
    "MethodDMP",
    "MethodOutcome",
    "Trial",
    "TrialSpec",
    "junction_peaks",
    "mcnemar_p",
    "parse_methods",
    "retained_change_mm",
    "run_trial",
    "run_trials",
    "specs_for",
    "summarize",
    "wilson",
]

FloatArray = NDArray[np.float64]


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval ``(low, high)`` of a binomial proportion (95 % by default).

    ``(p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`` with ``p = successes / n``;
    ``(0, 1)`` for ``n = 0``.
    """
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


@dataclass(frozen=True)
class TrialSpec:
    """What one worker runs: a scenario, a seed, the noise level, the methods."""

    scenario: str
    seed: int
    noise: str
    methods: tuple[str, ...]
    keep_paths: bool = False
    n_basis: int | None = None
    cell: tuple[tuple[str, float], ...] = ()
    #: who leads the arm back in the correction: ``"hand"`` or ``"robot"`` (``--back-off``)
    back_off: str = "hand"
    #: the formulation id of every DMP of the trial (``--formulation``; ``None``: the joint DMP)
    formulation: str | None = None

    def fit_options(self) -> dict[str, Any]:
        """Options of every DMP fit in the trial (``n_basis`` and ``formulation`` when
        given)."""
        options: dict[str, Any] = {} if self.n_basis is None else {"n_basis": self.n_basis}
        if self.formulation is not None:
            options["formulation"] = self.formulation
        return options

    def cell_options(self) -> dict[str, float]:
        """The cell options of the trial (:data:`CELL_OPTIONS`), as given."""
        return dict(self.cell)


#: the cell options of ``--clearance-mm`` … and what they are; the first three are the
#: simulated cell's geometry and friction (``dmp_teach.sim.variant``), the others the study's
CELL_OPTIONS: dict[str, str] = {
    "clearance_mm": "radial clearance between the peg and the hole (mm)",
    "chamfer_mm": "45° chamfer at the peg's tip edge (mm)",
    "friction": "sliding friction coefficient of every collision surface",
    "start_spread_mm": "std per axis of the tool's start position (mm)",
    "hole_offset_mm": "the hole moved by this much after teaching, before the methods are "
    "evaluated, in a direction drawn per trial (mm; a calibration error)",
    "mark_delay_s": "the operator's mark taken this much later in its corrective recording "
    "(s; negative: earlier), the motion as it was (a late or early key press)",
}
_GEOMETRY = ("clearance_mm", "chamfer_mm", "friction")

CellFactory = Callable[..., tuple[Any, Any]]


def _default_cell(
    scenario: str, seed: int, noise: str, cell: dict[str, float] | None = None
) -> tuple[Any, Any]:
    """The simulated robot (through the robot factory, with the cell's geometry options) and
    its virtual operator (with the start spread)."""
    from dmp_teach.robot import SupportsTaskCheck, SupportsVirtualOperator
    from dmp_teach.robots import open_robot

    cell = cell or {}
    geometry = {k: v for k, v in cell.items() if k in _GEOMETRY}
    robot = open_robot("sim", scenario=scenario, seed=seed, cell=geometry or None)
    if not (isinstance(robot, SupportsVirtualOperator) and isinstance(robot, SupportsTaskCheck)):
        raise InvalidParameters("the experiment needs a robot with a virtual operator")
    op = robot.virtual_operator(seed, noise=noise)
    if "start_spread_mm" in cell:
        op.start_spread = 1e-3 * float(cell["start_spread_mm"])  # type: ignore[attr-defined]
    return robot, op


def _hole_offset(seed: int, radius: float) -> FloatArray | None:
    """The hole's calibration error of trial ``seed``: ``radius`` (m) in a horizontal direction
    drawn from the trial's own stream (not the operator's: the other draws stay as they are)."""
    if radius == 0.0:
        return None
    angle = float(np.random.default_rng([seed, 22]).uniform(0.0, 2 * np.pi))
    return np.array([radius * np.cos(angle), radius * np.sin(angle), 0.0])


def run_trial(spec: TrialSpec, make_cell: CellFactory | None = None) -> Trial:
    """Run one trial (module docstring) and every method of ``spec`` on it.

    Engine errors end the trial with ``error`` set (no method counts as a success then);
    a method's own error (e.g. a correction the engine refuses) is that method's ``error``.
    """
    started = time.perf_counter()
    trial = Trial(spec.scenario, spec.seed, spec.noise)
    cell = spec.cell_options()
    if make_cell is None:
        robot, op = _default_cell(spec.scenario, spec.seed, spec.noise, cell)
    else:
        robot, op = make_cell(spec.scenario, spec.seed, spec.noise)
    try:
        steps = EngineSteps(
            robot,
            op,
            trial,
            spec.methods,
            spec.fit_options(),
            keep_paths=spec.keep_paths,
            hole_offset=_hole_offset(spec.seed, 1e-3 * float(cell.get("hole_offset_mm", 0.0))),
            mark_delay_s=float(cell.get("mark_delay_s", 0.0)),
            back_off=spec.back_off,
        )
        paper_trial(steps)
    except DmpTeachError as exc:
        trial.error = f"{type(exc).__name__}: {exc}"
    finally:
        close = getattr(robot, "close", None)
        if close is not None:
            close()
    trial.wall_s = time.perf_counter() - started
    return trial


# ----------------------------------------------------------------------------- many trials


def _run_spec(spec: TrialSpec) -> Trial:
    """Worker entry point (module level, so that a process pool can pickle it)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return run_trial(spec)


def run_trials(
    specs: Sequence[TrialSpec],
    *,
    workers: int = 1,
    on_done: Callable[[Trial], None] | None = None,
    executor: TrialExecutor | None = None,
) -> tuple[list[Trial], bool]:
    """Run ``specs`` on ``executor`` (default: ``workers`` processes of this machine,
    :mod:`dmp_teach.study.executors`); returns ``(trials, interrupted)``.

    Each trial builds its own robot and operator from its seed, so a seed's result does not
    depend on ``workers`` or the executor. The trials come back in the order of ``specs``
    (those that finished); ``on_done`` is called with each as it finishes. Ctrl-C stops the
    pending trials and returns what finished, with ``interrupted`` True.
    """
    if executor is None:
        executor = ProcessExecutor(workers)
    done: dict[int, Trial] = {}
    interrupted = False
    try:
        with closing(executor.map_unordered(_run_spec, specs)) as finished:
            for i, trial in finished:
                done[i] = trial
                if on_done is not None:
                    on_done(trial)
    except KeyboardInterrupt:
        interrupted = True
    return [done[i] for i in sorted(done)], interrupted


#: The most trials per scenario and noise level one run takes (``--trials``): 10,000 trials
#: are about an hour per scenario on a 2-core machine; a typo's 10^22 is refused at once
#: instead of filling the memory with the trial list.
MAX_TRIALS = 10_000


def specs_for(
    scenarios: Iterable[str],
    methods: tuple[str, ...],
    trials: int,
    seed: int,
    noises: Iterable[str],
    *,
    keep_paths_first: bool = False,
    keep_paths: bool = False,
    n_basis: int | None = None,
    cell: dict[str, float] | None = None,
    back_off: str = "hand",
    formulation: str | None = None,
) -> list[TrialSpec]:
    """Every (noise, scenario, seed) trial, seeds ``seed .. seed + trials - 1``
    (``keep_paths``: every trial keeps its paths for the figures; ``keep_paths_first``: the
    first of each scenario)."""
    out = []
    pairs = tuple(sorted((cell or {}).items()))
    for noise in noises:
        for scenario in scenarios:
            for i in range(trials):
                keep = keep_paths or (keep_paths_first and i == 0)
                out.append(
                    TrialSpec(
                        scenario,
                        seed + i,
                        noise,
                        methods,
                        keep,
                        n_basis,
                        pairs,
                        back_off,
                        formulation,
                    )
                )
    return out


def mcnemar_p(wins: int, losses: int) -> float:
    """Exact two-sided McNemar p-value of paired successes: ``wins`` trials where only the
    first method succeeded, ``losses`` where only the second did; under equal methods each
    discordant trial is a fair coin, so ``p = min(1, 2 P(X <= min(wins, losses)))`` with
    ``X ~ Binomial(wins + losses, 1/2)`` (1 without discordant trials)."""
    n = wins + losses
    if n == 0:
        return 1.0
    k = min(wins, losses)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def _median(values: Iterable[float | None]) -> float | None:
    finite = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.median(finite)) if finite else None


def summarize(trials: Sequence[Trial], scenario: str, method: str, noise: str) -> dict[str, Any]:
    """Success count, rate and Wilson interval of ``method`` in ``scenario`` at ``noise``;
    the paired exact McNemar test against ``paper`` on the same trials (``mcnemar_p``, with
    the discordant counts; ``None`` for paper itself or when it did not run), the operator's
    effort (medians: ``effort_s``, ``effort_m``, ``key_presses``, and ``effort_ending_s``,
    the part of ``effort_s`` after the mark; ``None`` for ``reteach``), the trials whose
    demonstration input failed (``failed_corrections``), how many of the method's DMPs an
    FR3 would refuse (``fr3_refused``, of ``fr3_checked``), and the operator's hand time against
    re-teaching on the same trials (``effort_vs_reteach``: the median over trials of
    ``effort_s / effort_s(reteach)``, and ``effort_s_reteach``, reteach's median on those
    trials; ``None`` without ``reteach``), and the medians of the retained part's change
    (``retained_change_mm``, sample by sample) and of its departure from the approved path
    (``retained_offpath_mm``), and why it failed (``failure_causes``: cause → trials,
    :func:`~dmp_teach.study.causes.count_causes`)."""
    mine = [t for t in trials if t.scenario == scenario and t.noise == noise]
    n = len(mine)
    k = sum(t.ok(method) for t in mine)
    low, high = wilson(k, n)
    outcomes = [t.outcomes[method] for t in mine if method in t.outcomes]
    doc: dict[str, Any] = {
        "successes": k,
        "n": n,
        "success_rate": k / n if n else 0.0,
        "ci95": [low, high],
        "mcnemar_p": None,
        "vs_paper": None,
        "effort_s": _median(o.effort_s for o in outcomes),
        "effort_m": _median(o.effort_m for o in outcomes),
        "effort_ending_s": _median(o.effort_ending_s for o in outcomes),
        "key_presses": _median(o.key_presses for o in outcomes),
        "failed_corrections": sum(o.demonstration_ok is False for o in outcomes),
        "fr3_checked": sum(o.fr3_ok is not None for o in outcomes),
        "fr3_refused": sum(o.fr3_ok is False for o in outcomes),
        "retained_change_mm": _median(o.retained_change_mm for o in outcomes),
        "retained_offpath_mm": _median(o.retained_offpath_mm for o in outcomes),
        "failure_causes": count_causes(mine, method),
    }
    doc.update(_against_reteach(mine, method))
    if method != "paper" and any("paper" in t.outcomes for t in mine):
        wins = sum(t.ok("paper") and not t.ok(method) for t in mine)
        losses = sum(t.ok(method) and not t.ok("paper") for t in mine)
        doc["mcnemar_p"] = mcnemar_p(wins, losses)
        doc["vs_paper"] = {"paper_only": wins, "method_only": losses}
    return doc


def _against_reteach(trials: Sequence[Trial], method: str) -> dict[str, float | None]:
    """``effort_vs_reteach`` and ``effort_s_reteach`` of :func:`summarize`: over the trials
    where both ``method`` and ``reteach`` have a finite, positive hand time."""
    pairs = [
        (t.outcomes[method].effort_s, t.outcomes["reteach"].effort_s)
        for t in trials
        if method in t.outcomes and "reteach" in t.outcomes
    ]
    pairs = [(a, b) for a, b in pairs if math.isfinite(a) and math.isfinite(b) and b > 0]
    return {
        "effort_vs_reteach": _median(a / b for a, b in pairs),
        "effort_s_reteach": _median(b for _, b in pairs),
    }


@dataclass(frozen=True)
class ExperimentRun:
    """What one run of the experiment measured, and on what: the input of the report, of
    ``results.json`` and of ``--json``.

    Attributes
    ----------
    trials : sequence of Trial
        Every trial that finished (all scenarios and noise levels).
    scenarios, methods, noises : tuple of str
        What ran, in the order the tables list them.
    cell : dict
        The cell's parameters (``clearance_mm``, ``chamfer_mm``, …; docs/formats.md).
    noise_params : dict
        Each noise level's operator parameters, by level.
    paper : dict
        The paper's result per scenario: ``(successful, attempts)``.
    """

    trials: Sequence[Trial]
    scenarios: tuple[str, ...]
    methods: tuple[str, ...]
    noises: tuple[str, ...]
    cell: dict[str, Any]
    noise_params: dict[str, Any]
    paper: dict[str, tuple[int, int]]

    def of(self, scenario: str, noise: str) -> list[Trial]:
        """The trials of one scenario at one noise level."""
        return [t for t in self.trials if t.scenario == scenario and t.noise == noise]

    def method_document(self, scenario: str, method: str, noise: str) -> dict[str, Any]:
        """The ``--json`` object of one scenario, method and noise level (docs/formats.md)."""
        stats = summarize(self.trials, scenario, method, noise)
        ok, attempts = self.paper.get(scenario, (0, 0))
        return {
            "scenario": scenario,
            "method": method,
            "operator_noise": noise,
            "operator": self.noise_params.get(noise, {}),
            "cell": self.cell,
            "trials": [t.to_json(method) for t in self.of(scenario, noise)],
            **stats,
            "paper": {"successful": ok, "attempts": attempts},
        }
