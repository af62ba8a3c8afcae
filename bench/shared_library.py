"""Measure the shared PostgreSQL library's "done when" (issue 24 items 1-3) on a throwaway
server; prints one line per check and exits 1 if any fails. Not part of the suite (minutes).

Usage::

    .venv/bin/python bench/shared_library.py [--writers 8] [--saves 100] [--skip-demo]

1. ``--writers`` processes x ``--saves`` ``dmp-teach fit DEMO.csv -o OUT --save --db URL`` at
   once (each process calls the command's entry point ``dmp_teach.cli.main`` in a loop: the
   command's whole path, without 800 interpreter starts): every reported save listed, none
   lost, no id twice; then the same with every writer SIGKILLed at a random moment: every
   reported save present, each DMP with its demonstration, the library's check ``ok``.
2. Cell A (one process) ``fit --save``; cell B (another process) ``modify --parent``;
   ``library history`` in two more processes shows the same lineage.
3. ``library copy`` SQLite -> PostgreSQL -> SQLite of a headless ``dmp-teach demo``'s
   library: every DMP's content hash and lineage equal (and every row of every table).
"""

from __future__ import annotations

import argparse
import json
import random
import re
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dmp_teach.dmp import Trajectory, write_csv  # noqa: E402
from dmp_teach.storage import open_library  # noqa: E402
from dmp_teach.storage.transfer import _read_all  # noqa: E402
from tests.storage.pgserver import running_server  # noqa: E402

CLI = [sys.executable, "-m", "dmp_teach"]
SAVED = re.compile(r"^saved DMP (\d+) \((w\d+-\d+)\)")

WRITER = textwrap.dedent(
    """
    import sys
    from dmp_teach.cli import main
    url, demo, out, tag, count = sys.argv[1:6]
    for i in range(int(count)):
        argv = ["fit", demo, "-o", out, "--save", "--db", url, "--name", f"{tag}-{i}"]
        assert main(argv) == 0
    """
)


def _demo_csv(path: Path) -> None:
    t = np.arange(0, 500) * 0.004
    write_csv(path, Trajectory(t, np.c_[np.sin(t), 0.3 * t, np.cos(t)], ("a", "b", "c")))


def _writers(url: str, tmp: Path, n: int, saves: int, kill: bool) -> dict[int, str]:
    """Start ``n`` writers; with ``kill`` SIGKILL each at a random moment. The saves they
    reported (id -> name)."""
    demo = tmp / "demo.csv"
    script = tmp / "writer.py"
    script.write_text(WRITER)
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                str(script),
                url,
                str(demo),
                str(tmp / f"w{k}.json"),
                f"w{k}",
                str(saves),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for k in range(n)
    ]
    lines: list[list[str]] = [[] for _ in procs]
    readers = [
        threading.Thread(target=lines[k].extend, args=(p.stderr,), daemon=True)
        for k, p in enumerate(procs)
    ]
    for r in readers:
        r.start()
    if kill:  # each writer at a random moment of its loop: after 1-40 saves, + 0-0.5 s
        rng = random.Random(24)
        after = [rng.randint(1, min(40, saves)) for _ in procs]
        extra = [rng.uniform(0.0, 0.5) for _ in procs]
        alive = set(range(len(procs)))
        while alive:
            for k in sorted(alive):
                if sum(1 for ln in lines[k] if ln.startswith("saved")) >= after[k]:
                    time.sleep(extra[k])
                    procs[k].send_signal(signal.SIGKILL)
                    alive.discard(k)
                elif procs[k].poll() is not None:
                    alive.discard(k)
            time.sleep(0.01)
    reported: dict[int, str] = {}
    for k, p in enumerate(procs):
        p.wait(timeout=1800)
        readers[k].join(timeout=60)
        if not kill and p.returncode != 0:
            raise SystemExit(f"a writer failed: {''.join(lines[k])[-2000:]}")
        for line in lines[k]:
            m = SAVED.match(line)
            if m and line.endswith("\n"):
                reported[int(m.group(1))] = m.group(2)
    return reported


def check_writers(url: str, tmp: Path, n: int, saves: int) -> list[tuple[str, bool, str]]:
    out = []
    _demo_csv(tmp / "demo.csv")
    t0 = time.perf_counter()
    reported = _writers(url, tmp, n, saves, kill=False)
    wall = time.perf_counter() - t0
    with open_library(url, readonly=True) as lib:
        rows = lib.list_dmps()
        ids = [d.id for d in rows]
        names = [d.name for d in rows]
    want = {f"w{k}-{i}" for k in range(n) for i in range(saves)}
    ok = (
        len(rows) == n * saves
        and len(set(ids)) == len(ids)
        and set(names) == want
        and len(set(names)) == len(names)
        and all(dict(zip(ids, names, strict=True)).get(i) == name for i, name in reported.items())
        and len(reported) == n * saves
    )
    lost = len(want - set(names))
    out.append(
        (
            f"{n} processes x {saves} fit --save at once: {len(rows)} listed, {lost} lost, "
            f"{len(ids) - len(set(ids))} duplicated ids, {len(names) - len(set(names))} "
            f"duplicated names ({wall:.1f} s wall)",
            ok,
            "",
        )
    )
    return out


def check_killed(url: str, tmp: Path, n: int, saves: int) -> tuple[str, bool, str]:
    _demo_csv(tmp / "demo.csv")
    reported = _writers(url, tmp, n, saves, kill=True)
    with open_library(url) as lib:
        stored = {d.id: d.name for d in lib.list_dmps()}
        present = all(stored.get(i) == name for i, name in reported.items())
        linked = all(len(lib.list_trajectories(dmp_id=i)) == 1 for i in stored)
        orphans = [t.id for t in lib.list_trajectories() if t.dmp_id is None]
        check = lib.integrity_check()
        after = lib.add_dmp(lib.get_dmp(min(stored)).parameters, name="after", origin="import")
    ok = present and linked and not orphans and check == "ok" and after.id > max(stored)
    return (
        f"{n} writers SIGKILLed at random moments: {len(reported)} saves reported, all present: "
        f"{present}; {len(stored)} stored, each with its demonstration: {linked}; orphan "
        f"recordings: {len(orphans)}; integrity: {check}",
        ok,
        "",
    )


def check_cells(url: str, tmp: Path) -> tuple[str, bool, str]:
    t = np.arange(0, 750) * 0.004
    write_csv(
        tmp / "cellA.csv", Trajectory(t, np.c_[np.sin(t), 0.3 * t, np.cos(t)], ("a", "b", "c"))
    )
    db = ["--db", url]
    a = subprocess.run(
        [*CLI, "fit", str(tmp / "cellA.csv"), "-o", str(tmp / "a.json"), "--save", *db],
        capture_output=True,
        text=True,
    )
    m = re.search(r"saved DMP (\d+)", a.stderr)
    assert a.returncode == 0 and m, a.stderr
    parent = m.group(1)
    from dmp_teach.dmp import DMP

    dmp = DMP.from_dict(json.loads((tmp / "a.json").read_text()))
    deficient = dmp.rollout(0.004).with_kind("deficient")
    k = 400
    back = deficient.y[::-1][: deficient.n_samples - k]
    fwd = deficient.y[k] + np.linspace(0, 1, 250)[:, None] * np.array([0.05, -0.04, 0.03])
    y_c = np.vstack([back, fwd[1:]])
    write_csv(tmp / "def.csv", deficient)
    write_csv(tmp / "cor.csv", Trajectory(np.arange(y_c.shape[0]) * 0.004, y_c, ("a", "b", "c")))
    b = subprocess.run(
        [
            *CLI,
            "modify",
            "--deficient",
            str(tmp / "def.csv"),
            "--corrective",
            str(tmp / "cor.csv"),
            "--mark-time",
            f"{(back.shape[0] - 1) * 0.004:.3f}",
            "-o",
            str(tmp / "b.json"),
            "--parent",
            parent,
            "--note",
            "cell B",
            *db,
        ],
        capture_output=True,
        text=True,
    )
    m = re.search(r"saved DMP (\d+)", b.stderr)
    assert b.returncode == 0 and m, b.stderr
    child = m.group(1)
    views = [
        subprocess.run(
            [*CLI, "library", "history", child, "--json", *db], capture_output=True, text=True
        ).stdout
        for _ in range(2)
    ]
    steps = json.loads(views[0])
    lineage = [s["dmp"]["id"] for s in steps]
    ok = views[0] == views[1] and lineage == [int(parent), int(child)] and steps[1]["correction"]
    return (
        f"cell A saved DMP {parent}, cell B corrected it into DMP {child}; library history from "
        f"two other processes: lineage {lineage}, identical: {views[0] == views[1]}",
        bool(ok),
        "",
    )


def check_copy(server_url: str, tmp: Path) -> tuple[str, bool, str]:
    demo = tmp / "demo-A"
    d = subprocess.run([*CLI, "demo", "--out", str(demo)], capture_output=True, text=True)
    assert d.returncode == 0, d.stderr
    first = str(demo / "library.sqlite3")
    back = str(tmp / "back.sqlite3")
    for src, dst in ((first, server_url), (server_url, back)):
        c = subprocess.run(
            [*CLI, "library", "copy", "--from", src, "--to", dst], capture_output=True, text=True
        )
        assert c.returncode == 0, c.stderr

    def view(url: str) -> tuple[object, ...]:
        with open_library(url, readonly=True) as lib:
            dmps = lib.list_dmps(include_deleted=True)
            hashes = {d.id: lib.get_dmp(d.id, include_deleted=True).content_hash for d in dmps}
            lineage = {
                d.id: [
                    (s.dmp.id, s.correction.id if s.correction else None) for s in lib.lineage(d.id)
                ]
                for d in dmps
            }
            return hashes, lineage, _read_all(lib)

    a, b, c = view(first), view(server_url), view(back)
    ok = a == b == c
    return (
        f"library copy SQLite -> PostgreSQL -> SQLite of a demo's library: {len(a[0])} DMPs, "
        f"content hashes equal: {a[0] == b[0] == c[0]}, lineage equal: {a[1] == b[1] == c[1]}, "
        f"every row equal: {a[2] == b[2] == c[2]}",
        ok,
        "",
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--writers", type=int, default=8)
    parser.add_argument("--saves", type=int, default=100)
    parser.add_argument("--skip-demo", action="store_true", help="leave out check 3")
    parser.add_argument(
        "--checks", default="writers,killed,cells,copy", help="which (comma-separated)"
    )
    args = parser.parse_args()
    checks = set(args.checks.split(","))
    if args.skip_demo:
        checks.discard("copy")
    results: list[tuple[str, bool, str]] = []
    with running_server() as server, tempfile.TemporaryDirectory(prefix="shared-lib-") as t:
        tmp = Path(t)
        if "writers" in checks:
            results += check_writers(server.new_database(), tmp, args.writers, args.saves)
            print(results[-1][0], flush=True)
        if "killed" in checks:
            results.append(check_killed(server.new_database(), tmp, args.writers, args.saves))
            print(results[-1][0], flush=True)
        if "cells" in checks:
            results.append(check_cells(server.new_database(), tmp))
            print(results[-1][0], flush=True)
        if "copy" in checks:
            results.append(check_copy(server.new_database(), tmp))
            print(results[-1][0], flush=True)
    failed = [r for r in results if not r[1]]
    print(f"{len(results) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
