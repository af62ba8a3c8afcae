"""The paper-style figures (``joints.png``, ``tool_path.png``; issue 12 item 6): every mark
drawn has its legend entry, and the joint panels run 1 to 7 down the columns."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dmp_teach.dmp import correct
from dmp_teach.workflow import plots
from dmp_teach.workflow.plots import CUT_LABEL, MARK_LABEL, STYLE, modified_trajectory
from tests.dmp.conftest import scenario_a_pair

CURVE_LABELS = [str(style["label"]) for style in STYLE.values()]


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The figures the plot functions draw (kept open instead of saved)."""
    figures: list[Any] = []

    def keep(fig: Any, path: str | Path, dpi: int = 110) -> Path:
        figures.append(fig)
        return Path(path)

    monkeypatch.setattr(plots, "save_figure", keep)
    yield figures
    for fig in figures:
        plots._pyplot().close(fig)


def _correction() -> tuple[tuple[Any, ...], dict[str, int], Any]:
    """A 7-joint correction: the figure's curves (deficient, corrective, modified and, as
    the resulting motion, the deficient one again), its two separation points, the result."""
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=7)
    result = correct(deficient, corrective, mark)
    modified = modified_trajectory(result, deficient)
    marks = {"mark_index": result.mark_index, "cut_index": result.cut_index}
    return (deficient, corrective, modified, deficient), marks, result


def _legend_texts(fig: Any) -> list[str]:
    (legend,) = fig.legends
    return [text.get_text() for text in legend.get_texts()]


def test_joints_figure_has_every_mark_in_its_legend_and_panels_in_joint_order(
    drawn: list[Any], tmp_path: Path
) -> None:
    curves, marks, result = _correction()
    deficient, corrective = curves[:2]
    plots.plot_joints(tmp_path / "joints.png", *curves, **marks)
    (fig,) = drawn
    texts = _legend_texts(fig)
    for label in [*CURVE_LABELS, CUT_LABEL, MARK_LABEL]:
        assert texts.count(label) == 1, (label, texts)
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.axison]
    assert len(panels) == 7
    # reading order: down the first column, then down the second (by where they are drawn)
    ordered = sorted(panels, key=lambda ax: (ax.get_position().x0, -ax.get_position().y0))
    titles = [ax.get_title(loc="left") for ax in ordered]
    assert titles == [f"joint {j + 1}: {name}" for j, name in enumerate(deficient.joint_names)]
    # the dots sit where the correction put them: the cut on y_d, the mark on y_c
    first = ordered[0]
    dots = {line.get_label(): line for line in first.get_lines()}
    cut_t = deficient.t[result.cut_index] - deficient.t[0]
    mark_t = corrective.t[result.mark_index] - corrective.t[0]
    np.testing.assert_allclose(
        dots[CUT_LABEL].get_xydata()[0], [cut_t, deficient.y[result.cut_index, 0]]
    )
    np.testing.assert_allclose(
        dots[MARK_LABEL].get_xydata()[0], [mark_t, corrective.y[result.mark_index, 0]]
    )


def test_tool_path_figure_has_the_start_end_and_separation_points_in_its_legend(
    drawn: list[Any], tmp_path: Path
) -> None:
    curves, marks, result = _correction()
    deficient = curves[0]

    def fk(q: np.ndarray) -> np.ndarray:  # a stand-in kinematics: the first three joints
        return np.asarray(q[:, :3])

    target = np.array([0.1, 0.2, 0.3])
    plots.plot_tool_path(tmp_path / "tool_path.png", fk, *curves, **marks, target=target)
    (fig,) = drawn
    texts = _legend_texts(fig)
    wanted = [*CURVE_LABELS, "start (each path)", "end (each path)"]
    wanted += ["cut $M$ (automatic)", "separation mark", "target (hole)"]
    for label in wanted:
        assert texts.count(label) == 1, (label, texts)
    tip = 1e3 * fk(deficient.y)
    h = int(np.argmax(np.ptp(tip[:, :2], axis=0)))  # the side view's horizontal axis
    side = fig.axes[0]
    cut = {line.get_label(): line for line in side.get_lines()}["cut $M$ (automatic)"]
    np.testing.assert_allclose(cut.get_xydata()[0], tip[result.cut_index, [h, 2]])
