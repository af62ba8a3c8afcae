"""What the TUI shows, as small immutable snapshots built in the session's worker thread.

:class:`SessionView` is everything a screen needs to draw the teaching state and to decide
which keys are enabled; :func:`plot_content` turns a view (plus the live recording) into the
series and markers of the trajectory plot. Nothing here touches a widget.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import SupportsArmStatus, SupportsRecovery, SupportsTaskCheck, TaskResult
from dmp_teach.ui import dmp_text
from dmp_teach.ui.keys import words
from dmp_teach.ui.plot import Marker, Series
from dmp_teach.workflow.advice import motion_seconds, seconds_into
from dmp_teach.workflow.machine import BACKING_OFF, CORRECTING, LEAD_THROUGH_STATES, TRIGGERS

# state -> (title shown big, style class)
STATE_TITLES: dict[str, tuple[str, str]] = {
    "idle": ("IDLE", "idle"),
    "demonstrating": ("DEMONSTRATING", "lead"),
    "creating_dmp": ("CREATING DMP", "software"),
    "ready": ("READY", "ready"),
    "evaluating": ("EVALUATING", "robot"),
    "awaiting_verdict": ("YOUR VERDICT", "verdict"),
    "correcting": ("CORRECTING", "lead"),
    "backing_off": ("BACKING OFF", "robot"),
    "modifying": ("MODIFYING DMP", "software"),
    "successful": ("SUCCESSFUL", "success"),
    "error": ("ERROR", "error"),
}

#: the states of a corrective recording: by hand, and while the robot backs off along the
#: executed motion (the back-off is the recording's first part, issue 27)
_CORRECTING = (CORRECTING, BACKING_OFF)

STYLE_RECORDING = "bright_white"
STYLE_DEMONSTRATION = "cyan"
STYLE_EVALUATION = "magenta"
STYLE_DEFICIENT = "red"
STYLE_CORRECTIVE = "dodger_blue1"
STYLE_MODIFIED = "green3"
STYLE_MARK = "yellow"
STYLE_REFERENCE = "grey62"
STYLE_CUT = "orange1"


@dataclass(frozen=True, eq=False)
class Curves:
    """Trajectories of the current teaching step, for the plot (any may be ``None``).

    ``mark_index`` is the separation mark's sample in ``corrective``; ``cut_index`` the
    automatic cut M in ``deficient``.
    """

    demonstration: Trajectory | None = None
    reference: Trajectory | None = None
    evaluation: Trajectory | None = None
    deficient: Trajectory | None = None
    corrective: Trajectory | None = None
    modified: Trajectory | None = None
    mark_index: int | None = None
    cut_index: int | None = None


@dataclass(frozen=True, eq=False)
class SessionView:
    """One snapshot of the session, safe to read from the UI thread.

    Attributes
    ----------
    state : str
        The machine state (``dmp_teach.workflow.machine.STATES``).
    next_step : str
        What the operator should do now, in words.
    valid : frozenset of str
        Operator triggers valid right now (``session.may_<trigger>()``).
    busy : bool
        The worker is executing a command (keys for triggers are disabled meanwhile).
    lead_through : bool
        The arm is compliant and recording (jog keys work).
    dmp : str
        The current DMP in words ("" when none).
    task : TaskResult or None
        The last evaluation's task check.
    proposed_success : bool or None
        What the task check proposes for the verdict.
    task_check : bool
        The robot judges the task itself; ``False`` (a real arm): the verdict is the operator's.
    arm_status : str
        What a real arm reports about itself (``SupportsArmStatus``), else "".
    arm_fault : str
        What a real arm needs error recovery for (``SupportsRecovery``), else "".
    curves : Curves
        What the plot shows besides the live recording.
    """

    state: str
    next_step: str
    valid: frozenset[str]
    busy: bool = False
    lead_through: bool = False
    dmp: str = ""
    dmp_id: int | None = None
    task: TaskResult | None = None
    proposed_success: bool | None = None
    curves: Curves = field(default_factory=Curves)
    joint_names: tuple[str, ...] = ()
    mark_sample: int | None = None
    #: the mark's time in the corrective recording (s from its start)
    mark_time: float | None = None
    #: why each operator trigger not valid now is refused, in words
    refusals: dict[str, str] = field(default_factory=dict)
    #: the session and its library, for the title
    session_id: int | None = None
    task_check: bool = True
    arm_status: str = ""
    arm_fault: str = ""
    #: the operator stopped the last evaluation (esc) before it ended
    stopped: bool = False

    @property
    def overridden(self) -> bool:
        """The operator accepted a run the task check called a failure (or stopped)."""
        return self.state == "successful" and self.proposed_success is False

    @property
    def title(self) -> str:
        """The state's title shown big (the operator's acceptance over the check says so)."""
        if self.overridden:
            return "ACCEPTED BY YOU"
        return STATE_TITLES.get(self.state, (self.state.upper(), "idle"))[0]

    @property
    def style_class(self) -> str:
        """CSS class colouring the state banner."""
        return STATE_TITLES.get(self.state, ("", "idle"))[1]

    def may(self, trigger: str) -> bool:
        """``trigger`` is valid now and the worker is free to run it."""
        return not self.busy and trigger in self.valid


def auto_joint(curves: Curves, live: Trajectory | None) -> int:
    """The joint that moves most in the trajectories shown (the default joint to plot)."""
    best, best_range = 0, -1.0
    for traj in (curves.deficient, curves.demonstration, curves.evaluation, live):
        if traj is None or traj.n_samples < 2:
            continue
        ranges = np.ptp(traj.y, axis=0)
        j = int(np.argmax(ranges))
        if ranges[j] > best_range:
            best, best_range = j, float(ranges[j])
        break
    return best


Projection = Callable[[Trajectory], tuple[np.ndarray, np.ndarray]]
"""Maps a trajectory to the (horizontal, vertical) coordinates of its samples, shape (N,)."""


@dataclass(frozen=True, eq=False)
class PlotContent:
    """What the trajectory plot shows: its series, markers, title and axes."""

    series: list[Series]
    markers: list[Marker]
    title: str
    x_unit: str
    x_label: str
    y_label: str


def plot_content(
    view: SessionView,
    live: Trajectory | None,
    live_mark: int | None,
    joint: int,
    project: Projection | None = None,
    axes: tuple[str, str, str, str] | None = None,
) -> PlotContent:
    """Series, markers, title and axes of the trajectory plot for ``view``.

    Two views. *Joint view* (``project=None``): joint ``joint`` over time; every trajectory
    starts at 0 s, except the corrective demonstration, which is drawn *after* the deficient
    execution (what the operator did next), so that its backward motion, the separation mark
    and the new ending read left to right in the order they happened; the modified trajectory
    starts at 0 s like the deficient one, and the cut M sits on the deficient curve where the
    modified one leaves it. *Path view*: ``project(trajectory)`` gives each sample's
    (horizontal, vertical) position, e.g. the tool's side view; time does not appear.

    Parameters
    ----------
    live : Trajectory or None
        The recording in progress (lead-through), or the motion being executed.
    live_mark : int or None
        The sample of ``live`` stamped when the mark key was pressed (not yet confirmed).
    joint : int
        Which joint to plot in the joint view (column of ``y``).
    project : callable, optional
        The path view's projection.
    axes : (title, x_unit, x_label, y_label), optional
        The projection's axes (default: the tool's side view, mm).
    """
    c = view.curves
    if view.state not in ("demonstrating", *_CORRECTING, "evaluating"):
        live, live_mark = None, None
    series: list[Series] = []
    markers: list[Marker] = []
    state = view.state

    def xy(traj: Trajectory, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        if project is not None:
            return project(traj)
        j = min(joint, traj.n_dims - 1)
        return traj.t - traj.t[0] + t0, traj.y[:, j]

    def add(label: str, traj: Trajectory, style: str, t0: float = 0.0) -> None:
        x, y = xy(traj, t0)
        series.append(Series(label, x, y, style))

    def mark(label: str, traj: Trajectory, k: int, style: str, symbol: str, t0: float) -> None:
        if 0 <= k < traj.n_samples:
            x, y = xy(traj, t0)
            markers.append(Marker(label, float(x[k]), float(y[k]), style, symbol))

    correcting = state in (*_CORRECTING, "modifying") or c.modified is not None
    if correcting and c.deficient is not None:
        d = c.deficient
        add("deficient", d, STYLE_DEFICIENT)
        t_after = float(d.t[-1] - d.t[0])
        corrective, mark_k = c.corrective, c.mark_index
        if state in _CORRECTING and live is not None:
            corrective, mark_k = live, live_mark if live_mark is not None else mark_k
        if corrective is not None:
            add("corrective", corrective, STYLE_CORRECTIVE, t_after)
        if c.modified is not None:
            add("modified", c.modified, STYLE_MODIFIED)
        if corrective is not None and mark_k is not None:
            moved = motion_seconds(corrective, mark_k)
            mark(
                "mark" if moved is None else f"mark after {moved:.2f} s",
                corrective,
                mark_k,
                STYLE_MARK,
                "◆",
                t_after,
            )
        if c.cut_index is not None:
            mark(f"cut {seconds_into(d, c.cut_index)}", d, c.cut_index, STYLE_CUT, "●", 0.0)
    else:
        if c.demonstration is not None:
            add("demonstration", c.demonstration, STYLE_DEMONSTRATION)
        if c.reference is not None:
            add("DMP rollout", c.reference, STYLE_REFERENCE)
        if c.evaluation is not None and state != "evaluating":
            add("evaluation", c.evaluation, STYLE_EVALUATION)
        if live is not None:
            add("executing" if state == "evaluating" else "recording", live, STYLE_RECORDING)
    if project is not None:
        title, x_unit, x_label, y_label = axes or ("tip y→z [mm]", "mm", "tip y [mm]", "tip z [mm]")
        return PlotContent(series, markers, title, x_unit, x_label, y_label)
    names = view.joint_names
    if not names:
        for traj in (live, c.deficient, c.demonstration, c.evaluation):
            if traj is not None:
                names = traj.joint_names
                break
    jname = names[joint] if joint < len(names) else f"q{joint + 1}"
    return PlotContent(series, markers, f"{jname} [rad]", "s", "time [s]", f"{jname} [rad]")


def correction_summary(correction: Any, deficient: Trajectory | None, corrective: Any) -> str:
    """A correction in the operator's words: what was kept of the run, then the ending (where
    it was marked is in the event log and the library; the sample indices, ``M`` and ``lam``
    in the library's expert view). ``corrective`` is unused (kept for the callers).
    """
    kept = seconds_into(deficient, int(correction.cut_index))
    return f"kept the first {kept}, then your ending"


def _dmp_text(session: Any) -> str:
    """The main screen's DMP panel: which DMP, its length (:mod:`dmp_teach.ui.dmp_text`, from
    the DMP's facts) and, after a correction, what the correction kept."""
    dmp_id = session.dmp_id
    if dmp_id is None:
        return ""
    parent = session.dmp_parent_id
    lines = [f"DMP {dmp_id}" + (f"  (parent: DMP {parent})" if parent is not None else "")]
    if session.dmp is not None:
        lines.append(dmp_text.length(session.dmp.facts(measure=False)))  # no extra rollout
    correction = session.correction
    if correction is not None and session.state in ("ready", "modifying"):
        deficient = session.deficient or session.evaluation
        lines.append(correction_summary(correction, deficient, session.corrective))
    return "\n".join(lines)


def make_view(session: Any, busy: bool) -> SessionView:
    """The :class:`SessionView` of a :class:`~dmp_teach.workflow.TeachingSession`.

    Call it only in the thread that owns the session.
    """
    state = str(session.state)
    correction = session.correction
    show_correction = state in (*_CORRECTING, "modifying") or (
        correction is not None and state == "ready"
    )
    if show_correction:
        curves = Curves(
            deficient=session.evaluation,
            corrective=session.corrective,
            modified=None if correction is None else correction.merged,
            mark_index=(
                int(correction.mark_index) if correction is not None else session.mark_sample
            ),
            cut_index=None if correction is None else int(correction.cut_index),
        )
    else:
        evaluated = session.evaluation is not None or session.reference is not None
        curves = Curves(
            demonstration=None if evaluated else session.demonstration,
            reference=session.reference,
            evaluation=session.evaluation,
        )
    robot = session.robot
    valid = frozenset(session.valid_triggers())
    return SessionView(
        state=state,
        next_step=words(session.next_step()),
        valid=valid,
        busy=busy,
        lead_through=state in LEAD_THROUGH_STATES,
        dmp=_dmp_text(session),
        dmp_id=session.dmp_id,
        task=session.task_result,
        proposed_success=session.proposed_success,
        curves=curves,
        joint_names=tuple(robot.joint_names),
        mark_sample=session.mark_sample,
        mark_time=session.mark_time,
        refusals={
            **{t: words(session.explain_refusal(t)) for t in TRIGGERS if t not in valid},
            "recover_arm": _why_no_recovery(robot),
        },
        session_id=getattr(session, "session_id", None),
        task_check=isinstance(robot, SupportsTaskCheck),
        arm_status=robot.arm_status() if isinstance(robot, SupportsArmStatus) else "",
        arm_fault=(robot.arm_fault() or "") if isinstance(robot, SupportsRecovery) else "",
        stopped=bool(getattr(session, "evaluation_stopped", False)),
    )


def _why_no_recovery(robot: Any) -> str:
    """Why the recover key does nothing now (it is offered only while the arm reports a fault):
    the same words as :func:`dmp_teach.workflow.arm.recover_arm`'s refusal."""
    if not isinstance(robot, SupportsRecovery):
        return f"{getattr(robot, 'name', 'this robot')} has no error recovery; nothing to do"
    return "The arm reports no error; nothing to recover"
