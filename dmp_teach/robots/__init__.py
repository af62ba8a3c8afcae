"""The robot factory: every robot dmp-teach drives is opened here, by name.

``open_robot(name="sim", **options)`` returns a :class:`dmp_teach.robot.Robot`. The drivers are
registered by name in one table; a driver's module is imported only when that robot is opened,
so ``--robot franka`` never imports MuJoCo and ``--robot sim`` never imports a network client.
Every command that moves or shows a robot, the TUI and the headless runs get their robot from
here (the CLI through ``dmp_teach.cli.common.add_robot_options``); nothing above
``dmp_teach.sim`` imports the simulation except through this package.

What a robot can do beyond :class:`~dmp_teach.robot.Robot` is asked with the capability
protocols of :mod:`dmp_teach.robot` (``isinstance(robot, SupportsToolPath)``, ...), never by
its class.

How a driver registers
----------------------
1. Write the driver: a module (e.g. ``dmp_teach/robots/myarm.py``) with a class implementing
   :class:`~dmp_teach.robot.Robot` (and the capability protocols it can honour) and an *opener*,
   a function taking keyword arguments only and returning the robot::

       def open_myarm(*, host: str, speed: float | None = None) -> MyArm: ...

   Errors the user can cause raise :class:`~dmp_teach.errors.RobotError` with ``param=`` set to
   the keyword they are about (``RobotError("cannot connect to 10.0.0.2", param="host")``); the
   CLI adds the option (``--host``) to the line it prints.
2. Add one entry to :data:`BUILTIN_DRIVERS` below (or call :func:`register_driver` at run time,
   e.g. from a test or a plug-in)::

       RobotDriver(
           "myarm",
           "My arm over the network",
           "dmp_teach.robots.myarm:open_myarm",
           options=(RobotOption("host", "address of the arm's controller", metavar="HOST"),),
       )

   ``options`` are the keywords the command line offers (``--host HOST``); an opener may take
   more keywords for programs (the simulation's ``seed``). Two drivers declaring an option of
   the same name share one command-line option. ``virtual_operator=True`` declares that the
   opened robot has a virtual operator (the simulation's): only such a robot runs the
   headless demo (``dmp-teach demo``, ``dmp-teach`` without a terminal); a real arm is
   refused before it is opened.
3. That is all: ``dmp-teach --robot myarm --host ...`` and ``dmp-teach execute ... --robot
   myarm`` now open it. Tests: open it with ``open_robot("myarm", ...)``.

The built-in drivers: ``sim`` (the MuJoCo cell, :mod:`dmp_teach.robots.sim`, the default) and
``franka`` (a Franka arm through franky, :mod:`dmp_teach.robots.franka`).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from dmp_teach.errors import RobotError
from dmp_teach.robot import Robot

DEFAULT_ROBOT = "sim"


@dataclass(frozen=True)
class RobotOption:
    """A keyword of a driver's opener that the command line offers as an option.

    Attributes
    ----------
    param : str
        Keyword name (``"host"``); the CLI option is ``--host`` (underscores become dashes).
    help : str
        One line for ``--help``.
    type : callable
        Converts the command-line text (``str``, ``float``, ...).
    metavar : str, optional
        Placeholder in the usage line.
    choices : callable, optional
        Returns the allowed values; called when the parser is built (so a registry such as
        the simulation's scenarios is read then, not at import).
    default : object
        Value when the option is not given on the command line; ``None`` leaves the opener's
        own default.
    """

    param: str
    help: str
    type: Callable[[str], Any] = str
    metavar: str | None = None
    choices: Callable[[], Sequence[str]] | None = None
    default: Any = None


@dataclass(frozen=True)
class RobotDriver:
    """One robot driver of the factory.

    Attributes
    ----------
    name : str
        What ``--robot`` takes (``"sim"``, ``"franka"``).
    summary : str
        One line for ``--help``.
    opener : str
        ``"package.module:function"``; imported when the robot is opened, not before.
    options : tuple of RobotOption
        The opener's keywords offered on the command line.
    virtual_operator : bool
        The opened robot comes with a virtual operator (``SupportsVirtualOperator``: the
        simulation), which the headless demo needs to lead it; known before it is opened, so
        that a demo of a real arm is refused before connecting to it.
    """

    name: str
    summary: str
    opener: str
    options: tuple[RobotOption, ...] = ()
    virtual_operator: bool = False

    def load(self) -> Callable[..., Robot]:
        """Import the driver module and return its opener."""
        module_name, _, attr = self.opener.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise RobotError(
                f"the {self.name} robot driver cannot be loaded ({exc}); is its package installed?",
                param="robot",
            ) from exc
        opener = getattr(module, attr, None)
        if not callable(opener):
            raise RobotError(f"the {self.name} robot driver has no opener {self.opener!r}")
        return opener


def _scenario_names() -> tuple[str, ...]:
    from dmp_teach.robots.sim import scenario_names

    return scenario_names()


def _friction_choices() -> tuple[str, ...]:
    from dmp_teach.robots.franka.feedforward import FRICTION_CHOICES  # (not franky)

    return FRICTION_CHOICES


BUILTIN_DRIVERS: tuple[RobotDriver, ...] = (
    RobotDriver(
        "sim",
        "the simulated YuMi-like arm in a MuJoCo cell (default)",
        "dmp_teach.robots.sim:open_sim",
        options=(
            RobotOption(
                "scenario",
                "simulated cell of the sim robot (default A; the scenario registry's names)",
                choices=_scenario_names,
            ),
            RobotOption(
                "speed",
                "robot speed factor; sim: its clock against the wall clock (TUI default 1.0); "
                "franka: the execution speed 0.1-1 (a DMP's first run at most 0.25)",
                type=float,
                metavar="F",
            ),
        ),
        virtual_operator=True,
    ),
    RobotDriver(
        "franka",
        "a Franka arm (FR3 or Panda) through franky-control (see docs/robots.md)",
        "dmp_teach.robots.franka:open_franka",
        options=(
            RobotOption("host", "the Franka's FCI address (franka)", metavar="HOST"),
            RobotOption("model", "Franka model: fr3 (default) or panda (franka)", metavar="M"),
            RobotOption("speed", "execution speed factor 0.1-1 (franka)", type=float),
            RobotOption(
                "realtime",
                "franka: require a realtime kernel: auto (default; not for a loopback host, "
                "i.e. a simulator), enforce, ignore",
                metavar="MODE",
            ),
            RobotOption(
                "joint_friction",
                "franka: joint friction fed forward: none (default; an arm compensates its own) "
                "or franky-sim (the simulator's, which it does not compensate)",
                choices=_friction_choices,
            ),
        ),
    ),
)
"""The drivers shipped with dmp-teach (add yours here, see the module docstring)."""

_DRIVERS: dict[str, RobotDriver] = {d.name: d for d in BUILTIN_DRIVERS}


def register_driver(driver: RobotDriver, *, replace: bool = False) -> None:
    """Add ``driver`` to the factory (``replace``: overwrite one of the same name)."""
    if driver.name in _DRIVERS and not replace:
        raise RobotError(f"a robot driver named {driver.name!r} is registered already")
    _DRIVERS[driver.name] = driver


def unregister_driver(name: str) -> None:
    """Remove the driver ``name`` (tests that registered one clean up with this)."""
    _DRIVERS.pop(name, None)


def drivers() -> dict[str, RobotDriver]:
    """The registered drivers by name (a copy)."""
    return dict(_DRIVERS)


def driver(name: str) -> RobotDriver:
    """The driver registered as ``name``; :class:`RobotError` (``param="robot"``) if none."""
    try:
        return _DRIVERS[name]
    except KeyError:
        known = ", ".join(sorted(_DRIVERS))
        raise RobotError(f"unknown robot {name!r}; choose one of {known}", param="robot") from None


def takes_option(name: str, param: str) -> bool:
    """Whether the opener of robot ``name`` takes keyword ``param`` (imports the driver)."""
    params = inspect.signature(driver(name).load()).parameters
    return param in params or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def open_robot(name: str = DEFAULT_ROBOT, **options: Any) -> Robot:
    """Open the robot ``name`` with the opener's keyword ``options``.

    Options whose value is ``None`` are left out (the opener's default applies), so a command
    line can hand over every option it parsed.

    Raises
    ------
    RobotError
        Unknown robot (``param="robot"``), an option this robot does not take
        (``param=`` that option), or whatever the driver raises when opening.
    """
    entry = driver(name)
    opener = entry.load()
    given = {k: v for k, v in options.items() if v is not None}
    params = inspect.signature(opener).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    for key in given:
        if not takes_any and key not in params:
            raise RobotError(f"the {name} robot does not take the option {key!r}", param=key)
    robot = opener(**given)
    if not isinstance(robot, Robot):
        raise RobotError(f"the {name} robot driver returned {type(robot).__name__}, not a Robot")
    return robot


__all__ = [
    "BUILTIN_DRIVERS",
    "DEFAULT_ROBOT",
    "RobotDriver",
    "RobotOption",
    "driver",
    "drivers",
    "open_robot",
    "register_driver",
    "takes_option",
    "unregister_driver",
]
