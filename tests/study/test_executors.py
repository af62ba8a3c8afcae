"""Where the study's trials run (issue 24 item 4): the process pool or Ray, the same results.

* (``--executor ray`` on a local Ray gives the ``results.json`` of ``--executor process`` for
  the same seeds: ``tests/study/test_cli_experiment.py``, beside the worker-count check);
* without Ray, a malformed or unreachable cluster address, an address for the process pool and
  ``--workers`` for a cluster are each one line, before any trial;
* the core install pulls in neither Ray nor psycopg (they are the ``ray`` and ``postgres``
  extras), and the lock pins the version the suite ran with.
"""

from __future__ import annotations

import importlib.metadata
import re
import socket
import sys
import tomllib
from pathlib import Path
from types import SimpleNamespace

import pytest

from dmp_teach.cli import main
from dmp_teach.study import experiment as ex
from dmp_teach.study.executors import INSTALL_HINT

ROOT = Path(__file__).resolve().parents[2]


def _names(requirements: list[str]) -> set[str]:
    """The distribution names of requirement strings (``"psycopg[binary]>=3.1"`` → psycopg)."""
    return {re.split(r"[\s\[<>=!~;]", r, maxsplit=1)[0].lower() for r in requirements}


def test_the_core_install_pulls_in_neither_ray_nor_psycopg() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = _names(project["dependencies"])
    assert "numpy" in core and not core & {"ray", "psycopg", "psycopg-binary"}
    extras = project["optional-dependencies"]
    assert "ray" in _names(extras["ray"]) and "psycopg" in _names(extras["postgres"])
    # the installed metadata says the same: what pip installs without an extra
    installed = importlib.metadata.requires("dmp-teach") or []
    unconditional = _names([r for r in installed if "extra ==" not in r])
    assert "numpy" in unconditional and not unconditional & {"ray", "psycopg"}
    pins = dict(
        line.split("==", 1)
        for line in (ROOT / "requirements.lock").read_text().splitlines()
        if "==" in line and not line.startswith("#")
    )
    assert re.fullmatch(r"\d+\.\d+\.\d+", pins["ray"]), "the lock pins ray exactly"


@pytest.fixture
def no_trials(monkeypatch: pytest.MonkeyPatch) -> None:
    """A trial that would run fails the test (the refusals come before any)."""

    def run_trials(*_: object, **__: object) -> object:
        raise AssertionError("a trial ran")

    monkeypatch.setattr(ex, "run_trials", run_trials)


def _refused(capsys: pytest.CaptureFixture[str], *options: str) -> str:
    """``experiment`` with ``options``: exit status 2 and its one line on stderr."""
    argv = ["experiment", "--scenario", "A", "--trials", "1", *options]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_without_ray_the_ray_executor_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], no_trials: None
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray: ImportError
    err = _refused(capsys, "--executor", "ray")
    assert "needs the ray package" in err and INSTALL_HINT in err


def _closed_port() -> int:
    """A port of 127.0.0.1 that nothing listens on (it was free a moment ago)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_bad_address_is_one_line_before_any_trial(
    capsys: pytest.CaptureFixture[str], no_trials: None
) -> None:
    pytest.importorskip("ray", reason="Ray is the `ray` extra (in `dev`)")
    nowhere = f"127.0.0.1:{_closed_port()}"
    err = _refused(capsys, "--executor", "ray", "--address", nowhere)
    assert f"cannot reach a Ray cluster at {nowhere}" in err and "ray start --head" in err
    err = _refused(capsys, "--executor", "ray", "--address", "head-node")
    assert "is not HOST:PORT or auto" in err and "(option --address)" in err
    err = _refused(capsys, "--address", nowhere)  # the process pool is this machine's
    assert "needs the Ray executor" in err
    err = _refused(capsys, "--executor", "ray", "--address", nowhere, "--workers", "2")
    assert "--workers sizes a local Ray" in err


def test_a_worker_without_the_trials_code_is_one_line() -> None:
    """What Ray raises when a node cannot import the task's function (seen on a local Ray
    with the function's module on the driver's path only, 2026-12-24): a ``RayTaskError``
    caused by a ``RuntimeError``; the executor says it in one line. Any other error of a task
    is raised as it is."""
    ray = pytest.importorskip("ray", reason="Ray is the `ray` extra (in `dev`)")
    from dmp_teach.errors import ExecutorError
    from dmp_teach.study.executors import _result

    def failing(cause: BaseException) -> SimpleNamespace:
        def get(_ref: object) -> object:
            raise ray.exceptions.RayTaskError("f", "tb", cause, "ray::f", 1, "127.0.0.1")

        return SimpleNamespace(get=get, exceptions=ray.exceptions)

    missing = RuntimeError("The remote function failed to import on the worker. This may be")
    with pytest.raises(ExecutorError, match="install the same dmp-teach, Ray and Python"):
        _result(failing(missing), object())
    with pytest.raises(ray.exceptions.RayTaskError):
        _result(failing(ValueError("a bug in a trial")), object())
    assert _result(SimpleNamespace(get=lambda ref: ref * 2, exceptions=ray.exceptions), 21) == 42
