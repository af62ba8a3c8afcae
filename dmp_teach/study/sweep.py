"""A parameter sweep of the experiment: the same trials once per value of one option.

``dmp-teach experiment --sweep NAME=a:b:step`` runs the whole experiment (every scenario,
method and seed asked for) once for each value ``a, a + step, …`` up to ``b`` of one option of
:data:`dmp_teach.study.experiment.CELL_OPTIONS`, named as its command-line flag without the
dashes (``mark-delay-s``, ``clearance-mm``, ``hole-offset-mm`` …). Every value runs the same
seeds, so the values are paired trial by trial like the methods are. ``results.json`` keeps
each value's results under ``sweep`` (:func:`sweep_document`), and ``sweep_<name>.png`` draws
success per method against the value (:func:`plot_sweep`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.errors import InvalidParameters
from dmp_teach.study.experiment import CELL_OPTIONS, ExperimentRun, summarize
from dmp_teach.study.report import METHOD_COLOR, _pyplot, markdown, results_document
from dmp_teach.workflow.plots import save_figure

__all__ = [
    "MAX_VALUES",
    "Sweep",
    "parse_sweep",
    "plot_sweep",
    "sweep_document",
    "sweep_markdown",
    "write_sweep_report",
]

#: the most values one sweep runs (each is a whole experiment)
MAX_VALUES = 50


def _flag_name(option: str) -> str:
    return option.replace("_", "-")


@dataclass(frozen=True)
class Sweep:
    """One option and its values.

    Attributes
    ----------
    name : str
        The option as the flag names it (``"mark-delay-s"``).
    option : str
        Its key in the cell options and ``results.json`` (``"mark_delay_s"``).
    values : tuple of float
        ``a, a + step, …, <= b`` (rounded to 12 significant digits, so that 0.1 steps print
        as 0.3, not 0.30000000000000004).
    """

    name: str
    option: str
    values: tuple[float, ...]


def parse_sweep(text: str) -> Sweep:
    """``NAME=a:b:step`` → :class:`Sweep`; a bad spec raises :class:`InvalidParameters`
    with one line naming the accepted names and the format."""
    names = ", ".join(_flag_name(o) for o in CELL_OPTIONS)
    usage = f"--sweep takes NAME=a:b:step (NAME one of {names}; e.g. mark-delay-s=-1:1:0.5)"
    name, sep, rng = text.partition("=")
    name = name.strip().removeprefix("--")
    option = name.replace("-", "_")
    if not sep or option not in CELL_OPTIONS:
        raise InvalidParameters(f"{usage}, got {text!r}", param="sweep")
    parts = rng.split(":")
    try:
        a, b, step = (float(p) for p in parts) if len(parts) == 3 else (math.nan,) * 3
    except ValueError:
        a = b = step = math.nan
    if not all(math.isfinite(x) for x in (a, b, step)):
        raise InvalidParameters(f"{usage}: three numbers after '=', got {text!r}", param="sweep")
    if step <= 0 or b < a:
        raise InvalidParameters(
            f"{usage}: step must be > 0 and b >= a, got {text!r}", param="sweep"
        )
    count = math.floor((b - a) / step + 1e-9) + 1
    if count > MAX_VALUES:
        raise InvalidParameters(
            f"{usage}: at most {MAX_VALUES} values, {text!r} has {count}", param="sweep"
        )
    values = tuple(float(f"{a + i * step:.12g}") for i in range(count))
    return Sweep(name, option, values)


def _point(run: ExperimentRun) -> dict[str, Any]:
    """One value's results: every (noise, scenario, method) document with its trials."""
    return results_document(run)


def sweep_document(sweep: Sweep, runs: Sequence[tuple[float, ExperimentRun]]) -> dict[str, Any]:
    """``results.json``'s ``sweep``: the option, its values and, per value run, the same
    ``runs`` list a single run writes (each with its ``cell``, which holds the value)."""
    return {
        "name": sweep.name,
        "option": sweep.option,
        "values": list(sweep.values),
        "points": [{"value": value, "runs": _point(run)["runs"]} for value, run in runs],
    }


def plot_sweep(path: Path, sweep: Sweep, runs: Sequence[tuple[float, ExperimentRun]]) -> Path:
    """``sweep_<name>.png``: success rate (Wilson 95 % whiskers) per method against the swept
    value, one panel per scenario (the first noise level)."""
    plt = _pyplot()
    first = runs[0][1]
    scenarios, methods, noise = first.scenarios, first.methods, first.noises[0]
    xs = np.array([value for value, _ in runs])
    span = float(xs.max() - xs.min()) if len(xs) > 1 else 1.0
    fig, axes = plt.subplots(1, len(scenarios), figsize=(5 * len(scenarios), 3.8), squeeze=False)
    for ax, s in zip(axes[0], scenarios, strict=True):
        for i, m in enumerate(methods):
            ys, lo, hi = [], [], []
            for _, run in runs:
                st = summarize(run.trials, s, m, noise)
                ys.append(100 * st["success_rate"])
                lo.append(max(0.0, 100 * (st["success_rate"] - st["ci95"][0])))
                hi.append(max(0.0, 100 * (st["ci95"][1] - st["success_rate"])))
            dx = 0.008 * span * (i - (len(methods) - 1) / 2)  # whiskers side by side
            ax.errorbar(
                xs + dx, ys, yerr=[lo, hi], marker="o", ms=4, capsize=2, lw=1.2,
                color=METHOD_COLOR.get(m, "black"), label=m,
            )  # fmt: skip
        n = summarize(runs[0][1].trials, s, methods[0], noise)["n"]
        ax.set_xlabel(sweep.name)
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(-5, 105)
        ax.set_title(f"Scenario {s} ({n} trials per value, operator {noise})", fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)  # whole or not at all; a full disk is one line (OutputNotWritable)
    return path


def sweep_markdown(sweep: Sweep, runs: Sequence[tuple[float, ExperimentRun]]) -> list[str]:
    """The report's sweep tables: per scenario, successes per method (rows) and value
    (columns), McNemar p against paper on the same trials where paper ran."""
    first = runs[0][1]
    noise = first.noises[0]
    lines = [f"## Sweep of {sweep.name}", "", f"{CELL_OPTIONS[sweep.option]}.", ""]
    for s in first.scenarios:
        head = " | ".join(f"{v:g}" for v, _ in runs)
        lines += [f"### Scenario {s}", "", f"| method | {head} |", "|---" * (len(runs) + 1) + "|"]
        for m in first.methods:
            cells = []
            for _, run in runs:
                st = summarize(run.trials, s, m, noise)
                p = st["mcnemar_p"]
                extra = "" if p is None else f" (p={p:.2g})"
                cells.append(f"{st['successes']}/{st['n']}{extra}")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def write_sweep_report(
    out: Path,
    sweep: Sweep,
    runs: Sequence[tuple[float, ExperimentRun]],
    *,
    command: str,
    wall_s: float,
    interrupted: bool = False,
    write_text: Any = None,
) -> list[Path]:
    """A sweep's report (:mod:`dmp_teach.study.sweep`): ``report.md`` (the sweep's tables,
    then each value's report), ``results.json`` (``sweep``: every value's results) and
    ``sweep_<name>.png``; the paths written."""
    writer = write_text or (lambda p, text: Path(p).write_text(text))
    out.mkdir(parents=True, exist_ok=True)
    figure = plot_sweep(out / f"sweep_{sweep.name}.png", sweep, runs)
    first = runs[0][1]
    doc = {
        "sweep": sweep_document(sweep, runs),
        "cell": {k: v for k, v in first.cell.items() if k != sweep.option},
        "operator_noise_levels": first.noise_params,
        "command": command,
        "wall_time_s": wall_s,
        "interrupted": interrupted,
    }
    writer(out / "results.json", json.dumps(doc, indent=1) + "\n")
    lines = [
        f"# Experiment report: a sweep of {sweep.name}",
        "",
        f"`{command}`; {len(runs)} of {len(sweep.values)} values"
        + (" (interrupted)" if interrupted else "")
        + f", {wall_s:.0f} s of trials. The same seeds at every value.",
        "",
        f"![success against {sweep.name}]({figure.name})",
        "",
        *sweep_markdown(sweep, runs),
    ]
    for value, run in runs:
        body = markdown(run, command=command, wall_s=0.0, figures=[], interrupted=False)
        lines += [f"## {sweep.name} = {value:g}", ""]
        body_lines = body.splitlines()
        start = next((i for i, line in enumerate(body_lines) if line.startswith("## ")), 0)
        lines += ["#" + line if line.startswith("#") else line for line in body_lines[start:]]
    writer(out / "report.md", "\n".join(lines) + "\n")
    return [out / "report.md", out / "results.json", figure]
