"""DMP records: add, get, list, derive, delete/restore, export/import."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np

from dmp_teach.dmp import validate_tau, validate_vector
from dmp_teach.dmp.formulations import DEFAULT_FORMULATION, get_formulation
from dmp_teach.errors import InvalidParameters, InvalidRecord, RecordNotFound, StorageError
from dmp_teach.storage.models import (
    DmpContext,
    DmpRecord,
    DmpSummary,
    PrimitiveDocument,
    normalised_document,
    utcnow,
    validate_document,
    validate_record,
)
from dmp_teach.storage.portable import export_document, parse_document
from dmp_teach.storage.protocol import Backend
from dmp_teach.storage.schema import (
    _dmp_document,
    _ts,
    decode_arrays,
    encode_arrays,
)
from dmp_teach.storage.text import check_text, printable

#: A DMP summary row (no arrays) and its keys, for the DMP and lineage parts.
SUMMARY_SQL = (
    "SELECT id, name, origin, parent_id, created_at, n_dims, n_basis, tau, formulation, "
    "robot_model, scenario, operator_note, deleted_at FROM dmps"
)
SUMMARY_KEYS = (
    "id",
    "name",
    "origin",
    "parent_id",
    "created_at",
    "n_dims",
    "n_basis",
    "tau",
    "formulation",
    "robot_model",
    "scenario",
    "operator_note",
    "deleted_at",
)


class DmpTables:
    """The DMP part of :class:`dmp_teach.storage.Library`, over its connection ``db``."""

    def __init__(self, db: Backend) -> None:
        self._db = db

    # -- DMPs -------------------------------------------------------------------------------

    def add_dmp(
        self,
        dmp: Any,
        *,
        name: str,
        origin: str,
        parent_id: int | None = None,
        context: DmpContext | Mapping[str, Any] | None = None,
        created_at: datetime | None = None,
        trajectory_ids: Sequence[int] = (),
    ) -> DmpRecord:
        """Store a DMP; one transaction. Returns the stored record (with its new id).

        ``dmp`` is a primitive of a registered formulation (:class:`dmp_teach.dmp.DMP` ...), its
        ``to_dict()`` document, or a :class:`PrimitiveDocument`; its formulation validates it,
        and the record stores ``from_dict(document).to_dict()``. ``origin`` is one of
        :data:`ORIGINS`. ``context`` defaults to an empty context; its ``joint_names`` default
        to the DMP's. ``trajectory_ids``: stored trajectories not linked to any DMP yet (e.g.
        the demonstration the DMP was fitted to) that are linked to the new DMP in the same
        transaction (``InvalidRecord`` if one is
        already linked to another DMP).
        """
        params = normalised_document(_dmp_document(dmp), "DMP parameters")
        ctx = self._context(context, params)
        check_text(name, "DMP name", "name")
        check_text(ctx.operator_note, "note", "note")
        record = validate_record(
            DmpRecord,
            {
                "id": 0,
                "name": name,
                "created_at": created_at or utcnow(),
                "parent_id": parent_id,
                "origin": origin,
                "context": ctx,
                "parameters": params,
                "content_hash": params.content_hash(),
            },
            "DMP record",
        )
        with self._db.write(f"the DMP {name!r}") as conn:
            if parent_id is not None:
                self._db.require(conn, "dmps", parent_id, "parent DMP")
            new_id = self._insert_dmp(conn, record)
            for trajectory_id in trajectory_ids:
                self._link_trajectory(conn, int(trajectory_id), new_id)
        return record.model_copy(update={"id": new_id})

    def _link_trajectory(self, conn: Any, trajectory_id: int, dmp_id: int) -> None:
        self._db.require(conn, "trajectories", trajectory_id, "trajectory")
        (linked,) = conn.execute(
            "SELECT dmp_id FROM trajectories WHERE id = ?", (trajectory_id,)
        ).fetchone()
        if linked is not None:
            raise InvalidRecord(
                f"trajectory {trajectory_id} already belongs to DMP {linked}; it is not linked "
                f"to a second one",
                param="trajectory_ids",
            )
        conn.execute("UPDATE trajectories SET dmp_id = ? WHERE id = ?", (dmp_id, trajectory_id))

    @staticmethod
    def _context(
        context: DmpContext | Mapping[str, Any] | None, params: PrimitiveDocument
    ) -> DmpContext:
        if context is None:
            ctx = DmpContext()
        elif isinstance(context, DmpContext):
            ctx = context
        else:
            ctx = validate_record(DmpContext, dict(context), "DMP context")
        if not ctx.joint_names:
            ctx = ctx.model_copy(update={"joint_names": params.joint_names})
        elif tuple(ctx.joint_names) != tuple(params.joint_names):
            raise InvalidRecord(
                f"context.joint_names {list(ctx.joint_names)} differ from the DMP's joint names "
                f"{list(params.joint_names)}"
            )
        return ctx

    def _insert_dmp(self, conn: Any, record: DmpRecord) -> int:
        params = record.parameters
        arrays = get_formulation(params.formulation).array_fields
        scalars = {k: v for k, v in params.to_dmp_dict().items() if k not in arrays}
        blob = encode_arrays(params.arrays())
        ctx = record.context
        new_id = self._db.insert(
            conn,
            "INSERT INTO dmps(name, created_at, parent_id, origin, context, "
            "n_dims, n_basis, tau, formulation, robot_model, scenario, operator_note, "
            "content_hash, deleted_at) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
            (
                record.name,
                _ts(record.created_at),
                record.parent_id,
                record.origin,
                ctx.model_dump_json(),
                params.n_dims,
                params.n_basis,
                params.tau,
                params.formulation,
                ctx.robot_model,
                ctx.scenario,
                ctx.operator_note,
                record.content_hash,
                None if record.deleted_at is None else _ts(record.deleted_at),
            ),
        )
        conn.execute(
            "INSERT INTO dmp_data(dmp_id, params, arrays) VALUES (?,?,?)",
            (new_id, json.dumps(scalars), blob),
        )
        return new_id

    _DMP_COLUMNS = (
        "id, name, created_at, parent_id, origin, context, params, arrays, content_hash, deleted_at"
    )
    _DMP_FROM = "dmps JOIN dmp_data ON dmp_data.dmp_id = dmps.id"

    def _dmp_from_row(self, row: tuple[Any, ...], *, verify: bool = True) -> DmpRecord:
        id_, name, created_at, parent_id, origin, context, params, blob, chash, deleted = row
        what = f"DMP {id_} in {self._db.location}"
        try:
            doc = json.loads(params)
            ctx = json.loads(context)
        except ValueError as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        if not isinstance(doc, dict):
            raise InvalidRecord(f"{what} is unreadable: its parameters are not a JSON object")
        # the formulation's array fields, in its order (the joint DMP's six since schema 1)
        formulation = doc.setdefault("formulation", DEFAULT_FORMULATION)
        try:
            fields = get_formulation(formulation).array_fields
        except InvalidParameters as exc:
            raise InvalidRecord(f"{what} is invalid: parameters.formulation: {exc}") from exc
        try:
            arrays = decode_arrays(blob, len(fields))
        except (ValueError, OSError) as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        doc.update(zip(fields, arrays, strict=True))
        record = validate_record(
            DmpRecord,
            {
                "id": id_,
                "name": name,
                "created_at": created_at,
                "parent_id": parent_id,
                "origin": origin,
                "context": ctx,
                "parameters": validate_document(doc, what, "parameters."),
                "content_hash": chash,
                "deleted_at": deleted,
            },
            what,
        )
        if verify and record.parameters.content_hash() != chash:
            raise InvalidRecord(
                f"{what} was changed outside dmp-teach or is damaged: its parameters no longer "
                f"match their content hash (stored {str(chash)[:12]}…, now "
                f"{record.parameters.content_hash()[:12]}…); it is not used. Restore a backup, "
                f"or look at it with `dmp-teach library show {id_} --unverified`"
            )
        return record

    def get_dmp(
        self, dmp_id: int, *, include_deleted: bool = False, verify: bool = True
    ) -> DmpRecord:
        """The DMP with id ``dmp_id`` (validated). A trashed one only with ``include_deleted``.

        Raises :class:`RecordNotFound` (a ``StorageError``) if there is none, and
        :class:`InvalidRecord` if its parameters no longer match the content hash stored with
        them (a changed or damaged file) unless ``verify`` is false (to look at it).
        """
        with self._db.read() as conn:
            row = conn.execute(
                f"SELECT {self._DMP_COLUMNS} FROM {self._DMP_FROM} WHERE id = ?", (int(dmp_id),)
            ).fetchone()
        if row is None:
            raise RecordNotFound(f"no DMP with id {dmp_id} in the library {self._db.location}")
        if row[-1] is not None and not include_deleted:
            raise RecordNotFound(
                f"DMP {dmp_id} is in the trash; restore it first (it keeps its id {dmp_id})"
            )
        return self._dmp_from_row(row, verify=verify)

    def _summary_rows(
        self, where: str = "", args: Sequence[Any] = ()
    ) -> tuple[list[DmpSummary], list[UnreadableRecord]]:
        with self._db.read() as conn:
            rows = conn.execute(f"{SUMMARY_SQL} {where} ORDER BY id", args).fetchall()
        keys = SUMMARY_KEYS
        good, bad = [], []
        for r in rows:  # one bad row hides nothing else (issue 25 item 11)
            try:
                good.append(
                    validate_record(DmpSummary, dict(zip(keys, r, strict=True)), f"DMP {r[0]}")
                )
            except InvalidRecord as exc:
                bad.append(UnreadableRecord(id=r[0], reason=str(exc)))
        return good, bad

    def _summaries(self, where: str = "", args: Sequence[Any] = ()) -> list[DmpSummary]:
        return self._summary_rows(where, args)[0]

    @staticmethod
    def _list_where(include_deleted: bool, trash: bool) -> str:
        if trash:
            return "WHERE deleted_at IS NOT NULL"
        return "" if include_deleted else "WHERE deleted_at IS NULL"

    def list_dmps(self, *, include_deleted: bool = False, trash: bool = False) -> list[DmpSummary]:
        """Summaries (no arrays) of the DMPs, by id. ``trash=True``: only the trashed ones.

        A row that does not validate (changed by another program) is left out; see
        :meth:`unreadable_dmps`."""
        return self._summaries(self._list_where(include_deleted, trash))

    def unreadable_dmps(
        self, *, include_deleted: bool = False, trash: bool = False
    ) -> list[UnreadableRecord]:
        """The DMP rows :meth:`list_dmps` leaves out because they do not validate, by id."""
        return self._summary_rows(self._list_where(include_deleted, trash))[1]

    def children(self, dmp_id: int) -> list[DmpSummary]:
        """DMPs (not trashed) whose parent is ``dmp_id``."""
        return self._summaries("WHERE parent_id = ? AND deleted_at IS NULL", (int(dmp_id),))

    def find_dmps_by_hash(self, content_hash: str) -> list[int]:
        """Ids of the (not trashed) DMPs whose parameters hash to ``content_hash``."""
        with self._db.read() as conn:
            rows = conn.execute(
                "SELECT id FROM dmps WHERE content_hash = ? AND deleted_at IS NULL ORDER BY id",
                (content_hash,),
            ).fetchall()
        return [int(r[0]) for r in rows]

    def derive_dmp(
        self,
        dmp_id: int,
        *,
        goal: Sequence[float] | np.ndarray | None = None,
        tau: float | None = None,
        name: str | None = None,
        note: str | None = None,
        origin: str = "manual_edit",
    ) -> DmpRecord:
        """A new version of DMP ``dmp_id`` (its parent) with a new goal / tau / name / note.

        The goal and tau are changed through ``DMP.with_goal`` / ``DMP.with_tau`` (the DMP
        engine's own modification), so the new record rolls out exactly like the modified DMP.
        The old record stays.
        """
        base = self.get_dmp(dmp_id)
        dmp = base.to_dmp()
        if goal is not None:  # validated as `fit` validates a DMP (dmp.validate_vector)
            g = np.asarray(goal, dtype=float).reshape(-1)
            if g.shape != (base.parameters.n_dims,):
                raise InvalidParameters(
                    f"goal has {g.shape[0]} values but DMP {dmp_id} has "
                    f"{base.parameters.n_dims} joints ({', '.join(base.parameters.joint_names)})",
                    param="goal",
                )
            dmp = dmp.with_goal(validate_vector(g, base.parameters.n_dims, "goal"))
        if tau is not None:
            dmp = dmp.with_tau(validate_tau(tau))
        if name is not None and not name.strip():
            raise InvalidParameters(
                f"a DMP name must not be empty; give a name or leave it out to keep "
                f"{printable(base.name)!r}",
                param="name",
            )
        ctx = base.context
        if note is not None:
            ctx = ctx.model_copy(update={"operator_note": note})
        return self.add_dmp(
            dmp, name=name or base.name, origin=origin, parent_id=base.id, context=ctx
        )

    def dependents(self, dmp_id: int) -> dict[str, list[int]]:
        """Records (not trashed) that depend on DMP ``dmp_id``: child DMPs, its trajectories."""
        with self._db.read() as conn:
            kids = conn.execute(
                "SELECT id FROM dmps WHERE parent_id = ? AND deleted_at IS NULL ORDER BY id",
                (int(dmp_id),),
            ).fetchall()
            trajs = conn.execute(
                "SELECT id FROM trajectories WHERE dmp_id = ? AND deleted_at IS NULL ORDER BY id",
                (int(dmp_id),),
            ).fetchall()
        return {"dmps": [int(r[0]) for r in kids], "trajectories": [int(r[0]) for r in trajs]}

    def delete_dmp(self, dmp_id: int, *, force: bool = False) -> DmpSummary:
        """Move DMP ``dmp_id`` to the trash (recoverable with :meth:`restore_dmp`).

        Its own trajectories (``dmp_id`` links: its demonstration, evaluations, merged
        trajectory) go to the trash with it, stamped with the same time, and come back with it.
        Refuses (``StorageError``) while child DMPs (corrections, manual edits) depend on it,
        unless ``force``; forcing trashes only this DMP and its trajectories (children keep it as
        their parent, and :meth:`lineage` still shows it, marked deleted).
        """
        with self._db.write(f"moving DMP {dmp_id} to the trash") as conn:
            row = self._db.require(conn, "dmps", int(dmp_id), "DMP")
            if row[1] is not None:
                raise StorageError(f"DMP {dmp_id} is already in the trash")
            kids = self.dependents(dmp_id)["dmps"]
            if kids and not force:
                head = "DMP" if len(kids) == 1 else "DMPs"
                raise StorageError(
                    f"DMP {dmp_id} cannot be deleted: {head} {', '.join(map(str, kids))} "
                    f"{'depends' if len(kids) == 1 else 'depend'} on it (derived from it); "
                    f"force the delete to move it to the trash anyway",
                    param="force",
                )
            stamp = _ts(utcnow())
            conn.execute("UPDATE dmps SET deleted_at = ? WHERE id = ?", (stamp, int(dmp_id)))
            conn.execute(
                "UPDATE trajectories SET deleted_at = ? WHERE dmp_id = ? AND deleted_at IS NULL",
                (stamp, int(dmp_id)),
            )
        return self.get_dmp(dmp_id, include_deleted=True).summary()

    def restore_dmp(self, dmp_id: int) -> DmpSummary:
        """Take DMP ``dmp_id`` out of the trash, with the trajectories trashed together with it."""
        with self._db.write(f"restoring DMP {dmp_id}") as conn:
            row = self._db.require(conn, "dmps", int(dmp_id), "DMP")
            if row[1] is None:
                raise StorageError(f"DMP {dmp_id} is not in the trash")
            conn.execute(
                "UPDATE trajectories SET deleted_at = NULL WHERE dmp_id = ? AND deleted_at = "
                "(SELECT deleted_at FROM dmps WHERE id = ?)",
                (int(dmp_id), int(dmp_id)),
            )
            conn.execute("UPDATE dmps SET deleted_at = NULL WHERE id = ?", (int(dmp_id),))
        return self.get_dmp(dmp_id).summary()

    # -- portable documents -------------------------------------------------------------------

    def export_dmp(self, dmp_id: int) -> dict[str, Any]:
        """The portable JSON document of DMP ``dmp_id`` (:func:`.portable.export_document`)."""
        return export_document(self.get_dmp(dmp_id))

    def import_dmp(
        self,
        doc: Any,
        *,
        name: str | None = None,
        as_new: bool = False,
        what: str = "import document",
    ) -> ImportResult:
        """Store a portable document (an export, or a plain ``dmp-teach fit`` output).

        The record gets ``origin="import"``, no parent, and the exported name and context.
        If a (not trashed) DMP with the same parameters (content hash) exists, nothing is
        stored and that record is returned with ``created=False`` — unless ``as_new``.
        ``what`` names the source in error messages. Raises :class:`InvalidRecord`.
        """
        params, meta = parse_document(doc, what)
        if not as_new:
            existing = self.find_dmps_by_hash(params.content_hash())
            if existing:
                return ImportResult(record=self.get_dmp(existing[0]), created=False)
        final_name = name or (meta.name if meta else None) or "imported DMP"
        record = self.add_dmp(
            params,
            name=final_name,
            origin="import",
            context=meta.context if meta else None,
        )
        return ImportResult(record=record, created=True)


@dataclass(frozen=True)
class UnreadableRecord:
    """A stored row that does not validate: its ``id`` and why (``reason``, one line)."""

    id: int
    reason: str


@dataclass(frozen=True)
class ImportResult:
    """What :meth:`Library.import_dmp` did: the record, and whether it is new."""

    record: DmpRecord
    created: bool
