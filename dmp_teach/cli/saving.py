"""Saving a fit or a correction to the library from ``fit --save`` and ``modify --save``:
the options, the checks before any work, and the one-transaction saves."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.cli.common import (
    DB_ENV_VAR,
    add_db_option,
    completes_dmp_ids,
    parse_id,
)
from dmp_teach.cli.library import open_db
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import StorageError
from dmp_teach.storage import (
    LibraryStore,
    locate_library,
    open_library,
)
from dmp_teach.storage.text import printable
from dmp_teach.workflow.steps import Corrected, Fitted


def add_save_options(parser: argparse.ArgumentParser, *, parent: bool = False) -> None:
    """``--save``, ``--db``, ``--name``, ``--note`` (and ``--parent ID``) for a file command."""
    group = parser.add_argument_group("library")
    group.add_argument(
        "--save", action="store_true", help="also store the result in the DMP library"
    )
    add_db_option(parser)
    group.add_argument(
        "--name",
        default=None,
        action=_ImpliesSave,
        help="name in the library (default: the file name; implies --save)",
    )
    group.add_argument(
        "--note", default=None, action=_ImpliesSave, help="operator note (implies --save)"
    )
    if parent:
        completes_dmp_ids(
            group.add_argument(
                "--parent",
                metavar="ID",
                default=None,
                action=_ImpliesSave,
                help="library id of the DMP whose motion was deficient: records the lineage "
                "(implies --save)",
            )
        )


class _ImpliesSave(argparse.Action):
    """Store the value and set ``save=True``."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        setattr(namespace, self.dest, values)
        namespace.save = True


def preflight_save(args: argparse.Namespace) -> None:
    """Before a file command does any work: with ``--save``, check that the library can be
    used (an existing library file, or a new one can be created there) and that ``--parent``
    exists, so that a mistake there fails before any output file is written."""
    if not args.save:
        return
    parent = getattr(args, "parent", None)
    parent_id = None if parent is None else parse_id(parent)
    where = locate_library(args.db)
    if where.file is None:  # a server library: reachable, ours (or empty), the parent there
        if parent_id is None:
            where.exists()
            return
        with open_library(args.db, create=False) as lib:
            lib.get_dmp(parent_id)
        return
    path = where.file
    if path.exists() or parent_id is not None:
        with open_library(args.db, create=False) as lib:
            if parent_id is not None:
                lib.get_dmp(parent_id)
        return
    folder = path.parent
    if not folder.exists():
        if args.db is not None:
            raise StorageError(f"cannot create library {path}: directory {folder} does not exist")
        return  # the default location's directory is created with the library
    try:  # the library is created by the save; check now that it can be
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise StorageError(
            f"cannot create library {path}: directory {folder} is not writable "
            f"({exc.strerror or exc}); give another path with --db or ${DB_ENV_VAR}"
        ) from None


def save_fit(
    args: argparse.Namespace, fitted: Fitted, demonstration: Trajectory, *, source: Path
) -> int:
    """Store a fitted DMP, its demonstration and how it was fitted (one transaction); print
    (after the commit) and return its id."""
    with open_db(args, create=True) as lib:
        with lib.transaction(f"the DMP fitted to {source.name} and its demonstration"):
            demo = lib.add_trajectory(
                demonstration.with_kind("demonstration"), source=f"file {source.name}"
            )
            rec = lib.add_dmp(
                fitted.dmp,
                name=args.name or source.stem,
                origin="demonstration",
                context={
                    "operator_note": args.note or "",
                    "description": f"dmp-teach fit {source.name}",
                    "fit": {**fitted.spec.to_dict(), "trajectory_id": demo.id},
                },
                trajectory_ids=(demo.id,),
            )
        where = lib.location
    print(
        f"saved DMP {rec.id} ({printable(rec.name)}) and demonstration trajectory {demo.id} "
        f"in {where}",
        file=sys.stderr,
    )
    return rec.id


def save_modify(
    args: argparse.Namespace,
    corrected: Corrected,
    deficient: Trajectory,
    corrective: Trajectory,
    *,
    sources: tuple[Path, Path],
) -> int:
    """Store a correction (deficient, corrective, merged, new DMP, correction record) in one
    transaction; print (after the commit) and return the new DMP's id.

    With ``--parent``, a deficient recording that is already stored with the parent (e.g. the
    demonstration it was fitted to) is referred to, not stored a second time.
    """
    parent_id = None if getattr(args, "parent", None) is None else parse_id(args.parent)
    about = f"correction{'' if parent_id is None else f' of DMP {parent_id}'}: dmp-teach modify "
    about += f"{sources[0].name} {sources[1].name}"
    with open_db(args, create=True) as lib:
        with lib.transaction("the correction (trajectories, new DMP and correction record)"):
            parent = None if parent_id is None else lib.get_dmp(parent_id)
            d_id = None if parent_id is None else _stored_with(lib, parent_id, deficient)
            if d_id is None:
                d_id = lib.add_trajectory(
                    deficient.with_kind("deficient"),
                    dmp_id=parent_id,
                    source=f"file {sources[0].name}",
                ).id
            c = lib.add_trajectory(
                corrective.with_kind("corrective"), source=f"file {sources[1].name}"
            )
            context = parent.context.model_dump() if parent is not None else {}
            context["description"] = about
            if args.note is not None or parent is None:
                context["operator_note"] = args.note or ""
            rec = lib.add_correction_result(
                corrected.result,
                spec=corrected.spec,
                deficient_id=d_id,
                corrective_id=c.id,
                parent_dmp_id=parent_id,
                name=args.name or (parent.name if parent is not None else sources[1].stem),
                context=context,
            )
        where = lib.location
    assert rec.result_dmp_id is not None
    print(
        f"saved DMP {rec.result_dmp_id} (correction {rec.id}"
        + ("" if parent_id is None else f" of DMP {parent_id}")
        + f"; trajectories {d_id} deficient, {c.id} corrective, {rec.merged_id} merged) "
        f"in {where}",
        file=sys.stderr,
    )
    return rec.result_dmp_id


def _stored_with(lib: LibraryStore, dmp_id: int, trajectory: Trajectory) -> int | None:
    """The id of a trajectory of DMP ``dmp_id`` with exactly ``trajectory``'s samples."""
    for summary in lib.list_trajectories(dmp_id=dmp_id):
        if summary.n_samples != trajectory.n_samples:
            continue
        stored = lib.get_trajectory(summary.id)
        if (
            tuple(stored.joint_names) == tuple(trajectory.joint_names)
            and np.array_equal(stored.t, trajectory.t)
            and np.array_equal(stored.y, trajectory.y)
        ):
            return summary.id
    return None
