"""The session's use of the library (:class:`dmp_teach.storage.Library`), in one place.

Every write is its own committed transaction in the library; recordings are written the moment
the robot hands them over, before anything processes them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.robot import Robot
from dmp_teach.storage.models import DmpContext, DmpRecord, PendingMark, SessionRecord


class SessionStore:
    """Thin adapter from :class:`~dmp_teach.workflow.session.TeachingSession` to a library."""

    def __init__(self, library: Any) -> None:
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

    def add_trajectory(self, trajectory: Trajectory, dmp_id: int | None, note: str = "") -> int:
        """Store a trajectory now; returns its id."""
        record = self.library.add_trajectory(
            trajectory, dmp_id=dmp_id, source="workflow", note=note
        )
        return int(record.id)

    def get_trajectory(self, trajectory_id: int) -> Trajectory:
        """The stored trajectory ``trajectory_id``."""
        trajectory: Trajectory = self.library.get_trajectory(trajectory_id).to_trajectory()
        return trajectory

    def get_dmp(self, dmp_id: int) -> DmpRecord:
        """The stored DMP record ``dmp_id`` (:class:`~dmp_teach.errors.RecordNotFound`)."""
        record: DmpRecord = self.library.get_dmp(dmp_id)
        return record

    def add_dmp(
        self,
        dmp: Any,
        *,
        origin: str,
        parent_id: int | None,
        robot: Robot,
        scenario: str | None,
        note: str,
        demonstration_id: int | None = None,
    ) -> DmpRecord:
        """Store a DMP with its context; returns the record."""
        if parent_id is not None:
            root = self.get_dmp(parent_id).name.split(" · corr ")[0]
            depth = len(self.library.lineage(parent_id))  # DMPs from the root to the parent
            name = f"{root} · corr {depth}"
        else:
            name = f"{robot.cell} demo" + (
                f" {demonstration_id}" if demonstration_id is not None else ""
            )
        context = DmpContext(
            robot_model=robot.name,
            joint_names=tuple(robot.joint_names),
            cell=robot.cell,
            scenario=scenario,
            operator_note=note,
            description=(
                f"fitted to demonstration {demonstration_id}"
                if demonstration_id is not None
                else (f"correction of DMP {parent_id}" if parent_id is not None else "")
            ),
        )
        record: DmpRecord = self.library.add_dmp(
            dmp, name=name, origin=origin, parent_id=parent_id, context=context
        )
        return record

    def add_correction(
        self,
        *,
        parent_dmp_id: int,
        deficient_id: int,
        corrective_id: int,
        mark_time: float,
        mark_sample: int,
        auto_cut: int,
        final_cut: int,
        lam: float,
        limits: dict[str, Any] | None,
        result_dmp_id: int,
        merged_id: int,
    ) -> int:
        """Store the correction record linking everything; returns its id."""
        record = self.library.add_correction(
            parent_dmp_id=parent_dmp_id,
            deficient_id=deficient_id,
            corrective_id=corrective_id,
            mark_time=mark_time,
            mark_sample=mark_sample,
            auto_cut=auto_cut,
            final_cut=final_cut,
            lam=lam,
            limits=limits,
            result_dmp_id=result_dmp_id,
            merged_id=merged_id,
        )
        return int(record.id)
