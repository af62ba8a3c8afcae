"""Helpers shared by the CLI subcommand modules."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory, TrajectoryKind
from dmp_teach.errors import DmpTeachError, InvalidTrajectory, OutputNotWritable
from dmp_teach.fsutil import check_output_path, write_atomic
from dmp_teach.storage import DB_ENV_VAR

#: What ``--db`` takes (every command, the TUI, the demo).
DB_HELP = (
    "the library: a database file (the same as sqlite:///FILE), or a library on a PostgreSQL "
    f"server, postgresql://USER@HOST/DBNAME (default: ${DB_ENV_VAR}, else a file in the user "
    "data directory)"
)


def add_db_option(parser: argparse.ArgumentParser) -> None:
    """``--db PATH|URL``: the library (default: $DMP_TEACH_DB, else the user data dir)."""
    parser.add_argument(
        "--db",
        metavar="PATH|URL",
        default=None,
        help=DB_HELP,
    )
    # storage errors about the library file name the Library parameter `path` (or `db`)
    flags = dict(parser.get_default("param_flags") or {})
    defaulted = set(parser.get_default("flags_with_a_default") or ())
    parser.set_defaults(
        param_flags={**flags, "path": "--db", "db": "--db"},
        flags_with_a_default=defaulted | {"--db"},  # no --db: $DMP_TEACH_DB or the user's own
    )


def add_robot_options(
    parser: argparse.ArgumentParser, *, dest_prefix: str = "", skip: tuple[str, ...] = ()
) -> None:
    """``--robot NAME`` (default ``sim``) and every registered driver's options (``--scenario``,
    ``--host`` ...; see :mod:`dmp_teach.robots`), except the parameters in ``skip``.

    ``dest_prefix`` keeps the root parser's (the TUI's) options apart from a subcommand's;
    :func:`robot_from_args` reads them back. The drivers' modules are not imported.
    """
    from dmp_teach.robots import DEFAULT_ROBOT, drivers

    registered = drivers()
    group = parser.add_argument_group("robot")
    group.add_argument(
        "--robot",
        dest=f"{dest_prefix}robot",
        choices=sorted(registered),
        default=DEFAULT_ROBOT,
        metavar="NAME",
        help="which robot: " + "; ".join(f"{d.name} = {d.summary}" for d in registered.values()),
    )
    flags: dict[str, str] = {"robot": "--robot"}
    for entry in registered.values():
        for option in entry.options:
            if option.param in skip or option.param in flags:
                continue
            flag = "--" + option.param.replace("_", "-")
            flags[option.param] = flag
            group.add_argument(
                flag,
                dest=dest_prefix + option.param,
                type=option.type,
                choices=tuple(option.choices()) if option.choices is not None else None,
                default=option.default,
                metavar=option.metavar,
                help=option.help,
            )
    parser.set_defaults(robot_dest_prefix=dest_prefix)
    if dest_prefix:  # the option's dest is not the parameter's name: say which flag sets it
        parser.set_defaults(param_flags=flags)


def robot_from_args(
    args: argparse.Namespace, *, dest_prefix: str | None = None
) -> tuple[str, dict[str, Any]]:
    """The robot name and its driver's options from :func:`add_robot_options`' options.

    ``dest_prefix`` defaults to the one :func:`add_robot_options` recorded. Options missing
    from ``args`` count as not given. Raises :class:`DmpTeachError` (``param=`` the option)
    when an option of another robot is given (``--host`` with ``--robot sim``).
    """
    from dmp_teach.robots import DEFAULT_ROBOT, driver, drivers

    prefix = getattr(args, "robot_dest_prefix", "") if dest_prefix is None else dest_prefix
    name = str(getattr(args, f"{prefix}robot", None) or DEFAULT_ROBOT)
    chosen = {option.param for option in driver(name).options}
    options: dict[str, Any] = {}
    for entry in drivers().values():
        for option in entry.options:
            value = getattr(args, prefix + option.param, None)
            if value is None or option.param in options:
                continue
            if option.param not in chosen:
                flag = "--" + option.param.replace("_", "-")
                raise DmpTeachError(
                    f"{flag} is an option of the {entry.name} robot, not of {name}; leave it "
                    "out or choose that robot",
                    param=option.param,
                )
            options[option.param] = value
    return name, options


def parse_floats(text: str, what: str) -> np.ndarray:
    """Parse ``"0.1,0.2,-0.3"`` into a float array; a clear error names ``what``."""
    try:
        values = [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError as exc:
        raise DmpTeachError(
            f"{what} must be comma-separated numbers like 0.1,-0.2,0.3 (got {text!r})"
        ) from exc
    if not values:
        raise DmpTeachError(f"{what} is empty; give comma-separated numbers like 0.1,-0.2")
    bad = [v for v in values if not math.isfinite(v)]
    if bad:
        raise DmpTeachError(f"{what} must be finite numbers, got {bad[0]!r} in {text!r}")
    return np.asarray(values, dtype=float)


_NUMBER_LIST = re.compile(r"^-\.?\d[\d.eE+\-, ]*$")


def formulation_type(text: str) -> str:
    """argparse type of ``--formulation``: a registered id or alias, as the registered id."""
    from dmp_teach.dmp.formulations import resolve_formulation
    from dmp_teach.errors import InvalidParameters

    try:
        return resolve_formulation(text)
    except InvalidParameters as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: ``--formulation`` of the commands that run a teaching session (demo, the TUI, experiment)
SESSION_FORMULATION_HELP = (
    "the formulation of the DMPs the session fits: 'joint' (default: the paper's joint DMP) or "
    "'cartesian' (tool position + unit quaternion, fitted to the forward kinematics of the "
    "lead-through and executed through the arm's inverse kinematics; docs/cli.md)"
)


def accept_negative_values(parser: argparse.ArgumentParser) -> None:
    """Let option values that start with a negative number (``--goal -0.5,0.2``) through.

    argparse takes a word that starts with ``-`` for an option unless it is a plain negative
    number (``-0.5``); a comma-separated list of numbers is a value too. (Only valid while the
    parser has no option that looks like a negative number, as none of ours do.)
    """
    parser._negative_number_matcher = _NUMBER_LIST


def _number_type(
    convert: Callable[[str], Any], ok: Callable[[Any], bool], noun: str, expected: str
) -> Callable[[str], Any]:
    """An argparse ``type=``: ``convert(text)`` that must satisfy ``ok`` (else a clear usage
    error: ``expected <expected>, got '<text>'``)."""

    def parse(text: str) -> Any:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {noun}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return parse


positive_float = _number_type(
    float, lambda v: math.isfinite(v) and v > 0, "a number", "a positive number"
)
"""argparse type: a finite number > 0 (durations, sample periods)."""
nonneg_float = _number_type(
    float, lambda v: math.isfinite(v) and v >= 0, "a number", "a number >= 0"
)
"""argparse type: a finite number >= 0 (smoothing weights)."""
finite_float = _number_type(float, math.isfinite, "a number", "a finite number")
"""argparse type: any finite number (times)."""
positive_int = _number_type(int, lambda v: v >= 1, "a whole number", "a positive whole number")
"""argparse type: a whole number >= 1 (basis counts, trials)."""
nonneg_int = _number_type(int, lambda v: v >= 0, "a whole number", "a whole number >= 0")
"""argparse type: a whole number >= 0 (seeds)."""


MAX_JSON_BYTES = 64 * 2**20
"""Largest JSON input read (64 MiB): a DMP of 2000 bases x 50 joints is ~2.5 MB."""


def read_json_file(
    path: str | os.PathLike[str], *, error: type[DmpTeachError] = DmpTeachError
) -> Any:
    """The parsed JSON document at ``path``; ``error`` (one line naming the file) when it is
    missing, unreadable, larger than :data:`MAX_JSON_BYTES`, not JSON (with line and column),
    nested too deeply or holding a number Python refuses to convert (over 4300 digits)."""
    p = Path(path).expanduser()
    try:
        size = p.stat().st_size
        if p.is_file() and size > MAX_JSON_BYTES:
            raise error(
                f"{p}: {size / 2**20:.0f} MiB is too large for a DMP document (at most "
                f"{MAX_JSON_BYTES // 2**20} MiB); is it the right file?"
            )
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{p}: cannot read ({exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(
            f"{p}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except RecursionError:
        raise error(f"{p}: JSON nested too deeply to be a DMP document") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise error(f"{p}: unusable JSON value ({str(exc).split(';')[0]})") from None
    except MemoryError:
        raise error(f"{p}: not enough memory to read this JSON document") from None


FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".eps")
"""Figure formats matplotlib writes here (``--plot``)."""


def check_output(
    path: str | os.PathLike[str],
    *,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    suffixes: tuple[str, ...] | None = None,
    what: str = "output file",
    force: bool = False,
) -> Path:
    """Check, before any work, that an output file can be written at ``path``.

    Refuses (:class:`OutputNotWritable`, one line saying what to do) everything
    :func:`dmp_teach.fsutil.check_output_path` refuses (an empty name, a symbolic link, a
    directory, a missing or read-only directory, a read-only file unless ``force``), a suffix
    not in ``suffixes``, one of the command's ``inputs`` (same file, also through links) and
    an existing dmp-teach library: a bad command must never destroy data.

    Returns
    -------
    Path
        ``path`` with ``~`` expanded.
    """
    from dmp_teach.storage import is_library_file

    p = check_output_path(path, force=force, what=what)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        hint = f"*{suffixes[0]}" if len(suffixes) == 1 else f"one of {', '.join(suffixes)}"
        raise OutputNotWritable(
            f"{p}: unsupported {what} format {p.suffix or '(no extension)'!r}; name it {hint}"
        )
    if p.exists():
        for src in inputs:
            if src is None:
                continue
            try:
                same = os.path.samefile(p, Path(src).expanduser())
            except OSError:
                continue
            if same:
                raise OutputNotWritable(
                    f"refusing to overwrite {p}: it is also an input of this command; "
                    "choose another output file"
                )
    if is_library_file(p):
        raise OutputNotWritable(
            f"refusing to overwrite {p}: it is (part of) a dmp-teach library; choose another "
            "output file"
        )
    return p


def write_text(path: str | os.PathLike[str], text: str, *, force: bool = False) -> Path:
    """Replace ``path`` whole with ``text`` (UTF-8; temporary file, fsync, rename: see
    :mod:`dmp_teach.fsutil`); errors as :class:`OutputNotWritable`."""
    return write_atomic(path, text, force=force)


def add_force_option(parser: argparse.ArgumentParser) -> None:
    """``--force``: replace read-only output files and lift the size limits of
    ``docs/limits.md`` (the command may then need much memory and time)."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace read-only output files and lift the input/output size limits "
        "(docs/limits.md)",
    )


RECORDING_HELP = "recording: a CSV file (t,<joint>,...) or a ROS bag (.bag, .db3, .mcap)"


def add_recording_options(parser: argparse.ArgumentParser) -> None:
    """``--topic`` and ``--joints`` for the commands that read recordings."""
    group = parser.add_argument_group("recordings (CSV files and ROS bags, docs/formats.md)")
    group.add_argument(
        "--topic",
        metavar="NAME",
        default=None,
        help="ROS bags: the sensor_msgs/JointState topic (default: the bag's only one)",
    )
    group.add_argument(
        "--joints",
        metavar="J1,J2,...",
        default=None,
        help="the joints to use, in this order, by name (default: all of the recording)",
    )


def joint_names_option(text: str | None) -> tuple[str, ...] | None:
    """``"a, b"`` → ``("a", "b")``; ``None`` stays ``None``."""
    if text is None:
        return None
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise DmpTeachError("--joints is empty; give joint names like joint1,joint2")
    return names


def is_recording_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a recording (``*.csv`` or a ROS bag) rather than a JSON file."""
    from dmp_teach.rosbag import is_bag

    return Path(path).suffix.lower() == ".csv" or is_bag(Path(path))


def read_recording(
    path: str | os.PathLike[str],
    kind: TrajectoryKind,
    args: argparse.Namespace,
    *,
    n_basis: int | None = None,
) -> Trajectory:
    """The recording at ``path`` (CSV or ROS bag, by its name), its joints chosen with
    ``args.joints`` (and ``args.topic`` for bags), checked against the recording limits
    (with ``n_basis``: of the fit it is for) unless ``args.force``.

    Raises
    ------
    InvalidTrajectory
        One line that starts with the file name.
    """
    from dmp_teach.dmp import check_recording, read_csv
    from dmp_teach.rosbag import is_bag, read_joint_states

    p = Path(path).expanduser()
    force = bool(getattr(args, "force", False))
    joints = joint_names_option(getattr(args, "joints", None))
    topic = getattr(args, "topic", None)
    if is_bag(p):
        traj = read_joint_states(p, topic=topic, joints=joints, kind=kind, force=force)
    else:
        if topic is not None:
            raise DmpTeachError(f"{p}: --topic is for ROS bags; this is read as a CSV file")
        traj = read_csv(p, kind, force=force)
    try:
        if joints is not None and not is_bag(p):
            traj = traj.select(joints)
        check_recording(traj, n_basis=n_basis, force=force)
    except InvalidTrajectory as exc:
        raise InvalidTrajectory(f"{p}: {exc}", param=exc.param) from None
    return traj


def print_json(obj: Any) -> None:
    """Print ``obj`` as indented JSON on stdout."""
    json.dump(obj, sys.stdout, indent=2, default=_json_default)
    sys.stdout.write("\n")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)


class PipeSafeStream:
    """A text stream wrapper that turns a closed pipe (``dmp-teach ... | head -1``) into
    silence instead of ``BrokenPipeError``: the command still finishes its work (files,
    library records) and its exit status does not depend on who reads its output."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self.broken = False

    def _closed_pipe(self) -> None:
        self.broken = True
        try:  # the interpreter's final flush must not complain either
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text: str) -> int:
        """Write ``text`` (dropped once the reader has gone)."""
        if not self.broken:
            try:
                return int(self._stream.write(text))
            except BrokenPipeError:
                self._closed_pipe()
        return len(text)

    def flush(self) -> None:
        """Flush (a no-op once the reader has gone)."""
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._closed_pipe()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


#: The shell function of ``dmp-teach completion``'s scripts that completes DMP ids.
DMP_ID_FUNCTION = "_dmp_teach_dmp_ids"


def completes_dmp_ids(action: argparse.Action) -> argparse.Action:
    """Mark ``action`` (an argument that takes a DMP id) for the shell completion: its words
    are the library's DMP ids (:mod:`dmp_teach.cli.completion`). Returns ``action``."""
    action.complete = {"bash": DMP_ID_FUNCTION, "zsh": DMP_ID_FUNCTION}  # type: ignore[attr-defined]
    return action


def parse_id(text: str, what: str = "DMP") -> int:
    """The record id the user typed (``"7"``, ``"#7"``), or one line saying what an id looks
    like (the ``library`` commands and ``fit``/``modify --save --parent``)."""
    value = text.strip().lstrip("#")
    if not (value.isascii() and value.isdigit()) or int(value) >= 2**63:
        listing = "trajectories" if what == "trajectory" else "list"
        raise DmpTeachError(
            f"a {what} id is a whole number like 7 (see `dmp-teach library {listing}`), "
            f"got {text!r}"
        )
    return int(value)
