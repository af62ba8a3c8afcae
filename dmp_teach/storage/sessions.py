"""The teaching sessions' records: the whole state and an append-only history."""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from dmp_teach.errors import InvalidRecord, RecordNotFound
from dmp_teach.storage.models import (
    PendingMark,
    SessionEvent,
    SessionRecord,
    utcnow,
    validate_record,
)
from dmp_teach.storage.protocol import Backend
from dmp_teach.storage.schema import (
    _jsonable,
    _ts,
)


class SessionTables:
    """The session part of :class:`dmp_teach.storage.Library`, over its connection ``db``."""

    def __init__(self, db: Backend) -> None:
        self._db = db

    # -- sessions ---------------------------------------------------------------------------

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
    ) -> SessionRecord:
        """Write the session's whole current state (and optionally append one history event),
        in one transaction. ``session_id=None`` creates a new session.

        ``ids``, ``pending_mark`` and ``data`` replace the stored values (``None`` = empty /
        no mark). ``event`` appends ``SessionEvent(name=event, from_state=<previous state>,
        to_state=state, data=event_data)``. Returns the stored session with its history.
        """
        if isinstance(pending_mark, int | float) and not isinstance(pending_mark, bool):
            pending_mark = PendingMark(time=float(pending_mark))
        now = utcnow()
        draft = validate_record(
            SessionRecord,
            {
                "id": session_id or 0,
                "state": state,
                "ids": dict(ids or {}),
                "pending_mark": pending_mark,
                "data": _jsonable(dict(data or {})),
                "created_at": now,
                "updated_at": now,
            },
            "session record",
        )
        mark = None if draft.pending_mark is None else draft.pending_mark.model_dump_json()
        with self._db.write("the session's state") as conn:
            if session_id is None:
                sid = self._db.insert(
                    conn,
                    "INSERT INTO sessions(created_at, updated_at, state, ids, pending_mark, data) "
                    "VALUES (?,?,?,?,?,?)",
                    (
                        _ts(now),
                        _ts(now),
                        draft.state,
                        json.dumps(draft.ids),
                        mark,
                        json.dumps(draft.data),
                    ),
                )
                previous = None
            else:
                sid = int(session_id)
                row = conn.execute("SELECT state FROM sessions WHERE id = ?", (sid,)).fetchone()
                if row is None:
                    raise RecordNotFound(
                        f"no session with id {sid} in the library {self._db.location}"
                    )
                previous = row[0]
                conn.execute(
                    "UPDATE sessions SET updated_at = ?, state = ?, ids = ?, pending_mark = ?, "
                    "data = ? WHERE id = ?",
                    (
                        _ts(now),
                        draft.state,
                        json.dumps(draft.ids),
                        mark,
                        json.dumps(draft.data),
                        sid,
                    ),
                )
            if event is not None:
                self.append_event(
                    sid, event, data=event_data, from_state=previous, to_state=draft.state
                )
            return self.load_session(sid)

    def append_event(
        self,
        session_id: int,
        name: str,
        *,
        data: Mapping[str, Any] | None = None,
        from_state: str | None = None,
        to_state: str | None = None,
    ) -> SessionEvent:
        """Append one event to a session's history (append-only); one transaction."""
        at = utcnow()
        with self._db.write(f"the session event {name!r}") as conn:
            self._db.require(conn, "sessions", int(session_id), "session")
            seq = int(
                conn.execute(
                    "SELECT COALESCE(MAX(seq), 0) + 1 FROM session_events WHERE session_id = ?",
                    (int(session_id),),
                ).fetchone()[0]
            )
            ev = validate_record(
                SessionEvent,
                {
                    "seq": seq,
                    "at": at,
                    "name": name,
                    "from_state": from_state,
                    "to_state": to_state,
                    "data": _jsonable(dict(data or {})),
                },
                "session event",
            )
            conn.execute(
                "INSERT INTO session_events(session_id, seq, at, name, from_state, to_state, data) "
                "VALUES (?,?,?,?,?,?,?)",
                (
                    int(session_id),
                    seq,
                    _ts(at),
                    ev.name,
                    ev.from_state,
                    ev.to_state,
                    json.dumps(ev.data),
                ),
            )
        return ev

    def load_session(self, session_id: int, *, events: bool = True) -> SessionRecord:
        """The session with id ``session_id`` and (unless ``events=False``) its history."""
        with self._db.read() as conn:
            row = conn.execute(
                "SELECT id, created_at, updated_at, state, ids, pending_mark, data FROM sessions "
                "WHERE id = ?",
                (int(session_id),),
            ).fetchone()
            if row is None:
                raise RecordNotFound(
                    f"no session with id {session_id} in the library {self._db.location}"
                )
            ev_rows = (
                conn.execute(
                    "SELECT seq, at, name, from_state, to_state, data FROM session_events "
                    "WHERE session_id = ? ORDER BY seq",
                    (int(session_id),),
                ).fetchall()
                if events
                else []
            )
        id_, created_at, updated_at, state, ids, mark, data = row
        what = f"session {id_} in {self._db.location}"
        try:
            doc = {
                "id": id_,
                "created_at": created_at,
                "updated_at": updated_at,
                "state": state,
                "ids": json.loads(ids),
                "pending_mark": None if mark is None else json.loads(mark),
                "data": json.loads(data),
                "events": [
                    {
                        "seq": e[0],
                        "at": e[1],
                        "name": e[2],
                        "from_state": e[3],
                        "to_state": e[4],
                        "data": json.loads(e[5]),
                    }
                    for e in ev_rows
                ],
            }
        except ValueError as exc:
            raise InvalidRecord(f"{what} is unreadable: {exc}") from exc
        return validate_record(SessionRecord, doc, what)

    def latest_session(self) -> SessionRecord | None:
        """The most recently updated session (with its history), or ``None``."""
        with self._db.read() as conn:
            row = conn.execute(
                "SELECT id FROM sessions ORDER BY updated_at DESC, id DESC LIMIT 1"
            ).fetchone()
        return None if row is None else self.load_session(int(row[0]))

    def list_sessions(self) -> list[SessionRecord]:
        """All sessions, by id, without their histories."""
        with self._db.read() as conn:
            ids = [int(r[0]) for r in conn.execute("SELECT id FROM sessions ORDER BY id")]
        return [self.load_session(i, events=False) for i in ids]
