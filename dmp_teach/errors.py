"""The one exception hierarchy of dmp-teach.

Every error that a *user* can cause (bad file, bad option, a trigger that is not valid now, a
DMP that would leave the joint limits, ...) is a :class:`DmpTeachError`. The CLI and the TUI turn
these into one clear line for the user; any other exception is a bug and may show a traceback.

Messages must name what is wrong and, where possible, how to fix it. The core (``dmp``,
``storage``, ``sim``, ``workflow``) never names a CLI flag or a key: an error about one input
names the API parameter in ``param`` (e.g. ``param="n_basis"``), and the CLI adds the flag that
sets it (``--basis``) to the line it prints (:func:`dmp_teach.cli.explain_error`).
"""

from __future__ import annotations


class DmpTeachError(Exception):
    """Base class of every user-facing dmp-teach error.

    Parameters
    ----------
    message : str
        One line for the user: what is wrong and how to fix it, in the core's words.
    param : str, optional
        The API parameter (keyword argument, record field) the error is about, e.g. ``"tau"``
        or ``"db_path"``. A front end that sets it from an option of its own names that option.
    """

    def __init__(self, *args: object, param: str | None = None) -> None:
        super().__init__(*args)
        self.param = param


class InvalidTrajectory(DmpTeachError, ValueError):
    """A trajectory (array, CSV file, recording) is unusable: NaN/inf, too few samples,
    non-increasing time, mismatched joint counts or names, ..."""


class InvalidParameters(DmpTeachError, ValueError):
    """DMP parameters or fit/rollout options are invalid (shapes, non-positive tau, ...)."""


class CorrectionError(DmpTeachError, ValueError):
    """A corrective demonstration cannot be interpreted: mark outside the recording, corrective
    motion never comes near the deficient one, infeasible limits, ..."""


class InvalidTransition(DmpTeachError):
    """A workflow trigger was fired that is not valid in the current state."""


class LimitViolation(DmpTeachError):
    """A reference trajectory would leave the robot's joint position or velocity limits."""


class StorageError(DmpTeachError):
    """The library cannot be read or written (not a library, newer schema, busy, corrupt)."""


class RecordNotFound(StorageError, KeyError):
    """No record with the given id exists in the library."""

    def __str__(self) -> str:  # KeyError would add quotes around the message
        return str(self.args[0]) if self.args else "record not found"


class InvalidRecord(StorageError, ValueError):
    """A stored or imported record does not validate; the message names the field."""


class SimulationUnstable(DmpTeachError):
    """The physics simulation produced NaN/inf or MuJoCo warnings (diverged)."""


class RobotError(DmpTeachError):
    """The robot (simulated or real) refused a command or lost connection."""


class UnreachablePose(RobotError):
    """A tool pose of a Cartesian reference that the arm cannot take inside its joint limits
    (the inverse kinematics left a residual); refused before anything moves."""


class TrialError(DmpTeachError):
    """A scripted run (the virtual operator's trial, a headless demo) could not go on: the
    session ended in an unexpected state, or there is nothing to draw yet."""


class ExecutorError(DmpTeachError):
    """A study's trials cannot be run where asked: the Ray executor without Ray installed, a
    cluster address that is malformed or cannot be reached, workers that lack dmp-teach."""


class MotionInterrupted(RobotError):
    """A motion or recording on the robot ended by a fault (reflex, lost connection, user stop).

    ``recording`` is what was measured up to the fault (a ``Trajectory``, or ``None`` when
    nothing was), so that the caller can save it before reporting the error; ``recoverable``
    says whether the robot's error recovery may clear the fault.
    """

    def __init__(self, *args: object, recording: object = None, recoverable: bool = False) -> None:
        super().__init__(*args)
        self.recording = recording
        self.recoverable = recoverable


class RenderingUnavailable(DmpTeachError):
    """Offscreen rendering is not possible on this machine (no EGL/OSMesa)."""


class OutputNotWritable(DmpTeachError):
    """An output file cannot be written where asked: the path is a directory or in a missing
    directory, the format is not supported, or it would overwrite one of the command's inputs
    or a dmp-teach library."""


def interrupted_by_ctrl_c(exc: BaseException) -> bool:
    """Whether ``exc`` is, or was caused while handling, a Ctrl-C (an extension module
    interrupted in its initialisation raises ``ImportError: initialization failed``)."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__  # type: ignore[assignment]
    return False
