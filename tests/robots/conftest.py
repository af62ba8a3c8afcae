"""franky-sim as a subprocess on a loopback address, for the Franka driver's tests.

:func:`franky_sim_server` starts franky-sim's MuJoCo arm, in lockstep with its controller
(:mod:`tests.robots.lockstep_sim`), on ``--hostname 127.X.Y.Z`` (a random loopback address, so
that a server someone started by hand on 127.0.0.1 does not interfere), waits until it prints
its address *and* accepts TCP connections on port 1337 (timeout :data:`READY_TIMEOUT`), and
stops it with SIGINT (then SIGKILL after 10 s). Tests that use one server must run one after
another: they live in one module (``test_franka_sim.py``), which ``scripts/test``'s
``--dist loadfile`` gives to one worker.
"""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

READY_TIMEOUT = 90.0
REPO = Path(__file__).resolve().parents[2]
FCI_PORT = 1337


@dataclass
class SimServer:
    """A running franky-sim: its address and process (``kill()`` for the lost-connection test)."""

    host: str
    process: subprocess.Popen[str]
    output: list[str]

    def kill(self) -> None:
        self.process.kill()
        self.process.wait(timeout=10)


def _free_loopback() -> str:
    rng = random.Random()
    for _ in range(50):
        host = f"127.{rng.randint(1, 254)}.{rng.randint(1, 254)}.{rng.randint(1, 254)}"
        with socket.socket() as probe:
            try:
                probe.bind((host, FCI_PORT))
            except OSError:
                continue
        return host
    raise RuntimeError("no free loopback address for franky-sim")


def _accepts(host: str) -> bool:
    try:
        with socket.create_connection((host, FCI_PORT), timeout=1.0):
            return True
    except OSError:
        return False


@contextmanager
def franky_sim_server(lockstep: bool = True) -> Iterator[SimServer]:
    """Start franky-sim, wait until it accepts connections, yield it, stop it.

    ``lockstep``: the simulator of :mod:`tests.robots.lockstep_sim`, whose arm waits for the
    controller's answer to each state during a motion (why: that module's docstring);
    ``False``: franky-sim as published, stepping on wall time.
    """
    host = _free_loopback()
    if lockstep:
        command = [sys.executable, "-m", "tests.robots.lockstep_sim", "--hostname", host]
    else:
        code = "import sys; from franky_sim import run_server_main; sys.exit(run_server_main())"
        command = [sys.executable, "-c", code, "-s", "mujoco", "--hostname", host]
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=REPO,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    output: list[str] = []
    announced = threading.Event()

    def read() -> None:
        assert process.stdout is not None
        for line in process.stdout:
            output.append(line.rstrip())
            if "Connect to the server using" in line:
                announced.set()

    threading.Thread(target=read, name="franky-sim-output", daemon=True).start()
    server = SimServer(host, process, output)
    try:
        deadline = time.monotonic() + READY_TIMEOUT
        while not (announced.is_set() and _accepts(host)):
            if process.poll() is not None:
                raise RuntimeError("franky-sim exited:\n" + "\n".join(output[-20:]))
            if time.monotonic() > deadline:
                raise RuntimeError(
                    f"franky-sim not ready within {READY_TIMEOUT:g} s:\n" + "\n".join(output[-20:])
                )
            time.sleep(0.2)
        time.sleep(0.5)  # let the server forget the probe connection before a client comes
        yield server
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)


@pytest.fixture(scope="module")
def franky_sim() -> Iterator[SimServer]:
    """One franky-sim for the whole module."""
    with franky_sim_server() as server:
        yield server


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Any:
    """A failed test that used franky-sim shows what the simulator was doing: the last lines
    it printed and whether it still runs (a section of the failure report)."""
    report = yield
    server = getattr(item, "funcargs", {}).get("franky_sim")
    if report.failed and isinstance(server, SimServer):
        alive = (
            "running" if server.process.poll() is None else f"exited ({server.process.returncode})"
        )
        tail = "\n".join(server.output[-30:]) or "(it printed nothing)"
        report.sections.append((f"franky-sim at {server.host}, {alive}", tail))
    return report
