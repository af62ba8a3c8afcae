"""The braille plot renderer, checked against hand-computed dot positions."""

from __future__ import annotations

import numpy as np

from dmp_teach.ui.plot import Marker, Series, _segment_pixels, render_plot

BRAILLE = range(0x2800, 0x2900)


def _dots(lines: list, rows: int) -> list[str]:
    """The plot area (without header, axis line and y labels) as plain strings."""
    return [line.plain[7:] for line in lines[1 : 1 + rows]]


def test_size_and_header() -> None:
    t = np.linspace(0.0, 2.0, 50)
    lines = render_plot([Series("deficient", t, np.sin(t), "red")], [], 60, 12, title="q2")
    assert len(lines) == 12
    assert all(line.cell_len <= 60 for line in lines)
    assert lines[0].plain.startswith("q2")
    assert "deficient" in lines[0].plain
    assert "0.0 s" in lines[-1].plain and "2.0 s" in lines[-1].plain


def test_horizontal_line_fills_one_row_of_dots() -> None:
    # y constant: the range is padded symmetrically, so the line sits in the middle pixel row.
    t = np.linspace(0.0, 1.0, 200)
    width, height = 28, 6  # 20 plot columns, 4 plot rows -> 40 x 16 pixels
    lines = render_plot([Series("flat", t, np.full(200, 0.3), "red")], [], width, height)
    area = _dots(lines, 4)
    # pixel row round(0.5 * 15) = 8 -> terminal row 2, dot row 0 (bits 0x01 | 0x08 = ⠉)
    assert area[2] == "⠉" * 20
    assert area[0].strip() == area[1].strip() == area[3].strip() == ""


def test_diagonal_goes_from_bottom_left_to_top_right() -> None:
    t = np.linspace(0.0, 1.0, 100)
    lines = render_plot([Series("ramp", t, t, "red")], [], 28, 6)
    area = _dots(lines, 4)
    # top row: dots only at the right end; bottom row: only at the left end
    assert area[0].rstrip()[-1] != " " and area[0][0] == " "
    assert area[3][0] != " " and area[3].rstrip() == area[3][: len(area[3].rstrip())]
    assert area[3].rstrip().__len__() < 10


def test_marker_drawn_on_top_at_its_cell() -> None:
    t = np.linspace(0.0, 1.0, 100)
    marker = Marker("mark", 1.0, 1.0, "yellow", "◆")
    lines = render_plot([Series("ramp", t, t, "red")], [marker], 28, 6)
    area = _dots(lines, 4)
    assert area[0].rstrip().endswith("◆")
    assert "mark" in lines[0].plain


def test_later_series_owns_shared_cells() -> None:
    t = np.linspace(0.0, 1.0, 50)
    a = Series("a", t, np.zeros(50), "red")
    b = Series("b", t, np.zeros(50), "green")
    lines = render_plot([a, b], [], 28, 6)
    row = lines[3]
    styles = {str(span.style) for span in row.spans if row.plain[span.start] in "⠉"}
    assert styles == {"green"}


def test_empty_shows_message() -> None:
    lines = render_plot([], [], 50, 8, empty_message="press d")
    assert any("press d" in line.plain for line in lines)
    assert len(lines) == 8


def test_tiny_sizes_do_not_fail() -> None:
    t = np.linspace(0.0, 1.0, 10)
    for w, h in [(1, 1), (5, 2), (9, 3), (200, 60)]:
        lines = render_plot([Series("s", t, t, "red")], [], w, h)
        assert len(lines) == h


def test_nan_samples_are_skipped() -> None:
    t = np.linspace(0.0, 1.0, 10)
    y = t.copy()
    y[3] = np.nan
    lines = render_plot([Series("s", t, y, "red")], [], 40, 8)
    assert len(lines) == 8


def test_segment_pixels_are_connected() -> None:
    px = np.array([0, 10, 10, 3])
    py = np.array([0, 4, 12, 12])
    xs, ys = _segment_pixels(px, py)
    steps = np.maximum(np.abs(np.diff(xs)), np.abs(np.diff(ys)))
    assert steps.max() <= 1
    assert (xs[0], ys[0]) == (0, 0) and (xs[-1], ys[-1]) == (3, 12)


def test_long_series_draws_the_same_dots_as_the_full_polyline() -> None:
    from dmp_teach.ui import plot

    rng = np.random.default_rng(0)
    t = np.arange(20000) / 250.0
    y = np.cumsum(rng.normal(0, 0.01, 20000))
    fast = render_plot([Series("s", t, y, "red")], [], 80, 20)
    original = plot._column_envelope
    try:
        plot._column_envelope = lambda px, py, w: (px, py)  # type: ignore[assignment]
        full = render_plot([Series("s", t, y, "red")], [], 80, 20)
    finally:
        plot._column_envelope = original  # type: ignore[assignment]
    assert [line.plain for line in fast] == [line.plain for line in full]
