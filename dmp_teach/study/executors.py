"""Where a study's trials run: one interface, a process pool on this machine or a Ray cluster.

A study is a list of independent trials, each a pure function of its :class:`TrialSpec`
(scenario, seed, noise level, methods, cell): the trial builds its own robot and operator from
its seed, so its result does not depend on where or beside what it ran. An executor maps such a
function over the specs and hands each result back as it finishes::

    for index, trial in executor.map_unordered(run_spec, specs):
        ...  # index: the spec's position in ``specs``

:func:`dmp_teach.study.experiment.run_trials` is the one caller: it restores the order of
``specs``, reports each finished trial (the progress bar) and turns Ctrl-C into "stop, keep what
finished". An executor's part of Ctrl-C is its generator's clean-up (``finally``): the pending
trials are dropped and the workers stopped, whether the consumer was interrupted, raised, or
closed the generator early.

The two executors (``dmp-teach experiment --executor process|ray``):

* :class:`ProcessExecutor` -- ``workers`` spawned processes of this machine
  (:class:`concurrent.futures.ProcessPoolExecutor`); one worker runs in this process.
* :class:`RayExecutor` -- each trial a Ray task (``num_cpus=1``; a task whose worker or node
  died is run again, up to 3 times: a trial is a pure function of its spec, so a rerun gives
  the same result); on a local Ray started for the run (sized to ``workers`` CPUs, no
  dashboard, no usage report, its workers at this process's niceness, stopped at the end) when
  no ``address`` is given, else on the cluster there
  (docs/experiment.md: ``ray start --head`` and what the workers need). Ray is an extra
  (``pip install 'dmp-teach[ray]'``) and imported only here, only when this executor runs.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
from collections.abc import Callable, Generator, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Protocol, TypeVar

from dmp_teach.errors import ExecutorError

__all__ = [
    "EXECUTORS",
    "INSTALL_HINT",
    "ProcessExecutor",
    "RayExecutor",
    "TrialExecutor",
    "open_executor",
]

T = TypeVar("T")
R = TypeVar("R")

#: the names of ``--executor``
EXECUTORS = ("process", "ray")

#: How to install Ray (said when it is missing).
INSTALL_HINT = "pip install 'dmp-teach[ray]'"

#: How often a Ray task whose worker or node died is run again (never for an exception of the
#: trial itself: that is raised, as with the process pool)
RETRIES = 3

#: Seconds to wait for a TCP connection to a cluster's address before saying it cannot be
#: reached (``ray.init`` itself retries a wrong address for minutes).
CONNECT_TIMEOUT_S = 5.0


class TrialExecutor(Protocol):
    """What runs a study's trials (module docstring).

    Used as a context manager around several :meth:`map_unordered` calls (a sweep's values),
    it keeps its workers (a Ray connection) between them; each call without it sets them up
    and tears them down itself.
    """

    def __enter__(self) -> TrialExecutor: ...

    def __exit__(self, *exc: object) -> None: ...

    def map_unordered(
        self, fn: Callable[[T], R], items: Sequence[T]
    ) -> Generator[tuple[int, R], None, None]:
        """``(i, fn(items[i]))`` for every item, in the order they finish.

        ``fn`` is a module-level function (it is pickled by reference); an exception raised by
        it is raised here. Closing the generator or an exception in it drops the pending items
        and stops the workers.
        """
        ...


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ctrl-C ignored while the workers start (from the main thread only): a spawned process
    keeps an ignored ``SIGINT``, so the terminal's Ctrl-C, which reaches every process of the
    group, stops the run through this process alone (a worker interrupted while importing
    printed a traceback, issue 25 item 9)."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


@contextmanager
def _sigint_held() -> Iterator[None]:
    """``SIGINT`` blocked while a local Ray starts (from the main thread only), then
    delivered: Ray's processes (GCS, raylet, agents, workers) inherit the blocked signal and
    never see the terminal's Ctrl-C, so this process alone stops the run and shuts Ray down
    (a raylet stopped by the Ctrl-C itself left its agents running); a Ctrl-C pressed while
    Ray starts is not lost, it arrives here when the block ends."""
    main = threading.current_thread() is threading.main_thread()
    if main:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        if main:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


class ProcessExecutor:
    """``workers`` spawned processes of this machine; ``workers <= 1`` runs in this process.

    Parameters
    ----------
    workers : int
        How many processes run trials at once.
    """

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    def __enter__(self) -> ProcessExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def map_unordered(
        self, fn: Callable[[T], R], items: Sequence[T]
    ) -> Generator[tuple[int, R], None, None]:
        """:meth:`TrialExecutor.map_unordered` on the process pool."""
        if self.workers <= 1:
            for i, item in enumerate(items):
                yield i, fn(item)
            return
        import concurrent.futures as cf
        import multiprocessing as mp

        with _sigint_ignored():
            pool = cf.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=mp.get_context("spawn")
            )
            futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
        finished = False
        try:
            for future in cf.as_completed(futures):
                yield futures[future], future.result()
            finished = True
        finally:
            if not finished:
                for future in futures:
                    future.cancel()
                for process in list(getattr(pool, "_processes", {}).values()):
                    process.terminate()  # their trials are dropped: nothing to wait for at exit
            pool.shutdown(wait=True, cancel_futures=True)


def _import_ray() -> Any:
    """The ``ray`` module, or :class:`ExecutorError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ExecutorError(
            f"the Ray executor needs the ray package: {INSTALL_HINT}", param="executor"
        ) from None
    return ray


def _host_port(address: str) -> tuple[str, int] | None:
    """The TCP endpoint of a cluster address (``HOST:PORT`` of its head), ``None`` for
    ``auto`` (the cluster ``ray start`` started on this machine, or ``$RAY_ADDRESS``);
    :class:`ExecutorError` for anything else."""
    if address == "auto":
        return None
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ExecutorError(
            f"the cluster address {address!r} is not HOST:PORT or auto "
            "(e.g. 10.0.0.5:6379, what `ray start --head` prints)",
            param="address",
        )
    return host.strip("[]"), int(port)


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Refuse, in one line, a cluster address that nothing listens on (before ``ray.init``,
    which would retry it for minutes and print the C++ core's warnings)."""
    endpoint = _host_port(address)
    if endpoint is None:
        return
    try:
        with socket.create_connection(endpoint, timeout=timeout):
            pass
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise ExecutorError(
            f"cannot reach a Ray cluster at {address}: {why} (is `ray start --head` running "
            "there, and is this its address?)",
            param="address",
        ) from None


class RayExecutor:
    """Each trial a Ray task, on a local Ray or on the cluster at ``address``.

    Parameters
    ----------
    address : str, optional
        A running cluster (``HOST:PORT`` of its head, or ``auto``); ``None`` starts a local
        Ray for the run and stops it at the end.
    workers : int, optional
        The local Ray's CPUs (default: every core); a cluster schedules on all of its own.
    """

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        self.ray = _import_ray()
        if address is not None:
            check_reachable(address)  # refused now, before anything runs
        self.address = address
        self.workers = workers
        self._held = False

    def __enter__(self) -> RayExecutor:
        self._connect()
        self._held = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._held:
            self._held = False
            self.ray.shutdown()

    def _connect(self) -> None:
        """``ray.init``: a cluster's, or a local one (no dashboard, usage statistics off)."""
        import logging

        ray = self.ray
        if ray.is_initialized():
            raise ExecutorError("Ray is already initialised in this process", param="executor")
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no report to the internet
        quiet = {"log_to_driver": False, "logging_level": logging.ERROR}
        if self.address is not None:
            try:
                ray.init(address=self.address, **quiet)
            except (ConnectionError, ValueError, RuntimeError, SystemExit) as exc:
                raise ExecutorError(
                    f"cannot connect to the Ray cluster at {self.address}: {exc}",
                    param="address",
                ) from None
            return
        with _sigint_held():
            ray.init(
                num_cpus=self.workers or os.cpu_count() or 1,
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                # Ray's workers run at niceness +15 by default (its raylet first): on a busy
                # machine they got a fraction of a core; a process pool's workers have ours
                _system_config={"worker_niceness": 0},
                **quiet,
            )

    def map_unordered(
        self, fn: Callable[[T], R], items: Sequence[T]
    ) -> Generator[tuple[int, R], None, None]:
        """:meth:`TrialExecutor.map_unordered` as Ray tasks (one CPU each; rerun, up to
        :data:`RETRIES` times, only when their worker or node died)."""
        ray = self.ray
        own = not self._held
        if own:
            self._connect()
        pending: list[Any] = []
        try:
            task = ray.remote(num_cpus=1, max_retries=RETRIES)(fn)
            refs = {task.remote(item): i for i, item in enumerate(items)}
            pending = list(refs)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    yield refs[ref], _result(ray, ref)
        finally:
            for ref in pending:  # dropped: cancelled, a running trial's worker stopped
                ray.cancel(ref, force=True)
            if own:
                ray.shutdown()


def open_executor(
    name: str, *, workers: int | None = None, address: str | None = None
) -> TrialExecutor:
    """The executor ``--executor name`` (:data:`EXECUTORS`) with ``workers`` (default: every
    core) and, for Ray, the cluster ``address``; refuses a missing Ray, a malformed address
    and an address for the process pool before any trial runs."""
    if name == "process":
        if address is not None:
            raise ExecutorError(
                "a cluster address needs the Ray executor (process runs on this machine)",
                param="address",
            )
        return ProcessExecutor(workers or os.cpu_count() or 1)
    if name == "ray":
        return RayExecutor(address, workers)
    raise ExecutorError(
        f"unknown executor {name!r} (choose from {', '.join(EXECUTORS)})", param="executor"
    )


def _result(ray: Any, ref: Any) -> Any:
    """A finished task's value. A worker that cannot import the trial's code (dmp-teach missing
    on a node) is said in one line; the trial's own exceptions are raised as they are
    (:class:`ray.exceptions.RayTaskError` is also an instance of the trial's exception class),
    as with the process pool."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        cause = getattr(exc, "cause", None)
        if isinstance(cause, RuntimeError) and "failed to import on the worker" in str(cause):
            raise ExecutorError(
                "a Ray worker cannot import the trial's code: install the same dmp-teach, Ray "
                f"and Python on every node of the cluster ({INSTALL_HINT})",
                param="address",
            ) from None
        raise
