"""`dmp-teach library ...`: the DMP library from the command line.

Subcommands (all take ``--db PATH`` and ``--json``)::

    dmp-teach library list [--trash | --all]      id, name, origin, parent, created, size, tau
    dmp-teach library show ID                     parameters and context
    dmp-teach library set ID [--goal q1,... | --goal-pose x,y,z,qw,qx,qy,qz |
                             --goal-shift dx,dy,dz[,rx,ry,rz]] [--tau S] [--name N] [--note TEXT]
                                                  a new version whose parent is ID
    dmp-teach library history ID                  lineage back to the first demonstration
    dmp-teach library export ID -o FILE.json      portable DMP document
    dmp-teach library import FILE.json [--name N] [--as-new]
    dmp-teach library delete ID [--force]         to the trash (refuses while depended on)
    dmp-teach library restore ID                  out of the trash
    dmp-teach library trajectories [--dmp ID] [--kind K]   stored recordings and executions
    dmp-teach library trajectory ID -o FILE.csv   a stored trajectory as CSV (t, joints)
    dmp-teach library info                        file, schema version, record counts
    dmp-teach library copy --from URL --to URL [--merge]   a whole library to another backend

The library is ``--db PATH|URL`` (a file, ``sqlite:///FILE``, or ``postgresql://USER@HOST/DB``),
else ``$DMP_TEACH_DB``, else a file in the user data directory.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.cli import library_copy, recompute
from dmp_teach.cli.common import (
    DB_ENV_VAR,
    accept_negative_values,
    add_db_option,
    add_force_option,
    add_recording_options,
    check_output,
    completes_dmp_ids,
    is_recording_file,
    parse_floats,
    parse_id,
    print_json,
    read_json_file,
    read_recording,
    write_text,
)
from dmp_teach.cli.tables import Col, print_table
from dmp_teach.dmp import write_csv
from dmp_teach.dmp.cartesian_pose import POSE_NAMES, pose_vector, shifted_pose
from dmp_teach.dmp.trajectory import TRAJECTORY_KINDS
from dmp_teach.errors import DmpTeachError, StorageError
from dmp_teach.storage import (
    CorrectionRecord,
    DmpRecord,
    DmpSummary,
    Library,
    LibraryLocation,
    locate_library,
    open_library,
    parse_document,
)
from dmp_teach.storage.text import printable


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add ``library`` and its subcommands to ``sub``."""
    lib = sub.add_parser(
        "library",
        help="the DMP library: list, show, set, history, export, import, delete, restore",
        description=(
            "The DMP library (an SQLite file or a PostgreSQL database: --db PATH|URL, else $"
            f"{DB_ENV_VAR}, else a file in the user data directory)."
        ),
    )
    lib.set_defaults(func=lambda args: _help(lib))
    cmds = lib.add_subparsers(dest="library_command", metavar="SUBCOMMAND")

    def command(name: str, help_: str) -> argparse.ArgumentParser:
        p: argparse.ArgumentParser = cmds.add_parser(name, help=help_, description=help_)
        add_db_option(p)
        p.add_argument("--json", action="store_true", help="machine-readable output")
        return p

    p = command("list", "list the DMPs (id, name, origin, parent, created)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--trash", action="store_true", help="only the deleted (trashed) DMPs")
    group.add_argument("--all", action="store_true", help="also the deleted DMPs")
    p.set_defaults(func=cmd_list)

    p = command("show", "show a DMP's parameters and context")
    completes_dmp_ids(p.add_argument("id", metavar="ID", help="DMP id"))
    p.add_argument(
        "--unverified",
        action="store_true",
        help="show it even if its parameters no longer match their content hash (said on stderr)",
    )
    p.set_defaults(func=cmd_show)

    p = command("set", "store a new version of a DMP (its parent is ID; the old one stays)")
    completes_dmp_ids(p.add_argument("id", metavar="ID", help="DMP id"))
    goal = p.add_mutually_exclusive_group()
    goal.add_argument("--goal", metavar="Q1,Q2,...", help="new goal, one value per joint (rad)")
    goal.add_argument(
        "--goal-pose",
        metavar="X,Y,Z,QW,QX,QY,QZ",
        help="new goal pose of a Cartesian DMP: position (m) and unit quaternion, w first",
    )
    goal.add_argument(
        "--goal-shift",
        metavar="DX,DY,DZ[,RX,RY,RZ]",
        help="a Cartesian DMP's goal moved with its part: by DX,DY,DZ mm and turned by the "
        "rotation vector RX,RY,RZ degrees about the goal point (base-frame axes)",
    )
    p.add_argument("--tau", metavar="S", type=str, help="new duration tau in seconds")
    p.add_argument("--name", help="name of the new version (default: the same name)")
    p.add_argument("--note", help="operator note of the new version")
    accept_negative_values(p)  # --goal -0.5,0.2
    p.set_defaults(func=cmd_set)

    p = command("history", "the lineage of a DMP back to its first demonstration")
    completes_dmp_ids(p.add_argument("id", metavar="ID", help="DMP id"))
    p.set_defaults(func=cmd_history)

    _register_transfers(command)
    recompute.register(command)
    library_copy.register(cmds)


def _register_transfers(command: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """``export``, ``import``, ``delete``, ``restore``, ``trajectories``, ``trajectory``,
    ``info`` (``command(name, help)`` adds a subcommand with ``--db`` and ``--json``)."""
    p = command("export", "write a DMP as a portable JSON document")
    completes_dmp_ids(p.add_argument("id", metavar="ID", help="DMP id"))
    p.add_argument("-o", "--output", metavar="FILE.json", required=True, help="output file")
    add_force_option(p)
    p.set_defaults(func=cmd_export)

    p = command(
        "import",
        "add a DMP document (an export or a `dmp-teach fit` output), or a recording (CSV or "
        "ROS bag) as a demonstration trajectory",
    )
    p.add_argument(
        "file", metavar="FILE", help="FILE.json, or a recording: FILE.csv / .bag / .db3 / .mcap"
    )
    add_recording_options(p)
    add_force_option(p)
    p.add_argument("--name", help="name in the library (default: the exported name / file)")
    p.add_argument(
        "--as-new",
        action="store_true",
        help="add it even if the same parameters are already in the library",
    )
    p.add_argument(
        "--create",
        action="store_true",
        help="make a new library when the file does not exist yet (else that is refused: a "
        "mistyped --db would make an empty library beside the real one)",
    )
    p.set_defaults(func=cmd_import)

    p = command("delete", "move a DMP to the trash (recoverable with `restore`)")
    completes_dmp_ids(p.add_argument("id", metavar="ID", help="DMP id"))
    p.add_argument("--force", action="store_true", help="delete even if other records depend on it")
    p.set_defaults(func=cmd_delete)

    p = command("restore", "take a DMP out of the trash")
    p.add_argument("id", metavar="ID", help="DMP id (of the trash: library list --trash)")
    p.set_defaults(func=cmd_restore)

    p = command("trajectories", "list the stored trajectories (recordings, executions, merged)")
    completes_dmp_ids(
        p.add_argument("--dmp", metavar="ID", default=None, help="only those of this DMP")
    )
    p.add_argument("--kind", default=None, help="only this kind (demonstration, deficient, ...)")
    p.set_defaults(func=cmd_trajectories)

    p = command("trajectory", "write a stored trajectory as a CSV file (t, one column per joint)")
    p.add_argument("id", metavar="ID", help="trajectory id")
    p.add_argument("-o", "--output", metavar="FILE.csv", required=True, help="output file")
    add_force_option(p)
    p.set_defaults(func=cmd_trajectory)

    p = command("info", "the library file, its schema version and record counts")
    p.set_defaults(func=cmd_info)


# -- `--save` for the file commands (fit, modify) ------------------------------------------


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


# -- helpers ---------------------------------------------------------------------------------


def open_db(args: argparse.Namespace, *, create: bool = False) -> Library:
    """The library of ``--db`` (``args.db``), opened for writing; made when ``create``."""
    return open_library(args.db, create=create)


def _open_to_read(args: argparse.Namespace) -> Library:
    """The library opened read-only (a reading command works in a read-only directory)."""
    return open_library(args.db, readonly=True)


def _backend(where: LibraryLocation) -> str:
    return "sqlite" if where.file is not None else "postgresql"


def _count(n: int, one: str, many: str | None = None) -> str:
    """``"1 correction"``, ``"2 corrections"``."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def _when(value: datetime | None) -> str:
    return "" if value is None else value.astimezone().strftime("%Y-%m-%d %H:%M:%S")


def _summary_json(s: DmpSummary) -> dict[str, Any]:
    return s.model_dump(mode="json")


def _record_json(rec: DmpRecord) -> dict[str, Any]:
    return rec.model_dump(mode="json")


_DMP_COLUMNS = (
    Col("ID", justify="right"),
    Col("NAME", flexible=True),
    Col("ORIGIN"),
    Col("PARENT", justify="right"),
    Col("CREATED"),
    Col("JOINTSxBASES"),
    Col("TAU/s", justify="right"),
    Col(""),
)
_TRAJECTORY_COLUMNS = (
    Col("ID", justify="right"),
    Col("KIND"),
    Col("DMP", justify="right"),
    Col("CREATED"),
    Col("SAMPLES", justify="right"),
    Col("JOINTS", justify="right"),
    Col("DURATION/s", justify="right"),
    Col("SOURCE", flexible=True),
)


# -- commands --------------------------------------------------------------------------------


def cmd_list(args: argparse.Namespace) -> int:
    """``library list``."""
    where = locate_library(args.db)
    if not where.exists():
        if args.json:
            print_json([])
        else:
            what = "no file at" if where.file is not None else "no library in"
            print(f"the library is empty ({what} {where.display} yet; `fit ... --save` creates it)")
        return 0
    with _open_to_read(args) as lib:
        rows = lib.list_dmps(include_deleted=args.all, trash=args.trash)
        bad = lib.unreadable_dmps(include_deleted=args.all, trash=args.trash)
    for record in bad:  # the rest is listed; each bad row named (issue 25 item 11)
        print(f"warning: not listed: {printable(record.reason)}", file=sys.stderr)
    status = 1 if bad else 0
    if args.json:
        print_json([_summary_json(r) for r in rows])
        return status
    if not rows:
        print("the trash is empty" if args.trash else f"no DMPs in {where.display}")
        return status
    table = [
        [
            str(r.id),
            printable(r.name),
            r.origin,
            "" if r.parent_id is None else str(r.parent_id),
            _when(r.created_at),
            f"{r.n_dims}x{r.n_basis}",
            f"{r.tau:.3g}",
            "deleted" if r.deleted_at is not None else "",
        ]
        for r in rows
    ]
    print_table(_DMP_COLUMNS, table)
    return status


def cmd_show(args: argparse.Namespace) -> int:
    """``library show ID``."""
    dmp_id = parse_id(args.id)
    with _open_to_read(args) as lib:
        rec = lib.get_dmp(dmp_id, include_deleted=True, verify=not args.unverified)
        kids = [k.id for k in lib.children(dmp_id)]
        made_by = lib.correction_of(dmp_id) if rec.origin == "correction" else None
    if args.unverified and rec.parameters.content_hash() != rec.content_hash:
        print(
            f"warning: DMP {rec.id}'s parameters do not match their content hash: the file was "
            "changed outside dmp-teach or is damaged",
            file=sys.stderr,
        )
    if args.json:
        shown = {**_record_json(rec), "children": kids}
        if made_by is not None:
            shown["correction"] = recompute.correction_json(made_by)
        print_json(shown)
        return 0
    ctx = rec.context
    lines = [
        f"DMP {rec.id}: {printable(rec.name)}" + ("   [in the trash]" if rec.deleted else ""),
        f"  origin    {rec.origin}"
        + ("" if rec.parent_id is None else f" (parent DMP {rec.parent_id})"),
        f"  created   {_when(rec.created_at)}",
    ]
    if kids:
        lines.append(f"  children  {', '.join(map(str, kids))}")
    for label, value in (
        ("robot", ctx.robot_model),
        ("cell", ctx.cell),
        ("scenario", ctx.scenario),
        ("note", ctx.operator_note),
        ("about", ctx.description),
    ):
        if value:
            lines.append(f"  {label:<9} {printable(value)}")
    if made_by is not None:
        lines.append(f"  made by   {recompute.correction_line(made_by)}")
    lines.append("")
    lines.extend(printable(line) for line in rec.to_dmp().summary().split("\n"))
    print("\n".join(lines))
    return 0


def cmd_set(args: argparse.Namespace) -> int:
    """``library set ID ...``."""
    dmp_id = parse_id(args.id)
    goals = (args.goal, args.goal_pose, args.goal_shift)
    if all(v is None for v in (*goals, args.tau, args.name, args.note)):
        raise DmpTeachError(
            "nothing to change: give --goal (or --goal-pose, --goal-shift), --tau, --name "
            "and/or --note"
        )
    goal = None if args.goal is None else parse_floats(args.goal, "--goal")
    tau = None
    if args.tau is not None:
        try:
            tau = float(args.tau)
        except ValueError:
            raise DmpTeachError(
                f"--tau is one number of seconds like 8 (the new duration), got {args.tau!r}"
            ) from None
    with open_db(args) as lib:
        if args.goal_pose is not None or args.goal_shift is not None:
            goal = _pose_goal(lib.get_dmp(dmp_id), args.goal_pose, args.goal_shift)
        new = lib.derive_dmp(dmp_id, goal=goal, tau=tau, name=args.name, note=args.note)
    if args.json:
        print_json(_record_json(new))
    else:
        changed = [
            name
            for name, value in (
                ("goal", goal),
                ("tau", tau),
                ("name", args.name),
                ("note", args.note),
            )
            if value is not None
        ]
        print(f"stored DMP {new.id} ({', '.join(changed)} changed; parent DMP {dmp_id} stays)")
    return 0


def _pose_goal(record: DmpRecord, pose: str | None, shift: str | None) -> np.ndarray:
    """The new goal pose (7,) of ``--goal-pose`` or ``--goal-shift`` for a Cartesian DMP."""
    flag = "--goal-pose" if pose is not None else "--goal-shift"
    if tuple(record.parameters.joint_names) != POSE_NAMES:
        raise DmpTeachError(
            f"{flag} is for a Cartesian DMP (a tool pose goal); DMP {record.id} is a joint DMP "
            f"({record.parameters.formulation}): give its new joint goal with --goal",
            param="goal",
        )
    if pose is not None:
        values = parse_floats(pose, "--goal-pose")
        if values.size != 7:
            raise DmpTeachError(
                f"--goal-pose is 7 numbers x,y,z,qw,qx,qy,qz (m, unit quaternion), got "
                f"{values.size}",
                param="goal",
            )
        return pose_vector(values, "--goal-pose")
    assert shift is not None
    values = parse_floats(shift, "--goal-shift")
    if values.size not in (3, 6):
        raise DmpTeachError(
            f"--goal-shift is dx,dy,dz or dx,dy,dz,rx,ry,rz (mm, degrees), got {values.size} "
            "numbers",
            param="goal",
        )
    return shifted_pose(np.asarray(record.parameters.goal, float), values)


def _correction_line(c: CorrectionRecord) -> str:
    cut = f"cut at sample {c.final_cut}"
    if c.cut_overridden:
        cut += f" (automatic {c.auto_cut}, overridden)"
    else:
        cut += " (automatic)"
    return (
        f"correction {c.id}: deficient trajectory {c.deficient_id}, corrective "
        f"{c.corrective_id}, mark t={c.mark_time:.3f} s (sample {c.mark_sample}), {cut}, "
        f"lambda={c.lam:g}" + (", with limits" if c.limits else "")
    )


def cmd_history(args: argparse.Namespace) -> int:
    """``library history ID``."""
    dmp_id = parse_id(args.id)
    with _open_to_read(args) as lib:
        steps = lib.lineage(dmp_id)
    if args.json:
        print_json([s.model_dump(mode="json") for s in steps])
        return 0
    for step in steps:
        d = step.dmp
        if step.correction is not None:
            print(f"  ↳ {_correction_line(step.correction)}")
        elif d.parent_id is not None:
            print(f"  ↳ {d.origin.replace('_', ' ')} of DMP {d.parent_id}")
        flag = "  [in the trash]" if d.deleted_at is not None else ""
        print(
            f"DMP {d.id}  {printable(d.name)}  ({d.origin}, {_when(d.created_at)}, "
            f"tau {d.tau:.3g} s){flag}"
        )
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """``library export ID -o FILE``."""
    dmp_id = parse_id(args.id)
    out = check_output(
        args.output, inputs=[locate_library(args.db).file], what="DMP file", force=args.force
    )
    with _open_to_read(args) as lib:
        doc = lib.export_dmp(dmp_id)
    write_text(out, json.dumps(doc, indent=2) + "\n", force=args.force)
    if args.json:
        print_json({"id": dmp_id, "file": str(out)})
    else:
        print(f"exported DMP {dmp_id} to {out}")
    return 0


def _open_to_import(args: argparse.Namespace) -> Library:
    """The library to import into: an existing one, or a new one only with ``--create``."""
    where = locate_library(args.db)
    if not getattr(args, "create", False) and not where.exists():
        raise StorageError(
            f"no library at {printable(where.display)}; to make a new one there, add --create "
            "(or give the existing library with --db PATH|URL)",
            param="create",
        )
    return open_library(args.db, create=True)


def cmd_import(args: argparse.Namespace) -> int:
    """``library import FILE``."""
    path = Path(args.file).expanduser()
    if is_recording_file(path):  # a CSV file or a ROS bag: stored as a trajectory
        return import_recording(args, path)
    doc = read_json_file(path)
    name = args.name
    if name is None and not (isinstance(doc, dict) and "library" in doc):
        name = path.stem
    parse_document(doc, str(path))  # a bad document fails before a library is created
    with _open_to_import(args) as lib:
        result = lib.import_dmp(doc, name=name, as_new=args.as_new, what=str(path))
    rec = result.record
    if args.json:
        print_json({"id": rec.id, "created": result.created, "name": rec.name})
    elif result.created:
        print(f"imported {printable(str(path))} as DMP {rec.id} ({printable(rec.name)})")
    else:
        print(
            f"{printable(str(path))} is already in the library as DMP {rec.id} "
            f"({printable(rec.name)}); nothing added "
            f"(use --as-new to add a copy)"
        )
    return 0


def cmd_delete(args: argparse.Namespace) -> int:
    """``library delete ID``."""
    dmp_id = parse_id(args.id)
    with open_db(args) as lib:
        gone = lib.delete_dmp(dmp_id, force=args.force)
    if args.json:
        print_json(_summary_json(gone))
    else:
        print(
            f"moved DMP {dmp_id} ({printable(gone.name)}) to the trash; undo with "
            f"`dmp-teach library restore {dmp_id}`"
        )
    return 0


def cmd_restore(args: argparse.Namespace) -> int:
    """``library restore ID``."""
    dmp_id = parse_id(args.id)
    with open_db(args) as lib:
        back = lib.restore_dmp(dmp_id)
    if args.json:
        print_json(_summary_json(back))
    else:
        print(f"restored DMP {dmp_id} ({printable(back.name)})")
    return 0


def cmd_trajectories(args: argparse.Namespace) -> int:
    """``library trajectories``."""
    where = locate_library(args.db)
    if args.kind is not None and args.kind not in TRAJECTORY_KINDS:
        raise DmpTeachError(
            f"unknown trajectory kind {args.kind!r}; use one of {', '.join(TRAJECTORY_KINDS)}"
        )
    bad = []
    if not where.exists():
        rows = []
    else:
        with _open_to_read(args) as lib:
            dmp_id = None if args.dmp is None else parse_id(args.dmp)
            rows = lib.list_trajectories(dmp_id=dmp_id, kind=args.kind)
            bad = lib.unreadable_trajectories(dmp_id=dmp_id, kind=args.kind)
    for record in bad:  # the rest is listed; each bad row named (issue 25 item 11)
        print(f"warning: not listed: {printable(record.reason)}", file=sys.stderr)
    status = 1 if bad else 0
    if args.json:
        print_json([r.model_dump(mode="json") for r in rows])
        return status
    if not rows:
        print("no trajectories")
        return status
    table = [
        [
            str(r.id),
            r.kind,
            "" if r.dmp_id is None else str(r.dmp_id),
            _when(r.created_at),
            str(r.n_samples),
            str(r.n_dims),
            f"{r.duration:.3f}",
            printable(r.source),
        ]
        for r in rows
    ]
    print_table(_TRAJECTORY_COLUMNS, table)
    return status


def cmd_trajectory(args: argparse.Namespace) -> int:
    """``library trajectory ID -o FILE.csv``."""
    traj_id = parse_id(args.id, "trajectory")
    out = check_output(
        args.output, inputs=[locate_library(args.db).file], what="CSV file", force=args.force
    )
    with _open_to_read(args) as lib:
        traj = lib.get_trajectory(traj_id).to_trajectory()
    write_csv(out, traj, force=args.force)  # the file CLI's CSV format (docs/formats.md)
    if args.json:
        print_json({"id": traj_id, "file": str(out), "n_samples": traj.n_samples})
    else:
        print(f"wrote trajectory {traj_id} ({traj.kind}, {traj.n_samples} samples) to {out}")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """``library info``."""
    where = locate_library(args.db)
    path = where.display
    if not where.exists():
        info: dict[str, Any] = {"path": path, "exists": False, "backend": _backend(where)}
    else:
        with _open_to_read(args) as lib:
            info = {
                "path": path,
                "exists": True,
                "backend": lib.backend,
                "schema_version": lib.schema_version,
                "dmps": len(lib.list_dmps()),
                "trash": len(lib.list_dmps(trash=True)),
                "trajectories": len(lib.list_trajectories()),
                "corrections": len(lib.list_corrections()),
                "sessions": len(lib.list_sessions()),
            }
    if args.json:
        print_json(info)
    elif not info["exists"]:
        print(f"{path}: no library yet (created by the first save)")
    else:
        print(
            f"{path}\n  schema version {info['schema_version']}\n  {_count(info['dmps'], 'DMP')} "
            f"({info['trash']} in the trash), "
            f"{_count(info['trajectories'], 'trajectory', 'trajectories')}, "
            f"{_count(info['corrections'], 'correction')}, "
            f"{_count(info['sessions'], 'session')}"
        )
    return 0


def import_recording(args: argparse.Namespace, path: Path) -> int:
    """``library import REC.csv|REC.bag``: store a recording as a demonstration trajectory
    (no DMP; ``dmp-teach library trajectory ID -o`` gives it back as CSV)."""

    traj = read_recording(path, "demonstration", args)
    with _open_to_import(args) as lib:
        rec = lib.add_trajectory(traj, source=f"file {path.name}", note=args.name or "")
        where = lib.location
    if args.json:
        print_json({"trajectory_id": rec.id, "n_samples": traj.n_samples})
    else:
        print(
            f"imported {path} as demonstration trajectory {rec.id} ({traj.n_samples} samples x "
            f"{traj.n_dims} joints: {', '.join(traj.joint_names)}) in {where}"
        )
    return 0
