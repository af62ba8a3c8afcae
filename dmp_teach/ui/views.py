"""What the TUI shows, as small immutable snapshots built in the session's worker thread.

:class:`SessionView` is everything a screen needs to draw the teaching state and to decide
which keys are enabled; :func:`plot_content` turns a view (plus the live recording) into the
series and markers of the trajectory plot. Nothing here touches a widget.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import TaskResult
from dmp_teach.ui.plot import Marker, Series

# state -> (title shown big, style class)
STATE_TITLES: dict[str, tuple[str, str]] = {
    "idle": ("IDLE", "idle"),
    "demonstrating": ("DEMONSTRATING", "lead"),
    "creating_dmp": ("CREATING DMP", "software"),
    "ready": ("READY", "ready"),
    "evaluating": ("EVALUATING", "robot"),
    "awaiting_verdict": ("YOUR VERDICT", "verdict"),
    "correcting": ("CORRECTING", "lead"),
    "modifying": ("MODIFYING DMP", "software"),
    "successful": ("SUCCESSFUL", "success"),
    "error": ("ERROR", "error"),
}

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

    @property
    def title(self) -> str:
        """The state's title shown big."""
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


def _series(label: str, traj: Trajectory, joint: int, style: str, t0: float = 0.0) -> Series:
    j = min(joint, traj.n_dims - 1)
    return Series(label, traj.t - traj.t[0] + t0, traj.y[:, j], style)


def plot_content(
    view: SessionView,
    live: Trajectory | None,
    live_mark: int | None,
    joint: int,
) -> tuple[list[Series], list[Marker], str]:
    """Series, markers and title of the trajectory plot for ``view``.

    Time axis: every trajectory starts at 0 s, except the corrective demonstration, which is
    drawn *after* the deficient execution (what the operator did next), so that its backward
    motion, the separation mark and the new ending read left to right in the order they
    happened. The modified trajectory starts at 0 s like the deficient one, and the cut M sits
    on the deficient curve where the modified one leaves it.

    Parameters
    ----------
    live : Trajectory or None
        The recording in progress (lead-through), or the motion being executed.
    live_mark : int or None
        The sample of ``live`` stamped when the mark key was pressed (not yet confirmed).
    joint : int
        Which joint to plot (column of ``y``).
    """
    c = view.curves
    if view.state not in ("demonstrating", "correcting", "evaluating"):
        live, live_mark = None, None
    series: list[Series] = []
    markers: list[Marker] = []
    names = view.joint_names
    state = view.state
    correcting = state in ("correcting", "modifying") or c.modified is not None
    if correcting and c.deficient is not None:
        d = c.deficient
        series.append(_series("deficient", d, joint, STYLE_DEFICIENT))
        t_after = float(d.t[-1] - d.t[0])
        corrective = c.corrective
        mark = c.mark_index
        if state == "correcting" and live is not None:
            corrective, mark = live, live_mark if live_mark is not None else mark
        if corrective is not None:
            series.append(_series("corrective", corrective, joint, STYLE_CORRECTIVE, t0=t_after))
            if mark is not None and 0 <= mark < corrective.n_samples:
                j = min(joint, corrective.n_dims - 1)
                markers.append(
                    Marker(
                        f"mark {mark}",
                        float(corrective.t[mark] - corrective.t[0]) + t_after,
                        float(corrective.y[mark, j]),
                        STYLE_MARK,
                    )
                )
        if c.modified is not None:
            series.append(_series("modified", c.modified, joint, STYLE_MODIFIED))
        if c.cut_index is not None and 0 <= c.cut_index < d.n_samples:
            j = min(joint, d.n_dims - 1)
            markers.append(
                Marker(
                    f"cut M {c.cut_index}",
                    float(d.t[c.cut_index] - d.t[0]),
                    float(d.y[c.cut_index, j]),
                    STYLE_CUT,
                    "●",
                )
            )
    else:
        if c.demonstration is not None:
            series.append(_series("demonstration", c.demonstration, joint, STYLE_DEMONSTRATION))
        if c.reference is not None:
            series.append(_series("DMP rollout", c.reference, joint, STYLE_REFERENCE))
        if c.evaluation is not None and state != "evaluating":
            series.append(_series("evaluation", c.evaluation, joint, STYLE_EVALUATION))
        if live is not None:
            label = "executing" if state == "evaluating" else "recording"
            series.append(_series(label, live, joint, STYLE_RECORDING))
    if not names:
        for traj in (live, c.deficient, c.demonstration, c.evaluation):
            if traj is not None:
                names = traj.joint_names
                break
    jname = names[joint] if joint < len(names) else f"q{joint + 1}"
    title = f"joint {jname} [rad]"
    return series, markers, title


def _dmp_text(session: Any) -> str:
    dmp_id = getattr(session, "dmp_id", None)
    if dmp_id is None:
        return ""
    parent = getattr(session, "dmp_parent_id", None)
    dmp = getattr(session, "dmp", None)
    lines = [f"DMP {dmp_id}" + (f"  (parent: DMP {parent})" if parent is not None else "")]
    if dmp is not None:
        tau = getattr(dmp, "tau", None)
        n_basis = getattr(dmp, "n_basis", None)
        parts = []
        if tau is not None:
            parts.append(f"tau {float(tau):.2f} s")
        if n_basis is not None:
            parts.append(f"{int(n_basis)} basis functions")
        if parts:
            lines.append(", ".join(parts))
    correction = getattr(session, "correction", None)
    if correction is not None and getattr(session, "state", "") in ("ready", "modifying"):
        lines.append(
            f"modified: kept y_d up to M={int(correction.cut_index)}, "
            f"y_cr from mark {int(correction.mark_index)}"
        )
    return "\n".join(lines)


def make_view(session: Any, busy: bool) -> SessionView:
    """The :class:`SessionView` of a :class:`~dmp_teach.workflow.TeachingSession`.

    Call it only in the thread that owns the session.
    """
    state = str(session.state)
    correction = session.correction
    show_correction = state in ("correcting", "modifying") or (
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
        curves = Curves(
            demonstration=session.demonstration if session.evaluation is None else None,
            reference=session.reference if session.evaluation is not None else None,
            evaluation=session.evaluation,
        )
    robot = session.robot
    return SessionView(
        state=state,
        next_step=str(session.next_step()),
        valid=frozenset(session.valid_triggers()),
        busy=busy,
        lead_through=state in ("demonstrating", "correcting"),
        dmp=_dmp_text(session),
        dmp_id=session.dmp_id,
        task=session.task_result,
        proposed_success=session.proposed_success,
        curves=curves,
        joint_names=tuple(robot.joint_names),
        mark_sample=session.mark_sample,
    )
