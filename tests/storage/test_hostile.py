"""The library under hostile conditions: kills at the report line, a read-only directory, a full
disk, terminal escapes in names, out-of-range edits, and a CLI correction of a stored recording.

The read-only and full-disk cases use a private mount namespace (``unshare -rm``: a read-only
bind mount, a 300 KiB tmpfs); where the machine does not allow one they are skipped, and the
full disk is also tested by injecting SQLite's own error; tests/test_cli_hostile.py injects both
faults (EROFS, ENOSPC) in-process into every writing command, so they are tested everywhere.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.cli import main
from dmp_teach.dmp import Trajectory, write_csv
from dmp_teach.errors import InvalidRecord, StorageError
from dmp_teach.storage import Library
from dmp_teach.storage.text import check_text, printable

from .conftest import dmp_doc, trajectory

ROOT = Path(__file__).resolve().parents[2]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _demo_csv(path: Path) -> Path:
    t = np.arange(0, 750) * 0.004
    write_csv(path, Trajectory(t, np.c_[np.sin(t), 0.3 * t, np.cos(t)], ("a", "b", "c")))
    return path


def _unshare_works() -> bool:
    try:
        probe = subprocess.run(
            ["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
            capture_output=True,
            timeout=20,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return probe.returncode == 0


needs_mounts = pytest.mark.skipif(
    not _unshare_works(), reason="needs a private mount namespace (unshare -rm)"
)


def _in_namespace(setup: str, argv: list[str]) -> subprocess.CompletedProcess[str]:
    """Run ``argv`` after the shell commands ``setup`` in a private mount namespace."""
    command = f"{setup} && exec {shlex.join(argv)}"
    return subprocess.run(
        ["unshare", "-rm", "sh", "-c", command],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


# -- a save is reported only after its commit (issue 11 item 1) ----------------------------------


def test_fit_save_killed_at_its_report_line_kept_what_it_reported(tmp_path: Path) -> None:
    demo = _demo_csv(tmp_path / "demo.csv")
    db = tmp_path / "lib.sqlite3"
    reported = []
    for i in range(5):
        argv = [sys.executable, "-m", "dmp_teach", "fit", str(demo), "-o"]
        argv += [str(tmp_path / f"d{i}.json"), "--save", "--db", str(db), "--name", f"n{i}"]
        proc = subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        assert proc.stderr is not None
        for line in proc.stderr:
            if line.startswith("saved DMP "):
                proc.send_signal(signal.SIGKILL)  # at the moment the save is reported
                reported.append(int(line.split()[2]))
                break
        proc.wait(timeout=60)
        proc.stderr.close()
    assert len(reported) == 5
    with Library.open(db) as lib:
        assert lib.integrity_check() == "ok"
        for dmp_id in reported:  # every reported save is there, with its demonstration
            assert lib.get_dmp(dmp_id).name.startswith("n")
            assert len(lib.list_trajectories(dmp_id=dmp_id, kind="demonstration")) == 1


# -- read-only directory (issue 11 item 8) --------------------------------------------------------


def test_a_read_only_open_reads_and_refuses_writes(db_path: Path) -> None:
    with Library.open(db_path) as lib:
        lib.add_dmp(dmp_doc(), name="kept", origin="demonstration")
    before = db_path.read_bytes()
    with Library.open(db_path, readonly=True) as lib:
        assert [d.name for d in lib.list_dmps()] == ["kept"]
        with pytest.raises(StorageError, match="open read-only") as info:
            lib.add_dmp(dmp_doc(seed=1), name="new", origin="demonstration")
        assert info.value.param == "path"
    assert db_path.read_bytes() == before
    with pytest.raises(StorageError, match="no library at"):
        Library.open(db_path.with_name("none.sqlite3"), readonly=True)
    assert not db_path.with_name("none.sqlite3").exists()


@needs_mounts
def test_a_library_in_a_read_only_directory_can_be_listed_and_shown(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    db = folder / "lib.sqlite3"
    with Library.open(db) as lib:
        lib.add_dmp(dmp_doc(), name="peg", origin="demonstration")
    ro = f"mount --bind {folder} {folder} && mount -o remount,ro,bind {folder}"
    cli = [sys.executable, "-m", "dmp_teach", "library"]
    listed = _in_namespace(ro, [*cli, "list", "--db", str(db)])
    assert listed.returncode == 0, listed.stderr
    assert "peg" in listed.stdout
    shown = _in_namespace(ro, [*cli, "show", "1", "--db", str(db)])
    assert shown.returncode == 0 and "DMP 1: peg" in shown.stdout, shown.stderr
    info = _in_namespace(ro, [*cli, "info", "--db", str(db)])
    assert info.returncode == 0 and "1 DMP (0 in the trash)" in info.stdout, info.stderr
    out = tmp_path / "export.json"
    exported = _in_namespace(ro, [*cli, "export", "1", "-o", str(out), "--db", str(db)])
    assert exported.returncode == 0 and json.loads(out.read_text())["tau"] > 0, exported.stderr
    changed = _in_namespace(ro, [*cli, "set", "1", "--tau", "2", "--db", str(db)])
    assert changed.returncode == 2 and changed.stderr.count("\n") == 1, changed.stderr
    assert "Traceback" not in changed.stderr


# -- a full disk (issue 11 item 8) ----------------------------------------------------------------

FILL = textwrap.dedent(
    """
    import sys
    from dmp_teach.errors import StorageError
    from dmp_teach.storage import Library
    from tests.storage.conftest import dmp_doc, trajectory
    lib = Library(sys.argv[1])
    first = lib.add_dmp(dmp_doc(), name="first", origin="demonstration")
    try:
        for i in range(1000):
            lib.add_trajectory(trajectory(n=2000, n_dims=7), dmp_id=first.id)
    except StorageError as exc:
        print("ERROR", exc)
    print("SAVED", len(lib.list_trajectories()), lib.integrity_check())
    """
)


@needs_mounts
def test_a_full_disk_says_disk_full_and_what_was_not_saved(tmp_path: Path) -> None:
    script = tmp_path / "fill.py"
    script.write_text(FILL)
    disk = tmp_path / "disk"
    disk.mkdir()
    done = _in_namespace(
        f"mount -t tmpfs -o size=300k tmpfs {disk}",
        [sys.executable, str(script), str(disk / "lib.sqlite3")],
    )
    assert done.returncode == 0, done.stderr
    error = next(line for line in done.stdout.splitlines() if line.startswith("ERROR"))
    assert error.startswith("ERROR disk full: the demonstration trajectory (2000 samples) was not ")
    assert "Free some space" in error and "disk I/O" not in error
    saved = next(line for line in done.stdout.splitlines() if line.startswith("SAVED"))
    assert saved.endswith(" ok")  # what was saved before is intact


class _FullDisk:
    """A connection whose data writes fail as SQLite's do on a full disk."""

    def __init__(self, conn: sqlite3.Connection) -> None:
        self._conn = conn

    def execute(self, sql: str, *args: Any) -> Any:
        if sql.startswith("INSERT"):
            raise sqlite3.OperationalError("database or disk is full")
        return self._conn.execute(sql, *args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._conn, name)


def test_an_injected_full_disk_error_names_what_was_not_saved(db_path: Path) -> None:
    with Library.open(db_path) as lib:
        lib.add_dmp(dmp_doc(), name="before", origin="demonstration")
        real = lib._conn
        lib._conn = _FullDisk(real)  # type: ignore[assignment]
        with pytest.raises(StorageError, match=r"^disk full: the DMP 'peg' was not saved") as info:
            lib.add_dmp(dmp_doc(seed=1), name="peg", origin="demonstration")
        assert info.value.param == "path"
        with pytest.raises(StorageError, match=r"^disk full: the session's state was not saved"):
            lib.save_session(state="idle")
        lib._conn = real
        assert [d.name for d in lib.list_dmps()] == ["before"]  # rolled back, nothing half-done


# -- names and notes: refused on input, escaped on output (issue 11 item 9) ------------------------


@pytest.mark.parametrize("bad", ["\x1b[2J", "two\nlines", "tab\there", "rtl\u202eevil"])
def test_control_characters_in_names_and_notes_are_refused(lib: Library, bad: str) -> None:
    with pytest.raises(InvalidRecord, match="control character") as info:
        lib.add_dmp(dmp_doc(), name=bad, origin="demonstration")
    assert info.value.param == "name"
    with pytest.raises(InvalidRecord, match="control character"):
        lib.add_dmp(dmp_doc(), name="ok", origin="demonstration", context={"operator_note": bad})
    with pytest.raises(InvalidRecord, match="control character"):
        lib.add_trajectory(trajectory(), note=bad)
    assert lib.list_dmps() == [] and lib.list_trajectories() == []
    assert check_text("Kühler · ✓ peg", "name", "name") == "Kühler · ✓ peg"


def test_list_and_show_escape_what_another_program_stored(
    capsys: pytest.CaptureFixture[str], db_path: Path
) -> None:
    with Library.open(db_path) as lib:
        lib.add_dmp(dmp_doc(), name="plain", origin="demonstration", context={"operator_note": "x"})
    hostile = "red\x1b[31m\nline"
    with sqlite3.connect(db_path) as raw:  # another program wrote these
        raw.execute("UPDATE dmps SET name = ?", (hostile,))
        ctx = json.loads(raw.execute("SELECT context FROM dmps").fetchone()[0])
        ctx["operator_note"] = "note\x07\x1b]0;title\x07"
        raw.execute("UPDATE dmps SET context = ?", (json.dumps(ctx),))
    raw.close()
    db = ["--db", str(db_path)]
    for argv in (["list"], ["show", "1"], ["history", "1"]):
        code, out, err = run(capsys, "library", *argv, *db)
        assert code == 0, err
        assert "\x1b" not in out and "\x07" not in out
        assert r"red\x1b[31m\nline" in out
    code, out, _ = run(capsys, "library", "show", "1", *db)
    assert r"note\x07\x1b]0;title\x07" in out
    code, out, _ = run(capsys, "library", "show", "1", "--json", *db)
    assert json.loads(out)["name"] == hostile  # JSON carries the exact text, escaped by JSON
    code, _, err = run(capsys, "library", "set", "1", "--name", "new\x1b[2J", *db)
    assert code == 2 and "control character" in err and "(option --name)" in err
    assert err.count("\n") == 1 and "\x1b" not in err


def test_printable_keeps_text_and_escapes_controls() -> None:
    assert printable("peg ✓ Kühler") == "peg ✓ Kühler"
    assert printable("a\x1b[0m\r\n\u2028b") == r"a\x1b[0m\r\n\u2028b"


# -- `library set` validates as `fit` does (issue 11 item 9) ---------------------------------------


@pytest.mark.parametrize(
    ("option", "value", "param"),
    [
        ("--tau", "1e-12", "tau"),
        ("--tau", "1e9", "tau"),
        ("--goal", "1e308,0,0", "goal"),
        ("--goal", "0,0", "goal"),
    ],
)
def test_library_set_refuses_out_of_range_values(
    capsys: pytest.CaptureFixture[str], db_path: Path, option: str, value: str, param: str
) -> None:
    t = np.linspace(0.0, 2.0, 400)
    from dmp_teach.dmp import DMP

    with Library.open(db_path) as lib:
        lib.add_dmp(
            DMP.fit(t, np.c_[np.sin(t), np.cos(t), t], n_basis=10), name="a", origin="demonstration"
        )
    code, _, err = run(capsys, "library", "set", "1", f"{option}={value}", "--db", str(db_path))
    assert code == 2 and err.count("\n") == 1 and f"(option {option})" in err, err
    assert param in err
    with Library.open(db_path) as lib:
        assert len(lib.list_dmps()) == 1  # nothing stored


# -- `modify --save --parent` (issue 12 item 8) ---------------------------------------------------


def test_modify_save_with_parent_reuses_the_stored_recording_and_describes_the_correction(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from dmp_teach.dmp import DMP

    db = ["--db", str(tmp_path / "lib.sqlite3")]
    demo_csv = _demo_csv(tmp_path / "demo.csv")
    code, _, err = run(capsys, "fit", str(demo_csv), "-o", str(tmp_path / "d.json"), "--save", *db)
    assert code == 0, err
    demo = DMP.from_dict(json.loads((tmp_path / "d.json").read_text())).rollout(0.004)
    from dmp_teach.dmp import read_csv

    recorded = read_csv(demo_csv)
    k = 400
    back = recorded.y[::-1][: recorded.n_samples - k]
    fwd = recorded.y[k] + np.linspace(0, 1, 250)[:, None] * np.array([0.05, -0.04, 0.03])
    y_c = np.vstack([back, fwd[1:]])
    write_csv(
        tmp_path / "cor.csv", Trajectory(np.arange(y_c.shape[0]) * 0.004, y_c, ("a", "b", "c"))
    )
    assert demo.n_samples > 0
    argv = ["modify", "--deficient", str(demo_csv), "--corrective", str(tmp_path / "cor.csv")]
    argv += ["--mark-time", f"{(back.shape[0] - 1) * 0.004:.3f}", "-o", str(tmp_path / "n.json")]
    code, _, err = run(capsys, *argv, "--save", "--parent", "1", *db)
    assert code == 0 and "trajectories 1 deficient" in err, err
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        kinds = [s.kind for s in lib.list_trajectories()]
        assert kinds == ["demonstration", "corrective", "merged"]  # the recording is stored once
        assert lib.get_correction(1).deficient_id == 1
    code, out, _ = run(capsys, "library", "show", "2", *db)
    about = next(line for line in out.splitlines() if line.strip().startswith("about"))
    assert "correction of DMP 1: dmp-teach modify demo.csv cor.csv" in about
    code, out, _ = run(capsys, "library", "info", *db)
    assert "2 DMPs (0 in the trash), 3 trajectories, 1 correction, 0 sessions" in out
