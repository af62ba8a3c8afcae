"""What the library screen shows, read from a library (:class:`dmp_teach.storage.LibraryStore`).

Plain functions (no widgets); the app runs them in a thread worker so the UI never waits on
the database.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
from rich.text import Text

from dmp_teach.storage.models import DmpContext, DmpSummary
from dmp_teach.storage.protocol import LibraryStore
from dmp_teach.storage.text import printable
from dmp_teach.ui import dmp_text
from dmp_teach.workflow.advice import motion_seconds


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


def list_rows(library: LibraryStore) -> list[LibraryRow]:
    """The library's DMPs as a lineage tree (children under their parent, depth-first)."""
    summaries = list(library.list_dmps())
    by_id = {int(s.id): s for s in summaries}
    children: dict[int | None, list[DmpSummary]] = {}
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


#: how a DMP came about, in the operator's words (``{parent}``: its parent's id)
MADE_BY = {
    "demonstration": "taught by demonstration",
    "correction": "corrected from DMP {parent}",
    "manual_edit": "goal/tau edited from DMP {parent}",
    "import": "imported",
}


def made_by(origin: str, parent_id: int | None) -> str:
    """``"corrected from DMP 1"``: a DMP's origin in words."""
    text = MADE_BY.get(origin, origin)
    return text.format(parent=parent_id) if parent_id is not None else text.split(" from ")[0]


def taught_in(ctx: DmpContext) -> str:
    """Where a DMP was taught: its cell (``scenario-A``; else its scenario) and robot."""
    place = ctx.cell or (f"scenario {ctx.scenario}" if ctx.scenario else "")
    robot = ctx.robot_model or ""
    if place and robot:
        return f"taught in {place} on {robot}"
    if place or robot:
        return f"taught {'in ' + place if place else 'on ' + robot}"
    return "where it was taught is not recorded"


def describe(library: LibraryStore, dmp_id: int, expert: bool = False) -> Text:
    """DMP ``dmp_id`` for the library's side panel.

    The operator's view: where it was taught, how it came about, how long it takes, where
    each joint starts and ends, and its lineage in words. ``expert`` adds the parameters
    (:func:`dmp_teach.ui.dmp_text.parameters`: formulation, gains, fit, scaling) and each
    correction's samples, cut and lambda.
    """
    record = library.get_dmp(int(dmp_id))
    ctx = record.context
    facts = record.to_dmp().facts()
    text = Text()
    text.append(f"DMP {record.id}  {printable(record.name)}\n", style="bold")
    text.append(f"{taught_in(ctx)}\n")
    text.append(f"{made_by(str(record.origin), record.parent_id)}\n")
    text.append(f"made {when(record.created_at)}\n")
    if ctx.operator_note:
        text.append(f"note: {printable(ctx.operator_note)}\n")
    text.append("\n")
    if expert:
        text.append("expert view\n", style="bold")
        text.append(dmp_text.parameters(facts))
    else:
        text.append(f"the motion takes {facts.tau:.2f} s\n")
        text.append(dmp_text.ends(facts))
    steps = library.lineage(int(dmp_id))
    if len(steps) > 1 or (steps and steps[0].correction is not None):
        text.append("\nlineage\n", style="bold")
        for step in steps:
            s = step.dmp
            parent = None if s.parent_id is None else int(s.parent_id)
            text.append(f"  DMP {s.id}: {made_by(str(s.origin), parent)}\n")
            c = step.correction
            if c is None:
                continue
            if expert:  # the technical detail the operator's view leaves out
                cut = "" if c.cut_time is None else f" ({c.cut_time:.2f} s)"
                text.append(f"    mark: sample {c.mark_sample} ({c.mark_time:.2f} s)\n")
                text.append(f"    cut M: sample {c.final_cut}{cut}\n")
                pair = f"{c.deficient_id} and {c.corrective_id}"
                text.append(f"    lam {c.lam:.2g}, trajectories {pair}\n")
            else:
                # (lines of at most 40 columns: the side panel's width)
                if c.cut_time is not None:
                    text.append(f"    kept the first {c.cut_time:.2f} s of the run\n")
                text.append("    then your ending\n")
                moved = _mark_motion(library, c.corrective_id, c.mark_sample)
                if moved is not None:
                    text.append(f"    marked after {moved:.2f} s of motion\n")
    return text


def _mark_motion(library: LibraryStore, corrective_id: int, mark_sample: int) -> float | None:
    """Seconds of corrective motion before the mark (``None`` if the recording is gone)."""
    from dmp_teach.errors import DmpTeachError

    try:
        corrective = library.get_trajectory(int(corrective_id)).to_trajectory()
    except DmpTeachError:
        return None
    return motion_seconds(corrective, int(mark_sample))


def edit_info(library: LibraryStore, dmp_id: int) -> tuple[str, float, list[float]]:
    """Label, tau and goal of DMP ``dmp_id`` for the goal/tau editor."""
    record = library.get_dmp(int(dmp_id))
    p = record.parameters
    return (
        f"DMP {record.id} ({printable(record.name)})",
        float(p.tau),
        [float(g) for g in np.asarray(p.goal).ravel()],
    )


def edit_dmp(library: LibraryStore, dmp_id: int) -> Any:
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


def new_version(library: LibraryStore, dmp_id: int, tau: float, goal: list[float]) -> int:
    """Save a new version of DMP ``dmp_id`` with ``tau`` and ``goal``; returns its id."""
    record = library.derive_dmp(int(dmp_id), goal=goal, tau=float(tau), origin="manual_edit")
    return int(record.id)
