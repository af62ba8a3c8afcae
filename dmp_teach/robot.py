"""The robot interface: what the teaching workflow needs from any robot, simulated or real.

The workflow (``dmp_teach.workflow``) talks to a robot only through :class:`Robot`. The MuJoCo
cell (``dmp_teach.sim.SimRobot``) implements it; a driver for a real arm implements the same few
members and plugs in unchanged.

Notes for driver authors
------------------------
A real robot must provide, for its arm's joints in a fixed order:

* **Joint names and limits** — position limits (rad) and absolute velocity limits (rad/s).
  The workflow refuses any DMP rollout outside them *before* anything moves.
* **State** — the measured joint positions and velocities, with the robot's own clock.
* **Position streaming at the control rate** — :meth:`Robot.execute` receives a reference
  trajectory (any sample times; the driver resamples to its control period with a zero-order
  hold or linear interpolation), streams it to the joint controller at ``control_rate`` Hz
  (the paper used ABB's ExtCtrl at 250 Hz), records the *measured* joint positions at the
  same rate, and returns them. It must stop promptly, holding position, when the ``stop`` event
  is set, and call ``on_tick`` from its control thread with each measured state (keep the
  callback cheap; the UI copies into a buffer).
* **Lead-through** — :meth:`Robot.start_lead_through` makes the arm gravity compensated and
  compliant so a person can lead it by hand, and starts recording the measured joint positions
  at the control rate in the driver's own thread. :meth:`Robot.recording_sample` returns the
  index of the newest recorded sample, so that a key press (the separation mark) can be stamped
  with the sample at which it happened. :meth:`Robot.stop_lead_through` stops recording, holds
  the arm where it is, and returns the recording.
* **Reset** — move (slowly, safely) to a start configuration.

Everything user-facing that can go wrong raises :class:`dmp_teach.errors.RobotError` (or
:class:`~dmp_teach.errors.LimitViolation`, :class:`~dmp_teach.errors.SimulationUnstable`).

Optional: a robot that can judge the task itself (the simulation can; a real cell may have
sensors) also implements :class:`SupportsTaskCheck`; the workflow then proposes a verdict to
the operator instead of asking blind.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Joint limits of an arm.

    Parameters
    ----------
    lower, upper : array, shape (n_joints,)
        Position limits in rad.
    velocity : array, shape (n_joints,)
        Absolute velocity limits in rad/s.
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray


@dataclass(frozen=True, eq=False)
class JointState:
    """One measured state of the arm.

    Parameters
    ----------
    t : float
        Robot clock in seconds.
    q, qd : array, shape (n_joints,)
        Joint positions (rad) and velocities (rad/s).
    """

    t: float
    q: FloatArray
    qd: FloatArray


@dataclass(frozen=True)
class TaskResult:
    """A robot's own judgement of the last execution (e.g. the simulation's task checks).

    Attributes
    ----------
    success : bool
        The task was achieved (e.g. the peg is inserted and held).
    collision : bool
        The arm or tool touched an obstacle it must not touch.
    stuck : bool
        The reference ran on but the arm stopped following (blocked by contact).
    summary : str
        One line for the operator, e.g. ``"inserted 18 mm deep"`` or ``"stuck on case edge"``.
    details : dict
        Figures behind the verdict (depths, distances, contact bodies), for logs and tests.
    """

    success: bool
    collision: bool = False
    stuck: bool = False
    summary: str = ""
    details: dict[str, object] = field(default_factory=dict)


TickCallback = Callable[[JointState], None]


@runtime_checkable
class Robot(Protocol):
    """The robot the workflow drives. See the module docstring for the contract."""

    @property
    def name(self) -> str:
        """Robot model, e.g. ``"yumi-sim-left"``; stored in DMP context metadata."""
        ...

    @property
    def cell(self) -> str:
        """Cell or scenario identifier, e.g. ``"scenario-A"``; stored in context metadata."""
        ...

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, in the order of every array this robot takes or returns."""
        ...

    @property
    def limits(self) -> JointLimits:
        """Position and velocity limits."""
        ...

    @property
    def control_rate(self) -> float:
        """Reference streaming and recording rate in Hz (250 for the paper's ExtCtrl)."""
        ...

    def read_state(self) -> JointState:
        """The current measured state."""
        ...

    def reset(self, q: FloatArray | None = None) -> None:
        """Move to start configuration ``q`` (shape ``(n_joints,)``); the home pose if ``None``."""
        ...

    def execute(
        self,
        reference: Trajectory,
        *,
        stop: threading.Event | None = None,
        on_tick: TickCallback | None = None,
    ) -> Trajectory:
        """Stream ``reference`` at the control rate and return the measured motion.

        Blocks until the reference is finished (plus a short settling time) or ``stop`` is set.
        The returned trajectory has kind ``"evaluation"`` and one sample per control period.
        """
        ...

    def start_lead_through(self) -> None:
        """Become compliant and start recording at the control rate."""
        ...

    def recording_sample(self) -> int:
        """Index of the newest sample of the current recording (``-1`` before the first)."""
        ...

    def recording(self) -> Trajectory | None:
        """A copy of what has been recorded so far (``None`` when nothing is), for live plots."""
        ...

    def stop_lead_through(self) -> Trajectory:
        """Stop recording, hold position, and return the recording (kind ``"demonstration"``)."""
        ...


@runtime_checkable
class SupportsTaskCheck(Protocol):
    """A robot that can judge whether its last execution achieved the task."""

    def task_result(self) -> TaskResult:
        """The verdict on the last :meth:`Robot.execute`."""
        ...
