"""The virtual operator: a seeded, human-like hand that teaches and corrects in the sim cell.

The operator plans the **hand target** (the tcp pose) in Cartesian space as minimum-jerk hand
paths (:mod:`dmp_teach.sim.hand`); the compliant arm follows it in lead-through (see
:mod:`dmp_teach.sim.robot`). How imperfect the hand is — how far off the executed path it leads
back, how uneven its speed, when it presses the mark, how well it knows where the hole is — is
the operator's noise level (:mod:`dmp_teach.sim.human`: ``ideal``, ``realistic`` (default),
``clumsy``). Into the hole it goes by feel (:class:`~dmp_teach.sim.human.FeelInsertion`,
through :meth:`VirtualOperator.insert_by_feel`).

What the operator does in a cell is the scenario's (:class:`~dmp_teach.sim.scenarios.Scenario`):
its deficient demonstration, where the executed motion was still good (the correction leads
back there and marks) and the desired ending. This module only runs them: the correction is
always "back along the executed motion to the last good sample, mark, the desired ending".
The scripts use the helpers here: :attr:`VirtualOperator.rng`, :attr:`~VirtualOperator.robot`,
:meth:`~VirtualOperator.tip_now`, :meth:`~VirtualOperator.plan`, :meth:`~VirtualOperator.lead`,
:meth:`~VirtualOperator.insert_by_feel`, :attr:`~VirtualOperator.noise` and
:attr:`~VirtualOperator.last`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidParameters, RobotError
from dmp_teach.robot import OPERATOR_PHASES, BackOffKeys
from dmp_teach.sim import human
from dmp_teach.sim.hand import TIP_TO_TCP, HandPath, plan
from dmp_teach.sim.scenarios import CASE_TOP, OBSTACLE_TOP

if TYPE_CHECKING:  # the robot module imports this one (SimRobot.virtual_operator)
    from dmp_teach.sim.robot import HandScript, SimRobot

FloatArray = NDArray[np.float64]
#: A hand script of any kind (a HandPath, a FeelInsertion, a callable).
_Script = TypeVar("_Script", bound="HandScript")

__all__ = [
    "CASE_TOP",
    "OBSTACLE_TOP",
    "PHASES",
    "TIP_TO_TCP",
    "HandPath",
    "OperatorRun",
    "VirtualOperator",
    "plan",
]

#: how often the operator looks at the tool while leading back (s): a person's fixations last
#: about 0.2-0.3 s; 0.1 s is a generous upper bound on how often the sighting is updated
LOOK_S = 0.1
#: the time the hand takes to come to rest at the turn (s; assumed, one sub-movement)
STOP_S = 0.25


def _lengths(points: FloatArray) -> FloatArray:
    """Segment lengths (n,) of the polyline ``points`` (n + 1, 3)."""
    return np.asarray(np.linalg.norm(np.diff(points, axis=0), axis=1))


#: The phases of a correction run (:class:`OperatorRun`), in order. Without ``wait_for_mark``
#: the second one is skipped (the hand presses the mark itself after a reaction time).
PHASES: tuple[str, ...] = OPERATOR_PHASES[1:]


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
    """The scripted operator of one :class:`SimRobot` (implements
    :class:`dmp_teach.robot.VirtualOperator`).

    Parameters
    ----------
    robot : SimRobot
        The cell; the operator reads its geometry (hole entries) and leads its hand.
    seed : int
        Everything random (via-point jitter, speeds, tremor, reaction time, start
        configurations, overshoot or undershoot) comes from ``numpy.random.default_rng(seed)``.
    noise : str
        The noise level (:data:`dmp_teach.sim.human.NOISE_LEVELS`; default ``"realistic"``).

    Attributes
    ----------
    rng : numpy.random.Generator
        The operator's random numbers (scripts draw from it).
    noise : dmp_teach.sim.human.OperatorNoise
        How imperfect the hand is.
    last : dict
        Details of the last script, for logs and tests (e.g. ``{"variant": "overshoot"}``).
    """

    def __init__(self, robot: SimRobot, seed: int = 0, noise: str = human.DEFAULT_NOISE) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise InvalidParameters(
                f"the operator's seed must be a whole number >= 0, got {seed!r}", param="seed"
            )
        self.noise = human.noise_level(noise)
        self.robot = robot
        self.rng = np.random.default_rng(seed)
        self._mark_event = threading.Event()
        self.last: dict[str, object] = {}

    # ------------------------------------------------------------------ public
    #: std of the start's tool position per axis (m; :meth:`start_configuration`)
    start_spread = 0.0015

    def start_configuration(self, spread: float | None = None) -> FloatArray:
        """Joints (7,) with the tip near the scenario's start (``spread`` m std, clipped 2σ;
        default :attr:`start_spread`)."""
        spread = self.start_spread if spread is None else spread
        offset = np.clip(self.rng.normal(0.0, spread, 3), -2 * spread, 2 * spread)
        return self.robot.start_configuration(offset)

    def demonstrate(self, *, deficient: bool = True) -> None:
        """The initial demonstration (robot in lead-through).

        ``deficient=True`` (default): the scenario's deliberately deficient demonstration, as
        in the paper's experiments. ``deficient=False``: the desired motion straight away (the
        scenario's desired motion from the start), e.g. for an evaluation that should succeed.
        """
        self._require_lead()
        if not deficient:
            self.last = {"variant": "desired"}
            self.lead(self.robot.scenario.desired_motion(self, self.tip_now()), hold=0.5)
        else:
            self.robot.scenario.deficient_demonstration(self)

    def correct(
        self,
        executed: Trajectory,
        *,
        wait_for_mark: bool = False,
        on_phase: Callable[[str], None] | None = None,
        back_off: BackOffKeys | None = None,
        hands_off: bool = False,
    ) -> int:
        """Corrective demonstration after ``executed`` (the deficient evaluation).

        What the operator knows is what a person would: the executed motion as it was seen
        (the peg tip's path, each remembered point off by the visual error), the task's
        visible landmarks (the scenario's ``still_good``: e.g. "past the slot, not yet
        lowered") and the tool while leading. It leads the arm back approximately along the
        remembered path (lateral error, uneven speed, pauses), looking at the tool every
        :data:`LOOK_S`; when the tool *as seen* (true position plus a visual error per look)
        is where the motion was still good, it stops the hand one reaction time later (an
        ex-Gaussian draw, :meth:`~dmp_teach.sim.human.OperatorNoise.reaction_time`), pauses,
        and demonstrates the desired ending from there. The mark is pressed another,
        independent, reaction time after the sighting: during the stop, during the pause, or
        after the hand has moved on. With ``wait_for_mark`` the hand waits after the stop
        until :meth:`press_mark` is called (a person at the keyboard; the mark is the
        recording sample then). ``on_phase`` is called (in this thread) with each phase of
        :data:`PHASES` as it begins. Returns the mark's sample index in the current recording.

        With ``back_off`` (issue 27) the robot goes back instead of the hand
        (:meth:`_correct_by_robot`); with ``hands_off`` a person backs it off
        (:meth:`_correct_after_back_off`).
        """
        phase = on_phase or (lambda _phase: None)
        self._require_lead()
        if back_off is not None:
            return self._correct_by_robot(back_off, phase)
        if hands_off:
            if not wait_for_mark:
                raise ValueError("hands_off waits for the person's mark: give wait_for_mark")
            return self._correct_after_back_off(phase)
        if wait_for_mark:
            self._mark_event.clear()  # a press before the hand waits does not release it
        rng, robot, noise = self.rng, self.robot, self.noise
        seen = robot.site_positions(executed.y, "peg_tip")  # the motion the operator watched
        k_seen = self._remembered_points(len(seen))
        back = seen[k_seen] + human.clipped_normal(rng, noise.visual_m, (len(k_seen), 3))
        back = np.vstack([self.tip_now(), back])
        back = np.vstack([back, 2 * back[-1] - back[-2]])
        back = human.lateral_jitter(rng, back, noise.lateral_m)[:-1]
        durations = np.maximum(0.35, _lengths(back) / 0.12)
        points, durations = human.with_pauses(rng, back, durations, overlap=0.35)
        phase("leading back")
        path = self.install(
            self.plan(
                points,
                durations,
                overlap=0.35,
                jitter=0.0,
                speed_spread=noise.speed_spread,
                tremor_mm=noise.tremor_mm,
                delay=0.2,
            )
        )
        t_seen = self._look_until_good(path.end)
        t_stop = t_seen + noise.reaction_time(rng)
        t_press = t_seen + noise.reaction_time(rng)
        robot.advance_until(min(t_stop, path.end))
        self._stop_hand()
        pause = float(rng.uniform(*noise.pause_s))
        mark = -1
        if wait_for_mark:  # a person at the keyboard presses it: the hand waits there
            robot.advance_until(robot.time + STOP_S)
            phase("waiting for the mark")
            self._wait_mark()
            mark = robot.recording_sample()
            t_go = robot.time
        else:
            t_go = robot.time + STOP_S + pause
            if t_press <= t_go:
                robot.advance_until(max(t_press, robot.time))
                mark = robot.recording_sample()
            robot.advance_until(t_go)
        ending = self.install(robot.scenario.desired_ending(self, self.tip_now()))
        if mark < 0:  # the press comes while the hand already moves on
            robot.advance_until(t_press)
            mark = robot.recording_sample()
        self.last = {
            "mark_sample": mark,
            "seen_good_s": t_seen - path.t0,
            "mark_after_stop_s": t_press - t_stop,
        }
        phase("demonstrating the ending")
        self.lead(ending, hold=0.5)
        feel = getattr(ending, "feel", ending)
        if isinstance(feel, human.FeelInsertion):
            self.last.update(search_s=feel.search_s, insertion=feel.phase)
        return mark

    def _correct_by_robot(self, keys: BackOffKeys, phase: Callable[[str], None]) -> int:
        """The correction with the robot-led back-off: the operator presses the back-off key
        one reaction time after the correction starts (its hand off the arm), watches the
        tool every :data:`LOOK_S` with its visual error, exactly as when it leads back by
        hand, and lets go one reaction time after it *sees* the tool where the motion was
        still good (the scenario's visible landmark, never the scenario's index); the
        back-off decelerates and its rest is the mark. After the pause a person takes to grip
        the arm, the desired ending by hand from where the arm stopped."""
        rng, robot, noise = self.rng, self.robot, self.noise
        still_good = robot.scenario.still_good
        phase("leading back")
        robot.advance_until(robot.time + noise.reaction_time(rng))
        keys.press()
        t0 = robot.time
        t_seen = t0
        while keys.moving():
            t_seen = robot.time + LOOK_S
            robot.advance_until(t_seen)
            if bool(still_good(self, self.tip_now_seen()[None, :])[0]):
                robot.advance_until(robot.time + noise.reaction_time(rng))
                break
        mark = keys.release()
        self.last = {"mark_sample": mark, "seen_good_s": t_seen - t0, "back_off": "robot"}
        return self._grip_and_lead_the_ending(phase, mark)

    def _correct_after_back_off(self, phase: Callable[[str], None]) -> int:
        """The correction when a person lets the robot back off (the TUI's held key): the hand
        stays off the arm while it waits for the mark (:meth:`press_mark`: the back-off's
        release placed it, or the person marked without one); after the pause a person takes
        to grip the arm, the desired ending by hand from where the arm is. Returns the
        recording sample when the mark came (the session holds the mark itself; the arm is at
        rest since the release). The operator reads nothing of the back-off: it waits, as a
        person with the hands off the arm would."""
        self._mark_event.clear()  # a press before the hand waits does not release it
        phase("waiting for the mark")
        self._wait_mark()
        mark = self.robot.recording_sample()
        self.last = {"mark_sample": mark, "back_off": "person"}
        return self._grip_and_lead_the_ending(phase, mark)

    def _grip_and_lead_the_ending(self, phase: Callable[[str], None], mark: int) -> int:
        """The pause to grip the arm, then the desired ending by hand from where it is;
        returns ``mark``."""
        robot = self.robot
        robot.advance_until(robot.time + float(self.rng.uniform(*self.noise.pause_s)))
        ending = self.install(robot.scenario.desired_ending(self, self.tip_now()))
        phase("demonstrating the ending")
        self.lead(ending, hold=0.5)
        feel = getattr(ending, "feel", ending)
        if isinstance(feel, human.FeelInsertion):
            self.last.update(search_s=feel.search_s, insertion=feel.phase)
        return mark

    def _remembered_points(self, n: int) -> NDArray[np.int_]:
        """Indices of the executed path's points the hand leads back through: from the end
        back to the start, one every ~40 mm of the path is plenty for a remembered way."""
        return np.unique(np.linspace(n - 1, 0, 12).round().astype(int))[::-1]

    def _look_until_good(self, t_end: float) -> float:
        """Lead on, looking at the tool every :data:`LOOK_S`, until it is seen where the motion
        was still good (the scenario's landmark on the tool *as seen*); the time of that look
        (``t_end`` if never)."""
        robot, still_good = self.robot, self.robot.scenario.still_good
        t = robot.time
        while t < t_end:
            t = min(t + LOOK_S, t_end)
            robot.advance_until(t)
            seen = self.tip_now_seen()
            if bool(still_good(self, seen[None, :])[0]):
                return t
        return t_end

    def tip_now_seen(self) -> FloatArray:
        """Where the operator sees the peg tip now: the true tip plus a visual error."""
        return np.asarray(self.robot.site_position("peg_tip")) + self.seen_error(3)

    def _stop_hand(self) -> None:
        """Bring the hand to rest from where it is going, over :data:`STOP_S`: a min-jerk
        move on by half the distance its current speed would cover in that time."""
        robot = self.robot
        t = robot.time
        script = robot.hand_script
        if isinstance(script, HandPath):
            tip = script.tip(t)
            velocity = (script.tip(t + 0.01) - tip) / 0.01
        else:
            tip, velocity = self.tip_now(), np.zeros(3)
        end = tip + 0.5 * velocity * STOP_S
        noise = self.noise
        stop = self.plan(
            np.array([tip, end]),
            np.array([STOP_S]),
            jitter=0.0,
            speed_spread=0.0,
            tremor_mm=noise.tremor_mm,
        )
        self.install(stop)

    def correct_async(self, executed: Trajectory, *, wait_for_mark: bool = True) -> OperatorRun:
        """:meth:`correct` in a background thread (for realtime mode).

        With ``wait_for_mark`` the hand waits at the end of the backward motion until
        :meth:`press_mark` is called; the mark index is then the recording sample at that call.
        The run's :attr:`~OperatorRun.phase` / :attr:`~OperatorRun.waiting_for_mark` say
        exactly when it waits (see :data:`PHASES`).
        """
        self._mark_event.clear()
        return OperatorRun(
            lambda run: self.correct(executed, wait_for_mark=wait_for_mark, on_phase=run.set_phase)
        )

    def press_mark(self) -> None:
        """Tell a hand waiting for the mark (``wait_for_mark``) that it was pressed."""
        self._mark_event.set()

    # ------------------------------------------------------------------ script helpers
    def tip_now(self) -> FloatArray:
        """Where the hand holds the peg tip now (3,), world frame (m)."""
        pos, _ = self.robot.hand_target()
        return pos - np.array([0.0, 0.0, TIP_TO_TCP])

    def plan(self, points: FloatArray, durations: FloatArray, **options: float) -> HandPath:
        """A human-like hand path from now through ``points`` (n + 1, 3) (see
        :func:`~dmp_teach.sim.hand.plan`; ``options``: overlap, jitter, speed_spread,
        tremor_mm, delay)."""
        return plan(self.rng, self.robot.time, points, durations, **options)

    def install(self, script: _Script) -> _Script:
        """Let ``script`` drive the hand from now (:meth:`SimRobot.set_hand
        <dmp_teach.sim.robot.SimRobot.set_hand>`: the time the physics ran on while it was
        planned is not skipped); returns it as installed."""
        return self.robot.set_hand(script)

    def lead(self, path: HandScript, hold: float) -> None:
        """Lead the arm along ``path``, then hold still for ``hold`` seconds.

        A script that finishes by feel (it has ``done_at``, e.g. :meth:`insert_by_feel`) is led
        until it says it is done (it holds on its own).
        """
        path = self.install(path)
        if hasattr(path, "done_at"):
            human.run_until_done(self.robot, path)
        else:
            self.robot.advance_until(float(getattr(path, "end", self.robot.time)) + hold)

    def seen_error(self, n: int = 3) -> FloatArray:
        """The error (n,) of where the operator sees a thing in the cell: ``noise.visual_m``
        std per axis, clipped at two."""
        return np.asarray(human.clipped_normal(self.rng, self.noise.visual_m, n), dtype=float)

    def believed_hole(self) -> FloatArray:
        """Where the operator sees the target hole's centre (x, y): the hole is in plain view,
        so its true centre plus the visual error (``noise.visual_m`` std per axis, clipped at
        two)."""
        e = self.robot.hole_entry
        return np.asarray(e[:2] + self.seen_error(2))

    def insert_by_feel(
        self,
        start: FloatArray,
        aim: FloatArray,
        *,
        depth: float = 0.030,
        before: HandPath | None = None,
    ) -> HandScript:
        """The hand's insertion into the target hole by feel, from peg-tip position ``start``.

        It lowers the peg at ``aim`` (where the operator believes the hole is,
        :meth:`believed_hole`), searches until it drops in and pushes it ``depth`` deep
        (:class:`~dmp_teach.sim.human.FeelInsertion`). With ``before`` (a path ending at
        ``start``) that path comes first.
        """
        e = self.robot.hole_entry
        t0 = self.robot.time if before is None else before.end
        feel = human.FeelInsertion(
            self.robot,
            t0,
            start,
            aim,
            seen_top=float(e[2] + self.seen_error(1)[0]),
            depth=depth,
            rng=self.rng,
            tremor_mm=self.noise.tremor_mm,
            feel_mm=self.noise.feel_mm,
        )
        return feel if before is None else human.PathThenFeel(before, feel)

    # ------------------------------------------------------------------ internals
    def _require_lead(self) -> None:
        if not self.robot.in_lead_through:
            raise RobotError(
                "the operator can only lead the arm in lead-through mode; "
                "call robot.start_lead_through() first"
            )

    def _wait_mark(self) -> None:
        while not self._mark_event.wait(0.05):
            if not self.robot.in_lead_through:
                raise RobotError("lead-through ended before the separation mark was pressed")
        self._mark_event.clear()
