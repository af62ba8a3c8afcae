"""The whole teaching loop, scripted, with the simulation's virtual operator (headless runs).

One *trial* is the paper's experiment step list (Karlsson et al. 2017, Sec. V):

1. the virtual operator teaches the deliberately deficient initial demonstration
   (``start_demonstration`` → ``op.demonstrate()`` → ``finish_demonstration`` → DMP),
2. the DMP is evaluated (this must fail the task: the deficient trajectory),
3. the operator rejects it and demonstrates the correction (``reject`` → ``op.correct(y_d)``
   leads back along the executed path, marks the separation, demonstrates the right ending →
   ``mark_separation(mark)`` → ``finish_correction`` → modified DMP),
4. the modified DMP is evaluated; the task check's verdict is confirmed (``accept`` on success).

Used by ``dmp-teach demo`` / ``dmp-teach experiment`` and by the tests; the session API is the
same one the TUI drives.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from dmp_teach.dmp import DMP, CorrectionResult, Trajectory, correct
from dmp_teach.errors import DmpTeachError, RenderingUnavailable
from dmp_teach.robot import TaskResult
from dmp_teach.workflow import machine as m
from dmp_teach.workflow.session import TeachingSession


class TrialError(DmpTeachError):
    """A scripted trial could not go on (the session ended in an unexpected state)."""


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


def run_trial(
    session: TeachingSession,
    operator: Any,
    *,
    seed: int = 0,
    on_step: Callable[[str], None] | None = None,
) -> TrialResult:
    """Run the paper's trial on ``session`` (a sim robot) with the virtual ``operator``.

    Parameters
    ----------
    session : TeachingSession
        On a :class:`dmp_teach.sim.SimRobot` (any state; it is reset first).
    operator : dmp_teach.sim.VirtualOperator
        Its ``start_configuration()``, ``demonstrate()`` and ``correct(executed) -> mark``.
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
    robot = session.robot
    say = on_step or (lambda _title: None)

    def timed(name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        try:
            return fn()
        finally:
            result.wall_s[name] = result.wall_s.get(name, 0.0) + time.perf_counter() - t0

    try:
        if session.state != m.IDLE:
            session.reset()
        say("initial (deliberately deficient) demonstration")
        robot.reset(operator.start_configuration())
        session.start_demonstration()
        timed("demonstrate", operator.demonstrate)
        timed("create_dmp", session.finish_demonstration)
        _expect(session, m.READY, "creating the DMP")
        assert session.dmp_id is not None
        result.dmp_ids.append(session.dmp_id)

        say("evaluation of the initial DMP (should fail)")
        timed("evaluate", session.evaluate)
        _expect(session, m.AWAITING_VERDICT, "the first evaluation")
        result.initial = session.task_result
        executed = session.evaluation

        say("corrective demonstration")
        session.reject()
        mark = timed("correct", lambda: operator.correct(executed))
        result.mark_sample = session.mark_separation(int(mark))
        timed("modify_dmp", session.finish_correction)
        _expect(session, m.READY, "modifying the DMP")
        assert session.dmp_id is not None and session.correction is not None
        result.dmp_ids.append(session.dmp_id)
        result.modify_ms = 1e3 * session.timings["modify"]
        result.cut_index = int(session.correction.cut_index)

        say("evaluation of the modified DMP")
        timed("evaluate", session.evaluate)
        _expect(session, m.AWAITING_VERDICT, "the final evaluation")
        result.final = session.task_result
        if session.proposed_success:
            session.accept()
    except DmpTeachError as exc:
        result.error = f"{type(exc).__name__}: {exc}"
    return result


@dataclass
class EngineTrial:
    """One paper trial run on the engine directly (no session, no library).

    ``first`` / ``last`` are the task checks of the deficient DMP's and the modified DMP's
    executions; ``mark`` is the separation mark's sample index in ``corrective``.
    """

    robot: Any
    demonstration: Trajectory
    dmp: DMP
    deficient: Trajectory
    first: TaskResult
    corrective: Trajectory
    mark: int
    result: CorrectionResult
    final: Trajectory
    last: TaskResult


def engine_trial(scenario: str, seed: int) -> EngineTrial:
    """The paper's trial with the simulation and the virtual operator, straight on the engine.

    Deficient demonstration → ``DMP.fit`` → execution (should fail) → corrective demonstration
    → ``correct`` → execution of the modified DMP. Used by ``dmp-teach sim storyboard``, the
    simulation benchmark and the simulation's end-to-end test; the session-driven version is
    :func:`run_trial`.
    """
    from dmp_teach.sim import SimRobot, VirtualOperator

    robot = SimRobot(scenario, seed=seed)
    op = VirtualOperator(robot, seed=seed)
    robot.reset(op.start_configuration())
    robot.start_lead_through()
    op.demonstrate()
    demo = robot.stop_lead_through()
    dmp = DMP.fit(demo.t, demo.y, joint_names=demo.joint_names)
    robot.reset(op.start_configuration())
    deficient = robot.execute(dmp.rollout(y0=robot.read_state().q))
    first = robot.task_result()
    robot.start_lead_through()
    mark = op.correct(deficient)
    corrective = robot.stop_lead_through()
    result = correct(deficient, corrective, float(corrective.t[mark]))
    robot.reset(op.start_configuration())
    final = robot.execute(result.dmp.rollout(y0=robot.read_state().q))
    last = robot.task_result()
    return EngineTrial(robot, demo, dmp, deficient, first, corrective, mark, result, final, last)


def make_sim_session(
    scenario: str, seed: int, library: Any, **options: Any
) -> tuple[Any, Any, TeachingSession]:
    """A simulated robot (synchronous), its virtual operator and a new session on ``library``.

    Returns ``(robot, operator, session)``; ``options`` go to :class:`TeachingSession`.
    """
    from dmp_teach.sim.operator import VirtualOperator
    from dmp_teach.sim.robot import SimRobot

    robot = SimRobot(scenario, seed=seed)
    operator = VirtualOperator(robot, seed=seed)
    options.setdefault("scenario", scenario)
    session = TeachingSession(robot, library, **options)
    return robot, operator, session


def write_figures(
    session: TeachingSession,
    robot: Any,
    out: Any,
    *,
    title: str = "",
    on_warning: Callable[[str], None] | None = None,
) -> list[Any]:
    """The paper-style figures of the session's last correction, and the storyboard.

    Writes ``joints.png`` and ``tool_path.png`` (deficient / corrective / modified /
    resulting, both separation points) and ``storyboard.png`` (the simulation's picture panels)
    into directory ``out``; returns the paths written. Without offscreen rendering the
    storyboard is skipped with ``on_warning(message)`` (raised when ``on_warning`` is None).
    """
    from pathlib import Path

    from dmp_teach.workflow import plots

    out = Path(out)
    result = session.correction
    deficient = session.deficient
    if result is None or deficient is None:
        raise TrialError("no correction to draw yet")
    modified = plots.modified_trajectory(result, deficient)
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
    if hasattr(robot, "site_positions"):
        target = getattr(robot, "hole_entry", None)
        files.append(
            plots.plot_tool_path(
                out / "tool_path.png",
                lambda q: robot.site_positions(q, "peg_tip"),
                deficient,
                session.corrective,
                modified,
                resulting,
                target=target,
                **kwargs,
            )
        )
    if hasattr(robot, "model"):
        try:
            files.append(write_storyboard(session, robot, out / "storyboard.png", title=title))
        except RenderingUnavailable as exc:
            if on_warning is None:
                raise
            on_warning(f"no storyboard: {exc}")
    return files


def write_storyboard(session: TeachingSession, robot: Any, path: Any, *, title: str = "") -> Any:
    """The paper-style photo panels of the session's last correction (simulation only).

    Panels: (a) the evaluation starts, (b) the end of the deficient execution, (c) the
    corrective demonstration at the separation mark, (d) the end of the modified DMP's
    execution. Frames are rendered from the recorded joint positions on a private copy of the
    model's data; the robot itself is not touched.

    Raises
    ------
    RenderingUnavailable
        No offscreen OpenGL context (see :mod:`dmp_teach.sim.render`).
    """
    import mujoco

    from dmp_teach.sim import render

    deficient, corrective, result = session.deficient, session.corrective, session.correction
    if deficient is None or corrective is None or result is None:
        raise TrialError("no correction to draw yet")
    final = session.evaluation if session.evaluation is not deficient else None
    first = _task_of(session)
    k_fail = deficient.n_samples - 1
    t_hit = first.get("first_collision_s")
    if t_hit is not None:
        k_fail = deficient.nearest_sample(float(deficient.t[0]) + float(t_hit))
    frames: list[tuple[str, Any]] = [
        ("the evaluation starts", deficient.y[0]),
        ("deficient DMP: " + _short(first), deficient.y[k_fail]),
        ("correction: at the separation mark", corrective.y[int(result.mark_index)]),
    ]
    if final is not None and session.task_result is not None:
        task = session.task_result
        flags = {"success": task.success, "collision": task.collision, "stuck": task.stuck}
        frames.append(("modified DMP: " + _short(flags), final.y[-1]))
    camera = render.Camera(robot.model, 480, 360)
    data = mujoco.MjData(robot.model)
    n = len(robot.joint_names)
    panels = []
    try:
        for caption, q in frames:
            data.qpos[:n] = q
            mujoco.mj_forward(robot.model, data)
            panels.append((caption, camera.render(data, "overview")))
    finally:
        camera.close()
    return render.storyboard(panels, path, title=title or None, columns=2)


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
