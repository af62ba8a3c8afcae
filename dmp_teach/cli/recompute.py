"""`dmp-teach library recompute ID`, and how ``library show`` tells a correction's spec.

``recompute`` runs the stored fit or correction of a DMP again from its stored recordings and
spec (:mod:`dmp_teach.workflow.recompute`) and prints ``{"dmp_id", "same", "max_abs_diff",
"step"}``; exit status 0 when it reproduces the stored DMP within 1e-9, 1 when it differs or
cannot be redone (a record stored before specs were kept: ``reason`` says so). A session's
Cartesian DMP was fitted to the tool poses of joint recordings: ``--robot`` (default ``sim``,
``--scenario``) is the robot whose forward kinematics recomputes them; no other DMP opens it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from dmp_teach.cli.common import (
    add_robot_options,
    completes_dmp_ids,
    parse_id,
    print_json,
    robot_from_args,
)
from dmp_teach.storage import open_library
from dmp_teach.storage.models import CorrectionRecord

__all__ = ["correction_json", "correction_line", "register"]


def register(command: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """Add ``recompute`` (``command(name, help)`` adds a subcommand with ``--db``, ``--json``)."""
    p = command(
        "recompute",
        "redo a DMP's stored fit or correction from its stored recordings and options, and "
        "compare with the stored DMP",
    )
    completes_dmp_ids(p.add_argument("id", metavar="ID", help="DMP id"))
    add_robot_options(p, skip=("speed", "seed"))  # the tool poses of a Cartesian DMP's recordings
    p.set_defaults(func=cmd_recompute)


def cmd_recompute(args: argparse.Namespace) -> int:
    """``library recompute ID``."""

    from dmp_teach.robots import open_robot
    from dmp_teach.workflow.recompute import TOLERANCE, recompute  # numerics when asked

    dmp_id = parse_id(args.id)
    name, options = robot_from_args(args)
    with open_library(args.db, readonly=True) as lib:
        found = recompute(lib, dmp_id, robot=lambda: open_robot(name, **options))
    if args.json:
        print_json(found.to_dict())
    elif found.same is None:
        print(f"DMP {dmp_id}: cannot recompute: {found.reason}")
    else:
        verdict = "the same" if found.same else f"NOT the same (tolerance {TOLERANCE:g})"
        print(
            f"DMP {dmp_id}: the {found.step} redone from the stored recordings gives {verdict}: "
            f"largest difference {found.max_abs_diff:.3g}"
        )
    return 0 if found.same else 1


def correction_json(record: CorrectionRecord) -> dict[str, Any]:
    """``library show --json``'s ``correction``: the options the correction was made with
    (``lam`` as used; the stored spec whole under ``spec``), or that none were stored."""
    doc: dict[str, Any] = {"id": record.id, "lam": record.lam, "mark_time": record.mark_time}
    spec = record.spec
    if spec is None:
        doc["spec"] = None
        doc["reason"] = "stored before corrections kept their options: unknown"
        return doc
    for key in ("blend", "solver", "max_gap", "formulation", "cut_time", "limits"):
        doc[key] = spec.get(key)
    doc["spec"] = spec
    return doc


def correction_line(record: CorrectionRecord) -> str:
    """``library show``'s line for the correction that made the DMP."""
    spec = record.spec
    head = f"correction {record.id}: lambda {record.lam:.4g}"
    if spec is None:
        return f"{head} (its other options were not stored)"
    gap = spec.get("max_gap")
    return (
        f"{head}, blend {spec.get('blend')} s, solver {spec.get('solver')}, max gap "
        f"{'default' if gap is None else f'{gap:g}'}, "
        f"limits {'yes' if spec.get('limits') else 'no'}, formulation {spec.get('formulation')}"
    )
