"""Portable DMP documents: what ``library export`` writes and ``library import`` reads.

An export file **is** the DMP JSON document of :meth:`dmp_teach.dmp.DMP.to_dict`
(``"format": "dmp-teach/dmp"``, ``"version": 1``, the parameters), plus one extra top-level
key ``"library"`` holding the record's name, origin, context, creation time and original id::

    {"format": "dmp-teach/dmp", "version": 1, "formulation": ..., "tau": ..., ...,
     "library": {"name": "peg insert", "origin": "correction", "created_at": "...",
                 "context": {...}, "exported_from": {"id": 12, "parent_id": 9,
                 "content_hash": "..."}, "exported_at": "..."}}

Import accepts that, and a plain DMP document as written by ``dmp-teach fit`` (no
``"library"`` key; the name then comes from the file name).
"""

from __future__ import annotations

from typing import Any

from pydantic import AwareDatetime, Field, ValidationError

from dmp_teach.errors import InvalidRecord
from dmp_teach.storage.models import (
    DMP_FORMAT,
    DmpContext,
    DmpRecord,
    Origin,
    PrimitiveDocument,
    _Record,
    describe_validation_error,
    normalised_document,
    utcnow,
)

#: The top-level key that carries the library metadata in an export file.
LIBRARY_KEY = "library"


class ExportedFrom(_Record):
    """Where an exported DMP came from."""

    id: int
    parent_id: int | None = None
    content_hash: str = ""


class LibraryMeta(_Record):
    """The ``"library"`` part of an export document."""

    name: str = Field(min_length=1)
    origin: Origin
    created_at: AwareDatetime
    context: DmpContext = Field(default_factory=DmpContext)
    exported_from: ExportedFrom | None = None
    exported_at: AwareDatetime | None = None


def export_document(record: DmpRecord) -> dict[str, Any]:
    """The portable JSON document of ``record`` (see the module docstring)."""
    doc = record.parameters.to_dmp_dict()
    meta = LibraryMeta(
        name=record.name,
        origin=record.origin,
        created_at=record.created_at,
        context=record.context,
        exported_from=ExportedFrom(
            id=record.id, parent_id=record.parent_id, content_hash=record.content_hash
        ),
        exported_at=utcnow(),
    )
    doc[LIBRARY_KEY] = meta.model_dump(mode="json")
    return doc


def parse_document(doc: Any, what: str) -> tuple[PrimitiveDocument, LibraryMeta | None]:
    """Validate an export document or a plain DMP document.

    Returns the parameters and the library metadata (``None`` for a plain DMP document).
    Raises :class:`InvalidRecord` naming every bad field (``what`` names the source).
    """
    if not isinstance(doc, dict):
        raise InvalidRecord(f"{what} is not a DMP document (expected a JSON object)")
    if doc.get("format") != DMP_FORMAT:
        raise InvalidRecord(
            f"{what} is not a dmp-teach DMP document (format is {doc.get('format')!r}, "
            f"expected {DMP_FORMAT!r})"
        )
    version = doc.get("version")
    if isinstance(version, int) and not isinstance(version, bool) and version > 1:
        raise InvalidRecord(
            f"{what} is a DMP document of version {version}, newer than this dmp-teach reads "
            "(1); upgrade dmp-teach"
        )
    body = {k: v for k, v in doc.items() if k != LIBRARY_KEY}
    params = normalised_document(body, what)  # by its formulation, every bad field named
    meta = None
    if LIBRARY_KEY in doc:
        try:
            meta = LibraryMeta.model_validate(doc[LIBRARY_KEY])
        except ValidationError as exc:
            parts = describe_validation_error(exc).split("; ")
            detail = "; ".join(f"{LIBRARY_KEY}.{p}" for p in parts)
            raise InvalidRecord(f"{what} is invalid: {detail}") from exc
    return params, meta


__all__ = ["LIBRARY_KEY", "ExportedFrom", "LibraryMeta", "export_document", "parse_document"]
