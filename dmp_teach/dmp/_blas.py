"""Single-threaded BLAS for the small, skinny matrix products of fitting and rollout.

OpenBLAS splits even a (2501 x 50) @ (50 x 7) product over all cores; on a busy 2-core
machine that made one product take ~4 ms instead of ~0.1 ms (measured). The DMP hot paths
therefore run with one BLAS thread via ``threadpoolctl`` (a no-op context if it is missing).
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Callable, Iterator
from typing import Any, ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")

_controller: Any = None
_held = threading.local()
"""``_held.depth``: how many :func:`one_blas_thread` calls this thread is inside."""


def single_threaded_blas() -> contextlib.AbstractContextManager[Any]:
    """A context manager limiting BLAS to one thread (``threadpoolctl``), else a no-op."""
    global _controller
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - threadpoolctl is a declared dependency
        return contextlib.nullcontext()
    if _controller is None:
        import scipy.linalg  # noqa: F401  (load scipy's OpenBLAS before inspecting)

        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")


@contextlib.contextmanager
def _held_limit() -> Iterator[None]:
    """:func:`single_threaded_blas`, set only by the outermost call of this thread (a nested
    one, e.g. the refit inside ``correct()``, would set and restore the same limit again:
    12 µs each, measured)."""
    depth = getattr(_held, "depth", 0)
    _held.depth = depth + 1
    try:
        if depth:
            yield
        else:
            with single_threaded_blas():
                yield
    finally:
        _held.depth = depth


def one_blas_thread(func: Callable[P, R]) -> Callable[P, R]:
    """Decorator: run ``func`` under :func:`single_threaded_blas` (once per thread when
    nested)."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with _held_limit():
            return func(*args, **kwargs)

    return wrapper
