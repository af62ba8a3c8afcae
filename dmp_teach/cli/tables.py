"""Text tables of the CLI (``library list``, ``library trajectories``, the benchmark table), drawn
with ``rich`` (installed with textual).

On a terminal the table fits the terminal's width: every row stays one line, the flexible
columns (names, sources) are cut with ``…`` first and the others keep their full text as long as
they fit; the header is bold. Piped or redirected, the output is plain text with no colour and
no cutting (columns separated by two spaces, no trailing blanks), for ``grep`` and ``awk``;
``--json`` is the format for programs.
"""

from __future__ import annotations

import io
import shutil
import sys
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Col:
    """A column: its header, whether it may be cut to fit (``flexible``) and its alignment."""

    header: str
    flexible: bool = False
    justify: str = "left"


def render_table(
    columns: Sequence[Col], rows: Sequence[Sequence[str]], *, width: int | None, color: bool
) -> str:
    """The table as text.

    Parameters
    ----------
    columns : sequence of Col
        The columns; a column whose header and cells are all empty is left out.
    rows : sequence of sequences of str, shape (n_rows, n_columns)
        The cells (already escaped for printing).
    width : int or None
        The terminal width to fit; ``None``: no limit (nothing is cut).
    color : bool
        Bold header with ANSI escapes (a terminal).

    Returns
    -------
    str
        The lines without trailing blanks, joined by newlines (no final newline).
    """
    from rich.console import Console
    from rich.table import Table

    keep = [i for i, c in enumerate(columns) if c.header or any(r[i] for r in rows)]
    natural = {i: max([len(columns[i].header), *(len(r[i]) for r in rows)]) for i in keep}
    widths = _fit(columns, keep, natural, width)
    table = Table(
        box=None,
        pad_edge=False,
        show_edge=False,
        padding=(0, 1),
        header_style="bold" if color else "",
    )
    for i, w in widths.items():
        col = columns[i]
        table.add_column(
            col.header,
            justify=col.justify,  # type: ignore[arg-type]
            no_wrap=True,
            overflow="ellipsis",
            width=w,
        )
    for r in rows:
        table.add_row(*(r[i] for i in widths))
    console = Console(
        file=io.StringIO(),
        width=sum(widths.values()) + _GAP * (len(widths) - 1),
        color_system="standard" if color else None,
        force_terminal=color,
        no_color=not color,
        highlight=False,
        emoji=False,
        markup=False,
        legacy_windows=False,
    )
    console.print(table)
    text = console.file.getvalue()  # type: ignore[attr-defined]
    return "\n".join(line.rstrip() for line in text.splitlines())


_GAP = 2  # blanks between columns
_MIN_FLEXIBLE = 6  # a flexible column is cut down to this width, no further


def _fit(
    columns: Sequence[Col], keep: list[int], natural: dict[int, int], width: int | None
) -> dict[int, int]:
    """The width of each shown column (in order): the natural widths when they fit; else the
    flexible columns share what the others leave (at least ``_MIN_FLEXIBLE`` each); on a
    terminal too narrow even for that, columns are left out from the right (never the first)."""
    shown = list(keep)
    while True:
        fixed = sum(natural[i] for i in shown if not columns[i].flexible)
        flexible = [i for i in shown if columns[i].flexible]
        room = None if width is None else width - fixed - _GAP * (len(shown) - 1)
        wanted = sum(natural[i] for i in flexible)
        if room is None or wanted <= room:
            return {i: natural[i] for i in shown}
        if room >= _MIN_FLEXIBLE * len(flexible) or len(shown) == 1:
            out = {i: natural[i] for i in shown}
            left = max(room, _MIN_FLEXIBLE * len(flexible))
            for n, i in enumerate(sorted(flexible, key=lambda i: natural[i])):
                out[i] = min(natural[i], max(_MIN_FLEXIBLE, left // (len(flexible) - n)))
                left -= out[i]
            return out
        shown.pop()


def print_table(columns: Sequence[Col], rows: Sequence[Sequence[str]]) -> None:
    """Print :func:`render_table` fitted to the terminal (plain and uncut when piped)."""
    tty = _stdout_is_terminal()
    width = shutil.get_terminal_size((80, 24)).columns if tty else None
    print(render_table(columns, rows, width=width, color=tty))


def _stdout_is_terminal() -> bool:
    isatty = getattr(sys.stdout, "isatty", None)
    return bool(isatty and isatty())
