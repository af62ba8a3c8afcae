"""CSV files of joint trajectories (format ``dmp-teach/csv`` version 1, see ``docs/formats.md``).

A header row, first column ``t`` (seconds), then one column per joint named in the header;
one sample per row; comma separated; ``#`` lines before the header are comments. Values are
written with ``repr`` precision (17 significant digits) so a file round-trips exactly.
"""

from __future__ import annotations

import csv
import math
from array import array
from pathlib import Path
from typing import IO, Any

import numpy as np

from dmp_teach.dmp.trajectory import RECORDING_LIMITS, Trajectory, TrajectoryKind
from dmp_teach.errors import InvalidTrajectory
from dmp_teach.fsutil import write_atomic

MAX_CSV_BYTES = 128 * 2**20
"""Largest CSV file read unless forced (128 MiB; 250 000 rows of 8 columns take ~45 MB)."""


def read_csv(
    path: str | Path, kind: TrajectoryKind = "demonstration", *, force: bool = False
) -> Trajectory:
    """Read a trajectory CSV file, streaming (memory: 8 bytes per value).

    Parameters
    ----------
    path : str or Path
    kind : str
        The trajectory kind to label it with.
    force : bool
        Read files larger than :data:`MAX_CSV_BYTES` or with more rows / values than
        :data:`~dmp_teach.dmp.trajectory.RECORDING_LIMITS` allows.

    Returns
    -------
    Trajectory
        ``t`` shape (N,), ``y`` shape (N, n_joints), joint names from the header.

    Raises
    ------
    InvalidTrajectory
        Missing/unreadable/too large file, bad header, ragged rows, non-numeric cells (with
        row and column), a cell over 131072 characters, and everything :class:`Trajectory`
        rejects.
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if not force and p.is_file() and size > MAX_CSV_BYTES:
            raise InvalidTrajectory(
                f"{p}: {size / 2**20:.0f} MiB is larger than the {MAX_CSV_BYTES // 2**20} MiB "
                "accepted for a recording (limits: docs/limits.md)",
                param="force",
            )
        with p.open(encoding="utf-8-sig", newline="") as fh:
            reader = csv.reader(fh)
            try:
                return _parse(p, reader, kind, force)
            except csv.Error as exc:  # e.g. a cell over csv.field_size_limit() characters
                raise InvalidTrajectory(
                    f"{p}: line {reader.line_num}: not a trajectory CSV ({exc})"
                ) from None
    except FileNotFoundError:
        raise InvalidTrajectory(f"{p}: no such file") from None
    except IsADirectoryError:
        raise InvalidTrajectory(f"{p}: is a directory, not a CSV file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidTrajectory(f"{p}: cannot read ({exc})") from None


def _header(p: Path, reader: Any) -> tuple[int, list[str]]:
    """The header row (line number, cells) after blank and ``#`` comment lines."""
    for row in reader:
        if not row or not any(c.strip() for c in row):
            continue
        if row[0].lstrip().startswith("#"):
            continue
        return reader.line_num, [h.strip() for h in row]
    raise InvalidTrajectory(f"{p}: empty file; expected a header 't,<joint>,...' and samples")


def _check_header(p: Path, header_line: int, header: list[str]) -> list[str]:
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
            f"got {header[0][:40]!r}"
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
    return names


def _parse(p: Path, reader: Any, kind: TrajectoryKind, force: bool) -> Trajectory:
    """Header and samples from ``reader`` (a ``csv.reader``), checked cell by cell."""
    header_line, header = _header(p, reader)
    names = _check_header(p, header_line, header)
    width = len(header)
    lim = RECORDING_LIMITS
    max_rows = min(lim.max_grid_samples, lim.max_grid_values // max(width - 1, 1))
    if not force and width - 1 > lim.max_joints:
        raise InvalidTrajectory(
            f"{p}: {width - 1} joint columns; at most {lim.max_joints} are accepted "
            "(limits: docs/limits.md)",
            param="force",
        )
    values = array("d")
    lines: list[int] = []
    for row in reader:
        if not row or not any(c.strip() for c in row):
            continue
        line = reader.line_num
        if len(row) != width:
            raise InvalidTrajectory(
                f"{p}: line {line}: {len(row)} values but the header has {width} columns"
            )
        if not force and len(lines) >= max_rows:
            raise InvalidTrajectory(
                f"{p}: more than {max_rows} samples of {width - 1} joints; at most "
                f"{lim.max_grid_samples} samples and {lim.max_grid_values} values are accepted "
                "(limits: docs/limits.md)",
                param="force",
            )
        for j, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                raise InvalidTrajectory(
                    f"{p}: line {line}, column {j + 1} ({header[j][:40]}): {cell.strip()[:40]!r} "
                    "is not a number"
                ) from None
            if not math.isfinite(v):
                raise InvalidTrajectory(
                    f"{p}: line {line}, column {j + 1} ({header[j][:40]}): value "
                    f"{cell.strip()[:40]!r} is not finite"
                )
            values.append(v)
        lines.append(line)
    if not lines:
        raise InvalidTrajectory(f"{p}: no samples after the header")
    data = np.frombuffer(values, dtype=float).reshape(len(lines), width)
    steps = np.diff(data[:, 0])
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        raise InvalidTrajectory(
            f"{p}: line {lines[k + 1]}: time {data[k + 1, 0]:.6g} does not come after "
            f"{data[k, 0]:.6g} (line {lines[k]}); t must be strictly increasing"
        )
    try:
        return Trajectory(data[:, 0].copy(), data[:, 1:].copy(), tuple(names), kind)
    except InvalidTrajectory as exc:
        raise InvalidTrajectory(f"{p}: {exc}") from None


def csv_bytes_estimate(n_samples: float, n_dims: int) -> float:
    """About how many bytes :func:`write_csv` writes for ``n_samples x n_dims`` (22 bytes a
    value: 17 significant digits, sign, point, exponent, comma)."""
    return float(n_samples) * (n_dims + 1) * 22.0


def write_csv(path: str | Path, traj: Trajectory, *, force: bool = False) -> None:
    """Write ``traj`` (positions only) as a trajectory CSV file with exact float values.

    The file is replaced whole (temporary file, fsync, rename; see :mod:`dmp_teach.fsutil`),
    streamed in blocks of rows; a symlink or (unless ``force``) a read-only file is refused.

    Raises
    ------
    OutputNotWritable
        The path is refused or the write failed (e.g. the disk is full: the old file stays).
    """
    write_atomic(path, lambda fh: write_rows(fh, traj), force=force)


def write_rows(fh: IO[bytes], traj: Trajectory, block: int = 4096) -> None:
    """Write ``traj`` as CSV text (header, then ``block`` rows at a time) to ``fh``."""
    fh.write((",".join(["t", *traj.joint_names]) + "\n").encode("utf-8"))
    for start in range(0, traj.n_samples, block):
        stop = start + block
        rows = np.column_stack([traj.t[start:stop], traj.y[start:stop]]).tolist()
        fh.write("".join(",".join(map(repr, r)) + "\n" for r in rows).encode("ascii"))
