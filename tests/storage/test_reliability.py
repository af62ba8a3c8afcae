"""Crash and concurrency safety of the library, with real processes, on every backend
(an SQLite file, a PostgreSQL database).

* A writer killed with SIGKILL at random moments during a loop of saves leaves a library that
  passes its integrity check and holds every save that reported success (the writer prints
  each id after its commit returned).
* Several processes read and write the same library at the same time (on PostgreSQL they also
  create it at the same time): no save lost, no id given twice.
"""

from __future__ import annotations

import random
import signal
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

from dmp_teach.storage import open_library

WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from dmp_teach.dmp import FORMULATION, Trajectory
    from dmp_teach.storage import open_library

    path, tag, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    rng = np.random.default_rng(abs(hash(tag)) % 2**32)
    lib = open_library(path, timeout=20.0)
    print("ready", flush=True)
    for i in range(count):
        doc = {
            "format": "dmp-teach/dmp", "version": 1, "formulation": FORMULATION,
            "joint_names": [f"q{k}" for k in range(1, 8)], "tau": 1.0 + i,
            "goal": rng.normal(size=7).tolist(), "y0": rng.normal(size=7).tolist(),
            "alpha_z": 25.0, "beta_z": 6.25, "alpha_x": 4.6,
            "centers": np.linspace(1, 0.01, 50).tolist(), "widths": [0.02] * 50,
            "weights": rng.normal(size=(7, 50)).tolist(),
            "scaling": ["goal-start"] * 7, "amplitude": [1.0] * 7, "fit": {},
        }
        rec = lib.add_dmp(doc, name=f"{tag}-{i}", origin="demonstration")
        print(f"dmp {rec.id} {rec.name}", flush=True)
        t = np.arange(500) / 250.0
        tr = lib.add_trajectory(Trajectory(t, rng.normal(size=(500, 7))), dmp_id=rec.id)
        print(f"traj {tr.id} {rec.id}", flush=True)
        if i % 10 == 0:
            lib.list_dmps()
    print("done", flush=True)
    """
)


def _spawn(path: str, tag: str, count: int, script: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, str(script), str(path), tag, str(count)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_sigkill_during_saves_loses_nothing_that_was_reported(
    tmp_path: Path, library_url: str
) -> None:
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    path = library_url
    sqlite = not path.startswith("postgresql:")
    rng = random.Random(1234)
    reported_dmps: dict[int, str] = {}
    reported_trajs: dict[int, int] = {}
    # a server's writers: two at once (they also create the library at once), each killed at
    # its own random moment; the file's: four in turn
    rounds = 4 if sqlite else 2
    started = [] if sqlite else [_spawn(path, f"r{k}", 100_000, script) for k in range(rounds)]
    for round_ in range(rounds):
        proc = started[round_] if started else _spawn(path, f"r{round_}", 100_000, script)
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        lines: list[str] = []
        reader = threading.Thread(target=lines.extend, args=(proc.stdout,))
        reader.start()
        time.sleep(rng.uniform(0.1, 0.7))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        reader.join(timeout=10)
        for line in lines:
            if not line.endswith("\n"):
                continue  # cut off by the kill: not reported
            kind, a, b = line.split()
            if kind == "dmp":
                reported_dmps[int(a)] = b
            else:
                reported_trajs[int(a)] = int(b)
        assert proc.returncode == -signal.SIGKILL
    assert len(reported_dmps) >= 5  # the writer really saved, and was killed mid-loop
    if sqlite:
        with sqlite3.connect(path) as raw:
            assert raw.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        raw.close()
    with open_library(path) as lib:
        assert lib.integrity_check() == "ok"
        stored = {d.id: d.name for d in lib.list_dmps()}
        for id_, name in reported_dmps.items():
            assert stored.get(id_) == name
            assert lib.get_dmp(id_).parameters.n_basis == 50
        for tid, dmp_id in reported_trajs.items():
            assert lib.get_trajectory(tid).dmp_id == dmp_id
        lib.add_dmp(lib.get_dmp(min(stored)).parameters, name="after", origin="import")


def test_two_processes_read_and_write_the_same_library(tmp_path: Path, library_url: str) -> None:
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    path = library_url
    if not path.startswith("postgresql:"):
        open_library(path).close()  # (the server's writers also create it, at the same time)
    procs = [_spawn(path, tag, 25, script) for tag in ("a", "b")]
    with open_library(path, timeout=20.0) as lib:  # a third party reads meanwhile
        seen = 0
        while any(p.poll() is None for p in procs):
            rows = lib.list_dmps()
            assert len(rows) >= seen
            seen = len(rows)
            if rows:
                lib.get_dmp(rows[-1].id)
            time.sleep(0.01)
    for p in procs:
        out, err = p.communicate(timeout=30)
        assert p.returncode == 0, err
        assert out.strip().endswith("done")
    with open_library(path) as lib:
        names = sorted(d.name for d in lib.list_dmps())
        assert names == sorted([f"a-{i}" for i in range(25)] + [f"b-{i}" for i in range(25)])
        trajectories = lib.list_trajectories()
        assert len(trajectories) == 50 and len({t.id for t in trajectories}) == 50
        assert sorted(t.dmp_id for t in trajectories) == sorted(d.id for d in lib.list_dmps())
        assert lib.integrity_check() == "ok"
