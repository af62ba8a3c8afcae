"""The ``sim`` driver: the MuJoCo cell (:mod:`dmp_teach.sim`) behind the robot factory.

The one place above the simulation that imports it. ``open_sim`` opens a
:class:`~dmp_teach.sim.robot.SimRobot`; the scenario registry (the cells it can load, each with
its title and the paper's reference result) is read through :func:`scenarios` /
:func:`scenario_names`, which do not load MuJoCo.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dmp_teach.errors import RobotError

if TYPE_CHECKING:
    from dmp_teach.sim.robot import SimRobot
    from dmp_teach.sim.scenarios import Scenario


def open_sim(
    *, scenario: str = "A", seed: int = 0, speed: float | None = None, realtime: bool = False
) -> SimRobot:
    """The simulated arm in ``scenario``'s cell.

    Parameters
    ----------
    scenario : str
        A name in the scenario registry (:func:`scenario_names`).
    seed : int
        Recorded with the run (the physics itself has no noise).
    speed : float or None
        ``None``: synchronous, as fast as possible (scripts, tests, experiments); a factor
        > 0: the simulation clock runs at ``speed`` × the wall clock, with a background physics
        thread in lead-through (the TUI; 1.0 = real time).
    realtime : bool
        Run against the wall clock even without a ``speed`` (then at 1.0): what an interactive
        front end asks of every robot (a real one always is).
    """
    if realtime and speed is None:
        speed = 1.0
    if speed is not None and not speed > 0:
        raise RobotError(
            f"the simulation speed must be a positive factor, got {speed}", param="speed"
        )
    from dmp_teach.sim.robot import SimRobot
    from dmp_teach.sim.scenarios import get

    return SimRobot(get(scenario), seed=seed, realtime_factor=speed)


def scenarios() -> dict[str, Scenario]:
    """The simulation's scenario registry, by name (a copy; see :mod:`dmp_teach.sim.scenarios`)."""
    from dmp_teach.sim import scenarios as registry

    return registry.scenarios()


def scenario_names() -> tuple[str, ...]:
    """The names ``--scenario`` takes, in registration order."""
    from dmp_teach.sim import scenarios as registry

    return registry.names()


def scenario(name: str) -> Scenario:
    """The registered scenario ``name`` (:class:`RobotError` with ``param="scenario"`` if none)."""
    from dmp_teach.sim import scenarios as registry

    return registry.get(name)
