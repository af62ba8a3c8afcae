"""Paper-style trajectory figures of one correction (matplotlib, Agg, imported lazily).

Like Karlsson et al. (2017), Figs. 4–8: the **deficient** trajectory ``y_d`` (the executed
motion that was rejected), the **corrective** demonstration ``y_c``, the **modified**
trajectory (``y_m`` followed by ``y_cr``, what the new DMP was fitted to) and the
**resulting** trajectory (the executed motion of the modified DMP), with the two separation
points: the operator's mark (start of ``y_cr``, on ``y_c``) and the automatic cut ``M`` (end of
``y_dr``, on ``y_d``).

* :func:`plot_joints` — joint space, one panel per joint, against time.
* :func:`plot_tool_path` — tool (peg tip) path in Cartesian space through the robot's forward
  kinematics ``fk(q (N, n_joints)) -> (N, 3)``: a side view (vertical against the horizontal
  direction the motion mostly moves along) and a zoom on the separation points.
* :func:`correction_figure` / :func:`plot_correction` — the figure of ``dmp-teach modify
  --plot``: the zoomed correction in joint space and one panel per joint over time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import OutputNotWritable, TrialError
from dmp_teach.fsutil import atomic_output
from dmp_teach.workflow.poses import pose_kinematics

FloatArray = NDArray[np.float64]
ForwardKinematics = Callable[[FloatArray], FloatArray]

STYLE = {
    "deficient": {"color": "tab:red", "lw": 1.6, "label": "deficient $y_d$"},
    "corrective": {"color": "tab:blue", "lw": 1.2, "ls": "--", "label": "corrective $y_c$"},
    "modified": {"color": "tab:green", "lw": 1.6, "label": "modified $y_m$ + $y_{cr}$"},
    "resulting": {"color": "black", "lw": 1.2, "ls": ":", "label": "resulting"},
}


CUT_LABEL = "cut $M$ (automatic, on $y_d$)"
MARK_LABEL = "separation mark (operator, on $y_c$)"


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` at ``path`` whole or not at all (:func:`dmp_teach.fsutil.atomic_output`:
    temp file, fsync, rename; refuses symlinks); closes the figure."""
    out = Path(path)
    try:
        with atomic_output(out) as fh:
            fig.savefig(fh, dpi=dpi, format=out.suffix[1:].lower() or "png")
    finally:
        _pyplot().close(fig)
    return out


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _curves(
    deficient: Trajectory,
    corrective: Trajectory | None,
    modified: Trajectory | None,
    resulting: Trajectory | None,
) -> list[tuple[str, Trajectory]]:
    out: list[tuple[str, Trajectory]] = [("deficient", deficient)]
    if corrective is not None:
        out.append(("corrective", corrective))
    if modified is not None:
        out.append(("modified", modified))
    if resulting is not None:
        out.append(("resulting", resulting))
    return out


def plot_joints(
    path: str | Path,
    deficient: Trajectory,
    corrective: Trajectory | None = None,
    modified: Trajectory | None = None,
    resulting: Trajectory | None = None,
    *,
    mark_index: int | None = None,
    cut_index: int | None = None,
    title: str = "",
) -> Path:
    """Joint angles against time (each trajectory from its own t = 0).

    Parameters
    ----------
    path : path
        PNG file to write.
    deficient, corrective, modified, resulting : Trajectory
        ``y`` of shape ``(N_i, n_joints)``; ``corrective`` … ``resulting`` optional.
    mark_index : int, optional
        Separation mark: sample of ``corrective`` where ``y_cr`` starts.
    cut_index : int, optional
        The cut ``M``: last retained sample of ``deficient``.
    """
    plt = _pyplot()
    n = deficient.n_dims
    cols = 2 if n > 3 else 1
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(10, 1.9 * rows + 0.8), sharex=True, squeeze=False)
    for j in range(rows * cols):
        ax = axes[j % rows, j // rows]
        if j >= n:
            ax.axis("off")
            continue
        for name, traj in _curves(deficient, corrective, modified, resulting):
            ax.plot(traj.t - traj.t[0], traj.y[:, j], **STYLE[name])
        if cut_index is not None:
            ax.plot(
                deficient.t[cut_index] - deficient.t[0],
                deficient.y[cut_index, j],
                "o",
                color="tab:green",
                ms=5,
                label=CUT_LABEL,
            )
        if corrective is not None and mark_index is not None:
            ax.plot(
                corrective.t[mark_index] - corrective.t[0],
                corrective.y[mark_index, j],
                "o",
                color="tab:blue",
                ms=5,
                label=MARK_LABEL,
            )
        # panels go down the columns in the robot's joint order; the number is that order
        ax.set_title(f"joint {j + 1}: {deficient.joint_names[j]}", fontsize=9, loc="left")
        ax.set_ylabel("[rad]")
        ax.grid(alpha=0.3)
    for c in range(cols):
        axes[-1, c].set_xlabel("time [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=3, frameon=False)
    if title:
        fig.suptitle(title, y=0.995, fontsize=10, x=0.01, ha="left")
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return save_figure(fig, path)


def plot_tool_path(
    path: str | Path,
    fk: ForwardKinematics,
    deficient: Trajectory,
    corrective: Trajectory | None = None,
    modified: Trajectory | None = None,
    resulting: Trajectory | None = None,
    *,
    mark_index: int | None = None,
    cut_index: int | None = None,
    target: FloatArray | None = None,
    title: str = "",
) -> Path:
    """Tool path in Cartesian space (mm): a side view and a zoom on the separation points.

    ``fk`` maps joint samples ``(N, n_joints)`` to tool positions ``(N, 3)`` in metres.
    ``target`` (3,) is drawn as a cross (e.g. the hole entry).
    """
    plt = _pyplot()
    curves = [
        (name, 1e3 * fk(traj.y))
        for name, traj in _curves(deficient, corrective, modified, resulting)
    ]
    d = curves[0][1]
    span = d.max(axis=0) - d.min(axis=0)
    h = 0 if span[0] >= span[1] else 1  # the horizontal axis the motion mostly moves along
    axis_names = "xyz"
    fig, (side, zoom) = plt.subplots(1, 2, figsize=(11, 4.8))
    marks = []
    if cut_index is not None:
        marks.append((d[cut_index], "tab:green", "cut $M$ (automatic)"))
    if corrective is not None and mark_index is not None:
        c = dict(curves)["corrective"]
        marks.append((c[mark_index], "tab:blue", "separation mark"))
    for ax in (side, zoom):
        for k, (name, p) in enumerate(curves):
            ax.plot(p[:, h], p[:, 2], **STYLE[name])
            first = k == 0
            ax.plot(
                p[0, h],
                p[0, 2],
                "s",
                color=STYLE[name]["color"],
                ms=4,
                label="start (each path)" if first else None,
            )
            ax.plot(
                p[-1, h],
                p[-1, 2],
                "^",
                color=STYLE[name]["color"],
                ms=5,
                label="end (each path)" if first else None,
            )
        for point, color, label in marks:
            ax.plot(point[h], point[2], "o", color=color, ms=8, mfc="none", mew=2, label=label)
        if target is not None:
            tgt = 1e3 * np.asarray(target, float)
            ax.plot(tgt[h], tgt[2], "x", color="goldenrod", ms=9, mew=2, label="target (hole)")
        ax.set_xlabel(f"{axis_names[h]} [mm]")
        ax.set_ylabel("z [mm]")
        ax.grid(alpha=0.3)
        ax.set_aspect("equal", adjustable="datalim")
    side.set_title("tool path, side view")
    if marks:
        pts = np.array([p for p, _c, _l in marks])
        centre = pts.mean(axis=0)
        radius = max(25.0, 1.5 * float(np.ptp(pts[:, [h, 2]], axis=0).max()))
        zoom.set_xlim(centre[h] - radius, centre[h] + radius)
        zoom.set_ylim(centre[2] - radius, centre[2] + radius)
        zoom.set_aspect("equal", adjustable="box")
        zoom.set_title("zoom on the separation points")
    else:
        zoom.set_title("tool path")
    handles, labels = side.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, frameon=False, fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10, x=0.01, ha="left")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return save_figure(fig, path)


def modified_trajectory(result: Any, deficient: Trajectory, robot: Any = None) -> Trajectory:
    """The engine's merged trajectory (``y_m`` then ``y_cr[1:]``) as a Trajectory from t = 0,
    in the deficient recording's joints.

    A correction of tool poses (a Cartesian DMP's, of joint recordings) merged poses (N, 7):
    they are drawn as the joints the ``robot``'s inverse kinematics gives them from the
    deficient recording's start (:meth:`~dmp_teach.robot.PoseKinematics.joint_reference`), so
    the joint and tool-path figures show them beside the recordings.
    """
    merged: Trajectory = result.merged
    t = merged.t - merged.t[0]
    if tuple(merged.joint_names) == POSE_NAMES and deficient.joint_names != POSE_NAMES:
        kinematics = pose_kinematics(robot)
        if kinematics is None:
            raise TrialError("the corrected tool poses cannot be drawn as joints on this robot")
        poses = Trajectory(t, merged.y, POSE_NAMES, "merged")
        return kinematics.joint_reference(poses, deficient.y[0])
    return Trajectory(t, merged.y, deficient.joint_names, "merged")


@dataclass(frozen=True, eq=False)
class CorrectionCurves:
    """The trajectories of a session's last correction, as the figures draw them.

    ``resulting`` is the evaluation of the modified DMP once there is one (else ``None``).
    """

    deficient: Trajectory
    corrective: Trajectory | None
    modified: Trajectory
    resulting: Trajectory | None
    mark_index: int
    cut_index: int

    @classmethod
    def of(cls, session: Any) -> CorrectionCurves | None:
        """From a :class:`~dmp_teach.workflow.TeachingSession` (its thread), or ``None``
        before its first correction."""
        result, deficient = session.correction, session.deficient
        if result is None or deficient is None:
            return None
        resulting = session.evaluation if session.evaluation is not deficient else None
        if session.state not in ("awaiting_verdict", "successful"):
            resulting = None
        return cls(
            deficient,
            session.corrective,
            modified_trajectory(result, deficient, session.robot),
            resulting,
            int(result.mark_index),
            int(result.cut_index),
        )


def write_correction_figures(
    out: Path,
    curves: CorrectionCurves,
    fk: ForwardKinematics | None = None,
    *,
    target: FloatArray | None = None,
    title: str = "",
) -> list[Path]:
    """``joints.png`` and (with forward kinematics ``fk``) ``tool_path.png`` in ``out``."""
    c = curves
    args = (c.deficient, c.corrective, c.modified, c.resulting)
    files = [
        plot_joints(
            out / "joints.png", *args, mark_index=c.mark_index, cut_index=c.cut_index, title=title
        )
    ]
    if fk is not None:
        files.append(
            plot_tool_path(
                out / "tool_path.png",
                fk,
                *args,
                mark_index=c.mark_index,
                cut_index=c.cut_index,
                target=target,
                title=title,
            )
        )
    return files


Curve = tuple[str, FloatArray, FloatArray, str]
"""(label, x (N,), y (N,), matplotlib colour)."""


def plot_curves(
    path: str | Path,
    curves: Sequence[Curve],
    points: Sequence[tuple[str, float, float, str]] = (),
    *,
    title: str = "",
    x_label: str = "",
    y_label: str = "",
    equal_aspect: bool = False,
) -> Path:
    """A few labelled curves and points on one pair of axes (the TUI's plot as a PNG)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    for label, x, y, color in curves:
        ax.plot(x, y, color=color, lw=1.4, label=label)
    for name, px, py, colour in points:
        ax.plot(px, py, "o", color=colour, ms=7, mfc="none", mew=2, label=name)
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    if equal_aspect:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="best")
    if title:
        ax.set_title(title, fontsize=10, loc="left")
    fig.tight_layout()
    return save_figure(fig, path)


# -- the correction figure of ``dmp-teach modify --plot`` -------------------------------------

#: the time panels: the trajectory the new DMP was fitted to, drawn wide and light, under the
#: DMP's rollout, narrow, dark and dashed (the rollout reproduces it, so they lie on top of
#: each other: only different widths *and* styles keep both visible)
MERGED_STYLE = {"color": "tab:purple", "lw": 4.5, "alpha": 0.35, "solid_capstyle": "butt"}
ROLLOUT_STYLE = {"color": "black", "lw": 1.0, "ls": "--"}
MERGED_LABEL = "merged $y_m$ + $y_{cr}$ (wide, light)"
ROLLOUT_LABEL = "modified DMP rollout (thin, dashed)"


def correction_figure(result: Any, deficient: Trajectory, corrective: Trajectory) -> Any:
    """The figure of one :func:`dmp_teach.dmp.correct` result (a matplotlib ``Figure``).

    Left, one panel: the paper's zoomed view (Figs. 5–6) of the two joints the correction
    changes most, as a path (one joint: over time) — deficient ``y_d``, corrective ``y_c``,
    the modified trajectory ``y_m`` + ``y_cr`` the new DMP was fitted to, its rollout, the
    automatic cut ``M`` on ``y_d`` and the operator's mark on ``y_c``. Right, **one panel per
    joint** over time: ``y_d``, the modified trajectory (wide, light) and the rollout (thin,
    dashed, dark), the junction as a vertical line.

    Parameters
    ----------
    result : dmp_teach.dmp.CorrectionResult
    deficient, corrective : Trajectory
        ``y`` of shape ``(N_d, n)`` and ``(N_c, n)``.
    """
    plt = _pyplot()
    n = deficient.n_dims
    fig = plt.figure(figsize=(13, max(5.2, 1.45 * n + 1.6)), layout="constrained")
    grid = fig.add_gridspec(n, 2, width_ratios=(1.15, 1))
    _correction_path(fig.add_subplot(grid[:, 0]), result, deficient, corrective)
    first = fig.add_subplot(grid[0, 1])
    axes = [first] + [fig.add_subplot(grid[j, 1], sharex=first) for j in range(1, n)]
    rollout = result.dmp.rollout(dt=deficient.sample_period)
    merged_t = result.merged.t - result.merged.t[0]
    t_cut = float(result.cut_time - deficient.t[0])
    for j, ax in enumerate(axes):
        ax.plot(deficient.t - deficient.t[0], deficient.y[:, j], **_DEFICIENT_THIN)
        ax.plot(merged_t, result.merged.y[:, j], label=MERGED_LABEL, **MERGED_STYLE)
        ax.plot(rollout.t, rollout.y[:, j], label=ROLLOUT_LABEL, **ROLLOUT_STYLE)
        ax.axvline(t_cut, color="tab:green", lw=1, ls=":", label="junction (cut $M$)")
        ax.set_ylabel(f"{deficient.joint_names[j]}\n[rad]", fontsize=8)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
        if j < n - 1:
            ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("each joint over time", fontsize=10, loc="left")
    axes[0].legend(fontsize=7, loc="best")
    return fig


_DEFICIENT_THIN = {"color": "tab:red", "lw": 1.0, "alpha": 0.8, "label": "deficient $y_d$"}


def _correction_path(ax: Any, result: Any, deficient: Trajectory, corrective: Trajectory) -> None:
    """The left panel of :func:`correction_figure`."""
    change = np.abs(corrective.y[-1] - deficient.y[-1]) + 1e-3 * np.ptp(corrective.y, axis=0)
    order = np.argsort(change)[::-1]
    a, b = (int(order[0]), int(order[1])) if len(order) > 1 else (0, 0)
    names = deficient.joint_names
    t0 = float(deficient.t[0])
    t_junction = float(result.cut_time) - t0
    # one joint: over time, the corrective recording shifted so its mark lies at the junction
    t_c = corrective.t - corrective.t[result.mark_index] + t_junction

    def xy(y: FloatArray, tt: FloatArray) -> tuple[FloatArray, FloatArray]:
        return (tt, y[:, a]) if a == b else (y[:, a], y[:, b])

    rollout = result.dmp.rollout(dt=deficient.sample_period)
    merged_t = result.merged.t - result.merged.t[0]
    ax.plot(*xy(deficient.y, deficient.t - t0), color="tab:red", lw=2.2, label="deficient $y_d$")
    ax.plot(*xy(corrective.y, t_c), color="tab:blue", lw=1.2, ls="--", label="corrective $y_c$")
    ax.plot(*xy(result.merged.y, merged_t), label=MERGED_LABEL, **MERGED_STYLE)
    ax.plot(*xy(rollout.y, rollout.t), label=ROLLOUT_LABEL, **ROLLOUT_STYLE)
    cut, mark = result.auto_cut_index, result.mark_index
    ax.plot(
        *xy(deficient.y[cut : cut + 1], deficient.t[cut : cut + 1] - t0),
        "o", ms=10, mfc="none", mec="tab:green", mew=2.5, label="cut $M$ (automatic, on $y_d$)",
    )  # fmt: skip
    ax.plot(
        *xy(corrective.y[mark : mark + 1], np.array([t_junction])),
        "s", ms=10, mfc="none", mec="tab:blue", mew=2.5, label="mark (operator, on $y_c$)",
    )  # fmt: skip
    if result.cut_index != result.auto_cut_index:
        k = result.cut_index
        ax.plot(
            *xy(deficient.y[k : k + 1], deficient.t[k : k + 1] - t0),
            "D", ms=9, mfc="none", mec="black", mew=2, label="cut (given)",
        )  # fmt: skip
    if a != b:  # zoom on the corrective recording and the junction, with a margin
        blend = min(len(result.y_m), max(10, int(3 * result.lam**0.25)))
        zoom = np.vstack([corrective.y, result.y_m[-blend:], deficient.y[result.cut_index :]])
        for axis, col in ((ax.set_xlim, zoom[:, a]), (ax.set_ylim, zoom[:, b])):
            pad = 0.08 * (float(np.ptp(col)) or 1e-3)
            axis(col.min() - pad, col.max() + pad)
        ax.set_xlabel(f"{names[a]} [rad]")
        ax.set_ylabel(f"{names[b]} [rad]")
    else:
        ax.set_xlabel("t [s] (the corrective recording aligned at the mark)")
        ax.set_ylabel(f"{names[a]} [rad]")
    title = "the correction, zoomed (joint space)" if a != b else "the correction"
    ax.set_title(title + (" — SUGGESTED mark" if result.suggested else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def plot_correction(
    result: Any,
    deficient: Trajectory,
    corrective: Trajectory,
    path: str | Path | IO[bytes],
    *,
    fmt: str | None = None,
) -> None:
    """Write :func:`correction_figure` to ``path`` (a file name or an open binary file, e.g.
    the staged output of ``dmp-teach modify --plot``); ``fmt`` as ``savefig``'s ``format``.

    Raises
    ------
    OutputNotWritable
        The figure cannot be written there (no figure file is left behind by this function).
    """
    fig = correction_figure(result, deficient, corrective)
    try:
        fig.savefig(path, dpi=110, format=fmt)
    except (OSError, ValueError) as exc:
        what = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        name = getattr(path, "name", path)
        raise OutputNotWritable(f"{name}: cannot write the figure ({what})") from None
    finally:
        _pyplot().close(fig)
