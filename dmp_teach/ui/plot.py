"""A terminal line plot drawn with braille characters (2 x 4 dots per cell).

:func:`render_plot` is a pure function from data to Rich text lines (tested directly);
:class:`TrajectoryPlot` is the Textual widget that shows it at its current size.

Several series share one pair of axes. Each terminal cell holds the dots of every series that
passes through it; its colour is that of the series drawn *last* (so later series in the list
have priority). Markers (separation points) are drawn on top as a symbol.
"""

from __future__ import annotations

import itertools
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from rich.text import Text
from textual.widget import Widget

FloatArray = NDArray[np.float64]

# Braille dot bit for (column 0..1, row 0..3) inside a cell.
_DOT_BITS = np.array([[0x01, 0x02, 0x04, 0x40], [0x08, 0x10, 0x20, 0x80]], dtype=np.uint8)
_BRAILLE_BASE = 0x2800
_Y_LABEL_WIDTH = 7


@dataclass(frozen=True, eq=False)
class Series:
    """One curve.

    Parameters
    ----------
    label : str
        Shown in the legend.
    t, y : array, shape (n_samples,)
        Abscissa (s) and ordinate (rad) of the samples, in drawing order.
    style : str
        Rich style (a colour) of the dots and legend entry.
    """

    label: str
    t: FloatArray
    y: FloatArray
    style: str


@dataclass(frozen=True)
class Marker:
    """A labelled point drawn on top of the curves (e.g. a separation point)."""

    label: str
    t: float
    y: float
    style: str
    symbol: str = "◆"


def _finite_range(values: list[FloatArray]) -> tuple[float, float] | None:
    finite = [v[np.isfinite(v)] for v in values if v.size]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    lo = float(min(v.min() for v in finite))
    hi = float(max(v.max() for v in finite))
    return lo, hi


def _pad_range(
    lo: float, hi: float, rel: float = 0.05, min_span: float = 1e-3
) -> tuple[float, float]:
    span = hi - lo
    if span < min_span:
        mid = 0.5 * (lo + hi)
        return mid - 0.5 * min_span, mid + 0.5 * min_span
    return lo - rel * span, hi + rel * span


def _segment_pixels(
    px: NDArray[np.int64], py: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """All pixels on the polyline through ``(px, py)`` (straight segments, inclusive)."""
    if px.size == 1:
        return px, py
    dx = np.diff(px)
    dy = np.diff(py)
    steps = np.maximum(np.maximum(np.abs(dx), np.abs(dy)), 1)
    seg = np.repeat(np.arange(dx.size), steps)
    # Position of each generated pixel inside its segment, 0 <= frac < 1.
    starts = np.cumsum(steps) - steps
    frac = (np.arange(seg.size) - starts[seg]) / steps[seg]
    xs = np.rint(px[seg] + frac * dx[seg]).astype(np.int64)
    ys = np.rint(py[seg] + frac * dy[seg]).astype(np.int64)
    return np.concatenate([xs, px[-1:]]), np.concatenate([ys, py[-1:]])


def _column_envelope(
    px: NDArray[np.int64], py: NDArray[np.int64], px_w: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Fewer points, same picture: for a long series whose ``px`` never decreases, each pixel
    column's run of points becomes first -> min -> max -> last (the drawn dots are identical)."""
    if px.size <= 4 * px_w or np.any(np.diff(px) < 0):
        return px, py
    starts = np.flatnonzero(np.r_[True, px[1:] != px[:-1]])
    ends = np.r_[starts[1:] - 1, px.size - 1]
    cols = px[starts]
    ys = np.stack(
        [py[starts], np.minimum.reduceat(py, starts), np.maximum.reduceat(py, starts), py[ends]],
        axis=1,
    )
    return np.repeat(cols, 4), ys.ravel()


def _legend(
    title: str, series: Sequence[Series], markers: Sequence[Marker], width: int, max_lines: int
) -> list[Text]:
    """The title and one legend entry per series and marker, flowed onto as many lines as
    they need (at most ``max_lines``; an entry never breaks across lines)."""
    entries = [Text(title, style="bold")] if title else []
    for s in series:
        entries.append(Text.assemble(("━ ", s.style), s.label))
    for m in markers:
        entries.append(Text.assemble((m.symbol + " ", m.style), m.label))
    lines = [Text()]
    for entry in entries:
        line = lines[-1]
        gap = 1 if line.cell_len else 0
        if line.cell_len and line.cell_len + gap + entry.cell_len > width:
            if len(lines) == max_lines:
                break
            lines.append(Text())
            line, gap = lines[-1], 0
        line.append(" " * gap)
        line.append_text(entry)
    for line in lines:
        line.truncate(width)
    return lines


def legend_lines(
    title: str, series: Sequence[Series], markers: Sequence[Marker], width: int, height: int
) -> list[Text]:
    """The first lines of :func:`render_plot`'s picture of ``width`` x ``height`` cells: the
    title and legend (at most a third of the rows, after the axis)."""
    return _legend(title, series, markers, width, max_lines=max(1, (height - 4) // 3))


def render_plot(
    series: Sequence[Series],
    markers: Sequence[Marker],
    width: int,
    height: int,
    *,
    title: str = "",
    empty_message: str = "nothing recorded yet",
    x_unit: str = "s",
    y_decimals: int = 2,
    min_span: tuple[float, float] = (1e-9, 1e-3),
) -> list[Text]:
    """Draw ``series`` and ``markers`` into ``height`` lines of ``width`` cells.

    Layout: the first line(s) hold the title and legend (flowed onto more lines in a narrow
    plot), the last line the time axis, and the rows between are the plot area with y-axis
    labels on the left.

    Parameters
    ----------
    series : sequence of Series
        Curves, drawn in order (later ones win a shared cell's colour).
    markers : sequence of Marker
        Points drawn on top of the curves.
    width, height : int
        Size in terminal cells.
    x_unit : str
        Unit printed on the horizontal axis (``"s"`` for time plots).
    y_decimals : int
        Decimals of the vertical axis labels.
    min_span : (float, float)
        Smallest horizontal and vertical axis ranges, so that a nearly still signal is not
        magnified into noise.

    Returns
    -------
    list of rich.text.Text, length ``height``
    """
    width = max(int(width), 1)
    height = max(int(height), 1)
    lines = legend_lines(title, series, markers, width, height)
    rows = height - 1 - len(lines)
    cols = width - _Y_LABEL_WIDTH - 1
    if rows < 2 or cols < 4:
        return (lines + [Text("")] * height)[:height]
    t_range = _finite_range([s.t for s in series] + [np.array([m.t]) for m in markers])
    y_range = _finite_range([s.y for s in series] + [np.array([m.y]) for m in markers])
    if t_range is None or y_range is None:
        body = [Text("") for _ in range(rows + 1)]
        message = textwrap.wrap(empty_message, width) or [""]
        top = max(0, (rows - len(message)) // 2)
        for k, text in enumerate(message[: rows + 1 - top]):
            body[top + k] = Text(text.center(width).rstrip(), style="dim")
        return lines + body
    t0, t1 = t_range
    if t1 - t0 < min_span[0]:
        mid = 0.5 * (t0 + t1)
        t0, t1 = mid - 0.5 * max(min_span[0], 1e-9), mid + 0.5 * max(min_span[0], 1e-9)
        if t1 - t0 < 1e-9:
            t1 = t0 + 1.0
    y0, y1 = _pad_range(*y_range, min_span=min_span[1])
    px_w, px_h = 2 * cols, 4 * rows

    def to_px(t: FloatArray, y: FloatArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        px = np.clip(np.rint((t - t0) / (t1 - t0) * (px_w - 1)), 0, px_w - 1).astype(np.int64)
        py = np.clip(np.rint((y1 - y) / (y1 - y0) * (px_h - 1)), 0, px_h - 1).astype(np.int64)
        return px, py

    bits = np.zeros((rows, cols), dtype=np.uint8)
    owner = np.full((rows, cols), -1, dtype=np.int64)
    for k, s in enumerate(series):
        ok = np.isfinite(s.t) & np.isfinite(s.y)
        if not np.any(ok):
            continue
        px, py = to_px(s.t[ok], s.y[ok])
        px, py = _column_envelope(px, py, px_w)
        xs, ys = _segment_pixels(px, py)
        cx, cy = xs // 2, ys // 4
        np.bitwise_or.at(bits, (cy, cx), _DOT_BITS[xs % 2, ys % 4])
        owner[cy, cx] = k
    marks: dict[tuple[int, int], Marker] = {}
    for m in markers:
        if np.isfinite(m.t) and np.isfinite(m.y):
            mx, my = to_px(np.array([m.t]), np.array([m.y]))
            marks[(int(my[0]) // 4, int(mx[0]) // 2)] = m
    label_rows = {0: y1, rows - 1: y0, (rows - 1) // 2: 0.5 * (y0 + y1)}
    for r in range(rows):
        line = Text()
        if r in label_rows:
            label = f"{label_rows[r]:+{_Y_LABEL_WIDTH - 1}.{y_decimals}f}"
            line.append(label[-(_Y_LABEL_WIDTH - 1) :], style="dim")
        else:
            line.append(" " * (_Y_LABEL_WIDTH - 1))
        line.append("┤" if r in label_rows else "│", style="dim")
        chars = [chr(_BRAILLE_BASE + int(b)) if b else " " for b in bits[r]]
        styles = [series[k].style if k >= 0 else "" for k in owner[r]]
        for (mr, mc), mark in marks.items():
            if mr == r:
                chars[mc], styles[mc] = mark.symbol, mark.style
        for style, run in itertools.groupby(zip(chars, styles, strict=True), key=lambda cs: cs[1]):
            line.append("".join(ch for ch, _ in run), style=style or None)
        lines.append(line)
    axis = Text(" " * (_Y_LABEL_WIDTH - 1) + "└", style="dim")
    left, right = f"{t0:.1f} {x_unit}", f"{t1:.1f} {x_unit}"
    centre = f"{0.5 * (t0 + t1):.1f}"
    fill = cols - len(left) - len(right)
    if fill > len(centre) + 2:
        pad_l = (fill - len(centre)) // 2
        axis.append(
            left + " " * pad_l + centre + " " * (fill - len(centre) - pad_l) + right, style="dim"
        )
    else:
        axis.append((left + " " * max(fill, 1) + right)[:cols], style="dim")
    lines.append(axis)
    return lines[:height]


class TrajectoryPlot(Widget):
    """A braille line plot of a few series; call :meth:`set_data` to change what it shows."""

    DEFAULT_CSS = """
    TrajectoryPlot {
        height: 1fr;
        min-height: 6;
    }
    """

    def __init__(
        self, *, name: str | None = None, id: str | None = None, classes: str | None = None
    ) -> None:
        super().__init__(name=name, id=id, classes=classes)
        self._series: tuple[Series, ...] = ()
        self._markers: tuple[Marker, ...] = ()
        self._title = ""
        self._empty = "nothing recorded yet"
        self._x_unit = "s"
        self._y_decimals = 2
        self._min_span = (1e-9, 1e-3)

    @property
    def series(self) -> tuple[Series, ...]:
        """The series currently shown."""
        return self._series

    @property
    def markers(self) -> tuple[Marker, ...]:
        """The markers currently shown."""
        return self._markers

    def set_data(
        self,
        series: Sequence[Series],
        markers: Sequence[Marker] = (),
        *,
        title: str = "",
        empty_message: str = "nothing recorded yet",
        x_unit: str = "s",
        y_decimals: int = 2,
        min_span: tuple[float, float] = (1e-9, 1e-3),
    ) -> None:
        """Replace the plotted data and repaint."""
        self._series = tuple(series)
        self._markers = tuple(markers)
        self._title = title
        self._empty = empty_message
        self._x_unit = x_unit
        self._y_decimals = y_decimals
        self._min_span = min_span
        self.refresh()

    def legend_lines(self) -> list[Text]:
        """The title and legend lines as drawn now, from the top of the content area."""
        width, height = (max(int(n), 1) for n in self.content_size)
        return legend_lines(self._title, self._series, self._markers, width, height)[:height]

    def render(self) -> Text:
        width, height = self.content_size
        lines = render_plot(
            self._series,
            self._markers,
            width,
            height,
            title=self._title,
            empty_message=self._empty,
            x_unit=self._x_unit,
            y_decimals=self._y_decimals,
            min_span=self._min_span,
        )
        return Text("\n").join(lines)
