"""dmp_teach.fsutil: outputs replaced whole, never through links, read-only files kept."""

from __future__ import annotations

import errno
import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from dmp_teach import fsutil
from dmp_teach.errors import OutputNotWritable
from dmp_teach.fsutil import StagedOutputs, atomic_output, check_output_path, write_atomic


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_write_replaces_whole_and_keeps_the_mode(tmp_path: Path) -> None:
    out = tmp_path / "a.csv"
    out.write_text("old\n")
    out.chmod(0o640)
    inode = out.stat().st_ino
    write_atomic(out, "new\n")
    assert out.read_text() == "new\n"
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert out.stat().st_ino != inode  # a new file renamed over the old one, not rewritten
    assert _leftovers(tmp_path) == []


def test_new_file_mode_follows_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "n.json", b"{}")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "n.json").stat().st_mode) == 0o640


@pytest.mark.parametrize("failing", ["write", "fsync"])
def test_a_full_disk_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, failing: str
) -> None:
    out = tmp_path / "r.csv"
    out.write_text("t,a\n0,1\n")

    def enospc(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    if failing == "fsync":
        monkeypatch.setattr(fsutil.os, "fsync", enospc)
        data: object = "t,a\n" + "0,2\n" * 1000
    else:

        def data(fh: object) -> None:  # the writer fails half-way, as a full disk does
            fh.write(b"t,a\n0,")  # type: ignore[attr-defined]
            enospc()

    with pytest.raises(OutputNotWritable, match="the disk is full; nothing written"):
        write_atomic(out, data)  # type: ignore[arg-type]
    assert out.read_text() == "t,a\n0,1\n"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("dangling", [False, True])
def test_symlinks_are_refused(tmp_path: Path, dangling: bool) -> None:
    target = tmp_path / "elsewhere" / "passwd"
    target.parent.mkdir()
    if not dangling:
        target.write_text("root:x:0:0\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    with pytest.raises(OutputNotWritable, match="symbolic link"):
        write_atomic(link, "t,a\n")
    with pytest.raises(OutputNotWritable, match="symbolic link"), atomic_output(link) as fh:
        fh.write(b"x")
    with pytest.raises(OutputNotWritable, match="symbolic link"), StagedOutputs() as out:
        out.add(link, "x")
    assert link.is_symlink()
    assert target.exists() is not dangling
    if not dangling:
        assert target.read_text() == "root:x:0:0\n"


def test_read_only_files_need_force(tmp_path: Path) -> None:
    out = tmp_path / "ro.json"
    out.write_text("keep")
    out.chmod(0o444)
    with pytest.raises(OutputNotWritable, match="read-only") as info:
        write_atomic(out, "new")
    assert info.value.param == "force"
    assert out.read_text() == "keep"
    write_atomic(out, "new", force=True)
    assert out.read_text() == "new"
    assert stat.S_IMODE(out.stat().st_mode) == 0o444


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p.mkdir(), "is a directory"),
        (lambda p: None, "does not exist"),
    ],
)
def test_bad_places_are_refused(tmp_path: Path, make: object, message: str) -> None:
    out = tmp_path / "x.csv"
    make(out)  # type: ignore[operator]
    target = out if message != "does not exist" else tmp_path / "missing" / "x.csv"
    with pytest.raises(OutputNotWritable, match=message):
        check_output_path(target)


def test_an_error_in_the_block_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    with pytest.raises(ZeroDivisionError), atomic_output(out) as fh:
        fh.write(b"half a figure")
        _ = 1 / 0
    assert not out.exists() and _leftovers(tmp_path) == []


def test_staged_outputs_all_or_nothing(tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.csv"
    b.write_text("old")
    with pytest.raises(RuntimeError), StagedOutputs() as out:
        out.add(a, "A")
        out.add(b, lambda fh: fh.write(b"B"))
        assert not a.exists() and b.read_text() == "old"  # staged, not in place
        raise RuntimeError("the library save failed")
    assert not a.exists() and b.read_text() == "old" and _leftovers(tmp_path) == []
    with StagedOutputs() as out:
        out.add(a, "A")
        out.add(b, "B")
        assert [p.name for p in out.commit()] == ["a.json", "b.csv"]
    assert a.read_text() == "A" and b.read_text() == "B"
    with pytest.raises(OutputNotWritable, match="two outputs"), StagedOutputs() as out:
        out.add(a, "1")
        out.add(a, "2")


def test_a_pipe_is_streamed(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    with StagedOutputs() as out:
        out.add(fifo, "streamed\n")
        out.commit()
    reader.join(10)
    assert got == [b"streamed\n"] and fifo.exists() and _leftovers(tmp_path) == []


def test_dev_stdout_streams_through_a_process() -> None:
    code = "from dmp_teach.fsutil import write_atomic; write_atomic('/dev/stdout', 'hello\\n')"
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert proc.returncode == 0 and proc.stdout == "hello\n"


def test_fsutil_is_a_leaf() -> None:
    code = (
        "import sys, dmp_teach.fsutil; "
        "print(sorted(m for m in sys.modules if m.startswith('dmp_teach')))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert proc.stdout.strip() == "['dmp_teach', 'dmp_teach.errors', 'dmp_teach.fsutil']"


def test_session_figures_and_pictures_go_through_fsutil(tmp_path: Path) -> None:
    import numpy as np

    from dmp_teach.dmp import Trajectory
    from dmp_teach.sim.render import save_png
    from dmp_teach.workflow.plots import plot_joints

    victim = tmp_path / "victim.png"
    victim.write_bytes(b"keep")
    link = tmp_path / "joints.png"
    link.symlink_to(victim)
    t = np.linspace(0.0, 1.0, 50)
    traj = Trajectory(t, np.c_[t, t * t])
    with pytest.raises(OutputNotWritable, match="symbolic link"):
        plot_joints(link, traj)
    with pytest.raises(OutputNotWritable, match="symbolic link"):
        save_png(np.zeros((4, 4, 3), dtype=np.uint8), link)
    assert victim.read_bytes() == b"keep"
    out = plot_joints(tmp_path / "fig.png", traj)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and _leftovers(tmp_path) == []
    png = save_png(np.zeros((4, 4, 3), dtype=np.uint8), tmp_path / "cell.png")
    assert png.read_bytes()[:4] == b"\x89PNG"
