"""CSV files of joint trajectories (format ``dmp-teach/csv`` version 1, see ``docs/formats.md``).

A header row, first column ``t`` (seconds), then one column per joint named in the header;
one sample per row; comma separated; ``#`` lines before the header are comments. Values are
written with ``repr`` precision (17 significant digits) so a file round-trips exactly.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory, TrajectoryKind
from dmp_teach.errors import InvalidTrajectory


def read_csv(path: str | Path, kind: TrajectoryKind = "demonstration") -> Trajectory:
    """Read a trajectory CSV file.

    Parameters
    ----------
    path : str or Path
    kind : str
        The trajectory kind to label it with.

    Returns
    -------
    Trajectory
        ``t`` shape (N,), ``y`` shape (N, n_joints), joint names from the header.

    Raises
    ------
    InvalidTrajectory
        Missing/unreadable file, bad header, ragged rows, non-numeric cells (with row and
        column), and everything :class:`Trajectory` rejects.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InvalidTrajectory(f"{p}: no such file") from None
    except IsADirectoryError:
        raise InvalidTrajectory(f"{p}: is a directory, not a CSV file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidTrajectory(f"{p}: cannot read ({exc})") from None
    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))]
    rows = [(n, r) for n, r in rows if r and any(c.strip() for c in r)]
    while rows and rows[0][1][0].lstrip().startswith("#"):
        rows.pop(0)
    if not rows:
        raise InvalidTrajectory(f"{p}: empty file; expected a header 't,<joint>,...' and samples")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    if len(header) == 1:
        sep = next((c for c in (";", "\t", "|") if c in header[0]), None)
        if sep is not None:
            raise InvalidTrajectory(
                f"{p}: line {header_line}: columns are separated by {sep!r}; dmp-teach CSV files "
                "use commas (t,<joint>,...) and '.' as the decimal point"
            )
    if header[0] != "t":
        raise InvalidTrajectory(
            f"{p}: line {header_line}: the header must start with 't' (time in seconds), "
            f"got {header[0]!r}"
        )
    names = header[1:]
    if not names:
        raise InvalidTrajectory(f"{p}: the header has no joint columns after 't'")
    if any(not n for n in names):
        where = " (a trailing comma?)" if not names[-1] else ""
        raise InvalidTrajectory(f"{p}: line {header_line}: empty joint name in the header{where}")
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InvalidTrajectory(f"{p}: line {header_line}: joint name {dup!r} appears twice")
    data = np.empty((len(rows) - 1, len(header)))
    for i, (line, row) in enumerate(rows[1:]):
        if len(row) != len(header):
            raise InvalidTrajectory(
                f"{p}: line {line}: {len(row)} values but the header has {len(header)} columns"
            )
        for j, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                raise InvalidTrajectory(
                    f"{p}: line {line}, column {j + 1} ({header[j]}): {cell.strip()!r} is not a "
                    "number"
                ) from None
            if not math.isfinite(v):
                raise InvalidTrajectory(
                    f"{p}: line {line}, column {j + 1} ({header[j]}): value {cell.strip()!r} is "
                    "not finite"
                )
            data[i, j] = v
    if data.shape[0] == 0:
        raise InvalidTrajectory(f"{p}: no samples after the header")
    steps = np.diff(data[:, 0])
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        (prev_line, _), (line, _) = rows[k + 1], rows[k + 2]
        raise InvalidTrajectory(
            f"{p}: line {line}: time {data[k + 1, 0]:.6g} does not come after "
            f"{data[k, 0]:.6g} (line {prev_line}); t must be strictly increasing"
        )
    try:
        return Trajectory(data[:, 0], data[:, 1:], tuple(names), kind)
    except InvalidTrajectory as exc:
        raise InvalidTrajectory(f"{p}: {exc}") from None


def write_csv(path: str | Path, traj: Trajectory) -> None:
    """Write ``traj`` (positions only) as a trajectory CSV file with exact float values."""
    p = Path(path)
    lines = [",".join(["t", *traj.joint_names])]
    data = np.column_stack([traj.t, traj.y])
    lines.extend(",".join(repr(float(v)) for v in row) for row in data)
    try:
        p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    except OSError as exc:
        raise InvalidTrajectory(f"{p}: cannot write ({exc.strerror or exc})") from None
