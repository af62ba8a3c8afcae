"""The session's use of the library (:class:`dmp_teach.storage.Library`), in one place.

Every write is its own committed transaction in the library (a correction with its DMP and
merged trajectory, a fitted DMP with the link to its demonstration); recordings are written the
moment the robot hands them over, before anything processes them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dmp_teach.dmp.correction import CorrectionResult
from dmp_teach.dmp.formulations import Primitive
from dmp_teach.dmp.specs import CorrectionSpec, FitSpec
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import Robot
from dmp_teach.storage.models import (
    CorrectionRecord,
    DmpContext,
    DmpRecord,
    PendingMark,
    SessionRecord,
)
from dmp_teach.storage.protocol import LibraryStore


class SessionStore:
    """Thin adapter from :class:`~dmp_teach.workflow.session.TeachingSession` to a library."""

    def __init__(self, library: LibraryStore) -> None:
        self.library = library

    # -- sessions ---------------------------------------------------------------------------

    def create(self, snapshot: dict[str, Any]) -> int:
        """Store a new session record; returns its id."""
        record = self.library.save_session(
            state=snapshot["state"],
            ids=snapshot["ids"],
            pending_mark=self._mark(snapshot),
            data=snapshot["data"],
            event="created",
        )
        return int(record.id)

    def save(
        self,
        session_id: int,
        snapshot: dict[str, Any],
        trigger: str,
        old: str,
        new: str,
        data: dict[str, Any],
    ) -> None:
        """Persist ``snapshot`` and append the history event ``trigger`` (``old`` → ``new``)."""
        self.library.save_session(
            session_id=session_id,
            state=snapshot["state"],
            ids=snapshot["ids"],
            pending_mark=self._mark(snapshot),
            data=snapshot["data"],
            event=trigger,
            event_data={"from": old, "to": new, **data},
        )

    def latest(self) -> SessionRecord | None:
        """The most recently updated session, or ``None``."""
        record: SessionRecord | None = self.library.latest_session()
        return record

    @staticmethod
    def _mark(snapshot: dict[str, Any]) -> PendingMark | None:
        mark = snapshot.get("mark")
        if mark is None:
            return None
        t = mark.get("time")
        return PendingMark(
            time=float(t) if t is not None and np.isfinite(t) else 0.0,
            sample=int(mark["sample"]),
        )

    @staticmethod
    def mark_of(record: SessionRecord) -> tuple[int, float] | None:
        """The persisted separation mark ``(sample, time)`` of ``record``, if any."""
        mark = record.pending_mark
        if mark is None or mark.sample is None:
            return None
        return int(mark.sample), float(mark.time)

    # -- records ----------------------------------------------------------------------------

    def add_trajectory(
        self,
        trajectory: Trajectory,
        dmp_id: int | None,
        note: str = "",
        source: str = "workflow",
    ) -> int:
        """Store a trajectory now (``source``: ``"workflow"``, or ``"recovered"`` for one kept
        from a journal); returns its id."""
        record = self.library.add_trajectory(trajectory, dmp_id=dmp_id, source=source, note=note)
        return int(record.id)

    def get_trajectory(self, trajectory_id: int) -> Trajectory:
        """The stored trajectory ``trajectory_id``."""
        trajectory: Trajectory = self.library.get_trajectory(trajectory_id).to_trajectory()
        return trajectory

    def get_dmp(self, dmp_id: int) -> DmpRecord:
        """The stored DMP record ``dmp_id`` (:class:`~dmp_teach.errors.RecordNotFound`)."""
        record: DmpRecord = self.library.get_dmp(dmp_id)
        return record

    def dmp_of_demonstration(self, demonstration_id: int) -> DmpRecord | None:
        """The DMP already fitted to (and linked to) stored demonstration ``demonstration_id``."""
        dmp_id = self.library.get_trajectory(demonstration_id).dmp_id
        return None if dmp_id is None else self.get_dmp(int(dmp_id))

    def find_correction(
        self, parent_id: int, deficient_id: int, corrective_id: int
    ) -> CorrectionRecord | None:
        """The committed correction of DMP ``parent_id`` made from these two recordings."""
        for record in self.library.list_corrections(dmp_id=parent_id):
            if (record.parent_dmp_id, record.deficient_id, record.corrective_id) == (
                parent_id,
                deficient_id,
                corrective_id,
            ):
                found: CorrectionRecord = record
                return found
        return None

    def add_dmp(
        self,
        dmp: Primitive,
        *,
        origin: str,
        parent_id: int | None,
        robot: Robot,
        scenario: str | None,
        note: str,
        demonstration_id: int | None = None,
        fit_spec: FitSpec | None = None,
    ) -> DmpRecord:
        """Store a DMP with its context (linked to its demonstration, in the same transaction;
        ``fit_spec``: how it was fitted to it, kept in the context); returns the record."""
        context = self._context(robot, dmp, scenario, note, parent_id, demonstration_id)
        if fit_spec is not None:
            fit = {**fit_spec.to_dict(), "trajectory_id": demonstration_id}
            context = context.model_copy(update={"fit": fit})
        record: DmpRecord = self.library.add_dmp(
            dmp,
            name=self._name(parent_id, robot, demonstration_id),
            origin=origin,
            parent_id=parent_id,
            context=context,
            trajectory_ids=() if demonstration_id is None else (demonstration_id,),
        )
        return record

    def add_correction_result(
        self,
        result: CorrectionResult,
        *,
        parent_id: int,
        deficient_id: int,
        corrective_id: int,
        robot: Robot,
        scenario: str | None,
        note: str,
        spec: CorrectionSpec,
    ) -> tuple[CorrectionRecord, DmpRecord]:
        """Store a :func:`dmp_teach.dmp.correct` result in one transaction (the corrected DMP,
        the merged trajectory and the correction record with mark, cuts, gap, ``lam``, the
        limits and the ``spec`` it was made with); returns the correction record and the new
        DMP's record."""
        correction: CorrectionRecord = self.library.add_correction_result(
            result,
            deficient_id=deficient_id,
            corrective_id=corrective_id,
            parent_dmp_id=parent_id,
            name=self._name(parent_id, robot, None),
            context=self._context(robot, result.dmp, scenario, note, parent_id, None),
            spec=spec,
        )
        assert correction.result_dmp_id is not None
        return correction, self.get_dmp(correction.result_dmp_id)

    def _name(self, parent_id: int | None, robot: Robot, demonstration_id: int | None) -> str:
        """``"<cell> demo <k>"`` for the k-th demonstrated DMP of this cell in the library
        (trashed ones count: a number is never given twice), ``"<root> · corr <depth>"`` for a
        correction. Trajectory ids, which also count evaluations and corrections, are in the
        record's context (``description``), shown by the library view."""
        if parent_id is not None:
            root = self.get_dmp(parent_id).name.split(" · corr ")[0]
            depth = len(self.library.lineage(parent_id))  # DMPs from the root to the parent
            return f"{root} · corr {depth}"
        prefix = f"{robot.cell} demo"
        earlier = [
            s
            for s in self.library.list_dmps(include_deleted=True)
            if s.origin == "demonstration" and s.parent_id is None and _numbered(s.name, prefix)
        ]
        return f"{prefix} {len(earlier) + 1}"

    @staticmethod
    def _context(
        robot: Robot,
        dmp: Primitive,
        scenario: str | None,
        note: str,
        parent_id: int | None,
        demonstration_id: int | None,
    ) -> DmpContext:
        return DmpContext(
            robot_model=robot.name,
            joint_names=tuple(dmp.joint_names),  # a joint DMP's are the robot's; a pose DMP's x..qz
            cell=robot.cell,
            scenario=scenario,
            operator_note=note,
            description=(
                f"fitted to demonstration trajectory {demonstration_id}"
                if demonstration_id is not None
                else (f"correction of DMP {parent_id}" if parent_id is not None else "")
            ),
        )


def _numbered(name: str, prefix: str) -> bool:
    """``name`` is ``prefix`` followed by a number (``"scenario-A demo 2"``)."""
    head, _, number = name.rpartition(" ")
    return head == prefix and number.isdigit()
