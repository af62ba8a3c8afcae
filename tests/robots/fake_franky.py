"""A stand-in for the parts of the ``franky`` module the Franka driver uses (tests only); its
exceptions are franky's own.

The fake arm runs its "1 kHz" cycle in a thread as fast as it can (``tick_s`` wall seconds per
1 ms arm cycle) and tracks the impedance motion's reference perfectly, calling the motion's
callbacks with each state. Faults are scripted: ``reflex_at`` (arm seconds into a motion: the
motion ends with a ``ControlException``, like a collision reflex), ``user_stop_at`` (the motion
ends without an error, like the user stop), ``hang_commands`` (commands never answer),
``refuse`` (connecting is refused), ``guiding_kills`` (the guiding-mode command is never
answered and the state stops, as franky-sim's server exits on it), ``chatter`` (joint 7's
measured velocity flips between +chatter and -chatter rad/s forever: an arm that never comes to
rest), ``stall_at`` (``(t, seconds)``: the motion's thread stops for ``seconds`` of wall time
at ``t`` arm seconds into a motion, as a loaded test machine stalls it), ``block_at``
(``(t, j)``: from ``t`` arm seconds into every impedance motion joint ``j`` stays where it
is, as if blocked by an obstacle), ``follow_tau`` (s; 0: the arm is on its reference at once;
else it approaches it as a first-order lag with that time constant, as an impedance-controlled
arm does), ``move_takes`` (arm seconds a ``JointMotion`` lasts;
0.01), ``hand``
(``hand(t) -> (7,)``: while guiding mode is unlocked the operator's hand moves the
joints to their position at unlocking plus ``hand(t)``, t in arm seconds since; the robot mode
reads ``Guiding``; every state served then is kept in ``served``). Calls to
``set_guiding_mode`` are recorded; a motion is refused while the arm is in ``Reflex`` mode,
until ``recover_from_errors``.

The stand-in's time is its own: :meth:`FakeFranky.clock` reads the arm's 1 ms cycle count, which
only the fake's cycles advance (a motion's thread, a state read while idle, a failed read of a
dead arm). The driver measures its "no state for 1 s" watchdog on it
(``FrankaRobot(..., clock=fake.clock)``), so a test machine that stalls the fake's thread stalls
its clock too, and a stall can never look like a lost connection.
"""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace
from typing import Any

import franky
import numpy as np

# franky's own exception types (franky-control 2.0), so that the driver is tested against what
# it will catch on an arm
FrankyException = franky.Exception
NetworkException = franky.NetworkException
ControlException = franky.ControlException
CommandException = franky.CommandException
InvalidOperationException = franky.InvalidOperationException


class RealtimeConfig:
    Enforce = "enforce"
    Ignore = "ignore"


class Duration:
    def __init__(self, ms: int) -> None:
        self.ms = ms

    def to_sec(self) -> float:
        return self.ms / 1000.0


class JointReference:
    def __init__(self, q: Any = None, dq: Any = None, tau_ff: Any = None) -> None:
        self.q = np.zeros(7) if q is None else np.array(q, float)
        self.dq = np.zeros(7) if dq is None else np.array(dq, float)
        self.tau_ff = np.zeros(7) if tau_ff is None else np.array(tau_ff, float)


class JointImpedanceTrackingMotion:
    def __init__(self, stiffness: Any = None, **_: Any) -> None:
        self.stiffness = stiffness
        self._ref: JointReference | None = None
        self.callbacks: list[Any] = []

    def set_reference(self, reference: JointReference) -> None:
        self._ref = reference

    def get_reference(self) -> JointReference | None:
        return self._ref

    def register_callback(self, callback: Any) -> None:
        self.callbacks.append(callback)


class JointMotion:
    def __init__(self, target: Any, relative_dynamics_factor: float = 1.0) -> None:
        self.target = np.array(target, float)
        self.relative_dynamics_factor = relative_dynamics_factor
        self.callbacks: list[Any] = []

    def register_callback(self, callback: Any) -> None:
        self.callbacks.append(callback)


class ToyModel:
    """A stand-in for libfranka's ``Model``: a smooth made-up forward kinematics (not a
    Franka's) for the tool's pose, and a unit mass matrix; enough for the TUI's tool-path and
    orientation views and the execution's feed-forward, not for inverse kinematics."""

    def pose(self, frame: Any, q: Any, f_t_ee: Any, ee_t_k: Any) -> SimpleNamespace:
        q = np.asarray(q, float)
        translation = np.array(
            [0.4 + 0.2 * np.sin(q[0]), 0.2 * np.sin(q[1] + q[3]), 0.5 + 0.1 * q[2]]
        )
        rotvec = 0.5 * q[4:7]
        angle = float(np.linalg.norm(rotvec))
        axis = rotvec / angle if angle > 0 else np.zeros(3)
        xyz = np.sin(angle / 2) * axis
        return SimpleNamespace(translation=translation, quaternion=np.r_[xyz, np.cos(angle / 2)])

    def mass(self, q: Any, i_total: Any, m_total: float, f_x_c: Any) -> np.ndarray:
        return np.eye(7)


class FakeArm:
    """The fake ``franky.Robot``; ``model`` is a :class:`ToyModel` (``None`` with
    ``model=False``: an arm without one; the object given with ``model=OBJ``)."""

    def __init__(self, host: str, config: FakeConfig) -> None:
        self.host = host
        self.cfg = config
        self.model = ToyModel() if config.model is True else config.model or None
        self.q = np.array(config.q0, float)
        self.dq = np.zeros(7)
        self.ms = 0
        self.mode = "Idle"
        #: the arm's current errors and those that ended the last motion (franky's names)
        self.errors: list[str] = []
        self.last_motion_errors: list[str] = []
        self.recoveries = 0
        self.dead = False
        self.guiding_calls: list[tuple[list[bool], bool]] = []
        #: (arm ms, q) when guiding was unlocked with a ``hand``; the states served since
        self._hand_from: tuple[int, np.ndarray] | None = None
        self.served: list[tuple[float, np.ndarray]] = []
        self._motion: Any = None
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()

    # state
    @property
    def state(self) -> SimpleNamespace:
        if self.dead:
            time.sleep(0.05)
            with self._lock:
                self.ms += 50  # libfranka's UDP receive timeout, on the arm's clock
            raise NetworkException("libfranka: UDP receive: Timeout")
        with self._lock:
            if self._thread is None:  # idle: the arm's clock still runs
                self.ms += 1
                if self._hand_from is not None:  # guiding: the operator's hand moves the arm
                    ms0, q0 = self._hand_from
                    self.q = q0 + np.asarray(self.cfg.hand((self.ms - ms0) / 1000.0), float)
                    self.served.append((self.ms / 1000.0, self.q.copy()))
            return self._state()

    def _state(self) -> SimpleNamespace:
        return SimpleNamespace(
            time=Duration(self.ms),
            q=self.q.copy(),
            dq=self.dq + self._chatter(),
            robot_mode=SimpleNamespace(name=self.mode),
            current_errors="[" + ", ".join(self.errors) + "]",
            last_motion_errors="[" + ", ".join(self.last_motion_errors) + "]",
            joint_contact=np.zeros(7),
            joint_collision=np.zeros(7),
            # the load configured on the arm (libfranka's names), none
            I_total=np.zeros((3, 3)),
            m_total=0.0,
            F_x_Ctotal=np.zeros(3),
            F_T_EE=None,
            EE_T_K=None,
        )

    def _chatter(self) -> np.ndarray:
        """``chatter`` rad/s on joint 7, its sign flipping every 1 ms cycle (franky-sim's idle
        hold of joint 7 after a ``JointMotion`` reads so; here it never stops)."""
        out = np.zeros(7)
        out[6] = self.cfg.chatter * (1.0 if self.ms % 2 else -1.0)
        return out

    # commands
    def _command(self) -> None:
        if self.cfg.hang_commands:
            time.sleep(3600)

    def set_guiding_mode(self, axes: list[bool], elbow: bool) -> None:
        if self.cfg.guiding_kills:  # like franky-sim 1.0.4: its server exits, nothing answers
            self.dead = True
            time.sleep(3600)
        self._command()
        self.guiding_calls.append((list(axes), bool(elbow)))
        with self._lock:
            if any(axes) and self.cfg.hand is not None:
                self._hand_from = (self.ms, self.q.copy())
                self.mode = "Guiding"
            elif not any(axes):
                self._hand_from = None
                self.mode = "Idle" if self.mode == "Guiding" else self.mode

    def recover_from_errors(self) -> bool:
        """Like libfranka: clears the reflex and the current errors (not the last motion's)."""
        self._command()
        self.recoveries += 1
        self._error = None
        self.errors = []
        if self.mode == "Reflex":
            self.mode = "Idle"
        return True

    def move(self, motion: Any, asynchronous: bool = False) -> None:
        if self.mode == "Reflex":  # libfranka refuses motions until the error is recovered
            raise CommandException("libfranka: Move command rejected: command not possible")
        self._motion = motion
        self._error = None
        self.last_motion_errors = []
        self._stop.clear()
        self.mode = "Move"
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not asynchronous:
            self.join_motion()

    def _run(self) -> None:
        motion = self._motion
        start = self.ms
        while not self._stop.is_set():
            with self._lock:
                self.ms += 1
                t = (self.ms - start) / 1000.0
                if self.cfg.reflex_at is not None and t >= self.cfg.reflex_at:
                    self._error = ControlException("libfranka: Move command aborted: joint_reflex")
                    self.errors = ["joint_reflex"]
                    self.last_motion_errors = ["joint_reflex"]
                    self.mode = "Reflex"  # in the same state packet as the error
                    self.cfg.reflex_at = None  # once: the next motion after recovery runs
                    break
                if self.cfg.user_stop_at is not None and t >= self.cfg.user_stop_at:
                    break
                stall = self.cfg.stall_at
                if stall is not None and t >= stall[0]:
                    self.cfg.stall_at = None  # once
                    time.sleep(stall[1])  # holding the lock: nothing of the arm moves
                if isinstance(motion, JointMotion):
                    self.q = motion.target.copy()
                    self.dq = np.zeros(7)
                    if t > self.cfg.move_takes:
                        break
                else:
                    ref = motion.get_reference()
                    if ref is not None:
                        held = self.q.copy()
                        tau = self.cfg.follow_tau
                        if tau > 0:  # q' = (q_ref - q) / tau over the 1 ms cycle, exactly
                            step = (ref.q - held) * (1.0 - np.exp(-0.001 / tau))
                            self.q, self.dq = held + step, step / 0.001
                        else:
                            self.q, self.dq = ref.q.copy(), ref.dq.copy()
                        block = self.cfg.block_at
                        if block is not None and t >= block[0]:
                            self.q[block[1]], self.dq[block[1]] = held[block[1]], 0.0
                state = self._state()
            for cb in getattr(motion, "callbacks", []):
                cb(state, None, None, None, None)
            time.sleep(self.cfg.tick_s)
        self.mode = "Reflex" if self._error else "Idle"
        self.dq = np.zeros(7)

    @property
    def is_in_control(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def poll_motion(self) -> bool:
        if self._error is not None:
            error, self._error = self._error, None
            raise error
        return not self.is_in_control

    def join_motion(self, timeout: float | None = None) -> bool:
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            if thread.is_alive():
                return False
            self._thread = None
        if self._error is not None:
            error, self._error = self._error, None
            raise error
        return True

    def stop(self) -> None:
        self._stop.set()


class FakeConfig:
    def __init__(self, **kw: Any) -> None:
        self.q0 = kw.get("q0", (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785))
        self.model: Any = kw.get("model", True)
        self.tick_s = kw.get("tick_s", 0.0002)
        self.reflex_at: float | None = kw.get("reflex_at")
        self.user_stop_at: float | None = kw.get("user_stop_at")
        self.hang_commands = kw.get("hang_commands", False)
        self.refuse = kw.get("refuse", False)
        self.guiding_kills = kw.get("guiding_kills", False)
        self.chatter: float = kw.get("chatter", 0.0)
        self.hand: Any = kw.get("hand")
        self.stall_at: tuple[float, float] | None = kw.get("stall_at")
        self.block_at: tuple[float, int] | None = kw.get("block_at")
        self.move_takes: float = kw.get("move_takes", 0.01)
        self.follow_tau: float = kw.get("follow_tau", 0.0)


class FakeFranky:
    """The module object: ``FakeFranky(...).Robot(host, realtime_config=...)`` makes the arm."""

    Exception = FrankyException
    NetworkException = NetworkException
    ControlException = ControlException
    CommandException = CommandException
    InvalidOperationException = InvalidOperationException
    RealtimeConfig = RealtimeConfig
    JointReference = JointReference
    JointImpedanceTrackingMotion = JointImpedanceTrackingMotion
    JointMotion = JointMotion
    Frame = SimpleNamespace(EndEffector="EndEffector")

    def __init__(self, **kw: Any) -> None:
        self.config = FakeConfig(**kw)
        self.arms: list[FakeArm] = []
        self.realtime_configs: list[str] = []

    def Robot(self, host: str, realtime_config: str = RealtimeConfig.Enforce) -> FakeArm:
        self.realtime_configs.append(realtime_config)
        if self.config.refuse:
            raise NetworkException(
                "libfranka: Connection to FCI refused. Please install FCI feature or enable "
                "FCI mode in Desk."
            )
        arm = FakeArm(host, self.config)
        self.arms.append(arm)
        return arm

    def clock(self) -> float:
        """The stand-in's time (s): the newest arm's 1 ms cycle count (0 before connecting)."""
        return self.arms[-1].ms / 1000.0 if self.arms else 0.0
