"""Single-threaded BLAS for the small, skinny matrix products of fitting and rollout.

OpenBLAS splits even a (2501 x 50) @ (50 x 7) product over all cores; on a busy 2-core
machine that made one product take ~4 ms instead of ~0.1 ms (measured). The DMP hot paths
therefore run with one BLAS thread via ``threadpoolctl`` (a no-op context if it is missing).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

P = ParamSpec("P")
R = TypeVar("R")

_controller: Any = None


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


def one_blas_thread(func: Callable[P, R]) -> Callable[P, R]:
    """Decorator: run ``func`` under :func:`single_threaded_blas`."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with single_threaded_blas():
            return func(*args, **kwargs)

    return wrapper
