"""Hostile inputs and outputs of the file commands (issue 11 items 3-8).

Runaway inputs run in a subprocess with its address space capped at 1.5 GB
(``resource.setrlimit(RLIMIT_AS)``) and a bound on the CPU time of each: each must be refused
with one line before any work. Outputs: replaced whole (a full disk leaves the old file), never
through a symlink, read-only files kept unless ``--force``, nothing written by a failed command.
"""

from __future__ import annotations

import errno
import json
import os
import re
import sqlite3
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach import fsutil
from dmp_teach.cli import main
from dmp_teach.dmp import DMP, write_csv
from dmp_teach.storage.sqlite import SqliteConnection

from .conftest import scenario_a_pair, smooth_demo

CAP_BYTES = 1_500_000_000
CPU_SECONDS = 15.0  # CPU time of one refusal (the imports of a command included)

#: The commands of ``sys.argv[1]`` (a JSON list of argument lists), one after the other in one
#: process under the memory cap, each as ``dmp-teach ARGS`` would run it: its exit status, the CPU
#: time it took, and what it wrote to the process's stderr (file descriptor 2, between the
#: markers) -- one interpreter start and one import of dmp-teach for all of them.
_CAPPED = f"""\
import json, os, resource, sys, traceback
resource.setrlimit(resource.RLIMIT_AS, ({CAP_BYTES}, {CAP_BYTES}))
from dmp_teach.cli import main
done = []
for i, argv in enumerate(json.loads(sys.argv[1])):
    sys.stderr.flush()
    os.write(2, ("\\0case %d\\n" % i).encode())
    before = resource.getrusage(resource.RUSAGE_SELF)
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    except BaseException:
        traceback.print_exc()
        code = 1
    sys.stderr.flush()
    after = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    done.append([code, cpu])
with open(sys.argv[2], "w") as fh:
    json.dump(done, fh)
"""


_MAIN = "import sys\nfrom dmp_teach.cli import main\nsys.exit(main(sys.argv[1:]))\n"


def run_capped(commands: list[list[str]], cwd: Path) -> list[tuple[int, str, float]]:
    """``dmp-teach ARGS`` for each of ``commands`` in one subprocess under the memory cap:
    (exit code, stderr, CPU s) of each."""
    results = cwd / "capped-results.json"
    proc = subprocess.run(
        [sys.executable, "-c", _CAPPED, json.dumps(commands), str(results)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0 and results.exists(), proc.stderr[-2000:]
    done: list[Any] = json.loads(results.read_text())
    results.unlink()
    errs = re.split(r"\x00case \d+\n", proc.stderr)
    assert errs[0] == "" and len(errs) == len(commands) + 1 == len(done) + 1, proc.stderr
    return [(code, err, cpu) for (code, cpu), err in zip(done, errs[1:], strict=True)]


def _csv(path: Path, t: np.ndarray, y: np.ndarray) -> Path:
    rows = np.column_stack([t, y])
    names = ",".join(f"q{j + 1}" for j in range(y.shape[1]))
    path.write_text(f"t,{names}\n" + "".join(",".join(map(repr, r)) + "\n" for r in rows.tolist()))
    return path


def _motion(seconds: float = 10.0, rate: float = 250.0, n_dims: int = 2) -> tuple:
    t = np.arange(int(seconds * rate) + 1) / rate
    s = (1 - np.cos(np.pi * t / t[-1])) / 2
    return t, np.outer(s, np.linspace(0.3, 0.8, n_dims))


def _runaway_inputs(tmp: Path) -> None:
    t, y = _motion()
    gap = t.copy()
    gap[1500:] += 1e6  # one bad timestamp: a 1e6 s gap
    _csv(tmp / "gap.csv", gap, y)
    ms = t.copy()
    ms[-1] = 10_000.0  # the last timestamp in ms
    _csv(tmp / "ms.csv", ms, y)
    burst = (np.arange(t.shape[0]) // 3) * 0.004 + (np.arange(t.shape[0]) % 3) * 1e-6
    _csv(tmp / "burst.csv", burst, y)
    slow_bursts = (np.arange(t.shape[0]) // 3) * 1.2 + (np.arange(t.shape[0]) % 3) * 1e-6
    _csv(tmp / "bursts_1000s.csv", slow_bursts, y)  # 1000 s at a median 1 MHz: 1e9 samples
    _csv(tmp / "huge_t.csv", t * 1e300, y)
    long_t, long_y = _motion(seconds=60.0)
    _csv(tmp / "long.csv", long_t, long_y)
    with (tmp / "huge.csv").open("w") as fh:  # 200 MiB, sparse: no disk used
        fh.write("t,q1\n0,0\n")
        fh.truncate(200 * 2**20)
    with (tmp / "huge.json").open("w") as fh:
        fh.write("{}")
        fh.truncate(100 * 2**20)
    many = np.arange(260_000) / 1000.0
    _csv(tmp / "many.csv", many, np.zeros((many.shape[0], 1)))
    (tmp / "d.json").write_text(json.dumps(DMP.fit_trajectory(smooth_demo(n_dims=2)).to_dict()))


RUNAWAY = [
    (["fit", "gap.csv"], "pass between samples 1499 and 1500"),
    (["fit", "ms.csv"], "9990 s pass between samples"),
    (["fit", "burst.csv"], "median sample rate is 1e+06 Hz"),
    (["fit", "huge_t.csv"], "timestamps reach 1e+301 s"),
    (["fit", "long.csv", "--basis", "2000"], "design matrix"),
    (["fit", "huge.csv"], "200 MiB is larger than the 128 MiB"),
    (["fit", "many.csv"], "more than 250000 samples"),
    (["rollout", "huge.json"], "too large for a DMP document"),
    (["rollout", "d.json", "--dt", "1.5e-6", "--duration", "60"], "4e+07 samples x 2 joints"),
    (["rollout", "d.json", "--tau", "1e300"], "2.5e+302 samples x 2 joints"),
    (["rollout", "d.json", "--duration", "1e300", "--dt", "1e-300"], "more than 1e308 samples"),
    # lifted bounds meet the memory cap: still one line
    (["fit", "bursts_1000s.csv", "--force"], "out of memory"),
]


@pytest.mark.slow
def test_runaway_inputs_are_refused_before_any_work(tmp_path: Path) -> None:
    _runaway_inputs(tmp_path)
    outs = [
        f"out{i}.{'csv' if argv[0] == 'rollout' else 'json'}" for i, (argv, _) in enumerate(RUNAWAY)
    ]
    commands = [[*argv, "-o", out] for (argv, _), out in zip(RUNAWAY, outs, strict=True)]
    done = run_capped(commands, tmp_path)
    failures = []
    for (argv, message), out, (code, err, cpu) in zip(RUNAWAY, outs, done, strict=True):
        ok = (
            code == 2
            and err.count("\n") == 1
            and message in err
            and "Traceback" not in err
            and not re.search(r"\d{20}", err)
            and not (tmp_path / out).exists()
            and cpu < CPU_SECONDS
        )
        if not ok:
            failures.append(f"{argv}: exit {code}, {cpu:.1f} s CPU: {err[-400:]}")
    assert not failures, "\n".join(failures)


def test_a_too_long_bag_topic_is_refused_before_decoding(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dmp_teach import rosbag
    from dmp_teach.dmp.trajectory import RecordingLimits
    from dmp_teach.errors import InvalidTrajectory

    from ..bagfiles import motion, write_bag

    bag = write_bag(tmp_path / "r.bag", {"/js": motion(300)}, ros=1)
    monkeypatch.setattr(rosbag, "RECORDING_LIMITS", RecordingLimits(max_grid_samples=100))
    with pytest.raises(InvalidTrajectory, match="/js has 300 messages; at most 100") as info:
        rosbag.read_joint_states(bag)
    assert info.value.param == "force"
    assert rosbag.read_joint_states(bag, force=True).n_samples == 300


# -- tracebacks for user mistakes become one line (item 7) -----------------------------------


def _one_line(capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err, err


def test_tracebacks_become_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, y = _motion(2.0)
    _csv(tmp_path / "huge_t.csv", t * 1e300, y)  # OverflowError in the smoothing before
    _one_line(capsys, ["fit", str(tmp_path / "huge_t.csv"), "-o", "x.json"], "timestamps reach")
    wide = tmp_path / "cell.csv"
    wide.write_text("t,a\n0," + "1" * 200_000 + "\n")  # _csv.Error: field larger than limit
    _one_line(capsys, ["fit", str(wide), "-o", "x.json"], "line 2: not a trajectory CSV")
    header = tmp_path / "header.csv"
    header.write_text("t," + "a" * 200_000 + "\n0,1\n")
    _one_line(capsys, ["fit", str(header), "-o", "x.json"], "line 1: not a trajectory CSV")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)  # RecursionError in json
    digits = tmp_path / "digits.json"
    digits.write_text('{"tau": ' + "1" * 5000 + "}")  # int-digits ValueError in json
    db = str(tmp_path / "lib.db")
    for doc, message in ((deep, "nested too deeply"), (digits, "4300 digits")):
        _one_line(capsys, ["rollout", str(doc), "-o", str(tmp_path / "r.csv")], message)
        _one_line(capsys, ["library", "import", str(doc), "--db", db], message)
    assert not (tmp_path / "r.csv").exists() and not (tmp_path / "lib.db").exists()


def test_memory_error_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import dmp_teach.workflow.steps as steps

    def no_memory(*args: object, **kwargs: object) -> None:
        raise MemoryError

    write_csv(tmp_path / "demo.csv", smooth_demo(n_dims=2))
    monkeypatch.setattr(steps, "fit_primitive", no_memory)  # `fit` fits through the steps
    _one_line(capsys, ["fit", str(tmp_path / "demo.csv"), "-o", "x.json"], "out of memory")


# -- messages (item 8) --------------------------------------------------------------------------


def test_negative_first_values_are_values(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    save = tmp_path / "d.json"
    save.write_text(json.dumps(DMP.fit_trajectory(smooth_demo(n_dims=2)).to_dict()))
    out = tmp_path / "r.csv"
    argv = ["rollout", str(save), "-o", str(out), "--goal", "-0.5,0.2", "--start", "-.1,-1e-2"]
    # 1.5 tau: with the default (Hoffmann et al.) scaling a goal change of 1 rad is reached to
    # 2.5 % at t = tau and to 0.25 % at 1.5 tau (dmp_teach.dmp.model, "Goal changes")
    argv += ["--duration", "15"]
    assert main(argv) == 0
    rows = out.read_text().splitlines()
    start = np.array([float(v) for v in rows[1].split(",")[1:]])
    assert np.allclose(start, [-0.1, -0.01], atol=1e-12)
    goal = np.array([float(v) for v in rows[-1].split(",")[1:]])
    assert np.allclose(goal, [-0.5, 0.2], atol=1e-2)
    demo = tmp_path / "demo.csv"
    write_csv(demo, smooth_demo(n_dims=2))
    db = str(tmp_path / "lib.db")
    assert main(["fit", str(demo), "-o", str(tmp_path / "f.json"), "--db", db, "--save"]) == 0
    assert main(["library", "set", "1", "--db", db, "--goal", "-0.5,0.2", "--json"]) == 0
    capsys.readouterr()
    assert main(["library", "show", "2", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["parameters"]["goal"] == [-0.5, 0.2]


def test_rollout_length_messages(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    save = tmp_path / "d.json"
    save.write_text(json.dumps(DMP.fit_trajectory(smooth_demo(n_dims=2)).to_dict()))
    base = ["rollout", str(save), "-o", str(tmp_path / "r.csv")]
    assert main([*base, "--tau", "1e-12"]) == 2
    err = capsys.readouterr().err
    assert "--tau 1e-12 s is shorter than one sample period" in err
    assert "smaller dt" not in err and "at least 0.008 s" in err
    assert main([*base, "--tau", "1e300"]) == 2
    err = capsys.readouterr().err
    assert "2.5e+302 samples" in err and not re.search(r"\d{10}", err)


def test_non_finite_fit_names_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, y = _motion(2.0)
    big = _csv(tmp_path / "big.csv", t, y * 1e308)
    _one_line(capsys, ["fit", str(big), "-o", "x.json"], f"{big}: positions reach 8e+307")
    _one_line(capsys, ["fit", str(big), "-o", "x.json", "--force"], f"{big}: ")


# -- outputs never destroy, clobber or follow links (items 3, 4, 5) --------------------------


def _files(tmp: Path) -> tuple[Path, Path, Path, Path]:
    write_csv(tmp / "demo.csv", smooth_demo(n_dims=2))
    deficient, corrective, *_ = scenario_a_pair()
    write_csv(tmp / "def.csv", deficient)
    write_csv(tmp / "cor.csv", corrective)
    assert main(["fit", str(tmp / "demo.csv"), "-o", str(tmp / "d.json")]) == 0
    return tmp / "demo.csv", tmp / "d.json", tmp / "def.csv", tmp / "cor.csv"


def test_a_full_disk_leaves_the_old_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _, dmp, _, _ = _files(tmp_path)
    old = tmp_path / "existing.csv"
    old.write_text("t,q1,q2\n0,1,2\n")

    def enospc(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(fsutil.os, "fsync", enospc)
    _one_line(capsys, ["rollout", str(dmp), "-o", str(old)], "the disk is full; nothing written")
    assert old.read_text() == "t,q1,q2\n0,1,2\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_outputs_refuse_symlinks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demo, dmp, deficient, corrective = _files(tmp_path)
    victim = tmp_path / "passwd-copy"
    victim.write_text("root:x:0:0:root:/root:/bin/bash\n")
    elsewhere = tmp_path / "elsewhere.csv"
    (tmp_path / "link").symlink_to(victim)
    (tmp_path / "dangling").symlink_to(elsewhere)
    db = tmp_path / "lib.db"
    assert main(["fit", str(demo), "-o", str(tmp_path / "x.json"), "--save", "--db", str(db)]) == 0
    capsys.readouterr()
    for name in ("link", "dangling"):
        link = str(tmp_path / name)
        modify = ["modify", "--deficient", str(deficient), "--corrective", str(corrective)]
        for argv in (
            ["rollout", str(dmp), "-o", link],
            ["fit", str(demo), "-o", link],
            ["library", "trajectory", "1", "--db", str(db), "-o", link],
            ["library", "export", "1", "--db", str(db), "-o", link],
            [*modify, "-o", str(tmp_path / "m.json"), "--merged-out", link],
            [*modify, "-o", str(tmp_path / "m.json"), "--plot", link + ".png"],
        ):
            if argv[-1].endswith(".png"):
                Path(argv[-1]).symlink_to(victim if name == "link" else elsewhere)
            _one_line(capsys, argv, "symbolic link")
    assert victim.read_text() == "root:x:0:0:root:/root:/bin/bash\n"
    assert not elsewhere.exists() and not (tmp_path / "m.json").exists()


def test_read_only_outputs_need_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demo, _, _, _ = _files(tmp_path)
    locked = tmp_path / "locked.json"
    locked.write_text("keep me")
    locked.chmod(0o444)
    _one_line(capsys, ["fit", str(demo), "-o", str(locked)], "read-only")
    assert capsys.readouterr().err == "" and locked.read_text() == "keep me"
    assert main(["fit", str(demo), "-o", str(locked)]) == 2
    assert "(option --force)" in capsys.readouterr().err
    assert main(["fit", str(demo), "-o", str(locked), "--force"]) == 0
    assert json.loads(locked.read_text())["format"] == "dmp-teach/dmp"
    assert oct(locked.stat().st_mode & 0o777) == "0o444"


def _short_lock_waits(monkeypatch: pytest.MonkeyPatch, seconds: float) -> None:
    """Every library waits ``seconds`` (not its default 5 s) for another program's lock
    before it fails "busy": what a command does when the wait ends is the same."""
    real = SqliteConnection.__init__

    def init(self: SqliteConnection, path: Any = None, **options: Any) -> None:
        real(self, path, **{**options, "timeout": seconds})

    monkeypatch.setattr(SqliteConnection, "__init__", init)


def test_a_failed_save_writes_no_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    demo, _, deficient, corrective = _files(tmp_path)
    db = tmp_path / "lib.db"
    assert (
        main(["fit", str(demo), "-o", str(tmp_path / "first.json"), "--db", str(db), "--save"]) == 0
    )
    out = tmp_path / "out.json"
    # a name that is not valid UTF-8 (as a shell passes raw bytes)
    bad_name = os.fsdecode(b"\xff\xfe")
    code = main(["fit", str(demo), "-o", str(out), "--save", "--db", str(db), "--name", bad_name])
    assert code == 2 and not out.exists()
    # a library locked by another program (the save waits its timeout, then fails)
    _short_lock_waits(monkeypatch, 0.2)
    con = sqlite3.connect(db, isolation_level=None)
    con.execute("BEGIN EXCLUSIVE")
    try:
        assert main(["fit", str(demo), "-o", str(out), "--save", "--db", str(db)]) == 2
        merged = tmp_path / "merged.csv"
        modify = ["modify", "--deficient", str(deficient), "--corrective", str(corrective)]
        argv = [
            *modify,
            "-o",
            str(out),
            "--merged-out",
            str(merged),
            "--plot",
            str(tmp_path / "p.png"),
        ]
        assert main([*argv, "--save", "--db", str(db)]) == 2
    finally:
        con.execute("ROLLBACK")
        con.close()
    assert "busy" in capsys.readouterr().err
    assert not out.exists() and not merged.exists() and not (tmp_path / "p.png").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []


def test_rollout_streams_to_dev_stdout(tmp_path: Path) -> None:
    save = tmp_path / "d.json"
    save.write_text(json.dumps(DMP.fit_trajectory(smooth_demo(n_dims=2)).to_dict()))
    proc = subprocess.run(
        [sys.executable, "-c", _MAIN, "rollout", str(save), "-o", "/dev/stdout"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("t,j1,j2\n0.0,")
