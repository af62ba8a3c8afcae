"""Shared pieces of the benchmarks: timing and the result table."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Row:
    """One line of the benchmark table.

    ``ours`` and ``peer`` are figures in ``unit`` (``peer`` is ``None`` for absolute targets);
    ``ratio`` is ``peer / ours`` for times; ``target`` says what must hold; ``passed``
    whether it did.
    """

    name: str
    unit: str
    ours: float
    peer: float | None = None
    peer_name: str = ""
    ratio: float | None = None
    target: str = ""
    passed: bool | None = None


def best_time(fn: Callable[[], object], repeat: int = 7, number: int = 1) -> float:
    """Best wall time of ``fn`` over ``repeat`` runs of ``number`` calls, in seconds per call."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def format_table(rows: list[Row]) -> str:
    """A Markdown table of ``rows``."""
    lines = [
        "| benchmark | dmp-teach | peer | ratio | target | ok |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        peer = f"{r.peer:.4g} {r.unit} ({r.peer_name})" if r.peer is not None else "—"
        ratio = f"{r.ratio:.1f}×" if r.ratio is not None else "—"
        ok = {True: "yes", False: "**NO**", None: ""}[r.passed]
        lines.append(f"| {r.name} | {r.ours:.4g} {r.unit} | {peer} | {ratio} | {r.target} | {ok} |")
    return "\n".join(lines)
