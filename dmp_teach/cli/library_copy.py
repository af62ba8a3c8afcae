"""`dmp-teach library copy --from URL --to URL [--merge]`: a whole library to another place or
backend (an SQLite file to a PostgreSQL server shared by several cells, and back).

Ids, lineage, recordings and content hashes are kept; the target is written in one
transaction (a failed copy leaves it as it was); a target that holds records is refused,
naming what would collide, unless ``--merge`` (:mod:`dmp_teach.storage.transfer`).
"""

from __future__ import annotations

import argparse
from typing import Any

from dmp_teach.cli.common import DB_HELP, print_json

__all__ = ["register"]


def register(cmds: Any) -> None:
    """Add ``copy`` to the ``library`` subcommands ``cmds``."""
    help_ = "copy a whole library (ids, lineage, recordings, content hashes) to another one"
    p: argparse.ArgumentParser = cmds.add_parser("copy", help=help_, description=help_)
    p.add_argument(
        "--from", dest="source", metavar="PATH|URL", required=True, help=f"the source: {DB_HELP}"
    )
    p.add_argument(
        "--to",
        dest="target",
        metavar="PATH|URL",
        required=True,
        help="the target (a file or a postgresql:// URL; made when missing, else it must be "
        "empty unless --merge)",
    )
    p.add_argument(
        "--merge",
        action="store_true",
        help="copy into a library that already holds records: add the records it lacks; a "
        "record under an id it has must be equal there (else nothing is copied)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(
        func=cmd_copy, param_flags={"merge": "--merge", "to": "--to", "path": "--from/--to"}
    )


def cmd_copy(args: argparse.Namespace) -> int:
    """``library copy``."""
    from dmp_teach.storage.transfer import copy_library

    result = copy_library(args.source, args.target, merge=args.merge)
    if args.json:
        print_json(result.to_json())
        return 0
    n = result.copied
    kept = sum(result.kept.values())
    print(
        f"copied {_count(n['dmps'], 'DMP')}, {_count(n['trajectories'], 'trajectory')}, "
        f"{_count(n['corrections'], 'correction')} and {_count(n['sessions'], 'session')} "
        f"({_count(n['session_events'], 'event')}) from {result.source} to "
        f"{'a new library ' if result.created else ''}{result.target}"
        + (f"; {kept} rows were already there, equal" if kept else "")
    )
    return 0


def _count(n: int, one: str) -> str:
    many = "trajectories" if one == "trajectory" else f"{one}s"
    return f"{n} {one if n == 1 else many}"
