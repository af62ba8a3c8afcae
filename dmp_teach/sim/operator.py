"""The virtual operator: a seeded, human-like hand that teaches and corrects in the sim cell.

The operator plans the **hand target** (the tcp pose) in Cartesian space; the compliant arm
follows it in lead-through (see :mod:`dmp_teach.sim.robot`). A hand path is a superposition of
minimum-jerk sub-movements through via points (Flash & Hogan),

.. math::

    p(t) = p_0 + \\sum_i (p_{i+1} - p_i)\\, s\\!\\left(\\frac{t - t_i}{T_i}\\right), \\qquad
    s(u) = 10u^3 - 15u^4 + 6u^5 \\ (u \\in [0, 1]),

where consecutive sub-movements overlap (``t_{i+1} < t_i + T_i``), giving a smooth path that
passes near, not through, the via points. Human imperfection: via points jittered by a few
millimetres, durations scaled by ±15 %, a physiological tremor (8–12 Hz, ~0.2 mm) and a slow
drift (~1 Hz, ~0.5 mm), and a reaction time of ~0.2 s (0.05–0.45 s) between reaching the
point of the separation mark and pressing it.

Scenario scripts (tip heights relative to the case top ``z_c`` = 70 mm; ``e`` the target hole):

* A, initial (deficient): start → 60 mm above a point 35–50 mm past (or, with probability
  1/2, short of) the hole → down onto the case top (the hand presses 6 mm into it; the peg
  rests on the case).
* A, correction: back along the executed motion until the tip is ~90 mm above the case, mark,
  then above the hole (±1.5 mm) and down to 30 mm deep.
* B, initial (deficient): taught in the old cell *without* the middle button: start (above the
  placed button at the right) → along the arc of the cases, lowered too early (tip 8–12 mm
  below the top of the middle button where it stands) → 15 mm above the left hole.
* B, correction: back along the executed motion to before the lowering (y ≤ -0.15 m), mark,
  then over the middle button 16–24 mm higher than before (8–12 mm clearance), above the
  left hole and down to 30 mm deep.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidParameters, RobotError
from dmp_teach.sim.kinematics import DOWN_QUAT
from dmp_teach.sim.robot import SimRobot

FloatArray = NDArray[np.float64]

#: tcp above the peg tip when the peg points down (m).
TIP_TO_TCP = 0.0595
CASE_TOP = 0.07
OBSTACLE_TOP = 0.1095


def min_jerk(u: FloatArray | float) -> FloatArray:
    """Minimum-jerk profile ``s(u) = 10u^3 - 15u^4 + 6u^5`` on ``clip(u, 0, 1)``."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return np.asarray(u**3 * (10.0 - 15.0 * u + 6.0 * u * u))


@dataclass
class HandPath:
    """A hand script: superposed minimum-jerk sub-movements of the peg tip, plus tremor.

    Attributes
    ----------
    t0 : float
        Robot-clock time of the start (s).
    points : array, shape (n + 1, 3)
        Via points of the peg tip (world, m); ``points[0]`` is the start.
    starts, durations : arrays, shape (n,)
        Start time (relative to ``t0``) and duration of each sub-movement (s).
    tremor : array, shape (k, 5)
        Rows ``(amplitude_m, frequency_hz, phase, direction_azimuth, direction_elevation)``.
    """

    t0: float
    points: FloatArray
    starts: FloatArray
    durations: FloatArray
    tremor: FloatArray = field(default_factory=lambda: np.zeros((0, 5)))

    @property
    def end(self) -> float:
        """Robot-clock time when the last sub-movement ends."""
        return self.t0 + float(np.max(self.starts + self.durations)) if self.starts.size else 0.0

    def tip(self, t: float) -> FloatArray:
        """Planned peg-tip position (3,) at robot time ``t`` (without tremor)."""
        u = (t - self.t0 - self.starts) / self.durations
        steps = np.diff(self.points, axis=0)
        return np.asarray(self.points[0] + min_jerk(u) @ steps)

    def sample(self, ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Hand (tcp) targets at robot times ``ts`` (N,): positions (N, 3), quaternions (N, 4)."""
        ts = np.asarray(ts, dtype=float).reshape(-1)
        u = (ts[:, None] - self.t0 - self.starts[None, :]) / self.durations[None, :]
        tip = self.points[0] + min_jerk(u) @ np.diff(self.points, axis=0)
        if self.tremor.size:
            a, f, ph, az, el = self.tremor.T
            amp = a * np.sin(2 * np.pi * f * (ts[:, None] - self.t0) + ph)
            dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)
            tip = tip + amp @ dirs
        pos = tip + np.array([0.0, 0.0, TIP_TO_TCP])
        return pos, np.repeat(DOWN_QUAT[None, :], ts.shape[0], axis=0)

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        pos, quat = self.sample(np.array([t]))
        return pos[0], quat[0]


def plan(
    rng: np.random.Generator,
    t0: float,
    points: FloatArray,
    durations: FloatArray,
    *,
    overlap: float = 0.3,
    jitter: float = 0.002,
    speed_spread: float = 0.15,
    tremor_mm: float = 0.2,
    delay: float = 0.0,
) -> HandPath:
    """A human-like :class:`HandPath` through ``points`` (n + 1, 3) with nominal ``durations``.

    The first point is kept exactly (it is where the hand is); the others are jittered by
    ``jitter`` m (std). Durations are scaled by ``U(1 - speed_spread, 1 + speed_spread)``;
    sub-movement ``i + 1`` starts when ``1 - overlap`` of sub-movement ``i`` has elapsed.
    """
    pts = np.array(points, dtype=float)
    pts[1:] += rng.normal(0.0, jitter, size=pts[1:].shape)
    dur = np.asarray(durations, dtype=float) * rng.uniform(
        1 - speed_spread, 1 + speed_spread, size=len(durations)
    )
    starts = np.empty_like(dur)
    t = delay
    for i, d in enumerate(dur):
        starts[i] = t
        t += d * (1.0 - overlap)
    k = 4
    tremor = np.column_stack(
        [
            np.concatenate(
                [rng.uniform(0.5, 1.0, 2) * tremor_mm * 1e-3, rng.uniform(1, 2, 2) * 2.5e-4]
            ),
            np.concatenate([rng.uniform(8, 12, 2), rng.uniform(0.5, 1.5, 2)]),
            rng.uniform(0, 2 * np.pi, k),
            rng.uniform(0, 2 * np.pi, k),
            rng.uniform(-0.6, 0.6, k),
        ]
    )
    return HandPath(t0, pts, starts, dur, tremor)


#: The phases of a correction run (:class:`OperatorRun`), in order. Without ``wait_for_mark``
#: the second one is skipped (the hand presses the mark itself after a reaction time).
PHASES: tuple[str, ...] = (
    "leading back",
    "waiting for the mark",
    "demonstrating the ending",
    "done",
)


class OperatorRun:
    """A correction running in a background thread (realtime mode); see ``correct_async``.

    Attributes
    ----------
    waiting_for_mark : threading.Event
        Set exactly while the hand has arrived at the end of the backward motion and waits
        for :meth:`VirtualOperator.press_mark` (``wait_for_mark=True``); cleared by the
        operator's thread the moment it goes on (after the press, or when the run ends).
    """

    def __init__(self, target: Callable[[OperatorRun], int]) -> None:
        self._result: int | None = None
        self._error: BaseException | None = None
        self._phase = PHASES[0]
        self._changed = threading.Condition()
        self.waiting_for_mark = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(target,), daemon=True)
        self._thread.start()

    def _run(self, target: Callable[[OperatorRun], int]) -> None:
        try:
            self._result = target(self)
        except BaseException as exc:  # handed to wait()
            self._error = exc
        finally:
            self.set_phase("done")

    @property
    def phase(self) -> str:
        """The phase now: one of :data:`PHASES` (thread-safe)."""
        with self._changed:
            return self._phase

    def set_phase(self, phase: str) -> None:
        """Enter ``phase`` (the operator's thread; sets/clears :attr:`waiting_for_mark`)."""
        if phase not in PHASES:
            raise ValueError(f"unknown operator phase {phase!r}; one of {PHASES}")
        with self._changed:
            self._phase = phase
            if phase == "waiting for the mark":
                self.waiting_for_mark.set()
            else:
                self.waiting_for_mark.clear()
            self._changed.notify_all()

    def wait_phase(self, phase: str, timeout: float | None = None) -> bool:
        """Block until the run has reached ``phase`` or a later one; ``False`` on timeout."""
        k = PHASES.index(phase)
        with self._changed:
            return self._changed.wait_for(lambda: PHASES.index(self._phase) >= k, timeout)

    def done(self) -> bool:
        """Whether the scripted correction has finished."""
        return not self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> int:
        """Join the run; the mark's sample index in the recording."""
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise RobotError("the operator's correction is still running")
        if self._error is not None:
            raise self._error
        assert self._result is not None
        return self._result


class VirtualOperator:
    """The scripted operator of one :class:`SimRobot`.

    Parameters
    ----------
    robot : SimRobot
        The cell; the operator reads its geometry (hole entries) and leads its hand.
    seed : int
        Everything random (via-point jitter, speeds, tremor, reaction time, start
        configurations, overshoot or undershoot) comes from ``numpy.random.default_rng(seed)``.
    """

    def __init__(self, robot: SimRobot, seed: int = 0) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise InvalidParameters(
                f"the operator's seed must be a whole number >= 0, got {seed!r}"
            )
        self.robot = robot
        self.rng = np.random.default_rng(seed)
        self._mark_event = threading.Event()
        #: details of the last script (for logs/tests): e.g. ``{"variant": "overshoot"}``
        self.last: dict[str, object] = {}

    # ------------------------------------------------------------------ public
    def start_configuration(self, spread: float = 0.0015) -> FloatArray:
        """Joints (7,) with the tip near the scenario's start (``spread`` m std, clipped 2σ)."""
        offset = np.clip(self.rng.normal(0.0, spread, 3), -2 * spread, 2 * spread)
        return self.robot.start_configuration(offset)

    def demonstrate(self, *, deficient: bool = True) -> None:
        """The initial demonstration (robot in lead-through).

        ``deficient=True`` (default): deliberately deficient, as in the paper's experiments.
        ``deficient=False``: the desired motion straight away (the corrective ending's path
        from the start), e.g. for an evaluation that should succeed.
        """
        self._require_lead()
        if not deficient:
            self.last = {"variant": "desired"}
            self._run(self._desired_ending(self._tip_now()), hold=0.5)
        elif self.robot.scenario.name == "A":
            self._demo_a()
        else:
            self._demo_b()

    def correct(self, executed: Trajectory) -> int:
        """Corrective demonstration after ``executed`` (the deficient evaluation).

        Leads the arm back approximately along ``executed``, presses the separation mark
        (reaction-time jitter) and demonstrates the desired ending. Returns the mark's sample
        index in the current recording.
        """
        return self._correct(executed, wait_for_mark=False)

    def correct_async(self, executed: Trajectory, *, wait_for_mark: bool = True) -> OperatorRun:
        """:meth:`correct` in a background thread (for realtime mode).

        With ``wait_for_mark`` the hand waits at the end of the backward motion until
        :meth:`press_mark` is called; the mark index is then the recording sample at that call.
        The run's :attr:`~OperatorRun.phase` / :attr:`~OperatorRun.waiting_for_mark` say
        exactly when it waits (see :data:`PHASES`).
        """
        self._mark_event.clear()
        return OperatorRun(
            lambda run: self._correct(executed, wait_for_mark=wait_for_mark, run=run)
        )

    def press_mark(self) -> None:
        """Tell a waiting :meth:`correct_async` run that the mark was pressed."""
        self._mark_event.set()

    # ------------------------------------------------------------------ scripts
    def _require_lead(self) -> None:
        if not self.robot.in_lead_through:
            raise RobotError(
                "the operator can only lead the arm in lead-through mode; "
                "call robot.start_lead_through() first"
            )

    def _tip_now(self) -> FloatArray:
        pos, _ = self.robot.hand_target()
        return pos - np.array([0.0, 0.0, TIP_TO_TCP])

    def _arc(self, y: float, z: float) -> FloatArray:
        """Point at height ``z`` and sideways position ``y`` on the arc of scenario B's cases."""
        radius = float(np.linalg.norm(self.robot.case_positions()["mid"][:2]))
        return np.array([np.sqrt(radius**2 - y**2), y, z])

    def _run(self, path: HandPath, hold: float) -> None:
        self.robot.set_hand(path)
        self.robot.advance_until(path.end + hold)

    def _demo_a(self) -> None:
        rng, e = self.rng, self.robot.hole_entry
        over = bool(rng.random() < 0.5)
        miss = rng.uniform(0.035, 0.050) * (-1.0 if over else 1.0)
        land = np.array([e[0] + rng.normal(0, 0.002), e[1] + miss, e[2]])
        p0 = self._tip_now()
        up, down = np.array([0.0, 0.0, 0.06]), np.array([0.0, 0.0, -0.006])
        pts = np.array([p0, land + up, land + down])
        path = plan(rng, self.robot.time, pts, np.array([2.2, 1.2]), delay=0.3)
        self.last = {"variant": "overshoot" if over else "undershoot", "miss_m": float(miss)}
        self._run(path, hold=0.5)

    def _demo_b(self) -> None:
        rng = self.rng
        cases = self.robot.case_positions()
        left, mid = cases["left"], cases["mid"]
        low = OBSTACLE_TOP - rng.uniform(0.008, 0.012)
        p0 = self._tip_now()
        arc = self._arc
        pts = np.array(
            [
                p0,
                arc(-0.17, p0[2] - 0.002),
                arc(mid[1] - 0.05, low),
                arc(mid[1] + 0.05, low - 0.003),
                arc(left[1] - 0.08, CASE_TOP + 0.018),
                [left[0], left[1], CASE_TOP + 0.015],
            ]
        )
        present = self.robot.obstacle_present
        self.robot.obstacle_present = False  # taught in the old cell
        try:
            path = plan(rng, self.robot.time, pts, np.array([0.8, 1.2, 0.9, 1.2, 0.8]), delay=0.3)
            self.last = {"variant": "lowered-too-early", "low_tip_z": float(low)}
            self._run(path, hold=0.4)
        finally:
            self.robot.obstacle_present = present

    def _correct(
        self, executed: Trajectory, *, wait_for_mark: bool, run: OperatorRun | None = None
    ) -> int:
        self._require_lead()
        rng, robot = self.rng, self.robot
        tips = robot.site_positions(executed.y, "peg_tip")
        if robot.scenario.name == "A":
            good = np.flatnonzero(tips[:, 2] > CASE_TOP + 0.09)
        else:
            good = np.flatnonzero(tips[:, 1] <= -0.15)
        k_good = int(good[-1]) if good.size else 0
        # backward: along the executed path, sub-sampled, from where the arm is now
        p0 = self._tip_now()
        idx = np.linspace(len(tips) - 1, k_good, 5).round().astype(int)
        back = np.vstack([p0, tips[idx[1:]]])
        seg = np.linalg.norm(np.diff(back, axis=0), axis=1)
        durations = np.maximum(0.35, seg / 0.12)
        path = plan(rng, robot.time, back, durations, overlap=0.35, jitter=0.003, delay=0.2)
        robot.set_hand(path)
        arrive = path.end
        if wait_for_mark:
            robot.advance_until(arrive)
            if run is not None:
                run.set_phase("waiting for the mark")
            self._wait_mark()
        else:
            reaction = float(np.clip(rng.normal(0.2, 0.08), 0.05, 0.45))
            robot.advance_until(arrive + reaction)
        mark = robot.recording_sample()
        self.last = {"mark_sample": mark, "k_good": k_good}
        if run is not None:
            run.set_phase("demonstrating the ending")
        # forward: the desired ending
        self._run(self._desired_ending(self._tip_now()), hold=0.5)
        return mark

    def _desired_ending(self, p1: FloatArray) -> HandPath:
        """From tip position ``p1`` (3,): the desired motion into the target hole."""
        rng, robot = self.rng, self.robot
        if robot.scenario.name == "A":
            e = robot.hole_entry
            aim = e[:2] + rng.normal(0, 0.0015, 2)
            pts = np.array(
                [
                    p1,
                    [aim[0], aim[1], CASE_TOP + 0.05],
                    [aim[0], aim[1], CASE_TOP - 0.030],
                ]
            )
            dur = np.array([max(0.8, np.linalg.norm(pts[1] - p1) / 0.12), 1.4])
        else:
            cases = robot.case_positions()
            left, mid = cases["left"], cases["mid"]
            high = OBSTACLE_TOP + rng.uniform(0.008, 0.012)
            aim = left[:2] + rng.normal(0, 0.0015, 2)
            pts = np.array(
                [
                    p1,
                    self._arc(mid[1] - 0.10, high + 0.004),
                    self._arc(mid[1] + 0.05, high),
                    [aim[0], aim[1], CASE_TOP + 0.045],
                    [aim[0], aim[1], CASE_TOP - 0.030],
                ]
            )
            dur = np.array([0.9, 1.2, 1.6, 1.4])
            self.last["high_tip_z"] = float(high)
        return plan(rng, robot.time, pts, dur, overlap=0.25, jitter=0.0015)

    def _wait_mark(self) -> None:
        while not self._mark_event.wait(0.05):
            if not self.robot.in_lead_through:
                raise RobotError("lead-through ended before the separation mark was pressed")
        self._mark_event.clear()
