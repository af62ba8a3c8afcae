"""Library scale: 10,000 DMPs (7 joints x 50 bases), list and load, against a naive peer.

Peer: the same records as one JSON file per DMP in a directory (``<id>.json``, the record's
``model_dump(mode="json")``) — what one writes first. Listing the peer reads and parses every
file; loading one reads and parses one file (``json.load`` only: no validation, which favours
the peer; ours validates every record it returns). Saving: our durable commit (WAL,
``synchronous=FULL``) against the peer writing a temporary file, ``fsync`` and ``rename``.

Targets (issue 3): list in under 200 ms, load one in under 5 ms.

The same records on PostgreSQL (issue 24: ``library list`` of 10,000 DMPs in under 500 ms), on
a throwaway server this benchmark starts (``tests/storage/pgserver.py``: unix socket, test
settings) and fills with ``library copy`` of the SQLite file; the rows say "(PostgreSQL)" and
have SQLite's figure as their peer. Left out, with a line on stderr, where there is no server
binary or no psycopg.
"""

from __future__ import annotations

import json
import os
import random
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from common import Row, best_time

from dmp_teach.dmp import DMP
from dmp_teach.storage import Library

N_DMPS = 10_000
N_DIMS = 7
N_BASIS = 50


def _base_dmp() -> DMP:
    t = np.linspace(0.0, 10.0, 2501)
    y = np.sin(np.outer(t / 10.0 * np.pi, np.arange(1, N_DIMS + 1) * 0.3)) + 0.1 * t[:, None]
    return DMP.fit(t, y, n_basis=N_BASIS)


def _populate(lib: Library, peer: Path, n: int) -> None:
    base = _base_dmp()
    rng = np.random.default_rng(0)
    with lib.transaction():
        for i in range(n):
            dmp = base.with_goal(np.asarray(base.goal) + rng.normal(scale=0.01, size=N_DIMS))
            rec = lib.add_dmp(
                dmp,
                name=f"motion {i}",
                origin="demonstration" if i % 3 == 0 else "correction",
                parent_id=None if i % 3 == 0 else i,
                context={"robot_model": "arm7", "scenario": "A" if i % 2 else "B"},
            )
            (peer / f"{rec.id}.json").write_text(json.dumps(rec.model_dump(mode="json")))


def _peer_list(peer: Path) -> list[dict[str, object]]:
    out = []
    for path in sorted(peer.glob("*.json"), key=lambda p: int(p.stem)):
        with path.open() as fh:
            doc = json.load(fh)
        out.append(
            {k: doc[k] for k in ("id", "name", "origin", "parent_id", "created_at", "deleted_at")}
        )
    return out


def _peer_load(peer: Path, id_: int) -> dict[str, object]:
    with (peer / f"{id_}.json").open() as fh:
        doc: dict[str, object] = json.load(fh)
    return doc


def _peer_save(peer: Path, doc: dict[str, object], id_: int) -> None:
    tmp = peer / f".{id_}.tmp"
    with tmp.open("w") as fh:
        json.dump(doc, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, peer / f"{id_}.json")


def _dir_size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.iterdir())


def run(quick: bool) -> list[Row]:
    """Rows: list all, load one, save one (durable), size on disk."""
    n = 2_000 if quick else N_DMPS
    repeat = 3 if quick else 7
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="bench-storage-") as tmp:
        root = Path(tmp)
        peer = root / "json-per-dmp"
        peer.mkdir()
        db = root / "library.sqlite3"
        with Library.open(db) as lib:
            t0 = time.perf_counter()
            _populate(lib, peer, n)
            print(f"  populated {n} DMPs in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
            assert len(lib.list_dmps()) == n and len(_peer_list(peer)) == n

            ours = best_time(lib.list_dmps, repeat=repeat)
            theirs = best_time(lambda: _peer_list(peer), repeat=repeat)
            rows.append(
                Row(
                    f"storage: list {n:,} DMPs (summaries)",
                    "ms",
                    ours * 1e3,
                    theirs * 1e3,
                    "JSON file per DMP",
                    theirs / ours,
                    "< 200 ms",
                    ours < 0.200,
                )
            )

            def open_and_list() -> None:
                with Library.open(db) as fresh:
                    fresh.list_dmps()

            ours = best_time(open_and_list, repeat=repeat)
            rows.append(
                Row(
                    f"storage: open the file + list {n:,} (what `library list` does)",
                    "ms",
                    ours * 1e3,
                    theirs * 1e3,
                    "JSON file per DMP",
                    theirs / ours,
                    "< 200 ms",
                    ours < 0.200,
                )
            )

            ids = random.Random(1).sample(range(1, n + 1), 200)
            ours = best_time(lambda: [lib.get_dmp(i) for i in ids], repeat=repeat) / len(ids)
            theirs = best_time(lambda: [_peer_load(peer, i) for i in ids], repeat=repeat) / len(ids)
            rows.append(
                Row(
                    f"storage: load one DMP ({N_DIMS}x{N_BASIS}, validated)",
                    "ms",
                    ours * 1e3,
                    theirs * 1e3,
                    "JSON file, json.load",
                    theirs / ours,
                    "< 5 ms",
                    ours < 0.005,
                )
            )

            ours = best_time(lambda: [lib.get_dmp(i).to_dmp() for i in ids[:50]], repeat=repeat)
            theirs = best_time(
                lambda: [DMP.from_dict(_peer_load(peer, i)["parameters"]) for i in ids[:50]],  # type: ignore[arg-type]
                repeat=repeat,
            )
            rows.append(
                Row(
                    "storage: load one + rebuild the DMP",
                    "ms",
                    ours / 50 * 1e3,
                    theirs / 50 * 1e3,
                    "JSON file + from_dict",
                    theirs / ours,
                    "",
                    None,
                )
            )

            template = lib.get_dmp(1)
            doc = template.model_dump(mode="json")
            counter = iter(range(10**9))
            n_save = 20 if quick else 50
            ours = best_time(
                lambda: lib.add_dmp(template.parameters, name="s", origin="import"),
                repeat=3,
                number=n_save,
            )
            theirs = best_time(
                lambda: _peer_save(peer, doc, 10**6 + next(counter)), repeat=3, number=n_save
            )
            rows.append(
                Row(
                    "storage: save one DMP (durable: fsync)",
                    "ms",
                    ours * 1e3,
                    theirs * 1e3,
                    "JSON tmp+fsync+rename",
                    theirs / ours,
                    "",
                    None,
                )
            )
        lib_bytes = db.stat().st_size + sum(
            Path(f"{db}{s}").stat().st_size for s in ("-wal",) if Path(f"{db}{s}").exists()
        )
        rows.append(
            Row(
                f"storage: size on disk ({n:,} DMPs)",
                "MB",
                lib_bytes / 1e6,
                _dir_size(peer) / 1e6,
                "JSON files",
                None,
                "",
                None,
            )
        )
        rows += _postgres_rows(db, rows, n, repeat)
    return rows


def _postgres_rows(db: Path, sqlite_rows: list[Row], n: int, repeat: int) -> list[Row]:
    """The list / open+list / load / save rows on PostgreSQL beside SQLite's."""
    try:
        import psycopg  # noqa: F401

        from tests.storage.pgserver import running_server, server_binaries
    except ImportError:
        print("  PostgreSQL rows left out: no psycopg", file=sys.stderr)
        return []
    if server_binaries() is None:
        print("  PostgreSQL rows left out: no server binaries", file=sys.stderr)
        return []
    from dmp_teach.storage import open_library
    from dmp_teach.storage.transfer import copy_library

    sqlite_ms = {r.name: r.ours for r in sqlite_rows}
    rows: list[Row] = []
    with running_server(durable=True) as server:  # fsync on: commits as in a cell
        url = server.new_database()
        t0 = time.perf_counter()
        copy_library(db, url)
        took = time.perf_counter() - t0
        print(f"  copied {n} DMPs to PostgreSQL in {took:.1f} s", file=sys.stderr)
        with open_library(url) as lib:
            assert len(lib.list_dmps()) >= n

            def open_and_list() -> None:
                with open_library(url, readonly=True) as fresh:
                    fresh.list_dmps()

            ids = random.Random(1).sample(range(1, n + 1), 200)
            template = lib.get_dmp(1)
            # (our row, SQLite's row, what is timed, calls per run, target, bound in s)
            cases: list[tuple[str, str, Callable[[], object], int, str, float | None]] = [
                (
                    f"list {n:,} DMPs (summaries)",
                    f"storage: list {n:,} DMPs (summaries)",
                    lib.list_dmps,
                    1,
                    "< 500 ms",
                    0.500,
                ),
                (
                    f"connect + list {n:,} (what `library list` does)",
                    f"storage: open the file + list {n:,} (what `library list` does)",
                    open_and_list,
                    1,
                    "< 500 ms",
                    0.500,
                ),
                (
                    f"load one DMP ({N_DIMS}x{N_BASIS}, validated)",
                    f"storage: load one DMP ({N_DIMS}x{N_BASIS}, validated)",
                    lambda: [lib.get_dmp(i) for i in ids],
                    len(ids),
                    "< 5 ms",
                    0.005,
                ),
                (
                    "save one DMP (durable: fsync on the server)",
                    "storage: save one DMP (durable: fsync)",
                    lambda: lib.add_dmp(template.parameters, name="s", origin="import"),
                    1,
                    "",
                    None,
                ),
            ]
            for name, theirs, fn, per, target, bound in cases:
                ours = best_time(fn, repeat=repeat) / per
                peer = sqlite_ms.get(theirs)
                rows.append(
                    Row(
                        f"storage (PostgreSQL): {name}",
                        "ms",
                        ours * 1e3,
                        peer,
                        "SQLite, same records",
                        None if peer is None else peer / (ours * 1e3),
                        target,
                        None if bound is None else ours < bound,
                    )
                )
    return rows


if __name__ == "__main__":
    from common import format_table

    print(format_table(run("--quick" in sys.argv)))
