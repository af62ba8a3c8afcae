"""The whole teaching loop, scripted, with the simulation's virtual operator (headless runs).

One *trial* is the paper's experiment step list (Karlsson et al. 2017, Sec. V):

1. the virtual operator teaches the deliberately deficient initial demonstration
   (``start_demonstration`` → the operator's demonstration → ``finish_demonstration`` → DMP),
2. the DMP is evaluated (this must fail the task: the deficient trajectory),
3. the operator rejects it and demonstrates the correction (``reject`` → it leads back along
   the executed path, marks the separation, demonstrates the right ending →
   ``mark_separation(mark)`` → ``finish_correction`` → modified DMP),
4. the modified DMP is evaluated; the task check's verdict is confirmed (``accept`` on success).

The loop is :func:`dmp_teach.study.trial.paper_trial`, the same one the experiment runs on the
engine; :class:`SessionSteps` does its steps through the session.

The operator is the robot's virtual operator (:class:`~dmp_teach.robot.SupportsVirtualOperator`,
the simulation's), run by :class:`~dmp_teach.workflow.operator.OperatorDriver`; the robot and
the session come from :func:`~dmp_teach.workflow.station.open_station` (the robot factory),
the same path the TUI takes. Used by ``dmp-teach demo`` / ``dmp-teach experiment`` and by the
tests; the session API is the same one the TUI drives.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from dmp_teach.dmp import CorrectionResult, Primitive, Trajectory
from dmp_teach.errors import DmpTeachError, RenderingUnavailable, TrialError
from dmp_teach.robot import (
    Robot,
    SupportsRendering,
    SupportsTaskCheck,
    SupportsToolPath,
    SupportsVirtualOperator,
    TaskResult,
)
from dmp_teach.robots import open_robot
from dmp_teach.study.outcomes import Trial
from dmp_teach.study.trial import EngineSteps, paper_trial
from dmp_teach.workflow import machine as m
from dmp_teach.workflow.operator import OperatorDriver
from dmp_teach.workflow.session import TeachingSession

__all__ = [
    "EngineTrial",
    "SessionSteps",
    "TrialError",
    "TrialResult",
    "engine_trial",
    "run_trial",
    "write_figures",
    "write_storyboard",
]


@dataclass
class TrialResult:
    """What one scripted trial produced.

    ``initial_*`` describe the evaluation of the DMP fitted to the deficient demonstration,
    ``final_*`` / ``collision`` that of the modified DMP. ``ok`` is the experiment's success
    criterion: the initial evaluation failed and the final one succeeded without collision.
    """

    seed: int
    initial: TaskResult | None = None
    final: TaskResult | None = None
    modify_ms: float = float("nan")
    mark_sample: int | None = None
    cut_index: int | None = None
    dmp_ids: list[int] = field(default_factory=list)
    wall_s: dict[str, float] = field(default_factory=dict)
    error: str | None = None

    @property
    def initial_success(self) -> bool:
        """The deficient DMP did the task (it should not)."""
        return bool(
            self.initial is not None and self.initial.success and not self.initial.collision
        )

    @property
    def final_success(self) -> bool:
        """The modified DMP did the task."""
        return bool(self.final is not None and self.final.success)

    @property
    def collision(self) -> bool:
        """The modified DMP's evaluation collided."""
        return bool(self.final is not None and self.final.collision)

    @property
    def ok(self) -> bool:
        """Initial evaluation failed, final one succeeded without collision."""
        return (
            self.error is None
            and not self.initial_success
            and self.final_success
            and not self.collision
        )

    def to_json(self) -> dict[str, Any]:
        """The experiment JSON's per-trial entry (plus a few diagnostics)."""
        return {
            "seed": self.seed,
            "initial_success": self.initial_success,
            "final_success": self.final_success,
            "collision": self.collision,
            "modify_ms": self.modify_ms,
            "initial_summary": None if self.initial is None else self.initial.summary,
            "final_summary": None if self.final is None else self.final.summary,
            "mark_sample": self.mark_sample,
            "cut_index": self.cut_index,
            "dmp_ids": self.dmp_ids,
            "error": self.error,
        }


def _expect(session: TeachingSession, state: str, step: str) -> None:
    if session.state != state:
        detail = f": {session.last_error}" if session.last_error else ""
        raise TrialError(f"{step} ended in '{session.state}', expected '{state}'{detail}")


class SessionSteps:
    """The paper's steps (:class:`dmp_teach.study.trial.Steps`) through a teaching session
    with the robot's virtual operator: the triggers the TUI fires, the session's library.

    Fills ``result`` (:class:`TrialResult`) as it goes; a step that does not end in the state
    it should raises :class:`~dmp_teach.errors.TrialError`.
    """

    def __init__(self, driver: OperatorDriver, result: TrialResult) -> None:
        self.driver, self.session, self.result = driver, driver.session, result
        self._evaluations = 0

    def _timed(self, name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            return fn()
        finally:
            wall = self.result.wall_s
            wall[name] = wall.get(name, 0.0) + time.perf_counter() - t0

    def teach(self) -> None:
        """``start_demonstration``, the operator's demonstration, ``finish_demonstration``."""
        session = self.session
        if session.state != m.IDLE:
            session.reset()
        self._timed("demonstrate", self.driver.demonstrate)
        self._timed("create_dmp", session.finish_demonstration)
        _expect(session, m.READY, "creating the DMP")
        assert session.dmp_id is not None
        self.result.dmp_ids.append(session.dmp_id)

    def evaluate(self) -> TaskResult | None:
        """``evaluate``; the second time the proposed success is accepted."""
        session = self.session
        first = self._evaluations == 0
        self._evaluations += 1
        self._timed("evaluate", session.evaluate)
        _expect(
            session, m.AWAITING_VERDICT, "the first evaluation" if first else "the final evaluation"
        )
        if first:
            self.result.initial = session.task_result
        else:
            self.result.final = session.task_result
            if session.proposed_success:
                session.accept()
        return self.result.initial if first else self.result.final

    def correct(self) -> int:
        """``reject``, the operator's correction, ``mark_separation``."""
        mark = int(self._timed("correct", self.driver.correct))
        self.result.mark_sample = mark
        return mark

    def modify(self) -> None:
        """``finish_correction``: the modified DMP."""
        session = self.session
        self._timed("modify_dmp", session.finish_correction)
        _expect(session, m.READY, "modifying the DMP")
        assert session.dmp_id is not None and session.correction is not None
        self.result.dmp_ids.append(session.dmp_id)
        self.result.modify_ms = 1e3 * session.timings["modify"]
        self.result.cut_index = int(session.correction.cut_index)


def run_trial(
    driver: OperatorDriver,
    *,
    seed: int = 0,
    on_step: Callable[[str], None] | None = None,
) -> TrialResult:
    """Run the paper's trial on ``driver.session`` with its virtual operator
    (:func:`dmp_teach.study.trial.paper_trial` on :class:`SessionSteps`).

    Parameters
    ----------
    driver : OperatorDriver
        The session (any state; it is reset first) and the robot's virtual operator, e.g.
        ``open_station(library, robot_options={"scenario": "A"}).driver``.
    seed : int
        Recorded in the result.
    on_step : callable, optional
        Called with a short title before each step (for printing).

    Returns
    -------
    TrialResult
        A trial that failed half-way has ``error`` set (and is not ``ok``); engine errors
        are caught there, not raised.
    """
    result = TrialResult(seed=seed)
    try:
        paper_trial(SessionSteps(driver, result), on_step)
    except DmpTeachError as exc:
        result.error = f"{type(exc).__name__}: {exc}"
    return result


@dataclass
class EngineTrial:
    """One paper trial run on the engine directly (no session, no library).

    ``first`` / ``last`` are the task checks of the deficient DMP's and the modified DMP's
    executions; ``mark`` is the separation mark's sample index in ``corrective``.
    """

    robot: Robot
    demonstration: Trajectory
    dmp: Primitive
    deficient: Trajectory
    first: TaskResult
    corrective: Trajectory
    mark: int
    result: CorrectionResult
    final: Trajectory
    last: TaskResult


def engine_trial(scenario: str, seed: int, *, robot: str = "sim") -> EngineTrial:
    """The paper's trial with a robot's virtual operator, straight on the engine.

    :func:`dmp_teach.study.trial.paper_trial` on
    :class:`~dmp_teach.study.trial.EngineSteps` with the paper's method only (the
    experiment's trial): deficient demonstration → ``DMP.fit`` → execution (should fail) →
    corrective demonstration → ``correct`` → execution of the modified DMP. The robot comes
    from the factory (``open_robot(robot, scenario=scenario, seed=seed)``) and must have a
    virtual operator and a task check. Used by ``dmp-teach sim storyboard``, the simulation
    benchmark and the simulation's end-to-end test; the session-driven version is
    :func:`run_trial`.

    Raises
    ------
    TrialError
        The robot has no virtual operator, or the correction or its execution failed.
    """
    arm = open_robot(robot, scenario=scenario, seed=seed)
    if not (isinstance(arm, SupportsVirtualOperator) and isinstance(arm, SupportsTaskCheck)):
        raise TrialError(
            f"the {robot} robot has no virtual operator and task check to run a trial with",
            param="robot",
        )
    trial = Trial(scenario, seed, "realistic")
    steps = EngineSteps(arm, arm.virtual_operator(seed), trial, ("paper",))
    first, mark, last = paper_trial(steps)
    outcome = trial.outcomes["paper"]
    if outcome.error is not None or first is None or last is None:
        raise TrialError(f"the paper's trial failed: {outcome.error}")
    assert steps.demonstration is not None and steps.dmp is not None
    assert steps.deficient is not None and steps.corrective is not None
    return EngineTrial(
        arm,
        steps.demonstration,
        steps.dmp,
        steps.deficient,
        first,
        steps.corrective,
        mark,
        steps.built["paper"].correction,
        steps.executed["paper"],
        last,
    )


def write_figures(
    session: TeachingSession,
    out: Any,
    *,
    title: str = "",
    on_warning: Callable[[str], None] | None = None,
) -> list[Any]:
    """The paper-style figures of the session's last correction, and the storyboard.

    Writes ``joints.png``, ``tool_path.png`` (deficient / corrective / modified / resulting,
    both separation points; for a robot with :class:`~dmp_teach.robot.SupportsToolPath`) and
    ``storyboard.png`` (picture panels; :class:`~dmp_teach.robot.SupportsRendering`) into
    directory ``out``; returns the paths written. Without offscreen rendering the storyboard is
    skipped with ``on_warning(message)`` (raised when ``on_warning`` is None).
    """
    robot = session.robot
    from pathlib import Path

    from dmp_teach.workflow import plots

    out = Path(out)
    result = session.correction
    deficient = session.deficient
    if result is None or deficient is None:
        raise TrialError("no correction to draw yet")
    modified = plots.modified_trajectory(result, deficient, robot)
    resulting = session.evaluation if session.evaluation is not deficient else None
    if session.state not in (m.AWAITING_VERDICT, m.SUCCESSFUL):
        resulting = None
    kwargs: dict[str, Any] = {
        "mark_index": int(result.mark_index),
        "cut_index": int(result.cut_index),
        "title": title,
    }
    files = [
        plots.plot_joints(
            out / "joints.png", deficient, session.corrective, modified, resulting, **kwargs
        )
    ]
    if isinstance(robot, SupportsToolPath):
        target = robot.tool_target()
        files.append(
            plots.plot_tool_path(
                out / "tool_path.png",
                robot.tool_kinematics().positions,
                deficient,
                session.corrective,
                modified,
                resulting,
                target=target,
                **kwargs,
            )
        )
    if isinstance(robot, SupportsRendering):
        try:
            files.append(write_storyboard(session, out / "storyboard.png", title=title))
        except RenderingUnavailable as exc:
            if on_warning is None:
                raise
            on_warning(f"no storyboard: {exc}")
    return files


def write_storyboard(session: TeachingSession, path: Any, *, title: str = "") -> Any:
    """The paper-style photo panels of the session's last correction.

    Panels: (a) the evaluation starts, (b) the end of the deficient execution (or where it
    first hit something), (c) the corrective demonstration at the separation mark, (d) the end
    of the modified DMP's execution. The robot draws them
    (:class:`~dmp_teach.robot.SupportsRendering`) from the recorded joint positions, without
    moving.

    Raises
    ------
    TrialError
        No correction yet, or the robot cannot draw pictures.
    RenderingUnavailable
        No offscreen OpenGL context (see :mod:`dmp_teach.sim.render`).
    """
    robot = session.robot
    if not isinstance(robot, SupportsRendering):
        raise TrialError("this robot cannot draw pictures of its cell", param="robot")
    deficient, corrective, result = session.deficient, session.corrective, session.correction
    if deficient is None or corrective is None or result is None:
        raise TrialError("no correction to draw yet")
    final = session.evaluation if session.evaluation is not deficient else None
    first = _task_of(session)
    k_fail = deficient.n_samples - 1
    t_hit = first.get("first_collision_s")
    if t_hit is not None:
        k_fail = deficient.nearest_sample(float(deficient.t[0]) + float(t_hit))
    frames: list[Any] = [
        ("the evaluation starts", deficient.y[0], ()),
        ("deficient DMP: " + _short(first), deficient.y[k_fail], ()),
        ("correction: at the separation mark", corrective.y[int(result.mark_index)], ()),
    ]
    if final is not None and session.task_result is not None:
        task = session.task_result
        flags = {"success": task.success, "collision": task.collision, "stuck": task.stuck}
        frames.append(("modified DMP: " + _short(flags), final.y[-1], ()))
    return robot.render_storyboard(frames, path, title=title or None, columns=2)


def _task_of(session: TeachingSession) -> dict[str, Any]:
    """The task check stored with the deficient evaluation (from the session history)."""
    record = session.library.load_session(session.session_id)
    for event in record.events:
        if event.name == "executed" and event.data.get("trajectory_id") == session.deficient_id:
            return dict(event.data)
    return {}


def _short(task: dict[str, Any]) -> str:
    if task.get("success"):
        return "inserted" + (" (collision)" if task.get("collision") else "")
    words = [w for w in ("stuck",) if task.get(w)]
    if task.get("collision"):
        t_hit = task.get("first_collision_s")
        words.insert(0, "collision" + (f" at {t_hit:.1f} s" if t_hit is not None else ""))
    return ", ".join([*words, "not inserted"])
