"""The throwaway test server itself: it does not outlive a test process killed by a signal."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .pgserver import server_binaries

pytestmark = pytest.mark.skipif(
    server_binaries() is None, reason="no PostgreSQL server binaries (initdb, pg_ctl) here"
)

ROOT = Path(__file__).resolve().parents[2]
CHILD = """
import sys
from tests.storage.pgserver import start_server
server = start_server()
print(server.base, flush=True)
sys.stdin.read()  # held until the test kills us
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_test_process_killed_by_sigkill_leaves_no_server_and_no_directory() -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None
        base = Path(child.stdout.readline().strip())
        postmaster = int((base / "data" / "postmaster.pid").read_text().split()[0])
        assert _alive(postmaster)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
        deadline = time.monotonic() + 60  # the watcher's pg_ctl stop -m immediate
        while (_alive(postmaster) or base.exists()) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(postmaster), f"the server (pid {postmaster}) outlived the killed test"
        assert not base.exists(), f"{base} left behind"
    finally:
        child.kill()
        child.wait()
