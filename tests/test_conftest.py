"""tests/conftest.py: the files run longest first by tests/durations.json, each file's tests in
their order; a skip fails the suite in CI (with the names of what was skipped and why), and stays
a skip elsewhere (run on a small suite of its own, with the suite's conftest)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from tests import conftest, durations
from tests.conftest import _in_ci

CONFTEST = Path(__file__).with_name("conftest.py")
SUITE = """
import pytest

def test_runs():
    assert True

def test_needs_a_tool():
    pytest.skip("no frobnicator on this machine")

@pytest.mark.xfail(strict=True)
def test_a_known_miss():
    assert False
"""


def _run(tmp_path: Path, ci: str | None, *args: str) -> subprocess.CompletedProcess[str]:
    (tmp_path / "conftest.py").write_text(CONFTEST.read_text())
    (tmp_path / "test_suite.py").write_text(SUITE)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(CONFTEST.parents[1])  # the copied conftest imports tests.durations
    if ci is not None:
        env["CI"] = ci
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args]
    return subprocess.run(
        [*command, str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )


def test_a_skip_fails_the_run_in_ci_and_names_what_was_skipped(tmp_path: Path) -> None:
    done = _run(tmp_path, "true", "-n", "1")  # as ./scripts/test runs it: through xdist
    assert done.returncode == 1, done.stdout + done.stderr
    assert "1 test(s) skipped in CI, which fails the run" in done.stdout
    assert "test_suite.py::test_needs_a_tool: Skipped: no frobnicator on this machine" in (
        done.stdout
    )
    assert "1 passed, 1 skipped, 1 xfailed" in done.stdout  # the xfail is not a skip


def test_outside_ci_a_skip_is_a_skip(tmp_path: Path) -> None:
    done = _run(tmp_path, None)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "skipped in CI" not in done.stdout


@pytest.mark.parametrize(
    ("value", "ci"), [("true", True), ("1", True), ("", False), ("0", False), ("false", False)]
)
def test_what_counts_as_ci(monkeypatch: pytest.MonkeyPatch, value: str, ci: bool) -> None:
    monkeypatch.setenv("CI", value)
    assert _in_ci() is ci


def test_files_run_longest_first_and_each_files_tests_in_their_order(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(durations, "load", lambda: {"t/b.py": 9.0, "t/c.py": 2.0})
    names = ["t/a.py::x", "t/a.py::y", "t/b.py::x", "t/c.py::x", "t/b.py::y", "t/d.py::x"]
    items = [SimpleNamespace(nodeid=name) for name in names]
    conftest.pytest_collection_modifyitems(items)  # type: ignore[arg-type]
    order = [item.nodeid for item in items]
    assert order == ["t/b.py::x", "t/b.py::y", "t/c.py::x", "t/a.py::x", "t/a.py::y", "t/d.py::x"]


def test_the_figures_are_each_files_sum_of_a_junit_report(tmp_path: Path) -> None:
    report = tmp_path / "junit.xml"
    report.write_text(
        '<testsuites><testsuite name="pytest">'
        '<testcase classname="tests.a.test_x" name="one" time="1.25"/>'
        '<testcase classname="tests.a.test_x" name="two" time="0.5"/>'
        '<testcase classname="tests.test_y" name="one" time="3"/>'
        "</testsuite></testsuites>"
    )
    assert durations.per_file([report]) == {"tests/a/test_x.py": 1.75, "tests/test_y.py": 3.0}


def test_every_file_the_figures_name_exists() -> None:
    """A renamed file keeps no stale figure (it would only cost time, but say so)."""
    root = Path(__file__).resolve().parents[1]
    figures = durations.load()
    assert len(figures) > 100
    assert [path for path in figures if not (root / path).is_file()] == []
