"""The robot interface: what the teaching workflow needs from any robot, simulated or real.

The workflow (``dmp_teach.workflow``) talks to a robot only through :class:`Robot`. The MuJoCo
cell (``dmp_teach.sim.SimRobot``) implements it; a driver for a real arm implements the same few
members and plugs in unchanged.

Notes for driver authors
------------------------
A real robot must provide, for its arm's joints in a fixed order:

* **Joint names and limits** — position limits (rad), absolute velocity limits (rad/s) and,
  where the maker documents them, acceleration (rad/s²) and jerk (rad/s³) limits. The workflow
  refuses any DMP rollout outside them, or one that does not start at the measured state,
  *before* anything moves (:func:`dmp_teach.workflow.check_limits`).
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

Optional capabilities
---------------------
Not every robot can do everything. A capability is a small :func:`typing.runtime_checkable`
protocol here; a front end checks it with ``isinstance(robot, SupportsX)`` and words what is
missing, never by asking for a concrete class:

* :class:`SupportsArmStatus` — a real arm's own report (mode, errors, reflexes, contact) for
  the task panel, where there is no task check.
* :class:`SupportsMoveToStart` — a real arm that moves to a DMP's start only after the
  operator confirmed the slow move (:class:`PoseMove`: how far, how long).
* :class:`SupportsRecovery` — a real arm whose errors and reflexes are cleared by an error
  recovery command.
* :class:`SupportsTaskCheck` — the robot judges its last execution (the simulation's insertion,
  collision and stuck checks); the workflow then *proposes* a verdict instead of asking blind.
* :class:`SupportsToolPath` — forward kinematics of the tool (for the tool-path plot and the
  paper-style figures) and, where known, where the task wants the tool to go.
* :class:`SupportsPoseKinematics` — the tool's pose from joints (a recording as poses, so a
  Cartesian DMP can be fitted to a lead-through) and joints from poses (inverse kinematics of a
  Cartesian DMP's rollout, so it can be executed, :class:`PoseKinematics`): the simulation
  (MuJoCo) and the Franka (libfranka's model).
* :class:`SupportsViewer` — a 3-D viewer window in which a person may lead the arm.
* :class:`SupportsJog` — the hand target moved in small Cartesian steps (keyboard lead-through).
* :class:`SupportsVirtualOperator` — a scripted operator that teaches and corrects by itself
  (:class:`VirtualOperator`); the workflow's operator driver runs it.
* :class:`SupportsRendering` — pictures of the cell (a snapshot, the paper-style storyboard).
* :class:`SupportsSpeedPolicy` — a driver that plays references at its own speed factor,
  slows a reference's first execution and asks before moving to a pose (the Franka).
* :class:`SupportsExecutionReport` — the arm's own figures of its last execution and of how it
  came to rest at the start (:class:`ExecutionFigures`, :class:`SettlingFigures`).
* :class:`SupportsStatusReport` — the arm's own state report (mode, errors; ``robot check``).
* :class:`SupportsClose` — a connection to close when the command is done.
* :class:`SupportsBackOff` — in lead-through, the robot moves itself slowly back (or forward)
  along an executed motion and stops smoothly when told (:class:`BackOffStatus`); the motion
  is recorded into the running lead-through recording (issue 27).

A robot is obtained by name from the robot factory, :func:`dmp_teach.robots.open_robot`; that
module says how a driver registers.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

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
    acceleration : array, shape (n_joints,), optional
        Absolute acceleration limits in rad/s² (``None``: not checked).
    jerk : array, shape (n_joints,), optional
        Absolute jerk limits in rad/s³, for robots whose interface rejects discontinuous
        references (e.g. libfranka); ``None``: not checked.
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    acceleration: FloatArray | None = None
    jerk: FloatArray | None = None


@dataclass(frozen=True)
class CartesianLimits:
    """Limits of a tool's motion in Cartesian space (an arm's datasheet, e.g. libfranka's).

    Parameters
    ----------
    translation_velocity : float
        Largest speed of the tool's position, m/s.
    translation_acceleration : float
        Largest acceleration of its position, m/s².
    rotation_velocity : float
        Largest angular speed of its orientation, rad/s.
    rotation_acceleration : float
        Largest angular acceleration, rad/s².
    """

    translation_velocity: float
    translation_acceleration: float
    rotation_velocity: float
    rotation_acceleration: float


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


@runtime_checkable
class SupportsArmStatus(Protocol):
    """A real arm that reports its own state (mode, errors, reflexes, contact) in words."""

    def arm_status(self) -> str:
        """One line, e.g. ``"Idle; no errors; no contact"`` (cheap: the UI asks often)."""
        ...


@dataclass(frozen=True, eq=False)
class PoseMove:
    """A slow move of the arm to a pose, planned for the operator to confirm it.

    Attributes
    ----------
    target : array, shape (n_joints,)
        Where the arm goes (rad).
    start : array, shape (n_joints,)
        The measured joints when the move was planned (rad).
    distance_rad : float
        The largest joint move, ``max |target - start|``.
    joint : str
        The joint that moves most.
    duration_s : float
        How long the slow move takes, estimated from the arm's limits (robot clock).
    """

    target: FloatArray
    start: FloatArray
    distance_rad: float
    joint: str
    duration_s: float


@runtime_checkable
class SupportsMoveToStart(Protocol):
    """A real arm that moves to a start pose only after the operator confirmed the slow move
    (it moves in the operator's workspace); the workflow asks before an evaluation."""

    def plan_move(self, q: FloatArray) -> PoseMove | None:
        """The slow move from the measured joints to ``q`` (shape (n_joints,)), or ``None`` when
        the arm is there already. Raises :class:`~dmp_teach.errors.RobotError` for a pose
        outside the limits."""
        ...

    def move_to(self, move: PoseMove) -> None:
        """Make the confirmed ``move`` slowly and wait until the arm is at its target.

        Raises :class:`~dmp_teach.errors.RobotError` (nothing moved) when the arm is now
        farther from the target than when the move was planned (it was moved meanwhile).
        """
        ...


@runtime_checkable
class SupportsRecovery(Protocol):
    """A real arm whose errors and reflexes (collision, limit) are cleared by error recovery."""

    def arm_fault(self) -> str | None:
        """Why the arm needs recovery now, in one line (``"Reflex: joint_reflex"``), or ``None``
        when it reports no error (cheap: the UI asks often)."""
        ...

    def recover(self) -> bool:
        """Run the arm's error recovery; ``True`` when its errors were cleared."""
        ...


@runtime_checkable
class ToolKinematics(Protocol):
    """Forward kinematics of a robot's tool on its *own* state (see :class:`SupportsToolPath`)."""

    def positions(self, q: FloatArray) -> FloatArray:
        """World positions (m), shape (N, 3), of the tool tip along joint samples ``q`` (N, n)."""
        ...


@runtime_checkable
class SupportsToolPath(Protocol):
    """A robot whose tool path can be computed from joint positions."""

    def tool_kinematics(self) -> ToolKinematics:
        """A new forward-kinematics object with its own scratch state: the caller may use it
        from its own thread while the robot moves (one object per thread)."""
        ...

    def tool_target(self) -> FloatArray | None:
        """Where the task wants the tool tip (world, m, shape (3,)), or ``None`` if unknown."""
        ...


@runtime_checkable
class PoseKinematics(Protocol):
    """Forward and inverse kinematics of a robot's tool pose on its *own* state.

    A pose is ``(x, y, z, qw, qx, qy, qz)``: position (m) and unit quaternion, scalar first, in
    the robot's base frame; a pose trajectory has the columns ``x, y, z, qw, qx, qy, qz``
    (:data:`dmp_teach.dmp.cartesian_pose.POSE_NAMES`).
    """

    def poses(self, recording: Trajectory) -> Trajectory:
        """The tool poses (N, 7) of a recording of this robot's joints (N, n): forward
        kinematics of the measured joints, same times and kind, sign-continuous quaternions."""
        ...

    def pose_of(self, q: FloatArray) -> FloatArray:
        """The tool pose (7,) at the joints ``q`` (n,)."""
        ...

    def joint_reference(self, reference: Trajectory, q_start: FloatArray) -> Trajectory:
        """Joint positions (N, n) whose tool poses are ``reference``'s (N, 7), starting from
        the joints ``q_start`` (n,), inside the position limits; same times and kind.

        Raises :class:`~dmp_teach.errors.UnreachablePose` naming the first pose not reached
        (its time, position, orientation and residual) before anything moves."""
        ...


@runtime_checkable
class SupportsPoseKinematics(Protocol):
    """A robot whose tool pose is known from its joints, and its joints from a tool pose."""

    def pose_kinematics(self) -> PoseKinematics:
        """A new kinematics object with its own scratch state (one per thread)."""
        ...


@runtime_checkable
class SupportsCartesianLimits(Protocol):
    """A robot whose tool motion has documented Cartesian limits: a pose reference (a
    Cartesian DMP) is checked against them before its inverse kinematics, and refused in one
    line naming the quantity, the time and the limit."""

    @property
    def cartesian_limits(self) -> CartesianLimits: ...


@runtime_checkable
class ViewerWindow(Protocol):
    """An open viewer window (see :class:`SupportsViewer`)."""

    def is_running(self) -> bool:
        """Whether the window is still open (the user may close it)."""
        ...

    def close(self) -> None:
        """Close the window (idempotent, any thread)."""
        ...


@runtime_checkable
class SupportsViewer(Protocol):
    """A robot with a 3-D viewer window."""

    def open_viewer(self, *, lead: bool = True) -> ViewerWindow:
        """Open the viewer; with ``lead`` the person leads the arm there in lead-through.

        Raises :class:`~dmp_teach.errors.RenderingUnavailable` without a display.
        """
        ...

    @property
    def viewer_leads(self) -> bool:
        """An open viewer leads the arm in lead-through (instead of the hand or the keys)."""
        ...


@runtime_checkable
class SupportsJog(Protocol):
    """A robot whose lead-through hand can be moved in Cartesian steps (keyboard lead)."""

    def jog(self, dx: float, dy: float, dz: float) -> None:
        """Shift the hand target by ``(dx, dy, dz)`` m (world frame) in lead-through."""
        ...


@runtime_checkable
class BackOffKeys(Protocol):
    """The back-off key as a virtual operator holds it (:meth:`VirtualOperator.correct`):
    ``press`` starts the robot-led back-off, ``release`` stops it smoothly and returns the
    recording sample where it came to rest (the separation mark). The study's engine presses
    the robot's own :class:`SupportsBackOff`; a session's operator driver fires the session's
    ``back_off`` / ``release_back_off``."""

    def press(self) -> None: ...

    def release(self) -> int: ...

    def moving(self) -> bool:
        """The back-off still moves (it stops by itself at the path's start or when blocked)."""
        ...


@runtime_checkable
class VirtualOperator(Protocol):
    """A scripted operator that leads the arm of its robot (in lead-through).

    The workflow's operator driver (:mod:`dmp_teach.workflow.operator`) pairs it with a
    session; phases are named by :data:`OPERATOR_PHASES`.
    """

    def start_configuration(self) -> FloatArray:
        """Joint positions (n,) near the task's start (they vary a little, as in the paper)."""
        ...

    def demonstrate(self, *, deficient: bool = True) -> None:
        """The initial demonstration (deliberately deficient by default); blocks."""
        ...

    def correct(
        self,
        executed: Trajectory,
        *,
        wait_for_mark: bool = False,
        on_phase: Callable[[str], None] | None = None,
        back_off: BackOffKeys | None = None,
        hands_off: bool = False,
    ) -> int:
        """The corrective demonstration after ``executed``; returns the mark's sample index.

        Leads back along ``executed``, marks the separation (by itself after a reaction time,
        or with ``wait_for_mark`` when :meth:`press_mark` is called), demonstrates the right
        ending. ``on_phase(phase)`` is called (in this thread) as each phase begins. With
        ``back_off`` the robot goes back instead of the hand: the operator holds the key and
        lets go where it sees the motion was still good (the release is the mark). With
        ``hands_off`` (and ``wait_for_mark``) a person lets the robot back off (the TUI's held
        key): the hand stays off the arm, ``waiting for the mark``, until :meth:`press_mark`
        (after the back-off's release, or the mark key), then leads the right ending from
        where the arm is.
        """
        ...

    def press_mark(self) -> None:
        """Release a hand waiting for the mark (any thread)."""
        ...


OPERATOR_PHASES: tuple[str, ...] = (
    "demonstrating",
    "leading back",
    "waiting for the mark",
    "demonstrating the ending",
    "done",
)
"""The phases a virtual operator goes through: a demonstration is ``demonstrating`` → ``done``;
a correction is ``leading back`` → (``waiting for the mark``) → ``demonstrating the ending`` →
``done``."""


@runtime_checkable
class SupportsVirtualOperator(Protocol):
    """A robot that comes with a scripted virtual operator (the simulation)."""

    def virtual_operator(self, seed: int = 0, noise: str | None = None) -> VirtualOperator:
        """A new virtual operator for this robot; everything random comes from ``seed``;
        ``noise`` names how imperfect it is (the robot's levels; ``None``: its default)."""
        ...


StoryboardFrame = tuple[str, FloatArray, Sequence[tuple[FloatArray, tuple[float, ...]]]]
"""One storyboard panel: caption, joint positions (n,), tool paths to draw as
``(positions (N, 3) in m, rgba)``."""


@runtime_checkable
class SupportsRendering(Protocol):
    """A robot whose cell can be drawn as pictures (offscreen rendering)."""

    def render_snapshot(
        self, path: str | PathLike[str], *, camera: str = "overview", size: tuple[int, int]
    ) -> Path:
        """Write a PNG of the cell as it is now; returns the path written."""
        ...

    def render_storyboard(
        self,
        frames: Sequence[StoryboardFrame],
        path: str | PathLike[str],
        *,
        camera: str = "overview",
        size: tuple[int, int] = (480, 360),
        title: str | None = None,
        columns: int = 2,
    ) -> Path:
        """Write the panels of ``frames`` (the arm posed at each) as one PNG; returns its path.

        Raises :class:`~dmp_teach.errors.RenderingUnavailable` without offscreen rendering.
        """
        ...


@runtime_checkable
class SupportsSpeedPolicy(Protocol):
    """A driver that slows a reference's first execution itself and asks before it moves to a
    pose (the Franka). A front end that applies its own first-execution rule sets
    ``first_speed = None``; ``confirm_motion(description) -> bool`` is the operator's answer
    (``None``: the driver's default)."""

    first_speed: float | None
    confirm_motion: Callable[[str], bool] | None


class ExecutionFigures(Protocol):
    """A real arm's own figures of its last execution (seconds on the arm's clock)."""

    @property
    def max_tracking_error_rad(self) -> float: ...

    @property
    def arm_rate_hz(self) -> float: ...

    @property
    def reference_rate_hz(self) -> float: ...

    @property
    def reference_max_gap_s(self) -> float: ...

    @property
    def reference_held_s(self) -> float: ...

    @property
    def raw_samples(self) -> int: ...

    @property
    def raw_max_gap_s(self) -> float: ...

    @property
    def clock_ratio(self) -> float: ...


class SettlingFigures(Protocol):
    """How the arm came to rest at a pose: after ``time_s`` arm seconds."""

    @property
    def time_s(self) -> float: ...


@runtime_checkable
class SupportsExecutionReport(Protocol):
    """A robot that reports its last execution and its last move to a start in its own
    figures (``None``: none yet)."""

    @property
    def last_execution(self) -> ExecutionFigures | None: ...

    @property
    def last_settling(self) -> SettlingFigures | None: ...


@runtime_checkable
class SupportsStatusReport(Protocol):
    """A real arm's own state report (mode, errors, its rate) and where it is connected."""

    @property
    def host(self) -> str: ...

    def status(self) -> dict[str, Any]:
        """JSON-ready facts the arm reports (``robot check --json`` adds them)."""
        ...


@runtime_checkable
class SupportsClose(Protocol):
    """A robot holding a connection that the command closes when it is done."""

    def close(self) -> None: ...


@dataclass(frozen=True)
class BackOffStatus:
    """Where a robot-led back-off is (:class:`SupportsBackOff`).

    Attributes
    ----------
    moving : bool
        The arm is moving along the path (also while it decelerates after a stop).
    direction : int
        -1 back towards the executed motion's start, +1 forwards.
    s, length : float
        Path parameter now and the path's length (rad, the largest joint's arc length;
        :mod:`dmp_teach.dmp.retrace`).
    t_path, duration : float
        The executed motion's time at the arm's point on the path, and its duration (s): the
        progress the operator reads ("at 3.1 s of 5.0 s").
    start_sample, stop_sample : int
        Recording samples (of the running lead-through recording) where this motion started
        and where it came to rest (``-1`` while it moves).
    reason : str or None
        Why it stopped, once at rest: ``"released"``, ``"reached the start of the executed
        motion"``, ``"reached the end of the executed motion"``, or a refusal's one line
        (``"stopped: ..."``) when the arm left the path (blocked).
    """

    moving: bool
    direction: int
    s: float
    length: float
    t_path: float
    duration: float
    start_sample: int
    stop_sample: int
    reason: str | None = None


@runtime_checkable
class SupportsBackOff(Protocol):
    """A robot that backs off by itself in lead-through: slowly along an executed motion's
    joints (reversed, or forwards again), its limits checked before it moves, stopped with a
    smooth deceleration (the release of the back-off key), every sample recorded into the
    running lead-through recording. After a stop the arm is compliant again where it stopped."""

    def start_back_off(self, executed: Trajectory, *, direction: int = -1) -> BackOffStatus:
        """Start moving along ``executed`` (shape (N, n)) from the arm's nearest point on it.

        Raises :class:`~dmp_teach.errors.LimitViolation` or :class:`~dmp_teach.errors.RobotError`
        (one line; nothing moves) when the path leaves the joint limits, the arm is farther
        from the path than the robot allows, or it is not in lead-through.
        """
        ...

    def stop_back_off(self) -> None:
        """Decelerate smoothly to rest (returns at once; :meth:`wait_back_off` waits)."""
        ...

    def back_off_status(self) -> BackOffStatus | None:
        """The current or last back-off of this lead-through (``None``: none yet)."""
        ...

    def wait_back_off(self) -> BackOffStatus:
        """Block until the back-off is at rest (a synchronous simulation steps its clock)."""
        ...
