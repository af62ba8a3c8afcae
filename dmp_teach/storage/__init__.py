"""Persisted records (pydantic v2) and the DMP library (an SQLite file, or a PostgreSQL
database shared by several cells).

Everything the operator produces at the robot — DMPs with their context and lineage, the
recordings, the corrections, the teaching session's state — lives in one library:
``$DMP_TEACH_DB`` if set (a path or a ``postgresql://`` URL), else
``platformdirs.user_data_dir("dmp-teach")/library.sqlite3`` (the CLI's ``--db PATH|URL``
overrides both); ``open_library(url)`` opens any of them. File format, schema version,
migrations and the server: ``docs/library.md``.

API (all ids are ``int``; every write is one committed transaction)::

    from dmp_teach.storage import Library

    with Library.open(path=None, timeout=5.0, create=True) as lib:   # or Library(path)
        # DMPs
        rec = lib.add_dmp(dmp, name="insert peg", origin="demonstration",
                          parent_id=None, context={"robot_model": "arm7", "scenario": "A",
                                                   "operator_note": "first try"})
        rec = lib.get_dmp(rec.id)                 # DmpRecord (validated); rec.to_dmp() -> DMP
        lib.list_dmps(include_deleted=False, trash=False)   # list[DmpSummary], no arrays
        lib.lineage(rec.id)                       # list[LineageStep] root ... rec, + corrections
        lib.children(rec.id)                      # list[DmpSummary]
        lib.derive_dmp(rec.id, goal=None, tau=None, name=None, note=None)  # new version
        lib.delete_dmp(rec.id, force=False)       # to the trash; refuses while DMPs derive from it
        lib.restore_dmp(rec.id)
        lib.dependents(rec.id)                    # {"dmps": [...], "trajectories": [...]}
        lib.export_dmp(rec.id) -> dict            # portable JSON document
        lib.import_dmp(doc, name=None, as_new=False) -> ImportResult(record, created)
        # trajectories (call add_trajectory the moment a recording stops)
        tr = lib.add_trajectory(traj, kind=None, dmp_id=None, source="", note="")
        lib.get_trajectory(tr.id)                 # TrajectoryRecord; .to_trajectory()
        lib.list_trajectories(dmp_id=None, kind=None)         # list[TrajectorySummary]
        # corrections (stores the resulting DMP and merged trajectory in the same transaction)
        cr = lib.add_correction(parent_dmp_id=None, deficient_id=..., corrective_id=...,
                                mark_time=..., mark_sample=..., auto_cut=..., final_cut=...,
                                lam=..., cut_time=None, gap=None, suggested_mark=False,
                                limits=None,
                                result_dmp=new_dmp, result_name=None, result_context=None,
                                merged=merged_traj, note="")     # or result_dmp_id=, merged_id=
        cr = lib.add_correction_result(result, deficient_id=..., corrective_id=...,
                                       parent_dmp_id=None, name=None, context=None,
                                       limits=None, note="")   # a dmp.correct() result
        lib.get_correction(cr.id); lib.list_corrections(dmp_id=None)
        # the workflow's session (whole state each time + optional event, one transaction)
        s = lib.save_session(state="idle", session_id=None, ids={"current_dmp_id": None},
                             pending_mark=None, data={}, event="created", event_data=None)
        lib.append_event(s.id, "note", data={...}, from_state=None, to_state=None)
        lib.load_session(s.id); lib.latest_session(); lib.list_sessions()
        # grouping several writes into one transaction
        with lib.transaction():
            ...

Errors (all :class:`dmp_teach.errors.StorageError`): ``RecordNotFound`` (no such id, or the
record is in the trash), ``InvalidRecord`` (a record or import does not validate; the message
names the field, e.g. ``parameters.tau: Input should be greater than 0``), plain
``StorageError`` for not-a-library / newer-schema files (never modified), a busy library
(``"library is busy: ..."`` after ``timeout`` seconds) and refused deletes.

Records (:mod:`.models`): :class:`DmpRecord` (``id, name, created_at, parent_id, origin,
context: DmpContext, parameters: PrimitiveDocument, content_hash, deleted_at``),
:class:`DmpContext` (``robot_model, joint_names, cell, scenario, operator_note,
description``), :class:`PrimitiveDocument` (the formulation's own document, exactly
``to_dict()`` of the primitive; its formulation validates it), :class:`TrajectoryRecord`
(``id, kind, joint_names, t, y, yd, ydd, created_at, dmp_id, source, note, deleted_at``),
:class:`CorrectionRecord` (``id, created_at, parent_dmp_id, deficient_id, corrective_id,
mark_time, mark_sample, suggested_mark, auto_cut, final_cut, cut_time, gap, lam, limits,
result_dmp_id, merged_id, note``), :class:`SessionRecord` (``id, state, ids,
pending_mark: PendingMark(time, sample), data, created_at, updated_at,
events: tuple[SessionEvent(seq, at, name, from_state, to_state, data)]``).
"""

from dmp_teach.storage.library import (
    APPLICATION_ID,
    DB_ENV_VAR,
    SCHEMA_VERSION,
    ImportResult,
    Library,
    LibraryLocation,
    default_library_path,
    is_library_file,
    locate_library,
    open_library,
    resolve_library_path,
)
from dmp_teach.storage.models import (
    ORIGINS,
    CorrectionRecord,
    DmpContext,
    DmpRecord,
    DmpSummary,
    LineageStep,
    Origin,
    PendingMark,
    PrimitiveDocument,
    SessionEvent,
    SessionRecord,
    TrajectoryRecord,
    TrajectorySummary,
)
from dmp_teach.storage.portable import export_document, parse_document
from dmp_teach.storage.protocol import LibraryStore

__all__ = [
    "APPLICATION_ID",
    "DB_ENV_VAR",
    "ORIGINS",
    "SCHEMA_VERSION",
    "CorrectionRecord",
    "DmpContext",
    "DmpRecord",
    "DmpSummary",
    "ImportResult",
    "Library",
    "LibraryLocation",
    "LibraryStore",
    "LineageStep",
    "Origin",
    "PendingMark",
    "PrimitiveDocument",
    "SessionEvent",
    "SessionRecord",
    "TrajectoryRecord",
    "TrajectorySummary",
    "default_library_path",
    "export_document",
    "is_library_file",
    "locate_library",
    "open_library",
    "parse_document",
    "resolve_library_path",
]
