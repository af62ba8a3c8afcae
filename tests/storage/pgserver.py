"""A throwaway PostgreSQL server for the library's tests and benchmarks.

:func:`start_server` runs ``initdb`` and ``pg_ctl start`` in a new temporary directory, the
server listening only on a unix socket in that directory (no TCP port, nothing reachable from
outside), and waits until it accepts connections (``pg_ctl -w``, then a connect loop, both
bounded by ``timeout``). ``initdb`` refuses to run as root, and the suite runs as root in CI:
then the server runs as the unprivileged system user :data:`SERVER_USER` (created with
``useradd --system`` when missing; ``nobody`` where that fails), which owns the temporary
directory; the tests connect to the socket as root. :meth:`PgServer.stop` (``pg_ctl stop -m
fast``) removes the directory. A test process killed by a signal cannot stop its server: a small
watcher process (:data:`_WATCHER`, in its own session) waits for the end of a pipe the test
process holds open, and stops the server (``-m immediate``) and removes the directory when the
pipe closes, however the test process ended.

The server is for tests only: ``fsync=off`` (a crash of the *server* may lose commits; the
tests kill clients, whose open transactions the server rolls back, which is what the library
promises).
"""

from __future__ import annotations

import contextlib
import glob
import os
import pwd
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

#: The system user the server runs as when the tests run as root.
SERVER_USER = "dmp-teach-pg"
#: The superuser name made by ``initdb`` (trust authentication on the socket only).
DB_USER = "dmp"


def server_binaries() -> Path | None:
    """The directory of ``initdb``/``pg_ctl`` (``PATH``, else Debian's
    ``/usr/lib/postgresql/N/bin``, newest first); ``None`` when there is no server here."""
    found = shutil.which("initdb")
    if found and shutil.which("pg_ctl"):
        return Path(found).resolve().parent
    for bindir in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if Path(bindir, "initdb").exists() and Path(bindir, "pg_ctl").exists():
            return Path(bindir)
    return None


def _server_account() -> tuple[int, int] | None:
    """``(uid, gid)`` to run the server as; ``None`` when we are not root (run as ourselves)."""
    if os.geteuid() != 0:
        return None
    try:
        entry = pwd.getpwnam(SERVER_USER)
    except KeyError:
        made = subprocess.run(
            [
                "useradd",
                "--system",
                "--no-create-home",
                "--shell",
                "/usr/sbin/nologin",
                SERVER_USER,
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        try:
            entry = pwd.getpwnam(SERVER_USER)
        except KeyError:
            if made.returncode not in (0, 9):  # 9: made meanwhile by another worker
                entry = pwd.getpwnam("nobody")
            else:
                entry = pwd.getpwnam(SERVER_USER)
    return entry.pw_uid, entry.pw_gid


@dataclass
class PgServer:
    """A running throwaway server: its socket directory and how to reach it."""

    base: Path
    bindir: Path
    account: tuple[int, int] | None
    _admin: object = field(default=None, repr=False)
    _watcher: subprocess.Popen[bytes] | None = field(default=None, repr=False)

    @property
    def data(self) -> Path:
        return self.base / "data"

    def url(self, dbname: str = "postgres", schema: str | None = None) -> str:
        """A libpq URL of database ``dbname`` on the socket (``search_path`` ``schema``)."""
        query = f"host={quote(str(self.base), safe='/')}"
        if schema is not None:
            query += f"&options={quote(f'-csearch_path={schema}', safe='')}"
        return f"postgresql://{DB_USER}@/{dbname}?{query}"

    def new_schema(self) -> str:
        """The URL of a new empty schema (one library), cheaper than a database per test."""
        import psycopg

        name = f"t_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(f"CREATE SCHEMA {name}")
        return self.url(schema=name)

    def new_database(self) -> str:
        """The URL of a new empty database."""
        import psycopg

        name = f"d_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(f"CREATE DATABASE {name}")
        return self.url(name)

    def _server_command(self, argv: list[str]) -> list[str]:
        cmd = [str(self.bindir / argv[0]), *argv[1:]]
        if self.account is not None:
            uid, gid = self.account
            cmd = ["setpriv", f"--reuid={uid}", f"--regid={gid}", "--clear-groups", *cmd]
        return cmd

    def _as_server(self, argv: list[str]) -> subprocess.CompletedProcess[str]:
        cmd = self._server_command(argv)
        return subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=self.base)

    def watch(self) -> None:
        """Start the watcher that stops the server when this process ends (see the module
        docstring); it holds no reference to this process but the pipe."""
        stop = self._server_command(["pg_ctl", "-D", str(self.data), "stop", "-m", "immediate"])
        self._watcher = subprocess.Popen(
            [sys.executable, "-c", _WATCHER, str(self.base), *stop],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # a signal to our process group does not reach it
        )
        pipe = self._watcher.stdin
        assert pipe is not None
        # a child forked by a test (fork servers, process pools) must not hold the pipe open
        os.register_at_fork(after_in_child=pipe.close)

    def stop(self) -> None:
        """``pg_ctl stop -m fast``, then remove the directory (also after a failed start), and
        let the watcher go."""
        try:
            if (self.data / "postmaster.pid").exists():
                self._as_server(["pg_ctl", "-D", str(self.data), "stop", "-m", "fast", "-w"])
        finally:
            shutil.rmtree(self.base, ignore_errors=True)
            if self._watcher is not None and self._watcher.stdin is not None:
                self._watcher.stdin.close()  # it finds nothing to stop and exits
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self._watcher.wait(timeout=30)
                self._watcher = None


#: The watcher (``python -c _WATCHER BASE STOP-COMMAND...``): blocks reading the pipe until its
#: write end is closed (our stop, or the end of the test process however it ended), then stops a
#: server still running in ``BASE/data`` and removes ``BASE``.
_WATCHER = """
import os, shutil, subprocess, sys
base, stop = sys.argv[1], sys.argv[2:]
sys.stdin.buffer.read()
if os.path.exists(os.path.join(base, "data", "postmaster.pid")):
    subprocess.run(stop, cwd=base, check=False, timeout=60)
shutil.rmtree(base, ignore_errors=True)
"""


def start_server(timeout: float = 60.0, *, durable: bool = False) -> PgServer:
    """Start a throwaway server (see the module docstring); raises ``RuntimeError`` with the
    server's log when it does not come up within ``timeout`` seconds. ``durable``: the
    server's defaults (``fsync``, full page writes), for benchmarks of commits."""
    bindir = server_binaries()
    if bindir is None:
        raise FileNotFoundError("no PostgreSQL server binaries (initdb, pg_ctl)")
    account = _server_account()
    base = Path(tempfile.mkdtemp(prefix="dmp-teach-pg-"))
    server = PgServer(base=base, bindir=bindir, account=account)
    try:
        if account is not None:
            os.chown(base, *account)
        server.watch()
        initdb = ["initdb", "-D", str(server.data), "-U", DB_USER, "-A", "trust", "-E", "UTF8"]
        log = ["-l", str(base / "server.log")]
        start = ["-o", _options(base, durable=durable), "start"]
        steps = [
            [*initdb, "--locale=C", "--no-sync", "--no-instructions"],
            ["pg_ctl", "-D", str(server.data), *log, "-w", "-t", f"{timeout:.0f}", *start],
        ]
        for argv in steps:
            done = server._as_server(argv)
            if done.returncode != 0:
                log = base / "server.log"
                tail = log.read_text()[-2000:] if log.exists() else ""
                raise RuntimeError(f"{argv[0]} failed: {done.stdout}{done.stderr}{tail}")
        _wait_ready(server, timeout)
    except BaseException:
        server.stop()
        raise
    return server


def _options(base: Path, *, durable: bool = False) -> str:
    settings = {
        "listen_addresses": "''",
        "unix_socket_directories": f"'{base}'",
        "max_connections": "60",
        "shared_buffers": "32MB",
    }
    if not durable:
        settings |= {"fsync": "off", "full_page_writes": "off"}
    return " ".join(f"-c {k}={v}" for k, v in settings.items())


def _wait_ready(server: PgServer, timeout: float) -> None:
    import psycopg

    deadline = time.monotonic() + timeout
    while True:
        try:
            with psycopg.connect(server.url(), connect_timeout=2):
                return
        except psycopg.OperationalError as exc:
            if time.monotonic() > deadline:
                raise RuntimeError(f"the test server did not accept connections: {exc}") from exc
            time.sleep(0.05)


@contextlib.contextmanager
def running_server(timeout: float = 60.0, *, durable: bool = False):  # type: ignore[no-untyped-def]
    """A server for the duration of a ``with`` block (stopped however the block ends)."""
    server = start_server(timeout, durable=durable)
    try:
        yield server
    finally:
        server.stop()
