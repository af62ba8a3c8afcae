"""The ``p`` key: the plot on screen and the session's paper-style figures, as PNG files.

:class:`SessionFigures` is read from the session in its worker thread (trajectories are
immutable, so it may then cross to another thread); :func:`write` draws the files with
:mod:`dmp_teach.workflow.plots` off the UI thread.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.color import Color

from dmp_teach.robot import Robot, SupportsToolPath
from dmp_teach.ui.views import PlotContent
from dmp_teach.workflow import plots

FloatArray = np.ndarray


@dataclass(frozen=True, eq=False)
class SessionFigures:
    """What the paper-style figures of the session's last correction need (or ``None``s)."""

    session_id: int | None
    curves: plots.CorrectionCurves | None

    @classmethod
    def of(cls, session: Any) -> SessionFigures:
        """Read from ``session`` (call it in the session's worker thread)."""
        return cls(getattr(session, "session_id", None), plots.CorrectionCurves.of(session))


def tool_kinematics(robot: Robot | object) -> plots.ForwardKinematics | None:
    """Tool-tip positions (N, 3) in m from joint samples (N, n), or ``None`` (no tool path).

    A kinematics object of its own (the caller's thread only), never the robot's live state.
    """
    if not isinstance(robot, SupportsToolPath):
        return None
    return robot.tool_kinematics().positions


def tool_target(robot: Robot | object) -> FloatArray | None:
    """Where the task wants the tool (world, m), if the robot knows."""
    return robot.tool_target() if isinstance(robot, SupportsToolPath) else None


def _rgb(style: str) -> str:
    """A Rich colour name as a matplotlib hex colour."""
    triplet = Color.parse(style).get_truecolor()
    return f"#{triplet.red:02x}{triplet.green:02x}{triplet.blue:02x}"


def write(
    folder: Path,
    plot: PlotContent | None,
    data: SessionFigures,
    fk: plots.ForwardKinematics | None,
    target: FloatArray | None = None,
) -> list[Path]:
    """Write ``plot-<time>.png`` (what the plot shows) and, after a correction, ``joints.png``
    and ``tool_path.png`` into ``folder/session-<id>``; returns the files written."""
    out = folder / (f"session-{data.session_id}" if data.session_id is not None else "session")
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if plot is not None and plot.series:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        written.append(
            plots.plot_curves(
                out / f"plot-{stamp}.png",
                [(s.label, s.t, s.y, _rgb(s.style)) for s in plot.series],
                [(m.label, m.t, m.y, _rgb(m.style)) for m in plot.markers],
                title=plot.title,
                x_label=plot.x_label,
                y_label=plot.y_label,
                equal_aspect=plot.x_unit == "mm",
            )
        )
    if data.curves is not None:
        title = f"session {data.session_id}" if data.session_id is not None else ""
        written += plots.write_correction_figures(out, data.curves, fk, target=target, title=title)
    return written
