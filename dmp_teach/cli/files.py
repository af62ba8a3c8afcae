"""`dmp-teach fit | rollout | modify`: DMPs from and to files (CSV recordings, JSON DMPs).

File formats: ``docs/formats.md`` (CSV ``dmp-teach/csv`` v1, DMP JSON ``dmp-teach/dmp`` v1).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from dmp_teach.cli.common import (
    FIGURE_SUFFIXES,
    RECORDING_HELP,
    accept_negative_values,
    add_force_option,
    add_recording_options,
    check_output,
    finite_float,
    formulation_type,
    nonneg_float,
    parse_floats,
    positive_float,
    positive_int,
    read_json_file,
    read_recording,
)
from dmp_teach.cli.saving import add_save_options, preflight_save, save_fit, save_modify
from dmp_teach.dmp import (
    DEFAULT_FORMULATION,
    DMP,
    Primitive,
    get_formulation,
    load_primitive,
)
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.csvio import csv_bytes_estimate, write_rows
from dmp_teach.dmp.junction import DEFAULT_BLEND_TIME
from dmp_teach.dmp.model import DEFAULT_N_BASIS, MAX_N_BASIS
from dmp_teach.errors import InvalidParameters, InvalidTrajectory, OutputNotWritable
from dmp_teach.fsutil import StagedOutputs, write_atomic
from dmp_teach.storage.text import printable
from dmp_teach.workflow.steps import CorrectionSpec, FitSpec, correct_recordings, fit_recording

# --------------------------------------------------------------------------------------------
# DMP JSON files
# --------------------------------------------------------------------------------------------


def load_dmp(path: str | Path) -> Primitive:
    """Read a DMP JSON file (``dmp-teach/dmp``) through the formulation registry (its
    ``"formulation"`` names who reads it); clear errors for every user mistake."""
    p = Path(path)
    data = read_json_file(p, error=InvalidParameters)
    try:
        return load_primitive(data)
    except InvalidParameters as exc:
        raise InvalidParameters(f"{p}: {exc}") from None


def dmp_json(dmp: DMP | Primitive) -> str:
    """``dmp`` as the text of a DMP JSON file (floats round-trip exactly)."""
    return json.dumps(dmp.to_dict(), indent=1) + "\n"


def save_dmp(path: str | Path, dmp: Primitive, *, force: bool = False) -> None:
    """Write ``dmp`` as a DMP JSON file (replaced whole: temporary file, fsync, rename)."""
    write_atomic(path, dmp_json(dmp), force=force)


MAX_ROLLOUT_VALUES = 2_000_000
"""Most ``samples x joints`` ``rollout`` writes unless forced (a CSV of ~45-50 MB)."""


# --------------------------------------------------------------------------------------------
# parsers
# --------------------------------------------------------------------------------------------


def _blend_seconds(text: str) -> float:
    """argparse type of ``--blend``: seconds > 0, or ``inf``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or 'inf', got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def add_fit_options(parser: argparse.ArgumentParser) -> None:
    """``--basis``, ``--method``, ``--formulation`` and ``--no-trim-rest`` (shared by ``fit``
    and ``modify``)."""
    parser.add_argument(
        "--basis",
        type=positive_int,
        default=None,
        metavar="N",
        help="Gaussian basis functions per joint (default 10 per second of the recording, "
        "at least 50)",
    )
    parser.add_argument(
        "--method",
        choices=("lstsq", "lwr"),
        default="lstsq",
        help="weight fit: global least squares (default) or the paper's locally weighted "
        "regression",
    )
    parser.add_argument(
        "--formulation",
        type=formulation_type,
        default=DEFAULT_FORMULATION,
        metavar="NAME",
        help="the DMP's formulation: 'joint' (default; the columns are joint angles) or "
        "'cartesian' (the columns must be t,x,y,z,qw,qx,qy,qz: position in m and a unit "
        "quaternion; docs/formats.md), or a registered formulation id",
    )
    parser.add_argument(
        "--no-trim-rest",
        dest="trim_rest",
        action="store_false",
        help="fit the recording as it is (default: the rest at its ends is removed first, as "
        "the TUI does: joint speed <= 0.05 rad/s, 0.2 s kept; for modify only the corrective "
        "recording's rest after the mark)",
    )
    # the engine names its parameters (param=); these options have other names
    flags = dict(parser.get_default("param_flags") or {})
    parser.set_defaults(param_flags={**flags, "n_basis": "--basis", "lam": "--smoothing"})


def register(sub: argparse._SubParsersAction, root: argparse.ArgumentParser) -> None:
    """Add ``fit``, ``rollout`` and ``modify`` to ``sub``."""
    p = sub.add_parser(
        "fit",
        help="fit a DMP to a demonstration CSV",
        description="Fit a DMP to a recorded demonstration (a CSV file with the header "
        "'t,<joint>,...' or a ROS bag of sensor_msgs/JointState; with --formulation "
        "cartesian a pose CSV 't,x,y,z,qw,qx,qy,qz').",
    )
    p.add_argument("demo", metavar="DEMO", help="demonstration " + RECORDING_HELP)
    p.add_argument("-o", "--output", required=True, metavar="DMP.json", help="DMP file to write")
    add_fit_options(p)
    add_recording_options(p)
    add_force_option(p)
    p.add_argument(
        "--smoothing-window",
        type=nonneg_float,
        default=0.1,
        metavar="S",
        help="Savitzky-Golay differentiator window in seconds (default 0.1; 0 = none)",
    )
    add_save_options(p)
    p.set_defaults(func=cmd_fit)

    p = sub.add_parser(
        "rollout",
        help="generate the trajectory of a DMP as CSV",
        description="Roll a DMP out into a trajectory CSV (optionally with a new goal or tau).",
    )
    p.add_argument("dmp", metavar="DMP.json", help="DMP file")
    p.add_argument("-o", "--output", required=True, metavar="TRAJ.csv", help="CSV to write")
    p.add_argument(
        "--dt", type=positive_float, default=0.004, metavar="S", help="sample period (0.004)"
    )
    p.add_argument(
        "--goal",
        metavar="q1,q2,...",
        help="new goal, one value per joint (rad); a Cartesian DMP's: a pose x,y,z,qw,qx,qy,qz",
    )
    p.add_argument(
        "--start", metavar="q1,q2,...", help="new start y0, one value per joint (or a pose)"
    )
    p.add_argument("--tau", type=positive_float, metavar="S", help="new duration tau in seconds")
    p.add_argument(
        "--duration",
        type=positive_float,
        metavar="S",
        help="length of the rollout in seconds (default: tau)",
    )
    add_force_option(p)
    accept_negative_values(p)
    p.set_defaults(func=cmd_rollout)

    p = sub.add_parser(
        "modify",
        help="correct a DMP from a deficient and a corrective recording",
        description=(
            "Interpret a corrective demonstration (Karlsson et al. 2017): keep the deficient "
            "motion up to the sample nearest the mark, smooth the junction, append the "
            "corrective part from the mark on, and fit the modified DMP."
        ),
    )
    p.add_argument("--deficient", required=True, metavar="D", help="deficient " + RECORDING_HELP)
    p.add_argument("--corrective", required=True, metavar="C", help="corrective recording")
    p.add_argument(
        "--mark-time",
        type=finite_float,
        metavar="T",
        help="separation mark (s, corrective clock); omitted: a suggestion is used and printed",
    )
    p.add_argument(
        "--cut-time",
        type=finite_float,
        metavar="T2",
        help="keep the deficient motion up to the sample nearest T2 instead of the automatic cut",
    )
    p.add_argument(
        "--smoothing",
        type=nonneg_float,
        metavar="LAMBDA",
        help="smoothing weight lambda (default (blend / sample period)^4; over the whole "
        "retained part, e.g. --blend inf, (0.2 s / sample period)^4)",
    )
    p.add_argument(
        "--blend",
        type=_blend_seconds,
        metavar="SECONDS",
        help="how long before the cut the junction blend may change the deficient motion "
        "(default 0.5 s: samples more than 0.5 s before the cut are kept exactly; measured, the "
        "blend moves samples by more than 1 mrad over the last 0.45-0.47 s); 'inf' smooths "
        "the whole retained part as the paper's QP is written",
    )
    p.add_argument(
        "--max-gap",
        type=positive_float,
        metavar="DIST",
        help="largest accepted distance between the corrective recording at the mark and the "
        "deficient motion, in the recordings' unit (default 20%% of the deficient motion's "
        "extent)",
    )
    p.add_argument("-o", "--output", required=True, metavar="NEW.json", help="DMP file to write")
    p.add_argument("--merged-out", metavar="MERGED.csv", help="also write the merged trajectory")
    p.add_argument("--plot", metavar="FIG.png", help="draw the correction (matplotlib)")
    add_fit_options(p)
    add_recording_options(p)
    add_force_option(p)
    add_save_options(p, parent=True)
    p.set_defaults(func=cmd_modify)


# --------------------------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------------------------


def _fitting(path: str, call: Any) -> Any:
    """``call()``; an error about the recording (or its fit) names the file."""
    try:
        return call()
    except (InvalidTrajectory, InvalidParameters) as exc:
        if str(exc).startswith(str(path)):
            raise
        raise type(exc)(f"{path}: {exc}", param=exc.param) from None


def fit_spec(args: argparse.Namespace, **options: Any) -> FitSpec:
    """The fit spec of ``--basis``, ``--method``, ``--formulation``, ``--no-trim-rest`` and
    ``options``. The rest trimming's thresholds are joint speeds and ranges (rad/s, rad): a
    formulation whose reference is not joint positions (the Cartesian DMP's poses) is fitted
    as recorded."""
    formulation = getattr(args, "formulation", DEFAULT_FORMULATION)
    joint = get_formulation(formulation).reference == "joint"
    return FitSpec.of(
        {"n_basis": args.basis, "method": args.method, **options},
        formulation=formulation,
        trim_rest=args.trim_rest and joint,
    )


def _basis(args: argparse.Namespace) -> int | None:
    """``--basis`` for the design-matrix bound; ``None`` above the fit's own cap, which the
    fit refuses (with its message) before any work."""
    if args.basis is None:  # the fit's default: at least DEFAULT_N_BASIS, above it only
        return DEFAULT_N_BASIS  # within the bound, so the floor is what the bound must admit
    return args.basis if args.basis <= MAX_N_BASIS else None


def cmd_fit(args: argparse.Namespace) -> int:
    """``dmp-teach fit``: every check, the fit and the library save succeed before the DMP
    file is put in place (a failed command writes nothing)."""
    out = check_output(args.output, inputs=[args.demo], what="DMP file", force=args.force)
    preflight_save(args)
    demo = read_recording(args.demo, "demonstration", args, n_basis=_basis(args))
    spec = fit_spec(args, smoothing_window=args.smoothing_window)
    fitted = _fitting(args.demo, lambda: fit_recording(demo, spec))
    dmp = fitted.dmp
    for note in fitted.notes:
        print(printable(note))
    if demo.joint_names == POSE_NAMES and get_formulation(spec.formulation).reference == "joint":
        print(
            "note: the columns are a pose (x,y,z,qw,qx,qy,qz) fitted as 7 joints; "
            "--formulation cartesian fits a Cartesian DMP"
        )
    with StagedOutputs(force=args.force) as outputs:
        outputs.add(out, dmp_json(dmp))
        saved = save_fit(args, fitted, demo, source=Path(args.demo)) if args.save else None
        _commit_after_save(outputs, saved)
    print(printable(dmp.summary(), keep_newlines=True))  # a CSV header's ESC is escaped
    print(f"wrote {printable(str(args.output))}")
    return 0


def _commit_after_save(outputs: StagedOutputs, saved: int | None) -> list[Path]:
    """Put the staged outputs in place after the library save (``saved``: the new DMP's id).

    The outputs are staged (written and fsynced) before the save, so only a rename can fail
    here — the file system turned read-only since. The save is then committed and stays; the
    message says so, and that the old output files are unchanged.
    """
    try:
        return outputs.commit()
    except OutputNotWritable as exc:
        if saved is None:
            raise
        raise OutputNotWritable(
            f"{exc}; the library save before it succeeded (DMP {saved} is stored)"
        ) from None


def _vector(text: str | None, n: int, what: str, names: tuple[str, ...] = ()) -> np.ndarray | None:
    if text is None:
        return None
    v = parse_floats(text, what)
    if v.shape[0] != n:
        which = f"a pose {','.join(names)}" if names == POSE_NAMES else "one per joint"
        raise InvalidParameters(f"{what} needs {n} values ({which}), got {v.shape[0]}")
    return v


def check_rollout_size(dmp: Primitive, args: argparse.Namespace) -> None:
    """Before rolling out: at least two samples, and (unless ``--force``) at most
    :data:`MAX_ROLLOUT_VALUES` samples x joints. Messages name the option to change."""
    tau = dmp.tau if args.tau is None else args.tau
    duration = tau if args.duration is None else args.duration
    dt = args.dt
    if duration / dt + 1e-9 < 1.0:
        which = (
            f"--duration {duration:g} s"
            if args.duration is not None
            else (f"--tau {tau:g} s" if args.tau is not None else f"tau = {tau:g} s")
        )
        raise InvalidParameters(
            f"{which} is shorter than one sample period (--dt {dt:g} s): the rollout would be "
            f"a single sample; give a duration of at least {2 * dt:g} s (the DMP's tau is "
            f"{dmp.tau:g} s)"
        )
    rows = duration / dt + 1.0
    if not args.force and rows * dmp.n_dims > MAX_ROLLOUT_VALUES:
        count = f"{rows:.3g}" if math.isfinite(rows) else "more than 1e308"
        size = _size(csv_bytes_estimate(rows, dmp.n_dims)) if rows < 1e300 else "beyond measure"
        raise InvalidParameters(
            f"the rollout would be {count} samples x {dmp.n_dims} joints ({duration:.4g} s at "
            f"--dt {dt:g} s, a CSV of about {size}); at most {MAX_ROLLOUT_VALUES:.3g} values "
            "are written: use a larger --dt or a shorter --duration/--tau (or --force; "
            "limits: docs/limits.md)"
        )


def _size(n_bytes: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} bytes"


def cmd_rollout(args: argparse.Namespace) -> int:
    """``dmp-teach rollout``."""
    out = check_output(args.output, inputs=[args.dmp], what="trajectory CSV", force=args.force)
    dmp = load_dmp(args.dmp)
    goal = _vector(args.goal, dmp.n_dims, "--goal", dmp.joint_names)
    y0 = _vector(args.start, dmp.n_dims, "--start", dmp.joint_names)
    check_rollout_size(dmp, args)
    traj = dmp.rollout(dt=args.dt, goal=goal, y0=y0, tau=args.tau, duration=args.duration)
    with StagedOutputs(force=args.force) as outputs:
        outputs.add(out, lambda fh: write_rows(fh, traj))
        outputs.commit()
    print(
        f"wrote {args.output}: {traj.n_samples} samples x {traj.n_dims} joints, "
        f"{traj.duration:.4g} s at dt = {args.dt:g} s"
    )
    return 0


def _modify_outputs(args: argparse.Namespace) -> tuple[Path, Path | None, Path | None]:
    """The checked output paths of ``modify`` (-o, --merged-out, --plot), each distinct."""
    inputs = [args.deficient, args.corrective]
    out = check_output(args.output, inputs=inputs, what="DMP file", force=args.force)
    extra = [
        None
        if not args.merged_out
        else check_output(args.merged_out, inputs=inputs, force=args.force),
        None
        if not args.plot
        else check_output(
            args.plot, inputs=inputs, suffixes=FIGURE_SUFFIXES, what="figure", force=args.force
        ),
    ]
    given = [o.resolve() for o in (out, *extra) if o is not None]
    if len(set(given)) != len(given):
        raise OutputNotWritable(
            "-o, --merged-out and --plot name the same file; give each output its own file"
        )
    return out, extra[0], extra[1]


def cmd_modify(args: argparse.Namespace) -> int:
    """``dmp-teach modify``: outputs are put in place only after the correction and the
    library save succeeded (a failed command writes nothing)."""
    out, merged_out, plot_out = _modify_outputs(args)
    preflight_save(args)
    deficient = read_recording(args.deficient, "deficient", args, n_basis=_basis(args))
    corrective = read_recording(args.corrective, "corrective", args, n_basis=_basis(args))
    spec = CorrectionSpec(
        lam=args.smoothing,
        blend=DEFAULT_BLEND_TIME if args.blend is None else args.blend,
        max_gap=args.max_gap,
        cut_time=args.cut_time,
        fit=fit_spec(args),
    )
    corrected = correct_recordings(deficient, corrective, args.mark_time, spec)
    result = corrected.result
    for note in corrected.notes:
        print(printable(note))
    print(printable(result.summary(), keep_newlines=True))
    with StagedOutputs(force=args.force) as outputs:
        outputs.add(out, dmp_json(result.dmp))
        if merged_out is not None:
            outputs.add(merged_out, lambda fh: write_rows(fh, result.merged))
        if plot_out is not None:
            from dmp_teach.workflow.plots import plot_correction  # matplotlib only when asked

            fmt = plot_out.suffix[1:].lower()
            outputs.add(
                plot_out,
                lambda fh: plot_correction(result, deficient, corrective, fh, fmt=fmt),
            )
        saved = None
        if args.save:
            saved = save_modify(
                args,
                corrected,
                deficient,
                corrective,
                sources=(Path(args.deficient), Path(args.corrective)),
            )
        written = _commit_after_save(outputs, saved)
    for path in written:
        print(f"wrote {printable(str(path))}")
    return 0
