"""Trajectory and correction records, and the lineage of a DMP."""

from __future__ import annotations

import json
from collections.abc import Mapping
from datetime import datetime
from typing import Any

from dmp_teach.dmp.correction import CorrectionResult
from dmp_teach.dmp.specs import CorrectionSpec
from dmp_teach.dmp.trajectory import TRAJECTORY_KINDS, Trajectory
from dmp_teach.errors import InvalidRecord, RecordNotFound
from dmp_teach.storage.dmps import SUMMARY_KEYS, SUMMARY_SQL, DmpTables, UnreadableRecord
from dmp_teach.storage.models import (
    CorrectionRecord,
    DmpContext,
    DmpSummary,
    LineageStep,
    TrajectoryRecord,
    TrajectorySummary,
    utcnow,
    validate_record,
)
from dmp_teach.storage.protocol import Backend
from dmp_teach.storage.schema import (
    _jsonable,
    _ts,
    decode_arrays,
    encode_arrays,
)
from dmp_teach.storage.text import check_text


class RecordTables:
    """The trajectory, correction and lineage part of :class:`dmp_teach.storage.Library`,
    over its connection ``db`` and its DMP part ``dmps`` (a correction stores its DMP)."""

    def __init__(self, db: Backend, dmps: DmpTables) -> None:
        self._db = db
        self._dmps = dmps

    # -- trajectories -----------------------------------------------------------------------

    def add_trajectory(
        self,
        trajectory: Trajectory,
        *,
        kind: str | None = None,
        dmp_id: int | None = None,
        source: str = "",
        note: str = "",
        created_at: datetime | None = None,
    ) -> TrajectoryRecord:
        """Store a trajectory in its own committed transaction (call it the moment a recording
        stops, before anything processes it). ``kind`` defaults to ``trajectory.kind``."""
        kind = kind or trajectory.kind
        check_text(note, "trajectory note", "note")
        if kind not in TRAJECTORY_KINDS:
            raise InvalidRecord(
                f"kind: unknown trajectory kind {kind!r}; use one of {', '.join(TRAJECTORY_KINDS)}"
            )
        record = validate_record(
            TrajectoryRecord,
            {
                "id": 0,
                "kind": kind,
                "joint_names": trajectory.joint_names,
                "t": trajectory.t,
                "y": trajectory.y,
                "yd": trajectory.yd,
                "ydd": trajectory.ydd,
                "created_at": created_at or utcnow(),
                "dmp_id": dmp_id,
                "source": source,
                "note": note,
            },
            "trajectory record",
        )
        with self._db.write(f"the {kind} trajectory ({record.n_samples} samples)") as conn:
            if dmp_id is not None:
                self._db.require(conn, "dmps", int(dmp_id), "DMP")
            new_id = self._insert_trajectory(conn, record)
        return record.model_copy(update={"id": new_id})

    def _insert_trajectory(self, conn: Any, record: TrajectoryRecord) -> int:
        keys = [k for k in TrajectoryRecord.ARRAY_FIELDS if getattr(record, k) is not None]
        new_id = self._db.insert(
            conn,
            "INSERT INTO trajectories(kind, created_at, dmp_id, joint_names, n_samples, n_dims, "
            "duration, source, note) VALUES (?,?,?,?,?,?,?,?,?)",
            (
                record.kind,
                _ts(record.created_at),
                record.dmp_id,
                json.dumps(list(record.joint_names)),
                record.n_samples,
                int(record.y.shape[1]),
                float(record.t[-1] - record.t[0]),
                record.source,
                record.note,
            ),
        )
        conn.execute(
            "INSERT INTO trajectory_data(trajectory_id, array_keys, arrays) VALUES (?,?,?)",
            (new_id, ",".join(keys), encode_arrays([getattr(record, k) for k in keys])),
        )
        return new_id

    def get_trajectory(self, trajectory_id: int) -> TrajectoryRecord:
        """The trajectory with id ``trajectory_id`` (validated); :class:`RecordNotFound` if none."""
        with self._db.read() as conn:
            row = conn.execute(
                "SELECT id, kind, created_at, dmp_id, joint_names, source, note, array_keys, "
                "arrays, deleted_at FROM trajectories JOIN trajectory_data "
                "ON trajectory_data.trajectory_id = trajectories.id WHERE id = ?",
                (int(trajectory_id),),
            ).fetchone()
        if row is None:
            raise RecordNotFound(
                f"no trajectory with id {trajectory_id} in the library {self._db.location}"
            )
        id_, kind, created_at, dmp_id, names, source, note, keys, blob, deleted = row
        what = f"trajectory {id_} in {self._db.location}"
        key_list = [k for k in keys.split(",") if k]
        try:
            arrays = decode_arrays(blob, len(key_list))
            joint_names = json.loads(names)
        except (ValueError, OSError) as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        doc: dict[str, Any] = {
            "id": id_,
            "kind": kind,
            "joint_names": joint_names,
            "created_at": created_at,
            "dmp_id": dmp_id,
            "source": source,
            "note": note,
            "deleted_at": deleted,
        }
        doc.update(zip(key_list, arrays, strict=True))
        return validate_record(TrajectoryRecord, doc, what)

    def list_trajectories(
        self, *, dmp_id: int | None = None, kind: str | None = None
    ) -> list[TrajectorySummary]:
        """Summaries (no arrays) of the trajectories, by id, optionally of one DMP / kind.

        A row that does not validate (changed by another program) is left out; see
        :meth:`unreadable_trajectories`."""
        return self._trajectory_rows(dmp_id, kind)[0]

    def unreadable_trajectories(
        self, *, dmp_id: int | None = None, kind: str | None = None
    ) -> list[UnreadableRecord]:
        """The rows :meth:`list_trajectories` leaves out because they do not validate."""
        return self._trajectory_rows(dmp_id, kind)[1]

    def _trajectory_rows(
        self, dmp_id: int | None, kind: str | None
    ) -> tuple[list[TrajectorySummary], list[UnreadableRecord]]:
        clauses: list[str] = ["deleted_at IS NULL"]
        args: list[Any] = []
        if dmp_id is not None:
            clauses.append("dmp_id = ?")
            args.append(int(dmp_id))
        if kind is not None:
            clauses.append("kind = ?")
            args.append(kind)
        with self._db.read() as conn:
            rows = conn.execute(
                "SELECT id, kind, n_samples, n_dims, duration, created_at, dmp_id, source, note, "
                f"deleted_at FROM trajectories WHERE {' AND '.join(clauses)} ORDER BY id",
                args,
            ).fetchall()
        keys = (
            "id",
            "kind",
            "n_samples",
            "n_dims",
            "duration",
            "created_at",
            "dmp_id",
            "source",
            "note",
            "deleted_at",
        )
        good, bad = [], []
        for r in rows:  # one bad row hides nothing else (issue 25 item 11)
            try:
                good.append(
                    validate_record(
                        TrajectorySummary, dict(zip(keys, r, strict=True)), f"trajectory {r[0]}"
                    )
                )
            except InvalidRecord as exc:
                bad.append(UnreadableRecord(id=r[0], reason=str(exc)))
        return good, bad

    # -- corrections ------------------------------------------------------------------------

    def add_correction(
        self,
        *,
        parent_dmp_id: int | None,
        deficient_id: int,
        corrective_id: int,
        mark_time: float,
        mark_sample: int,
        auto_cut: int,
        final_cut: int,
        lam: float,
        cut_time: float | None = None,
        gap: float | None = None,
        suggested_mark: bool = False,
        limits: Mapping[str, Any] | None = None,
        spec: Mapping[str, Any] | None = None,
        result_dmp_id: int | None = None,
        result_dmp: Any = None,
        result_name: str | None = None,
        result_context: DmpContext | Mapping[str, Any] | None = None,
        merged: Trajectory | None = None,
        merged_id: int | None = None,
        note: str = "",
    ) -> CorrectionRecord:
        """Store a correction, in one transaction with its resulting DMP and merged trajectory.

        Give either ``result_dmp_id`` (an already stored DMP) or ``result_dmp`` (a DMP to store
        now with ``origin="correction"``, ``parent_id=parent_dmp_id``, name ``result_name``
        (default: the parent's name) and context ``result_context`` (default: the parent's)).
        ``merged`` (the merged trajectory y_m + y_cr[1:]) is stored with ``kind="merged"``
        linked to the resulting DMP, unless ``merged_id`` names a stored one.
        """
        if result_dmp is not None and result_dmp_id is not None:
            raise InvalidRecord("give result_dmp or result_dmp_id, not both")
        if merged is not None and merged_id is not None:
            raise InvalidRecord("give merged or merged_id, not both")
        draft = validate_record(
            CorrectionRecord,
            {
                "id": 0,
                "created_at": utcnow(),
                "parent_dmp_id": parent_dmp_id,
                "deficient_id": deficient_id,
                "corrective_id": corrective_id,
                "mark_time": mark_time,
                "mark_sample": mark_sample,
                "auto_cut": auto_cut,
                "final_cut": final_cut,
                "cut_time": cut_time,
                "gap": gap,
                "suggested_mark": suggested_mark,
                "lam": lam,
                "limits": None if limits is None else _jsonable(limits),
                "spec": None if spec is None else _jsonable(spec),
                "result_dmp_id": result_dmp_id,
                "merged_id": merged_id,
                "note": note,
            },
            "correction record",
        )
        return self._store_correction(
            draft,
            result_dmp=result_dmp,
            result_name=result_name,
            result_context=result_context,
            merged=merged,
        )

    def _store_correction(
        self,
        draft: CorrectionRecord,
        *,
        result_dmp: Any,
        result_name: str | None,
        result_context: DmpContext | Mapping[str, Any] | None,
        merged: Trajectory | None,
    ) -> CorrectionRecord:
        """Check the links of ``draft``, store the resulting DMP and merged trajectory if given,
        then the record itself; all in one transaction."""
        with self._db.write("the correction (its DMP, merged trajectory and record)") as conn:
            parent = None
            if draft.parent_dmp_id is not None:
                self._db.require(conn, "dmps", draft.parent_dmp_id, "parent DMP")
                parent = self._dmps.get_dmp(draft.parent_dmp_id, include_deleted=True)
            self._db.require(conn, "trajectories", draft.deficient_id, "deficient trajectory")
            self._db.require(conn, "trajectories", draft.corrective_id, "corrective trajectory")
            if draft.result_dmp_id is not None:
                self._db.require(conn, "dmps", draft.result_dmp_id, "resulting DMP")
            if draft.merged_id is not None:
                self._db.require(conn, "trajectories", draft.merged_id, "merged trajectory")
            if result_dmp is not None:
                if result_context is None and parent is not None:
                    result_context = parent.context
                result_context = _without_fit(result_context)
                stored = self._dmps.add_dmp(
                    result_dmp,
                    name=result_name or (parent.name if parent else "corrected DMP"),
                    origin="correction",
                    parent_id=draft.parent_dmp_id,
                    context=result_context,
                )
                draft = draft.model_copy(update={"result_dmp_id": stored.id})
            if merged is not None:
                mrec = self.add_trajectory(
                    merged, kind="merged", dmp_id=draft.result_dmp_id, source="correction"
                )
                draft = draft.model_copy(update={"merged_id": mrec.id})
            new_id = self._db.insert(
                conn,
                "INSERT INTO corrections(created_at, parent_dmp_id, deficient_id, corrective_id, "
                "result_dmp_id, merged_id, record) VALUES (?,?,?,?,?,?,?)",
                (
                    _ts(draft.created_at),
                    draft.parent_dmp_id,
                    draft.deficient_id,
                    draft.corrective_id,
                    draft.result_dmp_id,
                    draft.merged_id,
                    draft.model_dump_json(exclude={"id"}),
                ),
            )
            return draft.model_copy(update={"id": new_id})

    def add_correction_result(
        self,
        result: CorrectionResult,
        *,
        deficient_id: int,
        corrective_id: int,
        parent_dmp_id: int | None = None,
        name: str | None = None,
        context: DmpContext | Mapping[str, Any] | None = None,
        limits: Mapping[str, Any] | None = None,
        note: str = "",
        spec: CorrectionSpec | None = None,
    ) -> CorrectionRecord:
        """Store what :func:`dmp_teach.dmp.correct` produced, in one transaction: the modified
        DMP (``origin="correction"``, parent ``parent_dmp_id``), the merged trajectory and the
        correction record (mark, automatic and final cut, ``lam``, ``gap``, ``limits``, and
        ``spec``: everything the correction was asked, to redo it; its limits are the record's
        ``limits`` when none are given)."""
        if spec is not None and limits is None:
            limits = spec.limits_document()
        return self.add_correction(
            parent_dmp_id=parent_dmp_id,
            deficient_id=deficient_id,
            corrective_id=corrective_id,
            mark_time=float(result.mark_time),
            mark_sample=int(result.mark_index),
            suggested_mark=bool(result.suggested),
            auto_cut=int(result.auto_cut_index),
            final_cut=int(result.cut_index),
            cut_time=float(result.cut_time),
            gap=float(result.gap),
            lam=float(result.lam),
            limits=limits,
            spec=None if spec is None else spec.to_dict(),
            result_dmp=result.dmp,
            result_name=name,
            result_context=context,
            merged=result.merged,
            note=note,
        )

    def _correction_from_row(self, row: tuple[Any, ...]) -> CorrectionRecord:
        id_, text = row
        what = f"correction {id_} in {self._db.location}"
        try:
            doc = json.loads(text)
        except ValueError as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        doc["id"] = id_
        return validate_record(CorrectionRecord, doc, what)

    def get_correction(self, correction_id: int) -> CorrectionRecord:
        """The correction with id ``correction_id``; :class:`RecordNotFound` if none."""
        with self._db.read() as conn:
            row = conn.execute(
                "SELECT id, record FROM corrections WHERE id = ?", (int(correction_id),)
            ).fetchone()
        if row is None:
            raise RecordNotFound(
                f"no correction with id {correction_id} in the library {self._db.location}"
            )
        return self._correction_from_row(row)

    def list_corrections(self, *, dmp_id: int | None = None) -> list[CorrectionRecord]:
        """Corrections, by id; with ``dmp_id`` those whose parent or result is that DMP."""
        with self._db.read() as conn:
            if dmp_id is None:
                rows = conn.execute("SELECT id, record FROM corrections ORDER BY id").fetchall()
            else:
                rows = conn.execute(
                    "SELECT id, record FROM corrections WHERE parent_dmp_id = ? "
                    "OR result_dmp_id = ? ORDER BY id",
                    (int(dmp_id), int(dmp_id)),
                ).fetchall()
        return [self._correction_from_row(r) for r in rows]

    def correction_of(self, dmp_id: int) -> CorrectionRecord | None:
        """The correction that made DMP ``dmp_id`` (the newest, if several); ``None``: none."""
        with self._db.read() as conn:
            row = conn.execute(
                "SELECT id, record FROM corrections WHERE result_dmp_id = ? ORDER BY id DESC",
                (int(dmp_id),),
            ).fetchone()
        return None if row is None else self._correction_from_row(row)

    # -- lineage ----------------------------------------------------------------------------

    def lineage(self, dmp_id: int) -> list[LineageStep]:
        """The chain from the first ancestor (the original demonstration) to ``dmp_id``.

        Each step holds the DMP's summary and the correction that produced it from its parent
        (``None`` for the root and for manual edits / imports). Trashed ancestors are included
        (their ``deleted_at`` is set).
        """
        steps: list[LineageStep] = []
        seen: set[int] = set()
        with self._db.read() as conn:
            current: int | None = int(dmp_id)
            while current is not None:
                if current in seen:
                    raise InvalidRecord(f"DMP {current}: lineage contains a cycle")
                seen.add(current)
                row = conn.execute(f"{SUMMARY_SQL} WHERE id = ?", (current,)).fetchone()
                if row is None:
                    if not steps:
                        raise RecordNotFound(
                            f"no DMP with id {dmp_id} in the library {self._db.location}"
                        )
                    break
                summary = validate_record(
                    DmpSummary, dict(zip(SUMMARY_KEYS, row, strict=True)), f"DMP {row[0]}"
                )
                crow = conn.execute(
                    "SELECT id, record FROM corrections WHERE result_dmp_id = ? ORDER BY id DESC",
                    (current,),
                ).fetchone()
                correction = self._correction_from_row(crow) if crow else None
                steps.append(LineageStep(dmp=summary, correction=correction))
                current = summary.parent_id
        steps.reverse()
        return steps


def _without_fit(
    context: DmpContext | Mapping[str, Any] | None,
) -> DmpContext | Mapping[str, Any] | None:
    """A corrected DMP's context: its parent's without the parent's fit spec (the
    correction record holds how the corrected DMP was made)."""
    if isinstance(context, DmpContext):
        return context.model_copy(update={"fit": None})
    if context is not None:
        return {k: v for k, v in context.items() if k != "fit"}
    return None
