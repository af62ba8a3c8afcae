"""What the two backend connections (:class:`~dmp_teach.storage.sqlite.SqliteConnection`,
:class:`~dmp_teach.storage.postgres.PostgresConnection`) share, written once: the context
manager and the clean-up, how they name themselves, the busy message, :meth:`require` and
:meth:`transaction` (portable SQL over their own :meth:`write`). Each backend keeps every
dialect-specific line in its own module."""

from __future__ import annotations

from abc import ABCMeta, abstractmethod
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager, suppress
from typing import Any, Self

from dmp_teach.errors import RecordNotFound, StorageError


class BackendConnection(metaclass=ABCMeta):
    """The common half of a backend connection; a backend gives :attr:`location`,
    :attr:`timeout`, :meth:`write` and :meth:`close` (abstract: a class without them cannot
    be made)."""

    timeout: float

    @property
    @abstractmethod
    def location(self) -> str:
        """Where the library is (its file, or its server URL without a password)."""

    @abstractmethod
    def write(self, what: str = "the change") -> AbstractContextManager[Any]:
        """One write transaction (a savepoint when nested)."""

    @abstractmethod
    def close(self) -> None:
        """Close the connection (idempotent)."""

    def __del__(self) -> None:
        with suppress(Exception):
            self.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Library({self.location!r})"

    def _busy_error(self) -> StorageError:
        return StorageError(
            f"library is busy: another program held the library {self.location} for "
            f"{self.timeout:g} s; close the other dmp-teach window or try again"
        )

    @contextmanager
    def transaction(self, what: str = "the changes") -> Iterator[Any]:
        """Group several writes into one transaction (all or nothing).

        Nested transactions (and the write methods called inside) are savepoints: an inner
        failure that the caller catches undoes only the inner part. ``what`` names what is
        being saved, for the message when the commit fails (e.g. the disk is full).
        """
        with self.write(what) as conn:
            yield conn

    @staticmethod
    def require(conn: Any, table: str, id_: int, what: str) -> Any:
        """The ``(id, deleted_at)`` of row ``id_`` of ``table``; :class:`RecordNotFound`
        naming ``what`` when there is none (also for an id beyond 64-bit integers)."""
        if not -(2**63) <= int(id_) < 2**63:
            raise RecordNotFound(f"{what} {id_} does not exist in the library")
        cols = "id, deleted_at" if table in ("dmps", "trajectories") else "id, NULL"
        row = conn.execute(f"SELECT {cols} FROM {table} WHERE id = ?", (int(id_),)).fetchone()
        if row is None:
            raise RecordNotFound(f"{what} {id_} does not exist in the library")
        return row
