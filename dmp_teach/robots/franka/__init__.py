"""The Franka driver (FR3 or Panda, through franky): ``open_robot("franka", host=...)``.

Modules: :mod:`.driver` (:class:`FrankaRobot`: connection, moves, status, recovery),
:mod:`.execution` (streaming a reference on the arm's clock and watching it), :mod:`.lead`
(lead-through in guiding mode), :mod:`.moves` (moves to a pose and the settle hold),
:mod:`.spec` (the datasheet limits), :mod:`.support` (importing franky, the execution report,
commands with a timeout, franky's errors in one line). The streaming parts that are not
Franka's (the reference plan, the state recorder, the resampling) are
:mod:`dmp_teach.robots.streaming`, for any real-arm driver.
"""

from dmp_teach.robots.franka.driver import (
    ARM_RATE,
    MAX_DEVIATION,
    SETTLE_TIME,
    ExecutionReport,
    FrankaRobot,
    open_franka,
)

__all__ = [
    "ARM_RATE",
    "MAX_DEVIATION",
    "SETTLE_TIME",
    "ExecutionReport",
    "FrankaRobot",
    "open_franka",
]
