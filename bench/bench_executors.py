"""The study's trials as Ray tasks against the process pool (issue 24 item 4: >= 0.7x its speed).

One study, ``dmp-teach experiment --scenario A --method paper,goal-only --trials N`` on the same
seeds, N the command's default (:data:`TRIALS`, what a user runs), run as the user runs it
(the whole command in a fresh Python, reports written, wall time from start to exit) with
``--executor process`` (every core's worker processes) and with
``--executor ray`` (a local Ray sized to every core, started and stopped by the command: its
start-up is part of the figure). The two commands alternate, ``REPEAT`` rounds, and each
keeps its best time, so that a change of the machine's load falls on both alike. The ratio is
``process / ray`` (bigger is better; 1 is the pool's speed); target >= 0.7.

The row also checks what makes the comparison fair: both commands' ``results.json`` are equal
but for the timings and the command line (else the row fails whatever the speed).

Left out, with a line on stderr, where Ray is not installed (``pip install 'dmp-teach[ray]'``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common import Row

ROOT = Path(__file__).resolve().parents[1]
TIMING = {"wall_time_s", "wall_s", "modify_ms", "command"}
SEED = 700
#: ``experiment --trials``' default (dmp_teach/cli/experiment.py): the study a user runs. Ray's
#: start-up is fixed per command (about 8 s idle), so a smaller study (16 trials: 0.61x idle,
#: 2026-12-24) measures mostly the start-up, and a larger one comes closer to 1x.
TRIALS = 50


def _without_timings(doc: Any) -> Any:
    if isinstance(doc, dict):
        return {k: _without_timings(v) for k, v in doc.items() if k not in TIMING}
    if isinstance(doc, list):
        return [_without_timings(v) for v in doc]
    return doc


def _study(executor: str, trials: int, out: Path) -> tuple[float, dict[str, Any]]:
    """Wall seconds of the whole command and its ``results.json``."""
    argv = [sys.executable, "-m", "dmp_teach", "experiment", "--scenario", "A"]
    argv += ["--method", "paper,goal-only", "--trials", str(trials), "--seed", str(SEED)]
    argv += ["--executor", executor, "--report", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=out.parent)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{executor}: exit {done.returncode}: {done.stderr[-2000:]}")
    return wall, json.loads((out / "results.json").read_text())


def run(quick: bool) -> list[Row]:
    if importlib.util.find_spec("ray") is None:
        print("  executors: left out (Ray is not installed: the `ray` extra)", file=sys.stderr)
        return []
    trials, repeat = (4, 1) if quick else (TRIALS, 2)
    best = {"process": float("inf"), "ray": float("inf")}
    docs: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="dmp-bench-exec-") as tmp:
        for r in range(repeat):
            for executor in ("process", "ray"):
                wall, docs[executor] = _study(executor, trials, Path(tmp) / f"{executor}-{r}")
                best[executor] = min(best[executor], wall)
                print(f"  {executor}: {wall:.1f} s", file=sys.stderr)
    equal = _without_timings(docs["ray"]) == _without_timings(docs["process"])
    ratio = best["process"] / best["ray"]
    cores = os.cpu_count() or 1
    return [
        Row(
            f"experiment --executor ray, {trials} trials x 2 methods, {cores} cores"
            + ("" if equal else " (results.json DIFFERS)"),
            "s",
            best["ray"],
            best["process"],
            "--executor process",
            ratio,
            ">= 0.7x the pool's speed, results.json equal",
            ratio >= 0.7 and equal,
        )
    ]
