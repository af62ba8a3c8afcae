"""The paper's trial, written once: the loop and its steps on the engine.

One *trial* is the paper's step list (Karlsson et al. 2017, Sec. V):

1. the virtual operator teaches the deliberately deficient demonstration → a DMP;
2. the DMP is evaluated (it must fail the task: the deficient trajectory ``y_d``);
3. the operator leads the arm back approximately along ``y_d``, presses the mark and
   demonstrates the desired ending (the corrective recording ``y_c``);
4. the DMP is modified and the new one evaluated.

:func:`paper_trial` is that loop and nothing else; *how* each step is done is a
:class:`Steps` object. Two exist: :class:`EngineSteps` here (the engine and the robot
directly, every method of the study on the same trial: ``dmp-teach experiment``,
``engine_trial``) and :class:`dmp_teach.study.scripted.SessionSteps` (through the teaching
session and its library, as the TUI does: ``dmp-teach demo``).

On the engine every execution starts from a configuration drawn near the scenario's start
(the operator's ``start_configuration``) and rolls the DMP out with ``start=`` that
configuration: the DMP keeps its own ``y0`` and the offset is removed by its transformation
system ("Starting away from y0" in :mod:`dmp_teach.dmp.model`). The draws are, in order: the
demonstration's start, the deficient evaluation's start, the corrective recording, the start
every method's DMP is evaluated from, then ``reteach``'s demonstration; so a seed gives the
same results for a method whatever else is selected.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import Primitive, Trajectory
from dmp_teach.dmp.cartesian_pose import shifted_pose
from dmp_teach.errors import DmpTeachError, InvalidParameters
from dmp_teach.robot import TaskResult
from dmp_teach.study import methods as mt
from dmp_teach.study.arm_limits import fr3_verdict
from dmp_teach.study.metrics import (
    demonstration_inserted,
    execute_into,
    junction_peaks,
    path_length,
    retained_changes_mm,
    retained_offpath_mm,
    tip_path,
)
from dmp_teach.study.outcomes import MethodOutcome, Trial
from dmp_teach.workflow.poses import is_pose_formulation, pose_kinematics, recording_for

FloatArray = NDArray[np.float64]


#: the operator's key presses of a correction (reject, the mark, finish) and of a new
#: demonstration (start, finish): the session's triggers the TUI binds to keys
CORRECTION_KEYS = 3
#: the figures' paths keep every this many samples (250 Hz: 50 Hz, 2.4 mm at 0.12 m/s)
PATH_EVERY = 5
RETEACH_KEYS = 2
#: ``--back-off``: who leads the arm back in a correction (issue 27)
BACK_OFF = ("hand", "robot")


class RobotKeys:
    """The back-off key pressed on the robot itself (:class:`~dmp_teach.robot.BackOffKeys`
    for the engine): back along ``executed``; remembers the back-off's recording samples."""

    def __init__(self, robot: Any, executed: Trajectory) -> None:
        self.robot, self.executed = robot, executed
        self.span: tuple[int, int] | None = None

    def press(self) -> None:
        self.robot.start_back_off(self.executed)

    def moving(self) -> bool:
        status = self.robot.back_off_status()
        return bool(status is not None and status.moving)

    def release(self) -> int:
        self.robot.stop_back_off()
        status = self.robot.wait_back_off()
        self.span = (int(status.start_sample), int(status.stop_sample))
        return int(status.stop_sample)


class Steps(Protocol):
    """One front end's way of doing the paper's steps (:func:`paper_trial` calls them in
    order: ``teach``, ``evaluate``, ``correct``, ``modify``, ``evaluate``)."""

    def teach(self) -> None:
        """The deliberately deficient demonstration, and the DMP made from it."""

    def evaluate(self) -> TaskResult | None:
        """Execute the current DMP (after ``modify``: the modified one(s)); the task check
        (``None`` when there is nothing to judge)."""

    def correct(self) -> int:
        """The corrective demonstration; the mark's sample index in it."""

    def modify(self) -> None:
        """The modified DMP(s) from the corrective demonstration."""


def paper_trial(
    steps: Steps, say: Callable[[str], None] | None = None
) -> tuple[TaskResult | None, int, TaskResult | None]:
    """The paper's trial (module docstring) on ``steps``; ``say(title)`` before each step.

    Returns the first evaluation's task check, the mark and the last evaluation's task check.
    """
    tell = say or (lambda _title: None)
    tell("initial (deliberately deficient) demonstration")
    steps.teach()
    tell("evaluation of the initial DMP (should fail)")
    first = steps.evaluate()
    tell("corrective demonstration")
    mark = steps.correct()
    steps.modify()
    tell("evaluation of the modified DMP")
    last = steps.evaluate()
    return first, mark, last


def demonstrate(robot: Any, op: Any, *, deficient: bool) -> Trajectory:
    """The operator's demonstration from a start it draws (the robot in lead-through)."""
    robot.reset(op.start_configuration())
    robot.start_lead_through()
    try:
        op.demonstrate(deficient=deficient)
    finally:
        demo = robot.stop_lead_through()
    return demo


def hand_effort(
    robot: Any, corrective: Trajectory, robot_span: tuple[int, int] | None
) -> tuple[float, float]:
    """The operator's effort in a corrective recording (N, n): seconds and metres (peg tip)
    led by hand; with ``robot_span`` (the robot's back-off, recording samples ``a..b``) that
    part is the robot's and does not count."""
    t, tips = corrective.t, tip_path(robot, corrective.y)
    if robot_span is None:
        return float(t[-1] - t[0]), path_length(tips)
    a, b = robot_span
    seconds = float(t[-1] - t[0]) - float(t[b] - t[a])
    return seconds, path_length(tips[: a + 1]) + path_length(tips[b:])


def ending_seconds(corrective: Trajectory, mark: int) -> float:
    """The hand time of a corrective recording (N, n) after the operator's mark (its sample
    ``mark``): the new ending's demonstration, the part a correction has whether the hand or
    the robot led back (with the robot's back-off the mark is its release). The rest of
    :func:`hand_effort` is the way back to the mark."""
    return float(corrective.t[-1] - corrective.t[mark])


class EngineSteps:
    """The paper's steps on the engine and a robot with a virtual operator, for every method
    in ``methods`` on the same trial (:mod:`dmp_teach.study.methods`).

    Parameters
    ----------
    robot : object
        A robot with a task check and a virtual operator (the simulation).
    op : object
        Its virtual operator.
    trial : Trial
        Filled in as the steps run (initial result, mark, cut, every method's outcome).
    methods : sequence of str
        The methods to run; ``reteach`` runs last.
    fit : dict
        Options of every DMP fit in the trial.
    keep_paths : bool
        Keep the peg-tip paths for the figures (``trial.paths``; every 5th sample).
    hole_offset : array, shape (3,), optional
        Move the target hole by this much (m) after the correction, before the methods are
        evaluated (``robot.shift_target``: a calibration error after teaching); ``reteach``'s
        new demonstration is taught in the moved cell.
    back_off : str
        ``"hand"`` (the paper's: the operator leads the arm back) or ``"robot"`` (the robot
        backs off along the executed motion while the operator holds the key; issue 27). The
        operator's effort counts only what the hand led: the corrective recording without the
        robot's back-off.
    mark_delay_s : float
        The mark the methods are given is this much later (s; negative: earlier) in the
        corrective recording than the operator pressed it, clamped to the recording; the
        motion is the same (``trial.operator_mark_sample`` keeps the pressed one).

    Attributes
    ----------
    demonstration, dmp, deficient, corrective, mark
        The shared part, once its step has run.
    built : dict
        Each method's :class:`~dmp_teach.study.methods.MethodDMP` (after ``modify``).
    executed, tasks : dict
        Each method's executed motion and task check (after the last ``evaluate``).
    """

    def __init__(
        self,
        robot: Any,
        op: Any,
        trial: Trial,
        methods: Sequence[str],
        fit: dict[str, Any] | None = None,
        *,
        keep_paths: bool = False,
        hole_offset: FloatArray | None = None,
        mark_delay_s: float = 0.0,
        back_off: str = "hand",
    ) -> None:
        if back_off not in BACK_OFF:
            raise ValueError(f"back_off is one of {BACK_OFF}, not {back_off!r}")
        self.back_off = back_off
        self.robot, self.op, self.trial = robot, op, trial
        self.methods = tuple(methods)
        self.fit = dict(fit or {})
        self.keep_paths = keep_paths
        self.hole_offset = hole_offset
        self.mark_delay_s = float(mark_delay_s)
        self.demonstration: Trajectory | None = None
        self.dmp: Primitive | None = None
        self.deficient: Trajectory | None = None
        self.corrective: Trajectory | None = None
        self.mark = -1
        self.q_eval: FloatArray | None = None
        self.built: dict[str, mt.MethodDMP] = {}
        self.executed: dict[str, Trajectory] = {}
        self.tasks: dict[str, TaskResult] = {}
        self._effort = (float("nan"), float("nan"))
        self._reteach_outcome = MethodOutcome("reteach", key_presses=RETEACH_KEYS)
        self._reteach_dmp: Primitive | None = None
        self._deficient_tips: FloatArray | None = None
        formulation = self.fit.get("formulation")
        self.kinematics = pose_kinematics(robot) if is_pose_formulation(formulation) else None

    # -- the steps -----------------------------------------------------------------------
    def teach(self) -> None:
        """The deficient demonstration, fitted."""
        demo = demonstrate(self.robot, self.op, deficient=True)
        self.demonstration = demo
        self.dmp = mt.fit_dmp(self._coordinates(demo), self.fit)

    def evaluate(self) -> TaskResult | None:
        """First call: the deficient DMP from a drawn start. After :meth:`modify`: every
        method's DMP from one drawn start, then ``reteach``."""
        if self.corrective is None:
            return self._evaluate_deficient()
        return self._evaluate_methods()

    def correct(self) -> int:
        """Lead-through: the operator corrects the deficient execution."""
        robot, trial = self.robot, self.trial
        assert self.deficient is not None
        keys = RobotKeys(robot, self.deficient) if self.back_off == "robot" else None
        robot.start_lead_through()
        try:
            mark = int(self.op.correct(self.deficient, back_off=keys))
        finally:
            corrective = robot.stop_lead_through()
        trial.operator_mark_sample = mark
        if self.mark_delay_s:
            h = float(np.median(np.diff(corrective.t)))
            mark = min(max(0, mark + round(self.mark_delay_s / h)), corrective.n_samples - 1)
        self.corrective, self.mark = corrective, mark
        trial.mark_sample = mark
        trial.correction_ok, trial.correction_summary = demonstration_inserted(robot, corrective)
        self._effort = hand_effort(robot, corrective, None if keys is None else keys.span)
        if self.keep_paths:
            self._deficient_tips = tip_path(robot, self.deficient.y)
            trial.paths["deficient"] = self._deficient_tips[::PATH_EVERY]
            trial.paths["corrective"] = tip_path(robot, corrective.y)[::PATH_EVERY]
            trial.target = np.asarray(robot.hole_entry, dtype=float)
        return mark

    def modify(self) -> None:
        """Draw the evaluation start; every method's new DMP (``reteach``'s comes later)."""
        self.q_eval = self.op.start_configuration()
        if "reteach" in self.methods:
            self._reteach_teach()
        if self.hole_offset is not None:
            self.robot.shift_target(self.hole_offset)
            self.trial.hole_offset_m = np.asarray(self.hole_offset, dtype=float)
        assert self.dmp is not None and self.deficient is not None
        assert self.corrective is not None and self.trial.operator_mark_sample is not None
        effort_s, effort_m = self._effort
        effort_ending_s = ending_seconds(self.corrective, self.trial.operator_mark_sample)
        for method in self.methods:
            if method == "reteach":
                continue
            outcome = MethodOutcome(
                method,
                effort_s=effort_s,
                effort_m=effort_m,
                effort_ending_s=effort_ending_s,
                key_presses=CORRECTION_KEYS,
                demonstration_ok=self.trial.correction_ok,
            )
            self.trial.outcomes[method] = outcome
            try:
                built, outcome.modify_ms = self._build(method)
            except DmpTeachError as exc:
                outcome.error = f"{type(exc).__name__}: {exc}"
                continue
            self.built[method] = built

    # -- internals -----------------------------------------------------------------------
    def _coordinates(self, recording: Trajectory) -> Trajectory:
        """What the trial's formulation fits of a joint recording: its tool poses for a
        Cartesian DMP (:func:`dmp_teach.workflow.poses.recording_for`), else itself."""
        return recording_for(self.fit.get("formulation"), recording, self.kinematics)

    def _reference(
        self, dmp: Primitive, q_start: FloatArray, goal: FloatArray | None = None
    ) -> Trajectory:
        """The joint reference of ``dmp`` from the joints ``q_start`` (with ``goal``): the
        rollout from there; a pose DMP's from the tool pose at ``q_start``, through the arm's
        inverse kinematics from ``q_start`` (an unreachable pose: ``UnreachablePose``)."""
        if self.kinematics is None:
            return dmp.rollout(start=q_start, goal=goal)
        poses = dmp.rollout(start=self.kinematics.pose_of(q_start), goal=goal)
        return self.kinematics.joint_reference(poses, q_start)

    def _build(self, method: str) -> tuple[mt.MethodDMP, float]:
        """``method``'s new DMP (on the tool poses of the recordings for a Cartesian DMP) and
        the milliseconds it took; ``paper-shifted``: the paper's, its goal moved by the
        declared part offset (``hole_offset``, none: unmoved), a Cartesian DMP only."""
        assert self.dmp is not None and self.deficient is not None
        assert self.corrective is not None
        deficient, corrective = (
            self._coordinates(self.deficient),
            self._coordinates(self.corrective),
        )
        if method != "paper-shifted":
            return mt.build(method, self.dmp, deficient, corrective, self.mark, self.fit)
        if self.kinematics is None:
            raise InvalidParameters(
                "paper-shifted moves a Cartesian DMP's goal with the part: run the study with "
                "--formulation cartesian",
                param="method",
            )
        built, ms = mt.build("paper", self.dmp, deficient, corrective, self.mark, self.fit)
        offset_mm = np.zeros(3) if self.hole_offset is None else 1e3 * self.hole_offset
        goal = shifted_pose(built.dmp.goal if built.goal is None else built.goal, offset_mm)
        return built._replace(goal=goal), ms

    def _evaluate_deficient(self) -> TaskResult:
        robot, trial = self.robot, self.trial
        assert self.dmp is not None
        q0 = self.op.start_configuration()
        robot.reset(q0)
        self.deficient = robot.execute(self._reference(self.dmp, q0))
        first = robot.task_result()
        trial.initial_success = bool(first.success)
        trial.initial_summary = first.summary
        return first

    def _evaluate_methods(self) -> TaskResult | None:
        robot, trial, q_eval = self.robot, self.trial, self.q_eval
        assert self.deficient is not None and q_eval is not None
        cut = None
        own: dict[str, Trajectory] = {}
        for method, built in self.built.items():
            outcome = trial.outcomes[method]
            try:
                reference = self._reference(built.dmp, q_eval, built.goal)
                if built.cut is not None:
                    cut = built.cut if method == "paper" or cut is None else cut
                executed, self.tasks[method] = execute_into(robot, q_eval, reference, outcome)
                self.executed[method] = executed
                if built.t_junction is not None:
                    outcome.junction_acc, outcome.junction_jerk = junction_peaks(
                        reference, built.t_junction
                    )
                if self.keep_paths:
                    trial.paths[f"resulting:{method}"] = robot.last_log["tip"][::PATH_EVERY].copy()
                own[method] = self._reference(built.dmp, self.deficient.y[0], built.goal)
                if self.kinematics is None:  # the FR3's joint limits: for a joint DMP
                    verdict = fr3_verdict(built.dmp, q_eval, built.goal)
                    outcome.fr3_ok, outcome.fr3_violation = verdict
            except DmpTeachError as exc:
                outcome.error = f"{type(exc).__name__}: {exc}"
        trial.cut_index = cut
        if cut is not None:
            for method, reference in own.items():
                self._retained(trial.outcomes[method], reference, cut)
        if "reteach" in self.methods:
            trial.outcomes["reteach"] = self._reteach(q_eval, cut)
        return self.tasks.get(self.methods[0])

    def _retained(self, outcome: MethodOutcome, reference: Trajectory, cut: int) -> None:
        """The retained part's change: over the whole retained part and before the blend
        (sample by sample), and off the approved path."""
        assert self.deficient is not None
        if self._deficient_tips is None:  # once per trial: the same for every method
            self._deficient_tips = tip_path(self.robot, self.deficient.y)
        kept = self._deficient_tips
        tips = tip_path(self.robot, reference.y[: max(1, cut) + 1])  # once, for both measures
        outcome.retained_change_mm, outcome.retained_change_before_blend_mm = retained_changes_mm(
            self.robot, reference, self.deficient, cut, deficient_tips=kept, reference_tips=tips
        )
        outcome.retained_offpath_mm = retained_offpath_mm(
            self.robot, reference, self.deficient, cut, deficient_tips=kept, reference_tips=tips
        )

    def _reteach_teach(self) -> None:
        """``reteach``'s new demonstration, fitted (before any calibration error: all the
        teaching happens in the cell as it was)."""
        import time

        robot = self.robot
        outcome = MethodOutcome("reteach", key_presses=RETEACH_KEYS)
        self._reteach_outcome = outcome
        try:
            demo = demonstrate(robot, self.op, deficient=False)
            outcome.demonstration_ok = demonstration_inserted(robot, demo)[0]
            outcome.effort_s = float(demo.t[-1] - demo.t[0])
            outcome.effort_m = path_length(tip_path(robot, demo.y))
            t0 = time.perf_counter()
            self._reteach_dmp = mt.fit_dmp(self._coordinates(demo), self.fit)
            outcome.modify_ms = 1e3 * (time.perf_counter() - t0)
        except DmpTeachError as exc:
            outcome.error = f"{type(exc).__name__}: {exc}"

    def _reteach(self, q_eval: FloatArray, cut: int | None) -> MethodOutcome:
        robot, trial = self.robot, self.trial
        assert self.deficient is not None
        outcome, dmp = self._reteach_outcome, self._reteach_dmp
        if outcome.error is not None or dmp is None:
            return outcome
        try:
            reference = self._reference(dmp, q_eval)
            executed, self.tasks["reteach"] = execute_into(robot, q_eval, reference, outcome)
            self.executed["reteach"] = executed
            if self.kinematics is None:
                outcome.fr3_ok, outcome.fr3_violation = fr3_verdict(dmp, q_eval)
            if cut is not None:
                self._retained(outcome, self._reference(dmp, self.deficient.y[0]), cut)
            if self.keep_paths:
                trial.paths["resulting:reteach"] = robot.last_log["tip"][::PATH_EVERY].copy()
        except DmpTeachError as exc:
            outcome.error = f"{type(exc).__name__}: {exc}"
        return outcome
