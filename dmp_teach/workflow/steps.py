"""The teaching steps, one path each, for every front end: fit a recording, correct a DMP.

The session (:mod:`dmp_teach.workflow.automatic`), ``dmp-teach fit`` / ``modify`` and
``dmp-teach library recompute`` call these, so a recording gives the same DMP whichever front
end fits it: the same trimming of the rest at the ends, the same defaults, the same
formulation registry (:func:`dmp_teach.dmp.fit_primitive`). What a step was asked to do is one
value, a :class:`~dmp_teach.dmp.specs.FitSpec` or :class:`~dmp_teach.dmp.specs.CorrectionSpec`,
returned with its result and stored with the record it makes.

A recording is trimmed as it was recorded (joints: the rest is the arm's); a formulation whose
coordinates are not the recorded ones (the Cartesian DMP's tool poses of a joint recording)
gets the trimmed recordings through ``coordinates``
(:func:`dmp_teach.workflow.poses.coordinates_for`),
sample for sample, so the mark and the cut stay on the same samples.

Each step returns what it trimmed as lines (``notes``) for the front end to show: the session
logs them, the CLI prints them.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

from dmp_teach.dmp.correction import CorrectionResult, correct
from dmp_teach.dmp.formulations import Primitive, fit_primitive
from dmp_teach.dmp.marks import suggest_mark
from dmp_teach.dmp.rest import trim_rest
from dmp_teach.dmp.specs import CorrectionSpec, FitSpec
from dmp_teach.dmp.trajectory import Trajectory

__all__ = [
    "Coordinates",
    "Corrected",
    "CorrectionSpec",
    "FitSpec",
    "Fitted",
    "correct_recordings",
    "fit_recording",
    "trimmed",
]


def trimmed(
    recording: Trajectory, spec: FitSpec, what: str, *, start: bool = True
) -> tuple[Trajectory, str | None]:
    """``recording`` without its rest at the ends when ``spec.trim_rest`` (only at the end
    with ``start=False``), and the line saying what was trimmed (``None``: nothing)."""
    if not spec.trim_rest:
        return recording, None
    kept, info = trim_rest(recording, start=start)
    return kept, (f"{info.describe()} of {what} before fitting" if info.changed else None)


@dataclass(frozen=True)
class Fitted:
    """A fitted recording.

    Attributes
    ----------
    dmp : Primitive
        The fitted primitive.
    fitted : Trajectory
        What was fitted (the recording without its rest), shape ``(N, n_dims)``.
    spec : FitSpec
        How.
    notes : tuple of str
        What was trimmed, one line each.
    seconds : float
        Wall-clock time of the fit.
    """

    dmp: Primitive
    fitted: Trajectory
    spec: FitSpec
    notes: tuple[str, ...]
    seconds: float


Coordinates = Callable[[Trajectory], Trajectory]
"""A map from a recording (N, n) to what the formulation fits (N, m), sample for sample."""


def fit_recording(
    recording: Trajectory,
    spec: FitSpec,
    what: str = "the demonstration",
    *,
    coordinates: Coordinates | None = None,
) -> Fitted:
    """Fit ``recording`` (shape ``(N, n_dims)``) as ``spec`` says, through the formulation
    registry; the rest at its ends trimmed first when ``spec.trim_rest``, then mapped by
    ``coordinates`` (``None``: fitted as recorded; ``fitted`` is what was fitted)."""
    kept, note = trimmed(recording, spec, what)
    if coordinates is not None:
        kept = coordinates(kept)
    t0 = time.perf_counter()
    dmp = fit_primitive(kept, spec.formulation, **spec.options)
    return Fitted(dmp, kept, spec, () if note is None else (note,), time.perf_counter() - t0)


@dataclass(frozen=True)
class Corrected:
    """A correction's result with its spec.

    Attributes
    ----------
    result : CorrectionResult
        The engine's result (``.dmp``, ``.merged``, cuts, ``lam`` used ...).
    spec : CorrectionSpec
        What was asked.
    corrective : Trajectory
        The corrective recording as it was used (its rest after the mark trimmed).
    notes : tuple of str
        What was trimmed.
    seconds : float
        Wall-clock time of the correction.
    """

    result: CorrectionResult
    spec: CorrectionSpec
    corrective: Trajectory
    notes: tuple[str, ...]
    seconds: float


def correct_recordings(
    deficient: Trajectory,
    corrective: Trajectory,
    mark_time: float | None,
    spec: CorrectionSpec,
    *,
    coordinates: Coordinates | None = None,
) -> Corrected:
    """Correct with the deficient and corrective recordings (each ``(N, n_dims)``) and the
    separation mark as ``spec`` says (:func:`dmp_teach.dmp.correct`).

    With ``spec.fit.trim_rest`` the corrective recording's rest after the mark is trimmed
    first (only its tail: the mark's sample stays where it is). ``mark_time`` ``None``: the
    suggested mark (:func:`~dmp_teach.dmp.suggest_mark`; ``result.suggested`` is True).
    ``coordinates`` maps both recordings, after the trimming, to what the formulation corrects
    (``corrective`` in the result is the mapped one).
    """
    t0 = time.perf_counter()
    suggestion = None
    if mark_time is None:
        suggestion = suggest_mark(deficient, corrective, max_gap=spec.max_gap)
        mark_time = suggestion.time
    notes: tuple[str, ...] = ()
    if spec.fit.trim_rest:
        mark = corrective.nearest_sample(float(mark_time))
        if mark < corrective.n_samples - 1:
            tail, note = trimmed(
                corrective.slice(mark),
                spec.fit,
                "the corrective demonstration (after the mark)",
                start=False,
            )
            corrective = corrective.slice(0, mark + tail.n_samples)
            notes = () if note is None else (note,)
    if coordinates is not None:
        deficient, corrective = coordinates(deficient), coordinates(corrective)
    result = correct(deficient, corrective, mark_time, **spec.correct_options())
    if suggestion is not None:
        result = dataclasses.replace(result, suggested=True, suggestion=suggestion)
    return Corrected(result, spec, corrective, notes, time.perf_counter() - t0)
