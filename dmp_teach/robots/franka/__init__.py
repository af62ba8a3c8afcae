"""The Franka driver (FR3 or Panda, through franky): ``open_robot("franka", host=...)``.

Modules: :mod:`.driver` (:class:`FrankaRobot`: connection, moves, status, recovery),
:mod:`.execution` (streaming a reference on the arm's clock and watching it), :mod:`.lead`
(lead-through in guiding mode), :mod:`.moves` (moves to a pose and the settle hold),
:mod:`.spec` (the datasheet limits), :mod:`.poses` (tool poses and the inverse kinematics of a
Cartesian DMP on libfranka's model), :mod:`.support` (importing franky, the execution report,
commands with a timeout, franky's errors in one line). The streaming parts that are not
Franka's (the reference plan, the state recorder, the resampling) are
:mod:`dmp_teach.robots.streaming`, for any real-arm driver.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from dmp_teach.robots.franka.driver import (
        ARM_RATE,
        MAX_DEVIATION,
        SETTLE_TIME,
        ExecutionReport,
        FrankaRobot,
        open_franka,
    )


def __getattr__(name: str) -> Any:
    """The driver's names, imported on first use (PEP 562): :mod:`.spec` alone (the datasheet
    limits, which the study's arm checks read) does not pull in the driver and the streaming
    parts with scipy.interpolate -- about 0.4 s of every ``dmp-teach`` command's start, as the
    parser's experiment options import the study."""
    if name in __all__:
        return getattr(importlib.import_module("dmp_teach.robots.franka.driver"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ARM_RATE",
    "MAX_DEVIATION",
    "SETTLE_TIME",
    "ExecutionReport",
    "FrankaRobot",
    "open_franka",
]
