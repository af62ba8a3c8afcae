"""The figure of ``dmp-teach modify --plot``: one time panel per joint, the merged trajectory
and the rollout told apart by width *and* style, a legend that matches the lines, the two
separation points where the correction put them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import correct
from dmp_teach.workflow.plots import (
    MERGED_LABEL,
    ROLLOUT_LABEL,
    correction_figure,
    plot_correction,
)
from tests.dmp.conftest import scenario_a_pair


@pytest.mark.parametrize("n_dims", [2, 7])
def test_one_panel_per_joint_and_lines_told_apart(n_dims: int, tmp_path: Path) -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=n_dims)
    result = correct(deficient, corrective, mark)
    fig = correction_figure(result, deficient, corrective)
    try:
        path_panel, *joint_panels = fig.axes
        assert len(joint_panels) == n_dims  # the path panel, then one per joint
        for j, ax in enumerate(joint_panels):
            lines = {line.get_label(): line for line in ax.get_lines()}
            merged, rollout = lines[MERGED_LABEL], lines[ROLLOUT_LABEL]
            assert merged.get_linewidth() >= 3 * rollout.get_linewidth()
            assert merged.get_linestyle() == "-" and rollout.get_linestyle() == "--"
            assert merged.get_color() != rollout.get_color()
            np.testing.assert_allclose(merged.get_ydata(), result.merged.y[:, j])
        # the legend shows the lines as they are drawn (same widths and styles)
        legend = joint_panels[0].get_legend()
        texts = [t.get_text() for t in legend.get_texts()]
        shown = dict(zip(texts, legend.get_lines(), strict=True))
        for label in (MERGED_LABEL, ROLLOUT_LABEL):
            drawn = {line.get_label(): line for line in joint_panels[0].get_lines()}[label]
            assert shown[label].get_linewidth() == drawn.get_linewidth()
            assert shown[label].get_linestyle() == drawn.get_linestyle()
        # the cut M on y_d and the mark on y_c, at the samples the correction chose
        points = {line.get_label(): line for line in path_panel.get_lines()}
        cut = points["cut $M$ (automatic, on $y_d$)"]
        mark_point = points["mark (operator, on $y_c$)"]
        labels = [t.get_text() for t in path_panel.get_legend().get_texts()]
        assert cut.get_label() in labels and mark_point.get_label() in labels
        names = list(deficient.joint_names)
        a = names.index(path_panel.get_xlabel().split()[0])  # the two joints drawn
        b = names.index(path_panel.get_ylabel().split()[0])
        y_cut, y_mark = deficient.y[result.auto_cut_index], corrective.y[result.mark_index]
        assert (cut.get_xdata()[0], cut.get_ydata()[0]) == (y_cut[a], y_cut[b])
        assert (mark_point.get_xdata()[0], mark_point.get_ydata()[0]) == (y_mark[a], y_mark[b])
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    out = tmp_path / "fig.png"
    plot_correction(result, deficient, corrective, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
