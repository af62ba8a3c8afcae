"""What the library screen shows, read from a :class:`dmp_teach.storage.Library`.

Plain functions (no widgets); the app runs them in a thread worker so the UI never waits on
the database.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
from rich.text import Text

from dmp_teach.storage.text import printable
from dmp_teach.ui import dmp_text


@dataclass(frozen=True)
class LibraryRow:
    """One DMP in the library table; ``lineage`` is its name indented under its parent."""

    id: int
    lineage: str
    origin: str
    tau: float
    n_basis: int
    created: str
    parent_id: int | None


def when(stamp: datetime) -> str:
    """A record's creation time in the local time zone, to the minute."""
    return stamp.astimezone().strftime("%Y-%m-%d %H:%M")


def list_rows(library: Any) -> list[LibraryRow]:
    """The library's DMPs as a lineage tree (children under their parent, depth-first)."""
    summaries = list(library.list_dmps())
    by_id = {int(s.id): s for s in summaries}
    children: dict[int | None, list[Any]] = {}
    for s in summaries:
        parent = int(s.parent_id) if s.parent_id is not None else None
        if parent is not None and parent not in by_id:
            parent = None  # parent trashed: show as a root
        children.setdefault(parent, []).append(s)
    rows: list[LibraryRow] = []

    def walk(parent: int | None, prefix: str) -> None:
        kids = sorted(children.get(parent, []), key=lambda s: int(s.id))
        for k, s in enumerate(kids):
            last = k == len(kids) - 1
            branch = "" if parent is None else ("└─ " if last else "├─ ")
            rows.append(
                LibraryRow(
                    id=int(s.id),
                    lineage=f"{prefix}{branch}{printable(s.name)}",
                    origin=str(s.origin),
                    tau=float(s.tau),
                    n_basis=int(s.n_basis),
                    created=when(s.created_at)[5:],
                    parent_id=None if s.parent_id is None else int(s.parent_id),
                )
            )
            child_prefix = prefix + ("" if parent is None else ("   " if last else "│  "))
            walk(int(s.id), child_prefix)

    walk(None, "")
    return rows


def describe(library: Any, dmp_id: int) -> Text:
    """Context, parameters (:func:`dmp_teach.ui.dmp_text.parameters` of the DMP's facts) and
    lineage of DMP ``dmp_id`` for the side panel."""
    record = library.get_dmp(int(dmp_id))
    ctx = record.context
    text = Text()
    text.append(f"DMP {record.id}  {printable(record.name)}\n", style="bold")
    text.append(f"origin {record.origin}")
    if record.parent_id is not None:
        text.append(f", parent DMP {record.parent_id}")
    text.append(f"\ncreated {when(record.created_at)}\n")
    if ctx.scenario or ctx.robot_model:
        text.append(f"robot {ctx.robot_model or '?'}, scenario {ctx.scenario or '?'}\n")
    if ctx.description:
        text.append(f"{printable(ctx.description)}\n")
    if ctx.operator_note:
        text.append(f"note: {printable(ctx.operator_note)}\n")
    text.append("\n")
    text.append(dmp_text.parameters(record.to_dmp().facts()))
    steps = library.lineage(int(dmp_id))
    if len(steps) > 1 or (steps and steps[0].correction is not None):
        text.append("\nlineage\n", style="bold")
        for step in steps:
            s = step.dmp
            text.append(f"  DMP {s.id} ({s.origin})\n")
            c = step.correction
            if c is not None:  # the technical detail the operator's log lines leave out
                cut = "" if c.cut_time is None else f" ({c.cut_time:.2f} s)"
                text.append(f"    mark: sample {c.mark_sample} ({c.mark_time:.2f} s)\n")
                text.append(f"    cut M: sample {c.final_cut}{cut}\n")
                pair = f"{c.deficient_id} and {c.corrective_id}"
                text.append(f"    lam {c.lam:.2g}, trajectories {pair}\n")
    return text


def edit_info(library: Any, dmp_id: int) -> tuple[str, float, list[float]]:
    """Label, tau and goal of DMP ``dmp_id`` for the goal/tau editor."""
    record = library.get_dmp(int(dmp_id))
    p = record.parameters
    return (
        f"DMP {record.id} ({printable(record.name)})",
        float(p.tau),
        [float(g) for g in np.asarray(p.goal).ravel()],
    )


def edit_dmp(library: Any, dmp_id: int) -> Any:
    """The DMP of record ``dmp_id`` (for the editor's preview of the new rollout)."""
    return library.get_dmp(int(dmp_id)).to_dmp()


def preview_edit(dmp: Any, tau: float, goal: list[float]) -> tuple[str, bool]:
    """The new rollout of ``dmp`` with ``tau`` and ``goal``, in words, and whether it leaves
    the demonstrated range (:func:`dmp_teach.dmp.range_excess`; then the text warns)."""
    from dmp_teach.dmp import range_excess
    from dmp_teach.errors import DmpTeachError

    try:
        ro = dmp.rollout(dt=0.01, goal=goal, tau=tau)
        excess = range_excess(dmp, ro)
    except DmpTeachError as exc:
        return f"no preview: {exc}", True
    except AttributeError:  # a formulation without a demonstrated range
        return "", False
    span = " ".join(
        f"{n} [{lo:+.2f}, {hi:+.2f}]"
        for n, lo, hi in zip(dmp.joint_names, ro.y.min(axis=0), ro.y.max(axis=0), strict=True)
    )
    lines = [f"new rollout ({ro.duration:.2f} s), rad: {span}"]
    lines += ["WARNING: " + e.describe() for e in excess]
    if not excess:
        lines.append("stays within the demonstrated range")
    return "\n".join(lines), bool(excess)


def new_version(library: Any, dmp_id: int, tau: float, goal: list[float]) -> int:
    """Save a new version of DMP ``dmp_id`` with ``tau`` and ``goal``; returns its id."""
    record = library.derive_dmp(int(dmp_id), goal=goal, tau=float(tau), origin="manual_edit")
    return int(record.id)
