"""Redo a stored fit or correction from its stored recordings and spec (``library recompute``).

A DMP fitted to a demonstration keeps its :class:`~dmp_teach.dmp.specs.FitSpec` and the id of
the recording in its context (``context.fit``); a corrected DMP's correction record keeps its
:class:`~dmp_teach.dmp.specs.CorrectionSpec` (``spec``), the ids of the deficient and the
corrective recording and the mark. :func:`recompute` runs the same step of
:mod:`dmp_teach.workflow.steps` again and measures the largest absolute difference between the
numbers of the new DMP's document and the stored one's (the fit's own report, ``fit``, is not
compared). A record stored before specs were kept says so (``reason``) instead of guessing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.specs import CorrectionSpec, FitSpec
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import Robot
from dmp_teach.storage.models import DmpRecord
from dmp_teach.storage.protocol import LibraryStore
from dmp_teach.workflow.poses import coordinates_for, is_pose_formulation
from dmp_teach.workflow.steps import Coordinates, correct_recordings, fit_recording

__all__ = ["TOLERANCE", "Recomputed", "max_abs_diff", "recompute"]

#: The largest difference at which a recomputed DMP counts as the same.
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Recomputed:
    """What :func:`recompute` found.

    Attributes
    ----------
    dmp_id : int
    step : str
        ``"fit"`` or ``"correction"`` (``""`` when nothing could be redone).
    same : bool or None
        Within :data:`TOLERANCE`; ``None`` when nothing could be redone.
    max_abs_diff : float or None
        Largest absolute difference over the document's numbers (``inf`` for a shape change).
    reason : str or None
        Why nothing could be redone (no spec stored, an edit, an import).
    """

    dmp_id: int
    step: str
    same: bool | None
    max_abs_diff: float | None
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """``{"dmp_id", "same", "max_abs_diff", "step"[, "reason"]}`` (JSON-ready)."""
        diff = self.max_abs_diff
        doc: dict[str, Any] = {
            "dmp_id": self.dmp_id,
            "same": self.same,
            "max_abs_diff": diff if diff is None or math.isfinite(diff) else "inf",
            "step": self.step,
        }
        if self.reason is not None:
            doc["reason"] = self.reason
        return doc


def _numbers(value: Any) -> np.ndarray | None:
    """``value`` as a float array when it is a number or a (nested) list of numbers."""
    if isinstance(value, (bool, str)) or value is None:
        return None
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return array


def max_abs_diff(a: Mapping[str, Any], b: Mapping[str, Any]) -> float:
    """Largest absolute difference between the numbers of two DMP documents (``inf`` when a
    numeric field is missing in one or changes shape); the fit report ``fit`` is skipped."""
    worst = 0.0
    for key in sorted(set(a) | set(b)):
        if key == "fit":
            continue
        x, y = _numbers(a.get(key)), _numbers(b.get(key))
        if x is None and y is None:
            continue
        if x is None or y is None or x.shape != y.shape:
            return math.inf
        if x.size:
            worst = max(worst, float(np.max(np.abs(x - y))))
    return worst


def _compare(record: DmpRecord, step: str, document: Mapping[str, Any]) -> Recomputed:
    diff = max_abs_diff(record.parameters.to_dmp_dict(), document)
    return Recomputed(record.id, step, diff <= TOLERANCE, diff)


def recompute(
    library: LibraryStore, dmp_id: int, *, robot: Callable[[], Robot] | None = None
) -> Recomputed:
    """Redo how DMP ``dmp_id`` was made and compare (see the module docstring).

    A DMP of tool poses made from joint recordings (a session's Cartesian DMP) is redone on
    the tool poses of those recordings: ``robot()`` opens the robot whose forward kinematics
    gives them (:mod:`dmp_teach.workflow.poses`; closed after); without it, ``reason`` says so.

    Raises
    ------
    RecordNotFound
        No such DMP, or a recording its spec names is gone.
    """
    record = library.get_dmp(int(dmp_id), include_deleted=True)
    opened: list[Robot] = []

    def coordinates(formulation: str, recording: Trajectory) -> Coordinates | str | None:
        """How to map ``recording`` for ``formulation`` (``str``: why it cannot be done)."""
        if not is_pose_formulation(formulation) or recording.joint_names == POSE_NAMES:
            return None
        if robot is None:
            return (
                "it was fitted to the tool poses of a joint recording: give the robot whose "
                "forward kinematics computes them (--robot sim)"
            )
        opened.append(robot())
        return coordinates_for(formulation, opened[-1])

    try:
        return _recompute(library, record, coordinates)
    finally:
        for each in opened:
            close = getattr(each, "close", None)
            if close is not None:
                close()


def _recompute(
    library: LibraryStore,
    record: DmpRecord,
    coordinates: Callable[[str, Trajectory], Coordinates | str | None],
) -> Recomputed:
    if record.origin == "correction":
        made = [
            c for c in library.list_corrections(dmp_id=record.id) if c.result_dmp_id == record.id
        ]
        if not made:
            return Recomputed(record.id, "", None, None, "no correction record made this DMP")
        correction = made[-1]
        if correction.spec is None:
            return Recomputed(
                record.id,
                "correction",
                None,
                None,
                f"correction {correction.id} was stored before corrections kept their spec; "
                "it cannot be redone without guessing its options",
            )
        spec = CorrectionSpec.from_dict(correction.spec)
        deficient = library.get_trajectory(correction.deficient_id).to_trajectory()
        corrective = library.get_trajectory(correction.corrective_id).to_trajectory()
        mapping = coordinates(spec.fit.formulation, deficient)
        if isinstance(mapping, str):
            return Recomputed(record.id, "correction", None, None, mapping)
        redone = correct_recordings(
            deficient, corrective, correction.mark_time, spec, coordinates=mapping
        )
        return _compare(record, "correction", redone.result.dmp.to_dict())
    fit = record.context.fit
    if fit is None or fit.get("trajectory_id") is None:
        why = (
            "it was not fitted to a stored recording"
            if record.origin != "demonstration"
            else "it was stored before DMPs kept how they were fitted"
        )
        return Recomputed(record.id, "fit" if fit else "", None, None, f"{why}; nothing to redo")
    recording = library.get_trajectory(int(fit["trajectory_id"])).to_trajectory()
    fit_spec = FitSpec.from_dict(fit)
    mapping = coordinates(fit_spec.formulation, recording)
    if isinstance(mapping, str):
        return Recomputed(record.id, "fit", None, None, mapping)
    redone_fit = fit_recording(recording, fit_spec, coordinates=mapping)
    return _compare(record, "fit", redone_fit.dmp.to_dict())
