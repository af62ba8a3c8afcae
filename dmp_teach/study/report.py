"""The experiment's report: ``report.md``, ``results.json`` and paper-style figures.

Figures (matplotlib, Agg):

* ``paths_<scenario>.png`` — the first trial's peg-tip paths like the paper's Figs. 5–7:
  deficient (red), corrective (blue, dashed), resulting of each method (the paper's in black),
  the hole; a side view (height against the main horizontal direction) and a top view.
* ``trials_<scenario>.png`` — every trial's resulting tool path of each method (top view,
  green inserted, red not): the figure over all trials.
* ``success.png`` — success rate per method and scenario with Wilson 95 % whiskers.
* ``noise.png`` — success rate against the operator-noise level per method (when more than
  one level ran).
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.study.causes import count_causes
from dmp_teach.study.experiment import METHOD_TEXT, METHODS, ExperimentRun, Trial, summarize
from dmp_teach.study.methods import NAMED_ONLY
from dmp_teach.workflow.plots import save_figure

STYLE = {
    "deficient": {"color": "tab:red", "lw": 1.6, "label": "deficient $y_d$"},
    "corrective": {"color": "tab:blue", "lw": 1.2, "ls": "--", "label": "corrective $y_c$"},
}
METHOD_STYLE = {
    "paper": {"color": "black", "lw": 1.4},
    "paper-exact": {"color": "tab:brown", "lw": 1.0, "ls": (0, (5, 1))},
    "ycr-only": {"color": "tab:cyan", "lw": 1.0, "ls": (0, (3, 1, 1, 1))},
    "goal-only": {"color": "tab:orange", "lw": 1.0, "ls": "-."},
    "append": {"color": "tab:purple", "lw": 1.0, "ls": ":"},
    "no-smoothing": {"color": "tab:green", "lw": 1.0, "ls": "--"},
    "reteach": {"color": "tab:gray", "lw": 1.0, "ls": (0, (1, 2))},
    "paper-shifted": {"color": "tab:olive", "lw": 1.2, "ls": "--"},
}
METHOD_COLOR = {m: str(s["color"]) for m, s in METHOD_STYLE.items()}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def results_document(run: ExperimentRun, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything the run measured, JSON-ready (docs/formats.md, "experiment results")."""
    runs = [
        run.method_document(scenario, method, noise)
        for noise in run.noises
        for scenario in run.scenarios
        for method in run.methods
    ]
    doc: dict[str, Any] = {
        "runs": runs,
        "cell": run.cell,
        "operator_noise_levels": run.noise_params,
    }
    doc.update(extra or {})
    return doc


def _p(p: float) -> str:
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def _num(x: Any, digits: int = 1) -> str:
    return "–" if x is None else f"{float(x):.{digits}f}"


def _paired_table(run: ExperimentRun) -> list[str]:
    """Per scenario and method: the paired exact McNemar test against paper, the trials whose
    demonstration failed, the operator's effort, the FR3 verdicts and the retained change."""
    out = [
        "| operator | scenario | method | success | McNemar p vs paper (paper only / method "
        "only) | failed corrections | led by hand s | of it after the mark s | led by hand s ÷ "
        "reteach's | led by hand "
        "m | key presses | FR3 refuses | retained part changed mm (whole / before the blend) | "
        "retained part off the approved path mm |",
        "|" + "---|" * 14,
    ]
    for noise in run.noises:
        for s in run.scenarios:
            for m in run.methods:
                st = summarize(run.trials, s, m, noise)
                if st["n"] == 0:
                    continue
                vs = st["vs_paper"]
                mc = (
                    "–"
                    if vs is None
                    else (f"{_p(st['mcnemar_p'])} ({vs['paper_only']} / {vs['method_only']})")
                )
                mine = [t.outcomes[m] for t in run.of(s, noise) if m in t.outcomes]
                before = [o.retained_change_before_blend_mm for o in mine]
                out.append(
                    f"| {noise} | {s} | {m} | {st['successes']}/{st['n']} | {mc} | "
                    f"{st['failed_corrections']} | {_num(st['effort_s'])} | "
                    f"{_num(st['effort_ending_s'])} | "
                    f"{_num(st['effort_vs_reteach'], 2)} | "
                    f"{_num(st['effort_m'], 2)} | {_num(st['key_presses'], 0)} | "
                    f"{st['fr3_refused']}/{st['fr3_checked']} | "
                    f"{_num(st['retained_change_mm'])} / {_median(before)} | "
                    f"{_num(st['retained_offpath_mm'])} |"
                )
    return out


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _median(values: list[float | None] | list[float]) -> str:
    finite = [v for v in values if v is not None and np.isfinite(v)]
    return f"{float(np.median(finite)):.1f}" if finite else "–"


def markdown(
    run: ExperimentRun,
    *,
    command: str,
    wall_s: float,
    figures: Sequence[str],
    interrupted: bool = False,
) -> str:
    """The text of ``report.md``."""
    trials, scenarios, methods, noises = run.trials, run.scenarios, run.methods, run.noises
    cell, noise_params, paper = run.cell, run.noise_params, run.paper
    n_by = {s: len({t.seed for t in trials if t.scenario == s}) for s in scenarios}
    lines = [
        "# dmp-teach experiment",
        "",
        f"Run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on "
        f"{platform.node() or 'this machine'} ({platform.machine()}, "
        f"{_cpu_count()} cores), {wall_s:.0f} s wall clock. Command: `{command}`.",
        "",
    ]
    if interrupted:
        lines += ["**Interrupted** (Ctrl-C): the tables cover the trials that finished.", ""]
    lines += [
        "A trial: deliberately deficient demonstration → DMP → execution (must fail) → "
        "corrective demonstration → each method's new DMP → execution from the same start. "
        "A method succeeds when its execution inserts the peg (depth reached, axis within "
        "3°), without jamming and without any contact over the force limit (20 N over 20 ms, "
        "on every surface). Intervals: Wilson 95 %; p: paired exact McNemar against paper.",
        "",
        "## Success rate",
        "",
    ]
    header = "| operator | method | " + " | ".join(f"Scenario {s}" for s in scenarios) + " |"
    lines += [header, "|" + "---|" * (2 + len(scenarios))]
    for noise in noises:
        for method in methods:
            cells = []
            for s in scenarios:
                st = summarize(trials, s, method, noise)
                low, high = st["ci95"]
                p_text = "" if st["mcnemar_p"] is None else f"; p = {_p(st['mcnemar_p'])}"
                cells.append(
                    f"{st['successes']}/{st['n']} ({_pct(st['success_rate'])}, "
                    f"{_pct(low)}–{_pct(high)}{p_text})"
                )
            lines.append(f"| {noise} | {method} | " + " | ".join(cells) + " |")
    paper_cells = [
        f"{paper[s][0]}/{paper[s][1]}" if paper.get(s, (0, 0))[1] else "not in the paper"
        for s in scenarios
    ]
    lines.append("| (the paper) | Karlsson et al. 2017 | " + " | ".join(paper_cells) + " |")
    lines += ["", "Trials per scenario: " + ", ".join(f"{s}: {n}" for s, n in n_by.items()), ""]
    lines += ["## Methods", ""]
    lines += [f"* `{m}` — {METHOD_TEXT[m]}" for m in methods]
    lines += [
        "",
        "## Paired against paper, effort and the arm's limits",
        "",
        "McNemar: the exact two-sided test on the same trials (only the discordant ones "
        "count). Failed corrections: trials whose corrective demonstration (for `reteach`: "
        "its new demonstration) did not itself end with the peg in the hole; they stay in "
        "the success counts. Led by hand: the corrective recording (lead back, mark, ending) "
        "or, for `reteach`, the new demonstration, medians; with `--back-off robot` the "
        "robot's way back is not counted (the cell's `back_off`); of it after the mark: the "
        "new ending's demonstration, which a correction has whichever way it went back. "
        "Led by hand ÷ reteach's: the "
        "median over the trials of the method's hand time over `reteach`'s on the same trial "
        "(when `reteach` ran). Key presses: reject, mark, finish "
        "(a correction) or start, finish (a new demonstration). FR3 refuses: the method's DMP, "
        "rolled out as executed at 1 kHz, leaves the FR3's velocity, acceleration or jerk "
        "limits (the arm here is YuMi-like: positions are not compared). Retained part "
        "changed: the largest peg-tip distance between the method's DMP and the deficient "
        "motion over the whole retained part (up to the cut), and up to 0.5 s before it, "
        "sample by sample (a re-timing along the same path counts); off the approved path: "
        "the largest distance of the method's motion over the retained part from the "
        "deficient path, nearest point (medians).",
        "",
    ]
    lines += _paired_table(run)
    lines += ["", "## Per-trial metrics (medians)", ""]
    lines += _metric_table(run)
    lines += ["", "## Why they failed", ""]
    lines += _cause_table(run)
    lines += ["", "## Failures", ""]
    lines += _failure_lines(trials, methods)
    lines += ["", "## The cell", ""]
    lines += [f"* {k}: {v}" for k, v in cell.items()]
    lines += ["", "## The operator (noise levels)", ""]
    for noise in noises:
        params = ", ".join(f"{k} {v}" for k, v in noise_params.get(noise, {}).items())
        lines.append(f"* `{noise}`: {params}")
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{Path(f).stem}]({Path(f).name})" for f in figures]
    return "\n".join(lines) + "\n"


def _cpu_count() -> int:
    import os

    return os.cpu_count() or 1


def _metric_table(run: ExperimentRun) -> list[str]:
    cols = [
        ("depth_mm", "depth mm"),
        ("lateral_mm", "lateral mm"),
        ("peak_force_n", "peak force N"),
        ("path_length_m", "path m"),
        ("duration_s", "duration s"),
        ("junction_acc", "junction acc rad/s²"),
        ("junction_jerk", "junction jerk rad/s³"),
        ("retained_change_mm", "retained change mm"),
        ("retained_offpath_mm", "retained off path mm"),
        ("effort_s", "operator s"),
        ("effort_m", "operator m"),
        ("modify_ms", "modify ms"),
    ]
    out = [
        "| operator | scenario | method | " + " | ".join(c[1] for c in cols) + " |",
        "|" + "---|" * (3 + len(cols)),
    ]
    for noise in run.noises:
        for s in run.scenarios:
            mine = run.of(s, noise)
            for m in run.methods:
                outcomes = [t.outcomes[m] for t in mine if m in t.outcomes]
                vals = [_median([getattr(o, key) for o in outcomes]) for key, _ in cols]
                out.append(f"| {noise} | {s} | {m} | " + " | ".join(vals) + " |")
    return out


def _cause_table(run: ExperimentRun) -> list[str]:
    """Per scenario and method: how many trials failed, and why (the first cause that applies,
    :mod:`dmp_teach.study.causes`), with the count of each."""
    out = [
        "Each failed trial counted once, by the first of: the trial's error, a refusal before "
        "the motion (the engine's, of the correction; the arm's limits, of the motion), the "
        "first thing hit over the force limit, a jam, the peg not in the hole. Whether the "
        "operator's own correction had failed is the paired table's failed corrections.",
        "",
        "| operator | scenario | method | failed | why (trials) |",
        "|---|---|---|---|---|",
    ]
    for noise in run.noises:
        for s in run.scenarios:
            trials = run.of(s, noise)
            if not trials:
                continue
            for m in run.methods:
                causes = count_causes(trials, m)
                why = ", ".join(f"{c} {k}" for c, k in causes.items()) or "–"
                out.append(f"| {noise} | {s} | {m} | {sum(causes.values())} | {why} |")
    return out


def _failure_lines(trials: Sequence[Trial], methods: Sequence[str], limit: int = 40) -> list[str]:
    out = []
    for t in trials:
        if t.error:
            out.append(f"* {t.noise} {t.scenario} seed {t.seed}: trial error — {t.error}")
            continue
        if t.initial_success:
            out.append(f"* {t.noise} {t.scenario} seed {t.seed}: the deficient DMP succeeded")
        for m in methods:
            o = t.outcomes.get(m)
            if o is not None and not t.ok(m) and m == "paper":
                why = o.error or o.summary
                out.append(f"* {t.noise} {t.scenario} seed {t.seed} `{m}`: {why}")
    if not out:
        return ["No trial of the paper's method failed."]
    if len(out) > limit:
        out = [*out[:limit], f"* … and {len(out) - limit} more (results.json)"]
    return out


# ----------------------------------------------------------------------------- figures


def plot_paths(path: Path, trial: Trial, methods: Sequence[str], title: str) -> Path:
    """``paths_<scenario>.png``: the trial's tip paths (side view and top view), in mm."""
    plt = _pyplot()
    curves: list[tuple[str, np.ndarray, dict[str, Any]]] = []
    for key in ("deficient", "corrective"):
        if key in trial.paths:
            curves.append((key, trial.paths[key], dict(STYLE[key])))
    for m in methods:
        p = trial.paths.get(f"resulting:{m}")
        if p is not None:
            style = dict(METHOD_STYLE[m])
            style["label"] = f"resulting: {m}" + (" ✓" if trial.ok(m) else " ✗")
            curves.append((m, p, style))
    allpts = np.vstack([c[1] for c in curves])
    spread = np.ptp(allpts[:, :2], axis=0)
    h = int(np.argmax(spread))  # the horizontal direction the motion mostly moves along
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    for _, pts, style in curves:
        axes[0].plot(1e3 * pts[:, h], 1e3 * pts[:, 2], **style)
        axes[1].plot(
            1e3 * pts[:, 0], 1e3 * pts[:, 1], **{k: v for k, v in style.items() if k != "label"}
        )
    if trial.target is not None:
        e = 1e3 * trial.target
        axes[0].plot(e[h], e[2], "v", color="tab:olive", ms=9, label="hole entry")
        axes[1].plot(e[0], e[1], "o", mfc="none", color="tab:olive", ms=9)
    axes[0].set_xlabel(f"{'xy'[h]} (mm)")
    axes[0].set_ylabel("z (mm)")
    axes[0].set_title("side view")
    axes[1].set_xlabel("x (mm)")
    axes[1].set_ylabel("y (mm)")
    axes[1].set_title("top view")
    axes[1].set_aspect("equal", adjustable="datalim")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)  # whole or not at all; a full disk is one line (OutputNotWritable)
    return path


def plot_all_trials(
    path: Path, trials: Sequence[Trial], methods: Sequence[str], scenario: str
) -> Path:
    """``trials_<scenario>.png``: every trial's resulting peg-tip path of each method (top
    view, one panel per method; green inserted, red not), the deficient ones in grey."""
    plt = _pyplot()
    n = len(methods)
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.4 * rows), squeeze=False)
    from matplotlib.collections import LineCollection

    # one collection per colour (not one line per trial: 100 trials x 7 methods of artists
    # took most of a report's time); the failures drawn over the successes
    grey = [1e3 * d[:, :2] for t in trials if (d := t.paths.get("deficient")) is not None]
    for ax, m in zip(axes.ravel(), methods, strict=False):
        ax.add_collection(LineCollection(grey, colors="0.8", linewidths=0.5))
        drawn = [(t.ok(m), t.paths.get(f"resulting:{m}")) for t in trials]
        good = [1e3 * r[:, :2] for ok, r in drawn if ok and r is not None]
        bad = [1e3 * r[:, :2] for ok, r in drawn if not ok and r is not None]
        ok = len(good)
        for paths, color in ((good, "tab:green"), (bad, "tab:red")):
            ax.add_collection(LineCollection(paths, colors=color, linewidths=0.6, alpha=0.6))
        ax.autoscale_view()
        target = next((t.target for t in trials if t.target is not None), None)
        if target is not None:
            ax.plot(1e3 * target[0], 1e3 * target[1], "o", mfc="none", color="black", ms=7)
        ax.set_title(f"{m}: {ok}/{len(trials)} inserted", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(
        f"Scenario {scenario}: every trial's resulting tool path (top view, mm; grey: the "
        "deficient executions)",
        fontsize=10,
    )
    fig.tight_layout()
    save_figure(fig, path, dpi=100)  # whole or not at all; a full disk is one line
    return path


def plot_success(
    path: Path,
    trials: Sequence[Trial],
    scenarios: Sequence[str],
    methods: Sequence[str],
    noise: str,
) -> Path:
    """``success.png``: success rate per method, one group per scenario, Wilson whiskers."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / max(1, len(methods))
    for i, m in enumerate(methods):
        xs, ys, lo, hi = [], [], [], []
        for j, s in enumerate(scenarios):
            st = summarize(trials, s, m, noise)
            xs.append(j + (i - (len(methods) - 1) / 2) * width)
            ys.append(100 * st["success_rate"])
            lo.append(max(0.0, 100 * (st["success_rate"] - st["ci95"][0])))
            hi.append(max(0.0, 100 * (st["ci95"][1] - st["success_rate"])))
        ax.bar(xs, ys, width * 0.9, color=METHOD_COLOR[m], label=m, alpha=0.85)
        ax.errorbar(xs, ys, yerr=[lo, hi], fmt="none", ecolor="black", capsize=3, lw=1)
    ax.set_xticks(range(len(scenarios)))
    ax.set_xticklabels([f"Scenario {s}" for s in scenarios])
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    n = summarize(trials, scenarios[0], methods[0], noise)["n"]
    ax.set_title(f"Success per method (operator: {noise}, {n} trials per scenario, 95 % Wilson)")
    ax.legend(fontsize=8, ncol=len(methods), loc="upper center", bbox_to_anchor=(0.5, -0.1))
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)  # whole or not at all; a full disk is one line (OutputNotWritable)
    return path


def plot_noise(
    path: Path,
    trials: Sequence[Trial],
    scenarios: Sequence[str],
    methods: Sequence[str],
    noises: Sequence[str],
) -> Path:
    """``noise.png``: success rate against the operator-noise level, one panel per scenario."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(5 * len(scenarios), 3.8), squeeze=False)
    for ax, s in zip(axes[0], scenarios, strict=True):
        for m in methods:
            ys, lo, hi = [], [], []
            for noise in noises:
                st = summarize(trials, s, m, noise)
                ys.append(100 * st["success_rate"])
                lo.append(max(0.0, 100 * (st["success_rate"] - st["ci95"][0])))
                hi.append(max(0.0, 100 * (st["ci95"][1] - st["success_rate"])))
            order = list(METHODS + NAMED_ONLY)
            xs = np.arange(len(noises)) + 0.04 * (order.index(m) - len(METHODS) // 2)
            ax.errorbar(
                xs, ys, yerr=[lo, hi], marker="o", capsize=3, color=METHOD_COLOR[m], label=m, lw=1.2
            )
        ax.set_xticks(range(len(noises)))
        ax.set_xticklabels(list(noises))
        ax.set_xlabel("operator noise")
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(-5, 105)
        ax.set_title(f"Scenario {s}")
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)  # whole or not at all; a full disk is one line (OutputNotWritable)
    return path


def report_files(
    scenarios: Sequence[str], noises: Sequence[str], *, sweep: str | None = None
) -> list[str]:
    """The names :func:`write_report` (or, for a sweep of option ``sweep``,
    :func:`write_sweep_report`) may write for a run of ``scenarios`` at ``noises`` (checked
    before any trial: ``StagedDirectory.check_names``)."""
    if sweep is not None:
        return ["report.md", "results.json", f"sweep_{sweep}.png"]
    names = ["report.md", "results.json", "success.png"]
    names += [f"{kind}_{s}.png" for s in scenarios for kind in ("paths", "trials")]
    return names + (["noise.png"] if len(noises) > 1 else [])


def write_report(
    out: Path,
    run: ExperimentRun,
    *,
    command: str,
    wall_s: float,
    interrupted: bool = False,
    write_text: Any = None,
) -> list[Path]:
    """Write ``report.md``, ``results.json`` and the figures into ``out``; the paths written.

    ``write_text(path, text)`` writes a text file whole (the CLI's safe writer; default
    ``Path.write_text``).
    """
    writer = write_text or (lambda p, text: Path(p).write_text(text))
    trials, scenarios, methods, noises = run.trials, run.scenarios, run.methods, run.noises
    out.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    for s in scenarios:
        first = next((t for t in trials if t.scenario == s and t.paths), None)
        if first is not None:
            title = f"Scenario {s}, seed {first.seed}, operator {first.noise}"
            figures.append(plot_paths(out / f"paths_{s}.png", first, methods, title))
    for s in scenarios:
        mine = [t for t in trials if t.scenario == s and t.paths]
        if len(mine) > 1:
            figures.append(plot_all_trials(out / f"trials_{s}.png", mine, methods, s))
    if trials:
        figures.append(plot_success(out / "success.png", trials, scenarios, methods, noises[0]))
    if len(noises) > 1 and trials:
        figures.append(plot_noise(out / "noise.png", trials, scenarios, methods, noises))
    doc = results_document(
        run, extra={"command": command, "wall_time_s": wall_s, "interrupted": interrupted}
    )
    writer(out / "results.json", json.dumps(doc, indent=1) + "\n")
    text = markdown(
        run,
        command=command,
        wall_s=wall_s,
        figures=[str(f) for f in figures],
        interrupted=interrupted,
    )
    writer(out / "report.md", text)
    return [out / "report.md", out / "results.json", *figures]
