"""The CLI under the third hostile sweep (issue 25 items 8, 9, 11, 12).

* No raw control character reaches the terminal: a CSV header's escape sequences in ``fit``'s
  parameter table, a file name's in an error line (which stays one line).
* No traceback: Ctrl-C at any moment of a command's first second, a second Ctrl-C during
  ``experiment``, a DMP with widths of 1e-300.
* Validation as documented: ``joint_names: []`` refused; ``rollout`` refuses weights given as
  strings as ``library import`` does.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import DMP, Trajectory, write_csv

ROOT = Path(__file__).resolve().parents[1]

HOSTILE = [
    "\x1b]0;owned\x07",  # an OSC window title
    "\x1b[31mred",  # a colour
    "c1\x9bcontrol",  # a C1 control (CSI)
    "rtl\u202eevil",  # a bidirectional override
]


def _raw_controls(text: str) -> list[str]:
    return [
        c for c in text if (ord(c) < 32 and c != "\n") or 0x7F <= ord(c) < 0xA0 or c == "\u202e"
    ]


def _csv(path: Path, names: tuple[str, ...]) -> Path:
    t = np.arange(0, 500) * 0.004
    write_csv(path, Trajectory(t, np.c_[np.sin(t), 0.3 * t, np.cos(t)], names))
    return path


@pytest.mark.parametrize("bad", HOSTILE)
def test_fit_escapes_a_csv_headers_control_characters(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: str
) -> None:
    demo = tmp_path / "demo.csv"
    text = demo.read_text() if demo.exists() else None
    assert text is None
    t = np.arange(0, 500) * 0.004
    rows = "\n".join(f"{a:.6f},{np.sin(a):.6f},{0.3 * a:.6f}" for a in t)
    demo.write_text(f"t,{bad},j2\n{rows}\n", encoding="utf-8")
    code = main(["fit", str(demo), "-o", str(tmp_path / "d.json")])
    out, err = capsys.readouterr()
    assert _raw_controls(out) == [] and _raw_controls(err) == [], (out, err)
    if code == 0:
        assert bad.encode("unicode_escape").decode("ascii")[:4] in out or "\\" in out
    else:
        assert err.count("\n") == 1


@pytest.mark.parametrize("bad", [*HOSTILE, "two\nlines"])
def test_an_error_naming_a_file_escapes_its_control_characters(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: str
) -> None:
    missing = tmp_path / f"demo{bad}.csv"
    code = main(["fit", str(missing), "-o", str(tmp_path / "d.json")])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("dmp-teach: error:"), err
    assert _raw_controls(err) == [], err


# -- Ctrl-C ---------------------------------------------------------------------------------------


INTERRUPTED = (
    "import os, signal, sys, threading\n"
    "threading.Timer(float(sys.argv[1]), os.kill, (os.getpid(), signal.SIGINT)).start()\n"
    "sys.argv = ['dmp-teach', *sys.argv[2:]]\n"
    "from dmp_teach.__main__ import run\n"
    "sys.exit(run())\n"
)


def _interrupt_at(delay: float, argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """``dmp-teach ARGV`` (the console script's entry) with a Ctrl-C ``delay`` s after the
    interpreter has started (earlier, Python's own start-up would be hit, not dmp-teach)."""
    return subprocess.run(
        [sys.executable, "-c", INTERRUPTED, str(delay), *argv],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


@pytest.mark.parametrize("delay", [round(0.02 + 0.05 * k, 2) for k in range(20)])
def test_ctrl_c_in_a_commands_first_second_is_one_line(tmp_path: Path, delay: float) -> None:
    demo = _csv(tmp_path / "demo.csv", ("a", "b", "c"))
    done = _interrupt_at(delay, ["fit", str(demo), "-o", str(tmp_path / "d.json")], tmp_path)
    assert "Traceback" not in done.stderr, done.stderr
    if done.returncode != 0:  # it may have finished first
        assert done.returncode == 130, (done.returncode, done.stderr)
        assert done.stderr.strip().splitlines()[-1] == "dmp-teach: interrupted", done.stderr


def _wait_for_a_worker(proc: subprocess.Popen[str]) -> None:
    """Until ``proc`` has started one of its trial worker processes (a ``spawn`` child:
    ``multiprocessing.spawn.spawn_main`` in its command line)."""
    for _ in range(3000):  # 60 s
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
                if ppid == proc.pid and b"spawn_main" in (stat.parent / "cmdline").read_bytes():
                    return
            except (OSError, IndexError, ValueError):
                continue  # gone meanwhile
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError("the experiment started no worker in 60 s")


def _study_in_its_own_group(argv: list[str], cwd: Path) -> subprocess.Popen[str]:
    """``dmp-teach ARGV`` in its own process group (so a Ctrl-C sent to the group reaches it
    and every process it starts, as a terminal's does), its output piped."""
    return subprocess.Popen(
        [sys.executable, "-m", "dmp_teach", *argv],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        start_new_session=True,
    )


def test_a_second_ctrl_c_during_the_experiment_is_one_line(tmp_path: Path) -> None:
    argv = ["experiment", "--scenario", "A", "--trials", "6", "--workers", "2"]
    argv += ["--report", str(tmp_path / "report")]
    proc = _study_in_its_own_group(argv, tmp_path)
    _wait_for_a_worker(proc)  # the workers are starting or running
    os.killpg(proc.pid, signal.SIGINT)
    time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert "Traceback" not in err and "Error" not in err, err
    # 130, or killed by the SIGINT itself (-2: what a shell shows as 130) when the second one
    # came while the interpreter was exiting
    assert proc.returncode in (2, 130, -signal.SIGINT), (proc.returncode, err)
    assert not (tmp_path / "report").exists() or (tmp_path / "report" / "report.md").exists()


def _descendants(pid: int) -> dict[int, bytes]:
    """The processes below ``pid`` (children, theirs, ...) with their command lines."""
    children: dict[int, list[int]] = {}
    cmdlines: dict[int, bytes] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdlines[int(stat.parent.name)] = (stat.parent / "cmdline").read_bytes()
        except (OSError, IndexError, ValueError):
            continue  # gone meanwhile
        children.setdefault(ppid, []).append(int(stat.parent.name))
    found: dict[int, bytes] = {}
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found[child] = cmdlines.get(child, b"")
            todo.append(child)
    return found


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def test_ctrl_c_during_a_study_on_ray_is_one_line_and_leaves_no_ray_process(
    tmp_path: Path, ray_tmpdir: Path
) -> None:
    """Issue 24: ``--executor ray`` stops on Ctrl-C as the process pool does (130, one line,
    what finished reported), and the local Ray it started (GCS, raylet, agents, workers) is
    gone afterwards."""
    pytest.importorskip("ray", reason="Ray is the `ray` extra (in `dev`)")
    argv = ["experiment", "--scenario", "A", "--trials", "6", "--workers", "2"]
    argv += ["--executor", "ray", "--report", str(tmp_path / "report")]
    proc = _study_in_its_own_group(argv, tmp_path)
    ray_processes: dict[int, bytes] = {}
    for _ in range(6000):  # 120 s: until Ray's trial workers run
        ray_processes = _descendants(proc.pid)
        if any(b"default_worker.py" in cmd for cmd in ray_processes.values()):
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    else:
        raise AssertionError("the study started no Ray worker in 120 s")
    ray_processes = _descendants(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert "Traceback" not in err, err
    assert proc.returncode == 130, (proc.returncode, err)
    assert "interrupted" in err.strip().splitlines()[-1], err
    for _ in range(1500):  # 30 s for Ray's own processes to go
        left = {pid: cmd for pid, cmd in ray_processes.items() if _running(pid)}
        if not left:
            break
        time.sleep(0.02)
    assert not left, f"left running after the study: {sorted(left.values())[:3]}"
    assert list(ray_tmpdir.glob("ray/session_*")), "the local Ray ran where it was told"


# -- parameters -----------------------------------------------------------------------------------


def _doc(**changes: object) -> dict[str, object]:
    t = np.linspace(0.0, 2.0, 500)
    doc = DMP.fit(t, np.c_[np.sin(t), np.cos(t), t], n_basis=10).to_dict()
    doc.update(changes)
    return doc


def test_rollout_of_a_dmp_with_vanishing_widths_is_a_parameter_refusal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = tmp_path / "d.json"
    doc.write_text(json.dumps(_doc(widths=[1e-300] * 10)))
    code = main(["rollout", str(doc), "-o", str(tmp_path / "r.csv")])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "widths" in err, err
    assert "warning" not in err.lower() and "nan" not in err.lower()


def test_empty_joint_names_and_string_weights_are_refused_as_import_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = {
        "no names": _doc(joint_names=[]),
        "string weights": _doc(weights=[[str(w) for w in row] for row in _doc()["weights"]]),  # type: ignore[attr-defined]
    }
    for what, document in cases.items():
        path = tmp_path / "d.json"
        path.write_text(json.dumps(document))
        code = main(["rollout", str(path), "-o", str(tmp_path / "r.csv")])
        _, err = capsys.readouterr()
        assert code == 2 and err.count("\n") == 1, (what, err)
        field = "joint_names" if what == "no names" else "weights"
        assert field in err, (what, err)
        code = main(["library", "import", str(path), "--db", str(tmp_path / "lib.sqlite3")])
        _, err_import = capsys.readouterr()
        assert code == 2 and field in err_import, (what, err_import)
    assert not (tmp_path / "r.csv").exists()


# -- words (item 12) ------------------------------------------------------------------------------


def test_a_zero_speed_is_refused_without_a_terminal_too(capsys: pytest.CaptureFixture[str]) -> None:
    started = time.perf_counter()
    assert main(["--speed", "0"]) == 2
    err = capsys.readouterr().err
    assert "positive" in err and err.count("\n") == 1 and "headless demo" not in err, err
    assert time.perf_counter() - started < 5.0


def test_an_invalid_session_record_names_new_session(tmp_path: Path) -> None:
    import sqlite3

    from dmp_teach.cli.tui import build_app
    from dmp_teach.errors import DmpTeachError
    from dmp_teach.storage import Library

    db = tmp_path / "lib.sqlite3"
    with Library.open(db) as lib:
        lib.save_session(state="idle")
    conn = sqlite3.connect(db)
    conn.execute("UPDATE sessions SET state = 'no-such-state', ids = '{\"x\": \"y\"}'")
    conn.commit()
    conn.close()
    with pytest.raises(DmpTeachError, match="--new-session"):
        build_app(robot="sim", robot_options={}, db=db, seed=0, speed=None, viewer=False,
                  lead="operator")  # fmt: skip


def test_execute_stopped_by_ctrl_c_saves_the_run_and_exits_130(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import threading
    from contextlib import contextmanager

    from dmp_teach.cli import robot as robot_cli
    from dmp_teach.robots import open_robot
    from dmp_teach.storage import Library

    robot = open_robot("sim")
    q0, names = np.asarray(robot.read_state().q, float), tuple(robot.joint_names)
    robot.close()  # type: ignore[attr-defined]
    t = np.arange(0.0, 2.0, 0.004)
    s = (t / 2.0)[:, None]
    y = q0[None, :] + 0.1 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    db = tmp_path / "lib.sqlite3"
    with Library.open(db) as lib:
        lib.add_dmp(DMP.fit(t, y, joint_names=names), name="m", origin="demonstration")

    @contextmanager
    def pressed():  # type: ignore[no-untyped-def]
        stop = threading.Event()
        stop.set()  # Ctrl-C during the motion
        yield stop

    monkeypatch.setattr(robot_cli, "_stop_on_interrupt", pressed)
    capsys.readouterr()
    code = main(["execute", "1", "--yes", "--db", str(db)])
    out, err = capsys.readouterr()
    with Library.open(db) as lib:
        assert len(lib.list_trajectories(kind="evaluation")) == 1, (out, err)  # saved
    assert code == 130, (out, err)
