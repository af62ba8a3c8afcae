"""``SimRobot``: the MuJoCo cell behind :class:`dmp_teach.robot.Robot`.

Controller (one 250 Hz tick, zero-order hold over 2 physics steps of 2 ms)::

    tau = sat(kp (q_ref - q)) + sat(kv (qd_ref - qd)) + M(q) qdd_ref      (+ gravity compensation)

``q_ref`` is the reference resampled to 250 Hz (linear interpolation), ``qd_ref``/``qdd_ref``
its finite-difference derivatives (``np.gradient``) — position, velocity and acceleration
feed-forward as a joint controller fed by ExtCtrl gets. Gravity is compensated by MuJoCo's
``gravcomp`` on every arm body. Servo torques are saturated (``forcerange``), so the arm is
stopped by contacts instead of crushing through them.

Lead-through: ``kp = 0``, ``kv`` reduced to a light damping, and the weld ``hand_weld`` between
the mocap body ``hand`` and the tcp switched on; ``hand`` follows the operator's target pose.

Viewer: :meth:`SimRobot.open_viewer` (:mod:`dmp_teach.sim.viewer`). Scenarios (scene file,
start pose, target, task check, operator scripts): :mod:`dmp_teach.sim.scenarios`.

See :mod:`dmp_teach.sim` for the time and threading model.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from importlib import resources
from os import PathLike
from pathlib import Path
from typing import TypeVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidTrajectory, LimitViolation, RobotError, SimulationUnstable
from dmp_teach.robot import JointLimits, JointState, TaskResult, TickCallback
from dmp_teach.sim import checks, human, render, scenarios
from dmp_teach.sim.backoff import BackOffMixin
from dmp_teach.sim.cell import CellMixin
from dmp_teach.sim.control import (
    Pacer,
    check_reference,
    check_stable,
    raise_unstable,
    resample,
    solve,
)
from dmp_teach.sim.kinematics import DOWN_QUAT, Kinematics
from dmp_teach.sim.operator import VirtualOperator
from dmp_teach.sim.scenarios import Scenario
from dmp_teach.sim.spec import ACCELERATION_LIMITS, JOINT_NAMES, VELOCITY_LIMITS
from dmp_teach.sim.stream import StreamMixin
from dmp_teach.sim.viewer import ViewerHandle, ViewerMixin

FloatArray = NDArray[np.float64]


#: A hand script: robot clock (s) -> target pose of the tcp, position (3,) and quaternion (4,).
#: A script may also have ``sample(ts) -> (pos (N, 3), quat (N, 4))`` for many times at once
#: (used by the synchronous mode to evaluate a whole segment in one vectorised call).
HandScript = Callable[[float], tuple[FloatArray, FloatArray]]
#: A hand script of any kind (a HandPath, a FeelInsertion, a callable) or ``None``.
_Script = TypeVar("_Script", bound="HandScript | None")

CONTROL_RATE = 250.0
#: physics steps per 250 Hz control tick with the arm file's 2 ms ``timestep``
#: (:meth:`SimRobot.__init__` derives it from the model's own timestep)
PHYSICS_STEPS_PER_TICK = 2
SETTLE_TIME = 0.4
#: velocity-servo gain factor in lead-through (light damping of the compliant arm: 5 % of the
#: stiff servo's kv, about the joint damping 12 % of the earlier, softer servo's kv gave).
LEAD_THROUGH_DAMPING = 0.05
#: null-space posture stiffness in lead-through (Nm/rad, the same for every joint so that the
#: equilibrium is the IK's null-space condition ``(I - J^+ J)(q_n - q) = 0``).
NULL_SPACE_STIFFNESS = 10.0
#: the null-space torque is recomputed every this many ticks (zero-order hold, 16 ms)
NULL_SPACE_EVERY = 4


def models_dir() -> Path:
    """Directory of the shipped MJCF files."""
    return Path(str(resources.files("dmp_teach.sim") / "models"))


class SimRobot(CellMixin, ViewerMixin, BackOffMixin, StreamMixin):
    """The simulated YuMi-like arm in one scenario's cell.

    Parameters
    ----------
    scenario : str or Scenario
        Which cell: a name in the scenario registry (:mod:`dmp_teach.sim.scenarios`; ``"A"``,
        ``"B"``) or a :class:`~dmp_teach.sim.scenarios.Scenario`.
    seed : int
        Recorded for the run's metadata. The simulation itself is deterministic (no noise);
        everything random lives in :class:`~dmp_teach.sim.VirtualOperator` (its own seed).
    realtime_factor : float or None
        ``None``: synchronous, as fast as possible. ``1.0``: paced to the wall clock, with a
        background physics thread during lead-through; ``k``: ``k`` × wall clock. A change
        of a realtime robot's factor applies from the next tick, also in a running
        lead-through (the time run so far stays as it ran).
    cell : dict, optional
        The cell's physical parameters (``clearance_mm``, ``chamfer_mm``, ``friction``;
        :mod:`dmp_teach.sim.variant`), default the scene file's.
    """

    def __init__(
        self,
        scenario: str | Scenario = "A",
        *,
        seed: int = 0,
        realtime_factor: float | None = None,
        cell: dict[str, float] | None = None,
    ) -> None:
        if realtime_factor is not None and not realtime_factor > 0:
            raise RobotError(
                f"the simulation speed must be positive, got {realtime_factor}",
                param="realtime_factor",
            )
        self.scenario = scenario if isinstance(scenario, Scenario) else scenarios.get(scenario)
        self.seed = seed
        self.realtime_factor = realtime_factor
        scene = self.scenario.scene_path(models_dir())
        from dmp_teach.sim import variant

        self.cell_options = variant.check(cell or {})
        try:
            if variant.is_default(self.cell_options):
                self.model = mujoco.MjModel.from_xml_path(str(scene))
            else:
                self.model = variant.compile_scene(scene, self.cell_options)
        except ValueError as exc:
            raise RobotError(
                f"scenario {self.scenario.name}: cannot load the scene {scene}: {exc}",
                param="scenario",
            ) from None
        self.data = mujoco.MjData(self.model)
        self.kin = Kinematics(self.model)
        self._n = len(JOINT_NAMES)
        if self.model.nv != self._n:
            raise RobotError(f"the cell model must have exactly the {self._n} arm joints")
        for i, name in enumerate(JOINT_NAMES):
            if self.model.jnt_qposadr[self.model.joint(name).id] != i:
                raise RobotError(f"model joint order does not match {JOINT_NAMES}")
        self._kp = self.model.actuator_gainprm[: self._n, 0].copy()
        self._kv = self.model.actuator_gainprm[self._n : 2 * self._n, 0].copy()
        self._weld = self.model.equality("hand_weld").id
        self._hand_mocap = int(self.model.body_mocapid[self.model.body("hand").id])
        self._tcp = self.model.site("tcp").id
        self._tip = self.model.site("peg_tip").id
        self._site_ids = {"tcp": int(self._tcp), "peg_tip": int(self._tip)}
        self._entry = self.model.site(f"hole_entry_{self.scenario.target}").id
        self.roles = checks.classify_geoms(self.model, self.scenario.target)
        self._init_obstacle()
        self._vec = np.zeros(self.model.nv)
        self._sites = (self.data.site_xpos, self.data.site_xmat)
        self._ff = np.zeros(self.model.nv)
        self._jac = np.zeros((6, self.model.nv))
        self._jacp = self._jac[:3]
        self._jacr = self._jac[3:]
        self._eps6 = 1e-6 * np.eye(6)
        self._k_null = NULL_SPACE_STIFFNESS
        self._steps = max(1, round(1.0 / (CONTROL_RATE * float(self.model.opt.timestep))))
        self._tick_dt = self._steps * float(self.model.opt.timestep)
        self._lock = threading.RLock()
        self._clock = threading.Condition(self._lock)
        self._mode = "idle"  # idle | lead | execute
        self._hand: HandScript | None = None
        self._hand_pos = np.zeros(3)
        self._hand_quat = DOWN_QUAT.copy()
        self._rec_t: list[float] = []
        self._rec_q: list[FloatArray] = []
        self._rec_t0 = 0.0
        self._thread: threading.Thread | None = None
        self._thread_stop = threading.Event()
        self._thread_error: BaseException | None = None
        self._last_result: TaskResult | None = None
        self._last_log: dict[str, FloatArray] = {}
        self._collisions: list[tuple[int, str, str]] = []
        self._tick_count = 0
        self._obstacle_present = True
        self._viewer: ViewerHandle | None = None
        self.reset()

    # ------------------------------------------------------------------ Robot protocol
    @property
    def name(self) -> str:
        """``"yumi-sim-left"``."""
        return "yumi-sim-left"

    @property
    def cell(self) -> str:
        """``"scenario-A"`` or ``"scenario-B"``."""
        return f"scenario-{self.scenario.name}"

    @property
    def joint_names(self) -> tuple[str, ...]:
        """YuMi joint names in kinematic order (1, 2, 7, 3, 4, 5, 6)."""
        return JOINT_NAMES

    @property
    def limits(self) -> JointLimits:
        """Published YuMi position ranges and velocity limits; :data:`ACCELERATION_LIMITS`."""
        return JointLimits(
            lower=self.model.jnt_range[: self._n, 0].copy(),
            upper=self.model.jnt_range[: self._n, 1].copy(),
            velocity=VELOCITY_LIMITS.copy(),
            acceleration=ACCELERATION_LIMITS.copy(),
        )

    @property
    def control_rate(self) -> float:
        """250 Hz."""
        return CONTROL_RATE

    @property
    def time(self) -> float:
        """The simulation clock (s)."""
        return float(self.data.time)

    def read_state(self) -> JointState:
        """Measured joints now."""
        with self._lock:
            return JointState(
                t=float(self.data.time),
                q=self.data.qpos[: self._n].copy(),
                qd=self.data.qvel[: self._n].copy(),
            )

    def reset(self, q: FloatArray | None = None) -> None:
        """Put the arm at ``q`` (shape (7,); the scenario's start pose if ``None``) at rest.

        In simulation the arm is placed there directly and the servo holds it; a real driver
        would move there slowly. The clock keeps running (it is never reset).
        """
        with self._lock:
            self._require_mode("idle", "reset")
            if q is None:
                q = self.start_configuration()
            q = np.asarray(q, dtype=float).reshape(-1)
            if q.shape != (self._n,):
                raise RobotError(f"reset needs {self._n} joint positions, got {q.shape[0]}")
            lim = self.limits
            if np.any(q < lim.lower) or np.any(q > lim.upper):
                bad = int(np.flatnonzero((q < lim.lower) | (q > lim.upper))[0])
                raise LimitViolation(
                    f"start configuration: {JOINT_NAMES[bad]} = {q[bad]:.3f} rad is outside "
                    f"[{lim.lower[bad]:.3f}, {lim.upper[bad]:.3f}]"
                )
            t = self.data.time
            mujoco.mj_resetData(self.model, self.data)
            self.data.time = t
            self.data.qpos[: self._n] = q
            self.data.ctrl[: self._n] = q
            self._set_servo(lead=False)
            mujoco.mj_forward(self.model, self.data)
            pos, quat = self.tcp_pose()
            self.data.mocap_pos[self._hand_mocap] = pos
            self.data.mocap_quat[self._hand_mocap] = quat
            for _ in range(10):
                self._step_tick()
            if self._viewer is not None:
                self._viewer.sync()

    def execute(
        self,
        reference: Trajectory,
        *,
        stop: threading.Event | None = None,
        on_tick: TickCallback | None = None,
    ) -> Trajectory:
        """Stream ``reference`` at 250 Hz, settle 0.4 s, return the measured motion.

        The reference is resampled to the control period (linear interpolation, times taken
        relative to its first sample). The returned trajectory (kind ``"evaluation"``) has
        times from 0 at the first tick. :meth:`task_result` gives the verdict afterwards.

        Raises
        ------
        InvalidTrajectory
            Wrong joints.
        LimitViolation
            The reference leaves the position or velocity limits.
        RobotError
            In lead-through, or the reference starts far from the current position.
        SimulationUnstable
            The physics diverged.
        """
        if reference.n_dims != self._n:
            raise InvalidTrajectory(
                f"reference has {reference.n_dims} joints; this robot has {self._n} "
                f"({', '.join(JOINT_NAMES)})"
            )
        q_ref, qd_ref, qdd_ref = resample(reference, CONTROL_RATE)
        check_reference(q_ref, qd_ref, self.limits, JOINT_NAMES, CONTROL_RATE)
        with self._lock:
            self._require_mode("idle", "execute")
            q_now = self.data.qpos[: self._n]
            gap = float(np.max(np.abs(q_ref[0] - q_now)))
            if gap > 0.05:
                raise RobotError(
                    f"the reference starts {gap:.3f} rad away from the current joint position; "
                    "reset the robot to its start (or roll out the DMP from the current state)"
                )
            self._mode = "execute"
        n_settle = round(SETTLE_TIME * CONTROL_RATE)
        total = q_ref.shape[0] + n_settle
        log = {
            "q_ref": np.vstack([q_ref, np.repeat(q_ref[-1:], n_settle, axis=0)]),
            "q": np.empty((total, self._n)),
            "tip": np.empty((total, 3)),
            "tcp": np.empty((total, 3)),
            "force": np.zeros(total),
            "axis": np.empty((total, 3)),
        }
        self._collisions = []
        try:
            done = self._stream(q_ref, qd_ref, qdd_ref, log, stop=stop, on_tick=on_tick)
        finally:
            with self._lock:
                self._mode = "idle"
                self.data.qfrc_applied[: self._n] = 0.0
                if self._viewer is not None:
                    self._viewer.sync()
        n = max(done, 1)
        self._last_log = {key: value[:n] for key, value in log.items()}
        self._last_result = self._evaluate(stopped=done < total)
        t = np.arange(n) / CONTROL_RATE
        return Trajectory(t, log["q"][:n].copy(), JOINT_NAMES, "evaluation")

    def task_result(self) -> TaskResult:
        """Verdict on the last :meth:`execute` (insertion, collision, stuck)."""
        if self._last_result is None:
            raise RobotError("no execution yet: evaluate a DMP before asking for the task result")
        return self._last_result

    def start_lead_through(self) -> None:
        """Compliant, gravity-compensated arm led by the hand; start recording at 250 Hz."""
        with self._lock:
            self._require_mode("idle", "start lead-through")
            self._set_servo(lead=True)
            pos, quat = self.tcp_pose()
            self._hand = None
            self._hand_pos, self._hand_quat = pos, quat
            self.data.mocap_pos[self._hand_mocap] = pos
            self.data.mocap_quat[self._hand_mocap] = quat
            self.data.eq_active[self._weld] = 0 if self.viewer_leads else 1
            self._rec_t0 = float(self.data.time)
            self._rec_t = [0.0]
            self._rec_q = [self.data.qpos[: self._n].copy()]
            self._mode = "lead"
            self._thread_error = None
            if self.realtime_factor is not None:
                self._thread_stop.clear()
                self._thread = threading.Thread(
                    target=self._realtime_loop, name="sim-lead-through", daemon=True
                )
                self._thread.start()

    def recording_sample(self) -> int:
        """Index of the newest recorded sample (``-1`` when not recording)."""
        with self._lock:
            return len(self._rec_t) - 1 if self._mode == "lead" else -1

    def recording(self) -> Trajectory | None:
        """Copy of the current recording (``None`` when not recording)."""
        with self._lock:
            if self._mode != "lead" or not self._rec_t:
                return None
            return Trajectory(
                np.array(self._rec_t), np.array(self._rec_q), JOINT_NAMES, "demonstration"
            )

    def stop_lead_through(self) -> Trajectory:
        """Stop recording, hold position with the servo, return the recording."""
        self._join_thread()
        with self._lock:
            self._require_mode("lead", "stop lead-through")
            self._backoff = None  # a back-off still moving holds where it is
            traj = Trajectory(
                np.array(self._rec_t), np.array(self._rec_q), JOINT_NAMES, "demonstration"
            )
            self.data.eq_active[self._weld] = 0
            self.data.qfrc_applied[:] = 0.0
            self.data.ctrl[: self._n] = self.data.qpos[: self._n]
            self.data.ctrl[self._n :] = 0.0
            self._set_servo(lead=False)
            self._mode = "idle"
            self._hand = None
            self._rec_t, self._rec_q = [], []
        if self._thread_error is not None:
            raise SimulationUnstable(str(self._thread_error))
        return traj

    # ------------------------------------------------------------------ lead-through API
    @property
    def in_lead_through(self) -> bool:
        """Whether lead-through mode is on."""
        return self._mode == "lead"

    def set_hand(self, hand: _Script) -> _Script:
        """Let ``hand(t)`` (robot clock) drive the hand target; ``None`` holds the last target.

        A script planned from an earlier robot time starts now, at its first point
        (:func:`~dmp_teach.sim.human.started_at`), shifted under the physics lock in the same
        step as the install (a caller reading the clock first could wait up to 110 ticks for
        the lock at 1000x: the hand then started part-way along). Returns it as installed.
        """
        with self._lock:
            self._require_mode("lead", "set the hand")
            if hand is None:
                if self._hand is not None:
                    self._hand_pos, self._hand_quat = self._eval_hand(self._hand, self.time)
            else:
                hand = human.started_at(hand, self.time)
            self._hand = hand
            return hand

    def jog(self, dx: float, dy: float, dz: float) -> None:
        """Shift the hand target by ``(dx, dy, dz)`` m (world frame) in lead-through.

        The target stays within 50 mm of the actual tcp, so jogging against an obstacle does
        not wind up a large force.
        """
        with self._lock:
            self._require_mode("lead", "jog")
            if self.viewer_leads:
                raise RobotError(
                    "the MuJoCo viewer leads the arm: Ctrl + right-drag a link there to move it "
                    "(the keyboard jog works when the viewer only shows the cell)"
                )
            if self._hand is not None:
                self._hand_pos, self._hand_quat = self._eval_hand(self._hand, self.time)
                self._hand = None
            target = self._hand_pos + np.array([dx, dy, dz], dtype=float)
            tcp = self.data.site_xpos[self._tcp]
            gap = target - tcp
            dist = float(np.linalg.norm(gap))
            if dist > 0.05:
                target = tcp + gap * (0.05 / dist)
            self._hand_pos = target

    def hand_target(self) -> tuple[FloatArray, FloatArray]:
        """Current hand target pose (position (3,), quaternion (4,))."""
        with self._lock:
            if self._hand is not None:
                return self._eval_hand(self._hand, self.time)
            return self._hand_pos.copy(), self._hand_quat.copy()

    def advance(self, duration: float) -> None:
        """Let ``duration`` seconds of lead-through pass (step, or wait in realtime mode)."""
        self.advance_until(self.time + duration)

    def advance_until(self, t: float) -> None:
        """Let the lead-through run until the robot clock reaches ``t``."""
        if self._mode != "lead":
            raise RobotError("advance works in lead-through mode only; start lead-through first")
        if self.realtime_factor is None:
            with self._lock:
                n_ticks = int(np.ceil((t - self.data.time) / self._tick_dt - 1e-6))
                if n_ticks <= 0:
                    return
                hand = self._hand
                sample = getattr(hand, "sample", None)
                if sample is None:
                    for _ in range(n_ticks):
                        self._lead_tick()
                    return
                ts = self.data.time + self._tick_dt * np.arange(n_ticks)
                poses, quats = sample(ts)
                for k in range(n_ticks):
                    self._lead_tick(poses[k], quats[k])
                check_stable(self.data)
            return
        with self._clock:
            while self.data.time < t - 1e-9 and self._mode == "lead":
                if self._thread_error is not None:
                    raise SimulationUnstable(str(self._thread_error))
                self._clock.wait(0.05)

    @property
    def last_log(self) -> dict[str, FloatArray]:
        """Arrays of the last execution: ``q_ref``, ``q`` (N, 7), ``tip``, ``tcp`` (N, 3)."""
        return self._last_log

    def virtual_operator(self, seed: int = 0, noise: str | None = None) -> VirtualOperator:
        """A new :class:`~dmp_teach.sim.operator.VirtualOperator` for this cell (``noise``: a
        level of :data:`dmp_teach.sim.human.NOISE_LEVELS`, default ``"realistic"``)."""
        return VirtualOperator(self, seed=seed, noise=noise or human.DEFAULT_NOISE)

    def render_snapshot(
        self,
        path: str | PathLike[str],
        *,
        camera: str = "overview",
        size: tuple[int, int] = (800, 600),
    ) -> Path:
        """Write a PNG of the cell now (:mod:`dmp_teach.sim.render`); returns the path."""
        return render.save_png(render.render_robot(self, camera, size), Path(path))

    def close(self) -> None:
        """Stop a background thread and close the viewer, if any."""
        self._thread_stop.set()
        self._join_thread()
        viewer = self._viewer
        if viewer is not None:
            viewer.close()

    # ------------------------------------------------------------------ internals
    def _require_mode(self, mode: str, what: str) -> None:
        if self._mode != mode:
            now = {"idle": "idle", "lead": "in lead-through", "execute": "executing"}[self._mode]
            need = {"idle": "idle", "lead": "in lead-through", "execute": "executing"}[mode]
            raise RobotError(f"cannot {what}: the robot is {now}; it must be {need}")

    def _set_servo(self, *, lead: bool) -> None:
        n = self._n
        kp = np.zeros(n) if lead else self._kp
        kv = self._kv * (LEAD_THROUGH_DAMPING if lead else 1.0)
        self.model.actuator_gainprm[:n, 0] = kp
        self.model.actuator_biasprm[:n, 1] = -kp
        self.model.actuator_gainprm[n : 2 * n, 0] = kv
        self.model.actuator_biasprm[n : 2 * n, 2] = -kv
        if lead:
            self.data.ctrl[:] = 0.0

    def _set_ref(self, q: FloatArray, qd: FloatArray, qdd: FloatArray | None) -> None:
        n = self._n
        data = self.data
        data.ctrl[:n] = q
        data.ctrl[n : 2 * n] = qd
        if qdd is None:
            data.qfrc_applied[:n] = 0.0
            return
        self._vec[:n] = qdd
        mujoco.mj_mulM(self.model, data, self._ff, self._vec)
        data.qfrc_applied[:n] = self._ff[:n]

    def _step_tick(self) -> None:
        """One control tick: 2 physics steps (the model's timestep), then the stability guard.

        MuJoCo resets the state (and the clock) when it detects a diverging acceleration, so a
        clock that did not advance by exactly one tick means instability; NaN and the MuJoCo
        warning counters are checked every 25 ticks (0.1 s) and at the end of every command.
        """
        data = self.data
        expected = data.time + self._tick_dt
        mujoco.mj_step(self.model, data, nstep=self._steps)
        self._tick_count += 1
        if abs(data.time - expected) > 1e-6:
            raise_unstable(self.data)
        if self._tick_count % 25 == 0:
            check_stable(self.data)
        if self._viewer is not None:
            self._viewer.tick()

    def _eval_hand(self, hand: HandScript, t: float) -> tuple[FloatArray, FloatArray]:
        pos, quat = hand(t)
        pos = np.asarray(pos, dtype=float).reshape(3)
        quat = np.asarray(quat, dtype=float).reshape(4)
        return pos, quat / math.sqrt(quat.dot(quat))  # np.linalg.norm's own sum, unwrapped

    def _lead_tick(self, pos: FloatArray | None = None, quat: FloatArray | None = None) -> None:
        """One lead-through tick; the hand pose is given, or taken from the hand/target (a
        running back-off, :mod:`dmp_teach.sim.backoff`, moves the arm instead)."""
        if self._backoff is not None:
            return self._back_off_tick()
        data = self.data
        if pos is None or quat is None:
            if self._hand is not None:
                pos, quat = self._eval_hand(self._hand, float(data.time))
            else:
                pos, quat = self._hand_pos, self._hand_quat
        data.mocap_pos[self._hand_mocap] = pos
        data.mocap_quat[self._hand_mocap] = quat
        if self._tick_count % NULL_SPACE_EVERY == 0:
            self._null_space_posture()
        expected = data.time + self._tick_dt  # _step_tick, inlined (hot loop)
        mujoco.mj_step(self.model, data, nstep=self._steps)
        self._tick_count += 1
        if abs(data.time - expected) > 1e-6:
            raise_unstable(self.data)
        if self._tick_count % 25 == 0:
            check_stable(self.data)
        if self._viewer is not None:
            self._viewer.tick()
        self._rec_t.append(float(data.time) - self._rec_t0)
        self._rec_q.append(data.qpos[: self._n].copy())

    def _null_space_posture(self) -> None:
        """The operator's other hand on the elbow: a joint spring towards the nominal posture,
        projected into the null space of the tcp Jacobian (no static force at the tcp):
        ``tau = (I - J^T (J J^T)^-1 J) k_n (q_n - q)``."""
        n = self._n
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._tcp)
        jac = self._jac  # nv == n: the arm is the only articulated body
        tau0 = self._k_null * self._null_scale() * (self.scenario.q_nominal - self.data.qpos[:n])
        proj = tau0 - jac.T @ solve(jac @ jac.T + self._eps6, jac @ tau0)
        self.data.qfrc_applied[:n] = proj

    def _realtime_loop(self) -> None:
        assert self.realtime_factor is not None
        factor = self.realtime_factor  # kept if it is set to None meanwhile
        pacer = Pacer(factor, self.time)
        try:
            while not self._thread_stop.is_set():
                with self._clock:
                    if self._mode != "lead":
                        break
                    self._lead_tick()
                    self._clock.notify_all()
                    t_sim = self.time
                factor = self.realtime_factor or factor
                pacer.follow(factor, t_sim)
                pacer.wait(t_sim)
        except SimulationUnstable as exc:
            self._thread_error = exc
            with self._clock:
                self._clock.notify_all()

    def _join_thread(self) -> None:
        thread = self._thread
        if thread is not None:
            self._thread_stop.set()
            thread.join()
            self._thread = None

    def _evaluate(self, *, stopped: bool) -> TaskResult:
        log = self._last_log
        ref_tcp = self.kin.positions(log["q_ref"][::2], "tcp")
        return checks.judge_execution(
            log["tip"],
            self.hole_entry,
            ref_tcp,
            log["tcp"][::2],
            self._collisions,
            force=log["force"],
            axis=log["axis"],
            stopped=stopped,
            target=self.scenario.target,
            task_check=self.scenario.task_check,
            rate=CONTROL_RATE,
        )
