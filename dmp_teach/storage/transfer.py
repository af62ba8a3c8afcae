"""Copying a whole library between backends (``dmp-teach library copy --from URL --to URL``).

Every row of every table is copied as it is stored: the ids (so lineage, the links between
DMPs, trajectories, corrections and sessions, and every id a cell wrote down stay true), the
recordings' and parameters' bytes (so every DMP's content hash still holds) and the times. The
rows are read in one snapshot of the source and written in **one transaction** of the target:
a copy that fails (a collision, a lost connection, a full disk, Ctrl-C) leaves the target as it
was; a target library that the copy created is removed again (:func:`copy_library`).

Into a target that already holds records the copy is refused, naming what would collide,
unless ``merge``: then the rows the target lacks are added, and a row whose key the target
already has must be equal there (the same record: an earlier copy of the same library); one
that differs refuses the whole copy, naming it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dmp_teach.errors import StorageError
from dmp_teach.storage.library import Library, locate_library, open_library
from dmp_teach.storage.schema import DEFAULT_TIMEOUT

#: The tables a copy carries (not ``meta``: the target keeps its own identity), in an order
#: that respects their references, each with its key columns and all its columns.
COPIED_TABLES: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    (
        "dmps",
        ("id",),
        (
            "id",
            "name",
            "created_at",
            "parent_id",
            "origin",
            "context",
            "n_dims",
            "n_basis",
            "tau",
            "formulation",
            "robot_model",
            "scenario",
            "operator_note",
            "content_hash",
            "deleted_at",
        ),
    ),
    ("dmp_data", ("dmp_id",), ("dmp_id", "params", "arrays")),
    (
        "trajectories",
        ("id",),
        (
            "id",
            "kind",
            "created_at",
            "dmp_id",
            "joint_names",
            "n_samples",
            "n_dims",
            "duration",
            "source",
            "note",
            "deleted_at",
        ),
    ),
    ("trajectory_data", ("trajectory_id",), ("trajectory_id", "array_keys", "arrays")),
    (
        "corrections",
        ("id",),
        (
            "id",
            "created_at",
            "parent_dmp_id",
            "deficient_id",
            "corrective_id",
            "result_dmp_id",
            "merged_id",
            "record",
        ),
    ),
    (
        "sessions",
        ("id",),
        ("id", "created_at", "updated_at", "state", "ids", "pending_mark", "data"),
    ),
    (
        "session_events",
        ("session_id", "seq"),
        ("session_id", "seq", "at", "name", "from_state", "to_state", "data"),
    ),
)
#: The tables whose ``id`` the backend hands out (they continue after a copy's largest id).
_ID_TABLES = ("dmps", "trajectories", "corrections", "sessions")
#: How a table's rows are named in messages.
_WHAT = {
    "dmps": "DMP",
    "dmp_data": "DMP parameters",
    "trajectories": "trajectory",
    "trajectory_data": "trajectory samples",
    "corrections": "correction",
    "sessions": "session",
    "session_events": "session event",
}


@dataclass(frozen=True)
class CopyResult:
    """What :func:`copy_library` did: rows ``copied`` (added to the target) and ``kept``
    (already there, equal: a merge) per table, and whether the target was ``created``."""

    source: str
    target: str
    copied: dict[str, int] = field(default_factory=dict)
    kept: dict[str, int] = field(default_factory=dict)
    created: bool = False

    def to_json(self) -> dict[str, Any]:
        return {
            "from": self.source,
            "to": self.target,
            "created": self.created,
            "copied": dict(self.copied),
            "kept": dict(self.kept),
        }


def _plain(value: Any) -> Any:
    """A column value as both backends return it (``memoryview`` → ``bytes``)."""
    return bytes(value) if isinstance(value, memoryview | bytearray) else value


def _read_all(lib: Library) -> dict[str, list[tuple[Any, ...]]]:
    """Every row of every copied table, in one snapshot, ordered by key."""
    rows: dict[str, list[tuple[Any, ...]]] = {}
    with lib._db.read() as conn:
        for table, key, cols in COPIED_TABLES:
            rows[table] = [
                tuple(_plain(v) for v in r)
                for r in conn.execute(
                    f"SELECT {', '.join(cols)} FROM {table} ORDER BY {', '.join(key)}"
                ).fetchall()
            ]
    return rows


def _ranges(ids: Sequence[Any]) -> str:
    """``1-5, 9, 12-13`` for ids (keys of one column); other keys listed as they are."""
    if not ids or not all(isinstance(i, int) for i in ids):
        return ", ".join(str(i) for i in ids[:10]) + (", ..." if len(ids) > 10 else "")
    out: list[str] = []
    start = prev = ids[0]
    for i in [*ids[1:], None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        out.append(str(start) if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    shown = out[:8]
    return ", ".join(shown) + (f", ... ({len(ids)} in all)" if len(out) > 8 else "")


def _plan(
    source: dict[str, list[tuple[Any, ...]]],
    target: dict[str, list[tuple[Any, ...]]],
    *,
    merge: bool,
    where: str,
) -> tuple[dict[str, list[tuple[Any, ...]]], dict[str, int]]:
    """The rows to add per table, and how many are kept; refuses as the module says."""
    adds: dict[str, list[tuple[Any, ...]]] = {}
    kept: dict[str, int] = {}
    collisions: list[str] = []
    different: list[str] = []
    for table, key, _cols in COPIED_TABLES:
        n = len(key)
        have = {r[:n]: r for r in target[table]}
        same, differ, new = [], [], []
        for row in source[table]:
            old = have.get(row[:n])
            if old is None:
                new.append(row)
            elif old == row:
                same.append(row[:n])
            else:
                differ.append(row[:n])
        adds[table] = new
        kept[table] = len(same)
        ids = [k[0] if n == 1 else "/".join(map(str, k)) for k in same + differ]
        if ids and table in _ID_TABLES:
            collisions.append(f"{_WHAT[table]} ids {_ranges(sorted(ids))}")
        if differ:
            keys = [k[0] if n == 1 else "/".join(map(str, k)) for k in differ]
            different.append(f"{_WHAT[table]} {_ranges(sorted(keys))}")
    if not merge and any(target.values()):
        held = ", ".join(
            f"{len(target[t])} {_WHAT[t]}{'' if len(target[t]) == 1 else 's'}"
            for t in _ID_TABLES
            if target[t]
        ).replace("trajectorys", "trajectories")
        clash = "; ids that would collide: " + "; ".join(collisions) if collisions else ""
        raise StorageError(
            f"the target library {where} is not empty ({held}){clash}; nothing was copied. "
            f"Copy into an empty library, or merge (--merge) to add the records it lacks "
            f"(records with the same id must then be equal)",
            param="merge",
        )
    if different:
        raise StorageError(
            f"cannot merge into {where}: records with the same id differ there ("
            + "; ".join(different)
            + "); nothing was copied",
            param="merge",
        )
    return adds, kept


def copy_library(
    source_url: str | os.PathLike[str] | None,
    target_url: str | os.PathLike[str] | None,
    *,
    merge: bool = False,
    timeout: float = DEFAULT_TIMEOUT,
) -> CopyResult:
    """Copy every record of the library at ``source_url`` into the one at ``target_url``
    (created when missing), keeping ids, lineage, recordings and content hashes; see the
    module docstring for ``merge`` and atomicity.

    Raises
    ------
    StorageError
        The source is missing or not a library; the target is the source, not empty (without
        ``merge``), holds different records under the same ids, or cannot be written.
    """
    src_where, dst_where = locate_library(source_url), locate_library(target_url)
    if src_where.display == dst_where.display or (
        src_where.file is not None
        and dst_where.file is not None
        and dst_where.file.exists()
        and os.path.samefile(src_where.file, dst_where.file)
    ):
        raise StorageError(
            f"the source and the target are the same library ({src_where.display})", param="to"
        )
    with open_library(source_url, readonly=True, timeout=timeout) as source:
        rows = _read_all(source)
        where = source.location
    existed = dst_where.exists()
    created_file = dst_where.file if not existed else None
    try:
        with open_library(target_url, create=True, timeout=timeout) as target:
            try:
                with target._db.write(f"the copy of {where}") as conn:
                    adds, kept = _plan(rows, _read_all(target), merge=merge, where=target.location)
                    for table, _key, cols in COPIED_TABLES:
                        if adds[table]:
                            marks = ", ".join("?" * len(cols))
                            conn.executemany(
                                f"INSERT INTO {table}({', '.join(cols)}) VALUES ({marks})",
                                adds[table],
                            )
                    target._db.reset_ids(conn, _ID_TABLES)
            except BaseException:
                if not existed and created_file is None:
                    _remove_new_server_library(target)
                raise
            result = CopyResult(
                source=where,
                target=target.location,
                copied={t: len(r) for t, r in adds.items()},
                kept=kept,
                created=not existed,
            )
    except BaseException:
        if created_file is not None:
            _remove_new_file(created_file)
        raise
    return result


def _remove_new_file(path: Path) -> None:
    """The library file a failed copy created (empty: its one transaction was undone)."""
    for suffix in ("", "-wal", "-shm"):
        Path(f"{path}{suffix}").unlink(missing_ok=True)


def _remove_new_server_library(target: Library) -> None:
    """The tables a failed copy created on the server (empty: its transaction was undone)."""
    drop = getattr(target._db, "drop_empty_library", None)
    if drop is not None:
        drop()
