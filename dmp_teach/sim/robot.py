"""``SimRobot``: the MuJoCo cell behind :class:`dmp_teach.robot.Robot`.

Controller (one 250 Hz tick, zero-order hold over 4 physics steps of 1 ms)::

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

import threading
from collections.abc import Callable, Sequence
from importlib import resources
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import (
    InvalidTrajectory,
    LimitViolation,
    RenderingUnavailable,
    RobotError,
    SimulationUnstable,
)
from dmp_teach.robot import (
    JointLimits,
    JointState,
    StoryboardFrame,
    TaskResult,
    TickCallback,
)
from dmp_teach.sim import checks, scenarios
from dmp_teach.sim import viewer as viewer_window
from dmp_teach.sim.control import Pacer, resample
from dmp_teach.sim.kinematics import DOWN_QUAT, Kinematics
from dmp_teach.sim.scenarios import Scenario
from dmp_teach.sim.viewer import VIEWER_SYNC_HZ, ViewerHandle

FloatArray = NDArray[np.float64]

if TYPE_CHECKING:
    from dmp_teach.sim.operator import VirtualOperator as VirtualOperatorType

#: A hand script: robot clock (s) -> target pose of the tcp, position (3,) and quaternion (4,).
#: A script may also have ``sample(ts) -> (pos (N, 3), quat (N, 4))`` for many times at once
#: (used by the synchronous mode to evaluate a whole segment in one vectorised call).
HandScript = Callable[[float], tuple[FloatArray, FloatArray]]

JOINT_NAMES: tuple[str, ...] = (
    "yumi_joint_1_l",
    "yumi_joint_2_l",
    "yumi_joint_7_l",
    "yumi_joint_3_l",
    "yumi_joint_4_l",
    "yumi_joint_5_l",
    "yumi_joint_6_l",
)
#: Velocity limits (rad/s): YuMi 180 deg/s for axes 1, 2, 7, 3 and 400 deg/s for 4, 5, 6.
VELOCITY_LIMITS: FloatArray = np.radians([180.0, 180.0, 180.0, 180.0, 400.0, 400.0, 400.0])

CONTROL_RATE = 250.0
PHYSICS_STEPS_PER_TICK = 4
SETTLE_TIME = 0.4
#: velocity-servo gain factor in lead-through (light damping of the compliant arm).
LEAD_THROUGH_DAMPING = 0.12
#: null-space posture stiffness in lead-through (Nm/rad, the same for every joint so that the
#: equilibrium is the IK's null-space condition ``(I - J^+ J)(q_n - q) = 0``).
NULL_SPACE_STIFFNESS = 10.0
#: the null-space torque is recomputed every this many ticks (zero-order hold, 16 ms)
NULL_SPACE_EVERY = 4


def models_dir() -> Path:
    """Directory of the shipped MJCF files."""
    return Path(str(resources.files("dmp_teach.sim") / "models"))


_WARNING_NAMES = {int(v): k for k, v in mujoco.mjtWarning.__members__.items() if k != "mjNWARNING"}


class SimRobot:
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
        background physics thread during lead-through; ``k``: ``k`` × wall clock.
    """

    def __init__(
        self,
        scenario: str | Scenario = "A",
        *,
        seed: int = 0,
        realtime_factor: float | None = None,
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
        try:
            self.model = mujoco.MjModel.from_xml_path(str(scene))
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
        self._entry = self.model.site(f"hole_entry_{self.scenario.target}").id
        self.roles = checks.classify_geoms(self.model, self.scenario.target)
        removable = self.scenario.obstacle
        self._obstacle_geoms = np.array(
            [
                i
                for i, n in enumerate(self.roles.names)
                if removable is not None and n.startswith(f"obstacle_{removable}")
            ],
            dtype=int,
        )
        self._obstacle_contype = self.model.geom_contype[self._obstacle_geoms].copy()
        self._obstacle_conaffinity = self.model.geom_conaffinity[self._obstacle_geoms].copy()
        self._obstacle_visual = np.array(
            [
                i
                for i in range(self.model.ngeom)
                if removable is not None
                and self.model.geom_bodyid[i] == self._body_id(f"button_{removable}")
            ],
            dtype=int,
        )
        self._obstacle_visual_rgba = self.model.geom_rgba[self._obstacle_visual].copy()
        self._vec = np.zeros(self.model.nv)
        self._ff = np.zeros(self.model.nv)
        self._jac = np.zeros((6, self.model.nv))
        self._jacp = self._jac[:3]
        self._jacr = self._jac[3:]
        self._eps6 = 1e-6 * np.eye(6)
        self._k_null = NULL_SPACE_STIFFNESS
        self._tick_dt = PHYSICS_STEPS_PER_TICK * float(self.model.opt.timestep)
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
        """Published YuMi position ranges and velocity limits."""
        return JointLimits(
            lower=self.model.jnt_range[: self._n, 0].copy(),
            upper=self.model.jnt_range[: self._n, 1].copy(),
            velocity=VELOCITY_LIMITS.copy(),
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
        self._check_limits(q_ref, qd_ref)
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
        n_ref = q_ref.shape[0]
        n_settle = round(SETTLE_TIME * CONTROL_RATE)
        total = n_ref + n_settle
        meas = np.empty((total, self._n))
        tip = np.empty((total, 3))
        tcp = np.empty((total, 3))
        refs = np.vstack([q_ref, np.repeat(q_ref[-1:], n_settle, axis=0)])
        self._collisions = []
        zero = np.zeros(self._n)
        pacer = Pacer(self.realtime_factor, self.time)
        done = 0
        try:
            for k in range(total):
                if stop is not None and stop.is_set():
                    break
                with self._lock:
                    if k < n_ref:
                        self._set_ref(q_ref[k], qd_ref[k], qdd_ref[k])
                    else:
                        self._set_ref(q_ref[-1], zero, None)
                    self._step_tick()
                    meas[k] = self.data.qpos[: self._n]
                    tip[k] = self.data.site_xpos[self._tip]
                    tcp[k] = self.data.site_xpos[self._tcp]
                    if self.data.ncon:
                        for a, b in checks.collision_contacts(self.data, self.roles):
                            self._collisions.append((k, a, b))
                    state = None
                    if on_tick is not None:
                        state = JointState(
                            float(self.data.time), meas[k].copy(), self.data.qvel[: self._n].copy()
                        )
                done = k + 1
                if on_tick is not None and state is not None:
                    on_tick(state)
                pacer.wait(self.time)
            with self._lock:
                self._check_warnings()
            if done < total:  # stopped: hold where we are
                with self._lock:
                    self._set_ref(self.data.qpos[: self._n].copy(), zero, None)
        finally:
            with self._lock:
                self._mode = "idle"
                self.data.qfrc_applied[: self._n] = 0.0
                if self._viewer is not None:
                    self._viewer.sync()
        done = max(done, 1)
        t = np.arange(done) / CONTROL_RATE
        self._last_log = {
            "q_ref": refs[:done],
            "q": meas[:done],
            "tip": tip[:done],
            "tcp": tcp[:done],
        }
        self._last_result = self._evaluate(stopped=done < total)
        return Trajectory(t, meas[:done].copy(), JOINT_NAMES, "evaluation")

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

    def set_hand(self, hand: HandScript | None) -> None:
        """Let ``hand(t)`` (robot clock) drive the hand target; ``None`` holds the last target."""
        with self._lock:
            self._require_mode("lead", "set the hand")
            if hand is None and self._hand is not None:
                self._hand_pos, self._hand_quat = self._eval_hand(self._hand, self.time)
            self._hand = hand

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
                    "(the keyboard jog works without --lead viewer)"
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
                self._check_warnings()
            return
        with self._clock:
            while self.data.time < t - 1e-9 and self._mode == "lead":
                if self._thread_error is not None:
                    raise SimulationUnstable(str(self._thread_error))
                self._clock.wait(0.05)

    # ------------------------------------------------------------------ cell helpers
    @property
    def obstacle_present(self) -> bool:
        """Scenario B: whether the button in the middle case is there (default True)."""
        return self._obstacle_present

    @obstacle_present.setter
    def obstacle_present(self, present: bool) -> None:
        with self._lock:
            self._obstacle_present = bool(present)
            if self._obstacle_geoms.size:
                on = 1 if present else 0
                self.model.geom_contype[self._obstacle_geoms] = self._obstacle_contype * on
                self.model.geom_conaffinity[self._obstacle_geoms] = self._obstacle_conaffinity * on
                for i, g in enumerate(self._obstacle_visual):
                    rgba = self._obstacle_visual_rgba[i].copy()
                    rgba[3] = rgba[3] if present else 0.0
                    self.model.geom_rgba[g] = rgba

    def start_configuration(self, offset: FloatArray | None = None) -> FloatArray:
        """Joints (7,) with the peg tip at the scenario's start (+ ``offset`` (3,) m), peg down."""
        tip = self.scenario.start_tip + (0 if offset is None else np.asarray(offset, float))
        return self.ik_tip(tip)

    def ik_tip(self, tip: FloatArray, quat: FloatArray = DOWN_QUAT) -> FloatArray:
        """Joints (7,) putting the peg tip at ``tip`` (3,) with tcp orientation ``quat`` (4,)."""
        q_n = self.scenario.q_nominal
        return self.kin.ik(np.asarray(tip, float), quat, q_n, q_n, site="peg_tip")

    def tcp_pose(self, q: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """tcp position (3,) and quaternion (4,), now or at joints ``q``."""
        if q is None:
            pos = self.data.site_xpos[self._tcp].copy()
            mat = self.data.site_xmat[self._tcp]
        else:
            pos, m3 = self.kin.site_pose(q, "tcp")
            mat = m3.ravel()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.asarray(mat, dtype=float))
        return pos, quat

    def site_positions(self, q: FloatArray, site: str = "peg_tip") -> FloatArray:
        """World positions (N, 3) of ``site`` along joint samples ``q`` (N, 7)."""
        return self.kin.positions(q, site)

    def site_position(self, site: str) -> FloatArray:
        """World position (3,) of ``site`` now (e.g. ``"peg_tip"``, ``"hole_entry_A"``)."""
        with self._lock:
            return self.data.site(site).xpos.copy()

    @property
    def hole_entry(self) -> FloatArray:
        """Target hole entry (3,) in the world frame."""
        return self.data.site_xpos[self._entry].copy()

    def case_positions(self) -> dict[str, FloatArray]:
        """Hole entries (3,) of every case in the cell, by case name."""
        out = {}
        for i in range(self.model.nsite):
            name = self.model.site(i).name
            if name.startswith("hole_entry_"):
                out[name.removeprefix("hole_entry_")] = self.data.site_xpos[i].copy()
        return out

    @property
    def last_log(self) -> dict[str, FloatArray]:
        """Arrays of the last execution: ``q_ref``, ``q`` (N, 7), ``tip``, ``tcp`` (N, 3)."""
        return self._last_log

    def close(self) -> None:
        """Stop a background thread and close the viewer, if any."""
        self._thread_stop.set()
        self._join_thread()
        viewer = self._viewer
        if viewer is not None:
            viewer.close()

    # ------------------------------------------------------------------ capabilities
    def tool_kinematics(self) -> Kinematics:
        """Forward kinematics on its own scratch data (:class:`~dmp_teach.robot.SupportsToolPath`):
        ``positions(q)`` gives the peg tip (N, 3) along joint samples ``q`` (N, 7)."""
        return _PegTip(self.model)

    def tool_target(self) -> FloatArray:
        """The target hole's entry (3,), world frame (m)."""
        return self.hole_entry

    def virtual_operator(self, seed: int = 0) -> VirtualOperatorType:
        """A new :class:`~dmp_teach.sim.operator.VirtualOperator` for this cell."""
        from dmp_teach.sim.operator import VirtualOperator

        return VirtualOperator(self, seed=seed)

    def render_snapshot(
        self,
        path: str | PathLike[str],
        *,
        camera: str = "overview",
        size: tuple[int, int] = (800, 600),
    ) -> Path:
        """Write a PNG of the cell now (:mod:`dmp_teach.sim.render`); returns the path."""
        from dmp_teach.sim import render

        return render.save_png(render.render_robot(self, camera, size), Path(path))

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
        """Pose a private copy of the cell at each frame's joints, draw its tool paths, and
        write the panels as one PNG (:func:`dmp_teach.sim.render.storyboard`).

        The robot itself is not touched (its own ``data`` is not used).
        """
        from dmp_teach.sim import render

        cam = render.Camera(self.model, *size)
        data = mujoco.MjData(self.model)
        panels = []
        try:
            for caption, q, paths in frames:
                data.qpos[: self._n] = np.asarray(q, dtype=float)
                mujoco.mj_forward(self.model, data)
                panels.append((caption, cam.render(data, camera, list(paths))))
        finally:
            cam.close()
        return render.storyboard(panels, Path(path), title=title, columns=columns)

    # ------------------------------------------------------------------ viewer
    def open_viewer(
        self, *, lead: bool = True, sync_hz: float = VIEWER_SYNC_HZ, show_ui: bool = False
    ) -> ViewerHandle:
        """Open MuJoCo's passive viewer on this cell (needs a display).

        Parameters
        ----------
        lead : bool
            The person leads the arm in the viewer: in lead-through the hand weld is off and
            MuJoCo's mouse perturbation (double-click a link to select it, then Ctrl +
            right-drag to pull it; Ctrl + left-drag turns it) moves the compliant arm; the
            recording records it. ``False``: the viewer only shows the cell (the virtual
            operator or the keyboard lead).
        sync_hz : float
            Most viewer syncs per wall-clock second (made by the physics, lock held).
        show_ui : bool
            Show the viewer's side panels.

        Returns
        -------
        ViewerHandle
            ``close()`` closes the window; ``n_syncs``, ``is_running()``.

        Raises
        ------
        RenderingUnavailable
            No display here (neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``, or GLFW cannot open
            it), or MuJoCo's viewer is unavailable.
        RobotError
            A viewer is open already.
        """
        if not sync_hz > 0:
            raise RobotError(f"sync_hz must be positive, got {sync_hz}")
        if self._viewer is not None and self._viewer.is_running():
            raise RobotError("the MuJoCo viewer is open already; close it first")
        why = viewer_window.display_problem()
        if why is not None:
            raise RenderingUnavailable(
                f"the MuJoCo viewer needs a display ({why}); open it where there is one (X "
                "forwarding, or a virtual display: Xvfb), or do without it",
                param="viewer",
            )
        try:
            module = viewer_window.viewer_module()
        except Exception as exc:
            raise RenderingUnavailable(f"MuJoCo's viewer is unavailable: {exc}") from exc
        with self._lock:
            before = set(threading.enumerate())
            try:
                raw = module.launch_passive(
                    self.model, self.data, show_left_ui=show_ui, show_right_ui=show_ui
                )
            except Exception as exc:
                raise RenderingUnavailable(f"MuJoCo's viewer could not open: {exc}") from exc
            threads = tuple(  # the viewer's render thread (mujoco.viewer names it so)
                t for t in threading.enumerate() if t not in before and "_launch_internal" in t.name
            )
            view = ViewerHandle(self, raw, leads=bool(lead), sync_hz=sync_hz, threads=threads)
            self._viewer = view
            if lead and self._mode == "lead":
                self.data.eq_active[self._weld] = 0
            view.sync()
        return view

    @property
    def viewer(self) -> ViewerHandle | None:
        """The open viewer, if any."""
        return self._viewer

    @property
    def viewer_leads(self) -> bool:
        """An open viewer leads the arm in lead-through (mouse drag instead of the hand)."""
        view = self._viewer
        return view is not None and view.leads

    def _viewer_gone(self, view: ViewerHandle) -> None:
        """Detach ``view`` (closed by the user or by ``close()``; lock held)."""
        if self._viewer is not view:
            return
        self._viewer = None
        self.data.xfrc_applied[:] = 0.0
        if self._mode == "lead" and view.leads:
            # the hand takes over where the arm is now, without a jump
            self._hand = None
            self._hand_pos, self._hand_quat = self.tcp_pose()
            self.data.mocap_pos[self._hand_mocap] = self._hand_pos
            self.data.mocap_quat[self._hand_mocap] = self._hand_quat
            self.data.eq_active[self._weld] = 1

    # ------------------------------------------------------------------ internals
    def _body_id(self, name: str) -> int:
        try:
            return int(self.model.body(name).id)
        except KeyError:
            return -2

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
        """One control tick: 4 physics steps, then the stability guard.

        MuJoCo resets the state (and the clock) when it detects a diverging acceleration, so a
        clock that did not advance by exactly one tick means instability; NaN and the MuJoCo
        warning counters are checked every 25 ticks (0.1 s) and at the end of every command.
        """
        data = self.data
        expected = data.time + self._tick_dt
        mujoco.mj_step(self.model, data, nstep=PHYSICS_STEPS_PER_TICK)
        self._tick_count += 1
        if abs(data.time - expected) > 1e-6:
            self._raise_unstable()
        if self._tick_count % 25 == 0:
            self._check_warnings()
        if self._viewer is not None:
            self._viewer.tick()

    def _check_warnings(self) -> None:
        data = self.data
        if not np.isfinite(data.qpos.sum() + data.qvel.sum()):
            self._raise_unstable()
        counts = data.warning.number
        if counts.any():
            self._raise_unstable(_WARNING_NAMES.get(int(np.flatnonzero(counts)[0]), "?"))

    def _raise_unstable(self, warning: str | None = None) -> None:
        what = f"MuJoCo warning {warning}" if warning else "the state diverged (NaN/reset)"
        self.data.warning.number[:] = 0
        raise SimulationUnstable(
            f"the physics simulation became unstable ({what}) at t={self.data.time:.3f} s; "
            "reset the robot (the last motion was probably too violent)"
        )

    def _eval_hand(self, hand: HandScript, t: float) -> tuple[FloatArray, FloatArray]:
        pos, quat = hand(t)
        pos = np.asarray(pos, dtype=float).reshape(3)
        quat = np.asarray(quat, dtype=float).reshape(4)
        return pos, quat / np.linalg.norm(quat)

    def _lead_tick(self, pos: FloatArray | None = None, quat: FloatArray | None = None) -> None:
        """One lead-through tick; the hand pose is given, or taken from the hand/target."""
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
        mujoco.mj_step(self.model, data, nstep=PHYSICS_STEPS_PER_TICK)
        self._tick_count += 1
        if abs(data.time - expected) > 1e-6:
            self._raise_unstable()
        if self._tick_count % 25 == 0:
            self._check_warnings()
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
        tau0 = self._k_null * (self.scenario.q_nominal - self.data.qpos[:n])
        proj = tau0 - jac.T @ np.linalg.solve(jac @ jac.T + self._eps6, jac @ tau0)
        self.data.qfrc_applied[:n] = proj

    def _realtime_loop(self) -> None:
        assert self.realtime_factor is not None
        pacer = Pacer(self.realtime_factor, self.time)
        try:
            while not self._thread_stop.is_set():
                with self._clock:
                    if self._mode != "lead":
                        break
                    self._lead_tick()
                    self._clock.notify_all()
                pacer.wait(self.time)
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

    def _check_limits(self, q: FloatArray, qd: FloatArray) -> None:
        lim = self.limits
        low = q < lim.lower - 1e-9
        high = q > lim.upper + 1e-9
        if np.any(low | high):
            k, j = np.argwhere(low | high)[0]
            raise LimitViolation(
                f"reference leaves the range of {JOINT_NAMES[j]} at t={k / CONTROL_RATE:.2f} s "
                f"({q[k, j]:.3f} rad, range [{lim.lower[j]:.3f}, {lim.upper[j]:.3f}])"
            )
        fast = np.abs(qd) > lim.velocity * 1.001
        if np.any(fast):
            k, j = np.argwhere(fast)[0]
            raise LimitViolation(
                f"reference exceeds the velocity limit of {JOINT_NAMES[j]} at "
                f"t={k / CONTROL_RATE:.2f} s ({abs(qd[k, j]):.2f} > {lim.velocity[j]:.2f} rad/s)"
            )

    def _evaluate(self, *, stopped: bool) -> TaskResult:
        log = self._last_log
        ref_tcp = self.kin.positions(log["q_ref"][::2], "tcp")
        return checks.judge_execution(
            log["tip"],
            self.hole_entry,
            ref_tcp,
            log["tcp"][::2],
            self._collisions,
            stopped=stopped,
            target=self.scenario.target,
            task_check=self.scenario.task_check,
            rate=CONTROL_RATE,
        )


class _PegTip(Kinematics):
    """:class:`Kinematics` whose ``positions(q)`` follows the peg tip (a tool kinematics)."""

    def positions(self, q: FloatArray, site: str = "peg_tip") -> FloatArray:
        """World positions (N, 3) of ``site`` (default the peg tip) along ``q`` (N, 7)."""
        return super().positions(q, site)
