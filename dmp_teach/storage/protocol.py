"""The library as its users see it: one protocol, whatever holds the records.

:class:`LibraryStore` is what the workflow, the study and the front ends use of a library
(:class:`dmp_teach.storage.Library`, over an SQLite file or a PostgreSQL database). Every
write is one committed transaction; reads return validated records
(:mod:`dmp_teach.storage.models`). A library is opened by :func:`dmp_teach.storage.open_library`
from a path or a URL.

:class:`Backend` is what the library's plain parts (:mod:`~dmp_teach.storage.dmps`,
:mod:`~dmp_teach.storage.records`, :mod:`~dmp_teach.storage.sessions`) need of a backend
connection (:class:`~dmp_teach.storage.sqlite.SqliteConnection`,
:class:`~dmp_teach.storage.postgres.PostgresConnection`): transactions that yield a
:class:`Cursorish` connection running portable SQL (``?`` parameters, ``bytes`` for blobs),
:meth:`Backend.require` and :meth:`Backend.insert` (the new row's id, however the dialect
returns it). Every dialect-specific word lives in the backend modules.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import AbstractContextManager
from datetime import datetime
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.storage.models import (
    CorrectionRecord,
    DmpContext,
    DmpRecord,
    DmpSummary,
    LineageStep,
    PendingMark,
    SessionRecord,
    TrajectoryRecord,
    TrajectorySummary,
)

if TYPE_CHECKING:
    from dmp_teach.dmp.correction import CorrectionResult
    from dmp_teach.dmp.specs import CorrectionSpec

__all__ = ["Backend", "Cursorish", "LibraryStore", "SqlConnection"]


class Cursorish(Protocol):
    """The result of :meth:`SqlConnection.execute`: rows as tuples."""

    def fetchone(self) -> Any: ...

    def fetchall(self) -> list[Any]: ...

    def __iter__(self) -> Iterator[Any]: ...


class SqlConnection(Protocol):
    """The connection a backend's transaction yields: portable SQL with ``?`` parameters."""

    def execute(self, sql: str, args: Sequence[Any] = ..., /) -> Cursorish: ...

    def executemany(self, sql: str, rows: Iterable[Sequence[Any]], /) -> Any: ...


@runtime_checkable
class Backend(Protocol):
    """What the library's parts use of a backend connection (SQLite, PostgreSQL).

    The connection its transactions yield (and that :meth:`require`, :meth:`insert` and
    :meth:`reset_ids` take) is a :class:`SqlConnection` (typed ``Any``: ``sqlite3.Connection``
    is one as it is).
    """

    @property
    def location(self) -> str:
        """Where the library is: its file, or its server URL without a password."""
        ...

    readonly: bool
    timeout: float

    def read(self) -> AbstractContextManager[Any]:
        """One consistent snapshot for several reads (inside a write: that transaction)."""
        ...

    def write(self, what: str = "the change") -> AbstractContextManager[Any]:
        """One write transaction, serialised with every other writer of the library (a
        savepoint when nested); ``what`` names the change in its errors."""
        ...

    def transaction(self, what: str = "the changes") -> AbstractContextManager[Any]:
        """:meth:`write` for a caller grouping several saves."""
        ...

    def require(self, conn: Any, table: str, id_: int, what: str) -> Any:
        """The ``(id, deleted_at)`` of row ``id_`` of ``table``, or ``RecordNotFound``."""
        ...

    def insert(self, conn: Any, sql: str, args: tuple[Any, ...]) -> int:
        """Run an ``INSERT`` of one row into a table with an ``id`` key; the new id."""
        ...

    def close(self) -> None: ...

    @property
    def schema_version(self) -> int: ...

    def integrity_check(self) -> str:
        """``"ok"`` for a sound library, else what is wrong."""
        ...

    def reset_ids(self, conn: Any, tables: Sequence[str]) -> None:
        """After rows were inserted with explicit ids (a copy): let new ids follow them."""
        ...


@runtime_checkable
class LibraryStore(Protocol):
    """A DMP library: DMPs with their lineage, trajectories, corrections, sessions."""

    @property
    def location(self) -> str:
        """Where the library is: its file, or its server URL without a password."""
        ...

    def close(self) -> None: ...

    def transaction(self, what: str = "the changes") -> AbstractContextManager[Any]:
        """One transaction around several writes (``what`` names it in an error)."""
        ...

    # -- DMPs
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
    ) -> DmpRecord: ...

    def get_dmp(
        self, dmp_id: int, *, include_deleted: bool = False, verify: bool = True
    ) -> DmpRecord: ...

    def list_dmps(
        self, *, include_deleted: bool = False, trash: bool = False
    ) -> list[DmpSummary]: ...

    def children(self, dmp_id: int) -> list[DmpSummary]: ...

    def lineage(self, dmp_id: int) -> list[LineageStep]: ...

    def derive_dmp(
        self,
        dmp_id: int,
        *,
        goal: Sequence[float] | np.ndarray | None = None,
        tau: float | None = None,
        name: str | None = None,
        note: str | None = None,
        origin: str = "manual_edit",
    ) -> DmpRecord: ...

    # -- trajectories
    def add_trajectory(
        self,
        trajectory: Trajectory,
        *,
        kind: str | None = None,
        dmp_id: int | None = None,
        source: str = "",
        note: str = "",
        created_at: datetime | None = None,
    ) -> TrajectoryRecord: ...

    def get_trajectory(self, trajectory_id: int) -> TrajectoryRecord: ...

    def list_trajectories(
        self, *, dmp_id: int | None = None, kind: str | None = None
    ) -> list[TrajectorySummary]: ...

    # -- corrections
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
    ) -> CorrectionRecord: ...

    def get_correction(self, correction_id: int) -> CorrectionRecord: ...

    def list_corrections(self, *, dmp_id: int | None = None) -> list[CorrectionRecord]: ...

    def correction_of(self, dmp_id: int) -> CorrectionRecord | None: ...

    # -- sessions
    def save_session(
        self,
        *,
        state: str,
        session_id: int | None = None,
        ids: Mapping[str, int | None] | None = None,
        pending_mark: PendingMark | float | None = None,
        data: Mapping[str, Any] | None = None,
        event: str | None = None,
        event_data: Mapping[str, Any] | None = None,
    ) -> SessionRecord: ...

    def load_session(self, session_id: int, *, events: bool = True) -> SessionRecord: ...

    def latest_session(self) -> SessionRecord | None: ...
