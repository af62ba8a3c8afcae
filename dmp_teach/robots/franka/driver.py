"""``FrankaRobot``: a Franka arm (FR3 or Panda) via franky: a :class:`~dmp_teach.robot.Robot`.

Client: **franky-control** (``import franky``), not ``pylibfranka``: franky wraps libfranka with
a Python-side motion API that runs its 1 kHz loop in C++ (a Python thread only publishes
references, so the interpreter's pauses do not break the control loop), reports every cycle's
state through a callback, has error recovery, and talks to **franky-sim**, which lets the tests
run against the real network protocol without an arm.

Execution (:meth:`FrankaRobot.execute`)
    The reference (the 250 Hz DMP rollout) is played at the speed factor ``speed`` as a C²
    cubic spline (:class:`~dmp_teach.robots.streaming.StreamPlan`) and tracked by franky's
    client-side joint impedance controller with a moving reference
    (``JointImpedanceTrackingMotion``: ``tau = K (q_r - q) + D (dq_r - dq)`` + Coriolis, gravity
    by the arm), with position *and* velocity reference. A Python thread publishes
    ``(q_r, dq_r)`` evaluated at the arm's own clock (+1 ms, the next cycle) about every 0.5 ms;
    the arm's 1 kHz state arrives through the motion callback and is the recording. Why the
    torque interface and not a joint-position motion generator: franky 2.0 has no joint
    position motion that follows an online reference except waypoint motions, which re-plan
    (time-optimally, to rest acceleration) at every waypoint — measured on franky-sim with one
    waypoint per 4 ms sample: the 4 s motion took 6 s and the commanded acceleration had
    800 rad/s² spikes. With the impedance controller (K = 3000 Nm/rad) franky-sim tracked a
    4 s, 7-joint motion at up to 0.74 rad/s within 1.4 mrad and with K = 1000 within 4.2 mrad
    (2026-12-16, this VM); K = 3000 on every joint became unstable on franky-sim when the
    loaded machine delayed its packets, so the default is 1000 (:data:`STIFFNESS`). A joint
    more than :data:`MAX_DEVIATION` from the reference it tracks stops the motion.
    After the path, the reference is held ``SETTLE_TIME`` s, then the motion is stopped (the
    arm holds its position). ``stop`` set during the motion: a smooth stop along the path
    (deceleration within half the acceleration limit, at least 0.1 s), then the hold.
Recording
    Measured joints at the arm's 1 kHz, resampled (linear interpolation) to one sample every
    4 ms of the *reference's* clock: played at ``speed``, the recording (and ``on_tick``'s
    states) runs on arm time × ``speed``, so the workflow gets the path at the DMP's timing
    whatever the speed (a first execution at 0.25 is not a 4× slower deficient motion to
    correct); :attr:`FrankaRobot.last_execution` has the arm's own figures: duration, raw
    sample count, the largest raw gap, the measured rates and the tracking error.
Lead-through
    :mod:`~dmp_teach.robots.franka.lead` (guiding mode on for a demonstration or a correction,
    locked again after it; the measured joints at 250 Hz; the mark at the robot's sample).
Moves to a pose (:meth:`plan_move`, :meth:`move_to`, :meth:`reset`)
    franky's ``JointMotion`` at relative dynamics :data:`RESET_DYNAMICS`; :meth:`plan_move` says
    how far and how long (:mod:`~dmp_teach.robots.franka.moves`) for the operator to confirm
    (the TUI, before an evaluation; ``confirm_motion`` in :meth:`reset`); after it the
    driver's impedance controller holds the target until the arm is at rest there (within
    :data:`AT_POSE` and :data:`SETTLE_SPEED` for :data:`SETTLE_WINDOW` s) or
    :data:`SETTLE_WAIT` s have passed; then not within the start tolerance (:data:`START_GAP`,
    :data:`SETTLE_SPEED`) the move is refused in one line with what was measured
    (:func:`~dmp_teach.robots.franka.moves.hold_until_settled` says why a hold, not a wait).
Faults
    Connection refused or lost, a reflex (collision, limit) or the user stop: one line
    (:class:`~dmp_teach.errors.RobotError`; during a motion or a recording
    :class:`~dmp_teach.errors.MotionInterrupted` carrying what was recorded), the arm left
    holding or stopped by its own safety; :meth:`arm_fault` says what needs clearing (a reflex,
    errors, the user stop) and :meth:`recover` (franky's ``recover_from_errors``) clears it.
    Every wait has a timeout.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from dmp_teach.errors import MotionInterrupted, RobotError
from dmp_teach.robot import CartesianLimits, JointLimits, JointState, PoseMove
from dmp_teach.robots.franka.backoff import BackOff
from dmp_teach.robots.franka.execution import (
    _RECOVER,
    ARM_RATE,
    FIRST_STATE_TIMEOUT,
    MAX_DEVIATION,
    RECORD_RATE,
    SETTLE_TIME,
    START_GAP,
    Execution,
)
from dmp_teach.robots.franka.feedforward import Feedforward, JointFriction, friction_model
from dmp_teach.robots.franka.lead import LEAD_THROUGH_HINT, LeadRecording, LeadThrough
from dmp_teach.robots.franka.moves import Settling, franky_limits, hold_until_settled, move_time
from dmp_teach.robots.franka.poses import FrankaPoses, FrankaToolPath
from dmp_teach.robots.franka.spec import HOME_POSE, FrankaModel, franka_model
from dmp_teach.robots.franka.support import (
    ExecutionReport,
    _Closed,
    _connect_error,
    _fault,
    _import_franky,
    _is_loopback,
    _one_line,
    _status_line,
    _status_of,
    _timed,
)
from dmp_teach.robots.streaming import StateRecorder

#: The execution's figures and report, importable from here as before the split.
__all__ = ["MAX_DEVIATION", "SETTLE_TIME", "ExecutionReport", "FrankaRobot", "open_franka"]

FloatArray = NDArray[np.float64]
T = TypeVar("T")

#: Joint stiffness of the tracking controller (Nm/rad).
STIFFNESS = (1000.0, 1000.0, 1000.0, 1000.0, 500.0, 500.0, 500.0)
#: Joint inertias (kg m²) the damping is made critical for, ``D = 2 sqrt(K I)``: the diagonal of
#: libfranka's mass matrix at the ready pose (1.4, 2.8, 1.4, 1.0, 0.04, 0.05, 0.002 read from
#: franky-sim's model) plus the motors' reflected inertia (franky-sim's MuJoCo armature: 0.07 to
#: 0.2), rounded up. franky's own default, ``2 sqrt(K)`` (critical for 1 kg m²), over-damps the
#: wrist 10× and made it oscillate when packets were delayed.
INERTIA = (1.6, 3.0, 1.6, 1.2, 0.12, 0.12, 0.08)
#: Speed of the move to a start or home pose, as franky's relative dynamics factor.
RESET_DYNAMICS = 0.1
#: A pose is reached when every joint is this close (rad): a move is not needed, or has arrived.
AT_POSE = 1e-3
#: After a move the driver holds the pose until every joint has stayed within ``AT_POSE`` and
#: below ``SETTLE_SPEED`` (rad/s; a quarter of the 0.04 rad/s start-velocity step the limit
#: check allows the FR3 at 250 Hz) for ``SETTLE_WINDOW`` s, at most ``SETTLE_WAIT`` s of arm
#: time, after which within the start tolerance ``START_GAP`` is enough
#: (:func:`~dmp_teach.robots.franka.moves.hold_until_settled`).
SETTLE_SPEED = 0.01
SETTLE_WINDOW = 0.1
SETTLE_WAIT = 3.0
#: A confirmed move is refused when the arm has moved more than this (rad) since it was planned.
MOVE_DRIFT = 0.02
#: Waits (s): connecting, the first state of a motion, a state during a motion, a command.
CONNECT_TIMEOUT = 10.0
STATE_TIMEOUT = 1.0
COMMAND_TIMEOUT = 10.0
#: The watchdog's "no state for" (s) on a simulator at a loopback address (franky-sim): the
#: simulator is a process on the same machine, and a loaded machine starves it -- its clock ran
#: at 0.22-0.28 of the wall clock at load 8-10, and once no state reached the driver for over
#: 1 s (docs/robots.md). No physical arm moves while it is starved, so a wide margin costs no
#: safety; a real arm keeps :data:`STATE_TIMEOUT`.
SIMULATOR_STATE_TIMEOUT = 10.0


class FrankaRobot(Execution, LeadThrough, BackOff):
    """A Franka arm at ``host`` (FR3 or Panda), through franky.

    Parameters
    ----------
    host : str
        The arm's FCI address (the Control box), or the address franky-sim prints.
    model : {"fr3", "panda"}
        Which datasheet the joint names and limits come from.
    speed : float or None
        Speed factor in (0, 1] for :meth:`execute` (``None``: 1.0).
    first_speed : float or None
        The first execution of a reference this driver has not executed before runs at most at
        this factor (default 0.25: a new DMP is first tried slowly); ``None``: no such rule.
    realtime : bool or None
        Require a realtime kernel (libfranka's ``RealtimeConfig.Enforce``); ``None``: required
        unless ``host`` is a loopback address (a simulator).
    configure_guiding : bool or None
        Send ``set_guiding_mode`` when lead-through starts; ``None``: unless ``host`` is a
        loopback address (franky-sim does not implement it).
    confirm_motion : callable, optional
        ``confirm_motion(description) -> bool`` is asked before every move to a pose (the
        operator confirms the slow move to the DMP's start); ``False`` refuses the move.
    cell : str
        Cell identifier stored with the DMPs (``"franka-cell"``).
    franky_module : module, optional
        The franky module to use (default: ``import franky``); tests pass a stand-in.
    state_timeout : float or None
        A motion is stopped when no state arrives for this long (s), measured on ``clock``;
        ``None``: :data:`STATE_TIMEOUT` (1 s) on an arm, :data:`SIMULATOR_STATE_TIMEOUT` on a
        loopback address.
    clock : callable
        ``clock() -> seconds``, what the state watchdog measures in: the wall clock
        (``time.monotonic``) on an arm; a stand-in arm whose cycle is driven by the test passes
        its own clock, so that a stalled test machine can never look like a lost connection.
    """

    def __init__(
        self,
        host: str,
        *,
        model: str = "fr3",
        speed: float | None = None,
        first_speed: float | None = 0.25,
        realtime: bool | None = None,
        configure_guiding: bool | None = None,
        confirm_motion: Callable[[str], bool] | None = None,
        cell: str = "franka-cell",
        franky_module: Any = None,
        state_timeout: float | None = None,
        clock: Callable[[], float] = time.monotonic,
        friction: JointFriction | None = None,
    ) -> None:
        self._franky = _import_franky() if franky_module is None else franky_module
        #: joint friction to feed forward during executions (``None`` on an arm, which
        #: compensates its own; :mod:`~dmp_teach.robots.franka.feedforward`)
        self.friction = friction
        self.host = host
        self._clock = clock
        self.spec: FrankaModel = franka_model(model)
        for name, value in (("speed", speed), ("first_speed", first_speed)):
            if value is not None and not 0.0 < value <= 1.0:
                raise RobotError(f"{name} must be in (0, 1], got {value}", param=name)
        self.speed = 1.0 if speed is None else float(speed)
        self.first_speed = first_speed
        self.simulator = _is_loopback(host)
        if state_timeout is None:
            state_timeout = SIMULATOR_STATE_TIMEOUT if self.simulator else STATE_TIMEOUT
        if not state_timeout > 0.0:
            raise RobotError(
                f"state_timeout must be > 0 s, got {state_timeout}", param="state_timeout"
            )
        self.state_timeout = float(state_timeout)
        self.realtime = (not self.simulator) if realtime is None else bool(realtime)
        self.configure_guiding = (
            (not self.simulator) if configure_guiding is None else bool(configure_guiding)
        )
        self.confirm_motion = confirm_motion
        self._cell = cell
        self._executed: set[bytes] = set()
        self._lock = threading.RLock()
        self._mode = "idle"  # idle | lead | execute
        self._lead: LeadRecording | None = None
        self.record_rate = RECORD_RATE
        self.last_execution: ExecutionReport | None = None
        #: how the arm came to rest after the last move to a pose
        self.last_settling: Settling | None = None
        self._t0 = 0.0  # arm time of the first state of the current execution
        self._reference_clock: list[tuple[float, float]] = [(0.0, 0.0)]  # (arm, reference) times
        self._status_last: dict[str, Any] | str = ""
        self._status_at = -1e9
        self._robot = self._connect()
        #: libfranka's ``Model`` of the arm (``None`` for a stand-in without one), read once,
        #: here: the inverse kinematics, the feed-forward and the TUI's plots on any thread
        #: share it, and none of them downloads it while another thread talks to the arm
        self._model: Any = self._command(lambda: self._robot.model, "reading the arm's model")

    # ------------------------------------------------------------------ connection
    def _connect(self) -> Any:
        franky = self._franky
        config = franky.RealtimeConfig.Enforce if self.realtime else franky.RealtimeConfig.Ignore
        try:
            return self._timed(
                lambda: franky.Robot(self.host, realtime_config=config),
                CONNECT_TIMEOUT,
                f"connecting to the Franka at {self.host}",
            )
        except RobotError as exc:
            raise _connect_error(self.host, str(exc)) from None

    def _timed(self, call: Callable[[], T], timeout: float, what: str) -> T:
        """Run ``call`` in a helper thread; :class:`RobotError` on its error or after timeout."""
        return _timed(call, timeout, what)

    def close(self) -> None:
        """Stop any back-off and recording thread and drop the connection (the arm serves one
        client)."""
        if self._back_run is not None:  # its smooth stop, then guiding as it was
            self.stop_back_off()
            with contextlib.suppress(RobotError):
                self.wait_back_off()
        lead, self._lead = self._lead, None
        if lead is not None:
            with contextlib.suppress(MotionInterrupted):
                lead.stop()
        self._robot = _Closed()

    # ------------------------------------------------------------------ Robot protocol
    @property
    def name(self) -> str:
        """``"franka-fr3"`` or ``"franka-panda"``."""
        return f"franka-{self.spec.name}"

    @property
    def cell(self) -> str:
        """The cell identifier given at construction."""
        return self._cell

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``fr3_joint1`` … ``fr3_joint7`` (or ``panda_…``)."""
        return self.spec.joint_names

    @property
    def limits(self) -> JointLimits:
        """The datasheet limits (position, velocity, acceleration, jerk); see :mod:`.spec`."""
        return self.spec.limits()

    @property
    def cartesian_limits(self) -> CartesianLimits:
        """The tool's Cartesian limits of this model (:mod:`.spec`), for Cartesian DMPs."""
        return self.spec.cartesian

    @property
    def control_rate(self) -> float:
        """250 Hz: the reference and recording rate (the arm runs at 1 kHz)."""
        return RECORD_RATE

    @property
    def home_pose(self) -> FloatArray:
        """Franka's ready pose, shape (7,)."""
        return np.array(HOME_POSE)

    def pose_kinematics(self) -> FrankaPoses:
        """Tool poses on libfranka's model (:mod:`~dmp_teach.robots.franka.poses`): franky's
        end-effector frame ``O_T_EE``; a Cartesian DMP runs as its inverse kinematics' joints."""
        return FrankaPoses(
            lambda: (self._model, self._read_raw_state()),
            self._franky,
            self.joint_names,
            self.limits,
        )

    def _feedforward(self) -> Feedforward:
        """The execution's torque feed-forward (:mod:`~dmp_teach.robots.franka.feedforward`):
        the inertia of :meth:`_inertia` and the ``friction`` model given when opened."""
        return Feedforward(self._inertia(), self.friction)

    def _inertia(self) -> Callable[[FloatArray], FloatArray] | None:
        """The arm's mass matrix ``q (7,) -> M (7, 7)`` (kg m²) from libfranka's model with
        the load configured on the arm (``I_total``, ``m_total``, ``F_x_Ctotal`` of its state,
        read now); ``None`` for an arm without a model (the tests' stand-in)."""
        model = self._model
        if model is None:
            return None
        state = self._read_raw_state()
        i_total = np.asarray(state.I_total, float).reshape(3, 3)
        m_total, f_x_c = float(state.m_total), np.asarray(state.F_x_Ctotal, float)

        def mass(q: FloatArray) -> FloatArray:
            return np.asarray(model.mass(q, i_total, m_total, f_x_c), float)

        return mass

    def tool_kinematics(self) -> FrankaToolPath:
        """The tool's positions on libfranka's model (its own :class:`FrankaPoses`, so the
        TUI's thread computes its plot apart from the driver's)."""
        return FrankaToolPath(self.pose_kinematics())

    def tool_target(self) -> FloatArray | None:
        """``None``: the arm does not know where its task wants the tool."""
        return None

    def _read_raw_state(self, timeout_factor: float = 5.0) -> Any:
        """franky's ``RobotState``, waiting at most ``timeout_factor`` × :data:`STATE_TIMEOUT`."""
        return self._timed(
            lambda: self._robot.state, STATE_TIMEOUT * timeout_factor, "reading the state"
        )

    def _command(self, call: Callable[[], T], what: str) -> T:
        """A franky command, waiting at most :data:`COMMAND_TIMEOUT` s."""
        return self._timed(call, COMMAND_TIMEOUT, what)

    def read_state(self) -> JointState:
        """The measured joints and the arm's clock."""
        state = self._read_raw_state()
        return JointState(
            t=float(state.time.to_sec()), q=np.array(state.q, float), qd=np.array(state.dq, float)
        )

    def status(self) -> dict[str, Any]:
        """What the arm reports: mode, current and last-motion errors, contacts (for the UI)."""
        return {**_status_of(self._read_raw_state()), "control_rate_hz": ARM_RATE}

    def _cached_status(self) -> dict[str, Any] | str:
        """:meth:`status` at most every 0.5 s and only while idle (during a motion or a
        lead-through the last one is kept); a string says why it could not be read."""
        now = time.monotonic()
        if self._mode != "idle" or now - self._status_at < 0.5:
            return self._status_last
        try:
            self._status_last = self.status()
        except RobotError as exc:
            self._status_last = f"no state: {exc}"
        self._status_at = now
        return self._status_last

    def arm_status(self) -> str:
        """One line of :meth:`status` (mode, errors, what ended the last motion, contact); in
        lead-through what the operator must do on the arm (:data:`LEAD_THROUGH_HINT`)."""
        if self._mode == "lead":
            lost = self.lead_fault()
            return LEAD_THROUGH_HINT if lost is None else f"{lost}; stop the recording: it is kept"
        info = self._cached_status()
        return info if isinstance(info, str) else _status_line(info, self.joint_names)

    def arm_fault(self) -> str | None:
        """Why the arm needs error recovery (a reflex, errors, the user stop, no state), or
        ``None`` when it reports none (from the same cached state as :meth:`arm_status`)."""
        info = self._cached_status()
        if isinstance(info, str):
            return info or None
        return _fault(info)

    def recover(self) -> bool:
        """franky's ``recover_from_errors``: True when the arm's errors were cleared;
        :class:`RobotError` while the user stop is pressed (recovery cannot clear that). A lost
        connection is connected again first (:class:`RobotError` when that fails)."""
        self._status_at = -1e9  # read the arm's state afresh, now and afterwards
        try:
            info = self.status()
        except RobotError:  # the connection is lost: connect again (the arm serves one client)
            if self._mode != "idle":
                raise
            self._robot = _Closed()
            self._robot = self._connect()
            info = self.status()
        if info["robot_mode"] == "UserStopped":
            raise RobotError("the user stop is pressed: release it, then recover the arm")
        return bool(self._timed(self._robot.recover_from_errors, COMMAND_TIMEOUT, "error recovery"))

    def reset(self, q: FloatArray | None = None) -> None:
        """Move slowly (relative dynamics 0.1) to ``q`` (shape (7,)); home pose if ``None``.

        Asks :attr:`confirm_motion` first when set. Raises :class:`RobotError` when the pose
        is outside the limits, the operator declines, or the move fails or times out.
        """
        move = self.plan_move(self.home_pose if q is None else q)
        if move is None:
            return
        what = "home" if q is None else "the start pose"
        if self.confirm_motion is not None and not self.confirm_motion(
            f"move the arm slowly to {what} (largest joint move {move.distance_rad:.2f} rad, "
            f"about {move.duration_s:.1f} s)"
        ):
            raise RobotError(f"the move to {what} was declined; nothing was moved")
        self._move(move, what)

    def plan_move(self, q: FloatArray) -> PoseMove | None:
        """The slow move from the measured joints to ``q`` (shape (7,)); ``None`` when the arm
        is within :data:`AT_POSE` of it. Its duration is franky's jerk-limited profile at
        :data:`RESET_DYNAMICS` (:mod:`~dmp_teach.robots.franka.moves`)."""
        target = np.asarray(q, float).reshape(-1)
        lim = self.limits
        if target.shape != (7,):
            raise RobotError(f"a Franka pose has 7 joints, got {target.shape[0]}")
        bad = np.flatnonzero((target < lim.lower) | (target > lim.upper))
        if bad.size:
            j = int(bad[0])
            raise RobotError(
                f"pose outside the range of {self.joint_names[j]}: {target[j]:.3f} rad not in "
                f"[{lim.lower[j]:.3f}, {lim.upper[j]:.3f}]; nothing was moved"
            )
        with self._lock:
            if self._mode != "idle":
                raise RobotError(f"cannot move to a pose during {self._mode}")
        current = self.read_state().q
        delta = target - current
        j = int(np.argmax(np.abs(delta)))
        if abs(delta[j]) < AT_POSE:
            return None
        v, a, jerk = franky_limits(self._robot, lim)
        duration = move_time(delta, v, a, jerk, RESET_DYNAMICS)
        return PoseMove(target, current, float(abs(delta[j])), self.joint_names[j], duration)

    def move_to(self, move: PoseMove) -> None:
        """Make the confirmed ``move``; refused (nothing moved) when the arm was moved more
        than :data:`MOVE_DRIFT` since it was planned."""
        now = self.read_state().q
        drift = float(np.max(np.abs(now - move.start)))
        if drift > MOVE_DRIFT:
            raise RobotError(
                f"the arm was moved {drift:.3f} rad since the move to the start pose was "
                "confirmed; confirm the move again; nothing was moved"
            )
        self._move(move, "the start pose")

    def _move(self, move: PoseMove, what: str) -> None:
        """franky's ``JointMotion`` to ``move.target``, then hold it until the arm is at rest."""
        limit = 10.0 + 3.0 * move.duration_s
        motion = self._franky.JointMotion(move.target, relative_dynamics_factor=RESET_DYNAMICS)
        recorder = StateRecorder(self._clock)

        def on_state(state: Any, *_: Any) -> None:
            recorder.add(float(state.time.to_sec()), np.array(state.q), np.array(state.dq))

        motion.register_callback(on_state)
        self._move_and_join(motion, recorder, limit, f"the move to {what}")
        self._settle(move.target, what)

    def _settle(self, target: FloatArray, what: str) -> None:
        """Hold ``target`` (shape (7,)) until every joint is within :data:`AT_POSE` and
        :data:`SETTLE_SPEED` for :data:`SETTLE_WINDOW` s (:func:`hold_until_settled`), at most
        :data:`SETTLE_WAIT` s of the arm's clock; then still within the start tolerance
        :data:`START_GAP` is accepted, else :class:`RobotError` (the arm held, nothing else
        moved). :attr:`last_settling` says how it went."""
        recorder = StateRecorder(self._clock)
        motion = self._impedance_motion(target, recorder)
        try:
            result = hold_until_settled(
                self._robot,
                motion,
                recorder,
                np.asarray(target, float),
                position_tol=AT_POSE,
                speed_tol=SETTLE_SPEED,
                window=SETTLE_WINDOW,
                timeout=SETTLE_WAIT,
                first_state_timeout=FIRST_STATE_TIMEOUT,
                state_timeout=self.state_timeout,
            )
        except (self._franky.Exception, RobotError) as exc:
            self._safe_stop()
            raise RobotError(
                f"holding the arm at {what} failed: {_one_line(exc)}; {_RECOVER}"
            ) from None
        self._safe_stop()
        self.last_settling = result
        if result.settled or result.within(START_GAP, SETTLE_SPEED):
            return
        j = result.worst(START_GAP, SETTLE_SPEED)
        raise RobotError(
            f"the arm did not come to rest at {what} within {SETTLE_WAIT:g} s: joint "
            f"{self.joint_names[j]} was up to {result.position_error_rad[j] * 1e3:.1f} mrad from "
            f"it and moved at up to {result.speed_rad_s[j]:.3f} rad/s in the last "
            f"{SETTLE_WINDOW:g} s (at rest: within {START_GAP * 1e3:g} mrad and {SETTLE_SPEED:g} "
            "rad/s); nothing else was moved; check that nothing touches or pushes the arm and "
            "that its load is set in Desk, then try again"
        )

    def _impedance_motion(
        self, q: FloatArray, recorder: StateRecorder, on_tick: Callable[[Any], None] | None = None
    ) -> Any:
        """franky's ``JointImpedanceTrackingMotion`` (:data:`STIFFNESS`, damping critical for
        :data:`INERTIA`) with reference ``(q, 0)``; one callback feeds every state to
        ``recorder``, then to ``on_tick(state)``. franky calls it from a Python thread of its own
        through a queue (its "callback relay thread"), not from the 1 kHz control loop, so on a
        loaded machine states reach it late and in bursts."""
        franky = self._franky
        stiffness = np.array(STIFFNESS)
        damping = 2.0 * np.sqrt(stiffness * np.array(INERTIA))
        motion = franky.JointImpedanceTrackingMotion(stiffness=stiffness, damping=damping)
        motion.set_reference(franky.JointReference(q=np.asarray(q, float), dq=np.zeros(7)))

        def on_state(state: Any, *_: Any) -> None:
            recorder.add(float(state.time.to_sec()), np.array(state.q), np.array(state.dq))
            if on_tick is not None:
                on_tick(state)

        motion.register_callback(on_state)
        return motion

    def _move_and_join(self, motion: Any, recorder: StateRecorder, limit: float, what: str) -> None:
        """Start ``motion`` (which feeds ``recorder``) and wait until it has finished.

        The wait is measured on the arm's clock (the time of its states), like the watchdog of
        an execution: ``limit`` s of the arm's time, or ``state_timeout`` s without a state
        (on the driver's ``clock``), or no first state within ``FIRST_STATE_TIMEOUT`` s stop the
        arm and raise. On a real arm the two clocks agree; a simulator that a loaded machine
        slows down is slow, not stuck.
        """
        started = self._clock()
        try:
            self._robot.move(motion, asynchronous=True)
            while not self._robot.join_motion(timeout=0.05):
                if len(recorder) == 0:
                    if self._clock() - started <= FIRST_STATE_TIMEOUT:
                        continue
                    reason = f"the arm sent no state within {FIRST_STATE_TIMEOUT:g} s"
                elif recorder.latest()[0] - recorder.first_time() > limit:
                    reason = f"it did not finish within {limit:.0f} s of the arm's time"
                elif recorder.silence() > self.state_timeout:
                    reason = f"the arm sent no state for {self.state_timeout:g} s"
                else:
                    continue
                self._safe_stop()
                raise RobotError(f"{what} was stopped: {reason}; the arm was stopped")
        except self._franky.Exception as exc:
            raise RobotError(f"{what} failed: {_one_line(exc)}; {_RECOVER}") from None

    def _safe_stop(self) -> None:
        """Stop whatever moves; swallow the preemption franky reports for it."""
        try:
            self._robot.stop()
            self._robot.join_motion(timeout=2.0)
        except self._franky.Exception:
            pass


def open_franka(
    *,
    host: str | None = None,
    model: str = "fr3",
    speed: float | None = None,
    realtime: str | bool | None = None,
    joint_friction: str | None = None,
) -> FrankaRobot:
    """The robot factory's opener (``--robot franka --host HOST``).

    ``joint_friction``: the joint friction fed forward during executions, ``"none"`` (default: an
    arm compensates its own) or ``"franky-sim"`` (franky-sim's model friction, which the
    simulator leaves to the controller; :mod:`~dmp_teach.robots.franka.feedforward`).

    ``realtime``: ``"auto"`` (default: required unless the host is a loopback address),
    ``"enforce"`` or ``"ignore"``; a bool (the TUI's hint that a person watches, which sets the
    simulation's clock to real time; an arm always runs in real time) counts as ``"auto"``.
    """
    if isinstance(realtime, bool):
        realtime = None
    if not host:
        raise RobotError("the franka robot needs the arm's address", param="host")
    choice = {None: None, "auto": None, "enforce": True, "ignore": False}
    if realtime not in choice:
        raise RobotError(
            f"realtime must be auto, enforce or ignore, got {realtime!r}", param="realtime"
        )
    return FrankaRobot(
        host,
        model=model,
        speed=speed,
        realtime=choice[realtime],
        friction=friction_model(joint_friction),
    )
