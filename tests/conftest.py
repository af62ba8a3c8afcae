"""Suite-wide rules.

The files run longest first, by their measured worker-seconds (tests/durations.py): with
``--dist loadfile --no-loadscope-reorder`` (``./scripts/test``) xdist hands them out in this
order, so no long file starts last. Within a file the order is unchanged.

In CI (``CI`` set, as ``./scripts/test`` is run there) a skipped test fails the run: every skip
of this suite is a missing tool, package or server (tmux, zsh, Ray, PostgreSQL's binaries, the
mount namespaces), and on the CI machine that is a broken set-up hiding the tests it would run,
not a reason to pass. Elsewhere skips stay skips (a laptop without PostgreSQL).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests import durations

_skipped: list[str] = []


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() not in ("", "0", "false", "no")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    seconds = durations.load()
    items.sort(key=lambda item: -seconds.get(item.nodeid.split("::", 1)[0], 0.0))  # stable


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        _skipped.append(f"{report.nodeid}: {reason}")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if _in_ci() and _skipped and exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if _in_ci() and _skipped:
        terminalreporter.write_line(
            f"dmp-teach: {len(_skipped)} test(s) skipped in CI, which fails the run (install "
            "what they name; scripts/bootstrap.sh installs tmux, zsh and the `dev` extra):",
            red=True,
        )
        for line in _skipped:
            terminalreporter.write_line(f"  {line}")


@pytest.fixture
def ray_tmpdir(monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Where a local Ray keeps its session (logs, sockets): a short directory of our own
    (unix socket paths are at most 107 bytes), removed afterwards (Ray leaves it in /tmp/ray)."""
    path = Path(tempfile.mkdtemp(prefix="ray-"))
    monkeypatch.setenv("RAY_TMPDIR", str(path))
    yield path
    shutil.rmtree(path, ignore_errors=True)
