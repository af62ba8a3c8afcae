"""The persisted records (pydantic v2 models).

Every record the library stores or returns is one of these models; every record read from the
database or from an imported file is validated through them, and a record that does not
validate raises :class:`~dmp_teach.errors.InvalidRecord` naming the offending field(s)
(``parameters.weights: expected a 2-D array of numbers, got shape (7,)``).

Arrays (``goal``, ``y0``, ``weights``, ``centers``, ``widths``, trajectory ``t``/``y``/...) are
held as ``numpy.ndarray`` of ``float64``; in JSON mode (``model_dump(mode="json")``) they become
nested lists whose float values round-trip exactly (``repr`` precision). In the database they are
stored as binary ``.npy`` bytes, never as JSON number lists.

Shapes (``n_dims`` joints, ``n_basis`` basis functions, ``n_samples`` samples):

* :class:`PrimitiveDocument` – a DMP's parameters: its formulation's own document
  (``to_dict()`` of the primitive), validated by that formulation; the paper's joint DMP's is
  :class:`dmp_teach.dmp.document.DmpParameters` (``goal``, ``y0``: ``(n_dims,)``;
  ``weights``: ``(n_dims, n_basis)``; ...). Storage names none of its fields.
* :class:`TrajectoryRecord` – ``t``: ``(n_samples,)``; ``y``, ``yd``, ``ydd``:
  ``(n_samples, n_dims)``.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from typing import Annotated, Any, ClassVar, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    AwareDatetime,
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    ValidationError,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from dmp_teach.dmp.document import Matrix, Vector, describe_validation_error
from dmp_teach.dmp.formulations import (
    DEFAULT_FORMULATION,
    Primitive,
    get_formulation,
    load_primitive,
)
from dmp_teach.dmp.parameters import jsonable
from dmp_teach.dmp.specs import CorrectionSpec, FitSpec
from dmp_teach.dmp.trajectory import TRAJECTORY_KINDS, Trajectory, TrajectoryKind
from dmp_teach.errors import DmpTeachError, InvalidRecord

FloatArray = NDArray[np.float64]

#: The ``format`` and ``version`` of the DMP JSON document (owned by :mod:`dmp_teach.dmp`).
DMP_FORMAT = "dmp-teach/dmp"
DMP_FORMAT_VERSION = 1

#: Where a DMP came from.
Origin = Literal["demonstration", "correction", "manual_edit", "import"]
ORIGINS: tuple[Origin, ...] = ("demonstration", "correction", "manual_edit", "import")


def utcnow() -> datetime:
    """The current time, timezone-aware UTC (what every ``created_at`` holds)."""
    return datetime.now(UTC)


_ModelT = TypeVar("_ModelT", bound=BaseModel)


def validate_record(model: type[_ModelT], data: Any, what: str) -> _ModelT:
    """``model.model_validate(data)``, turning a ValidationError into :class:`InvalidRecord`.

    ``what`` names the record in the message (``"DMP 12"``, ``"import file x.json"``).
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InvalidRecord(f"{what} is invalid: {describe_validation_error(exc)}") from exc


def _checked(parse: Callable[[Any], object], value: dict[str, Any] | None) -> Any:
    """``value`` when ``parse`` accepts it (a spec document), else a ValueError for pydantic."""
    if value is not None:
        try:
            parse(value)
        except DmpTeachError as exc:
            raise ValueError(str(exc)) from None
    return value


class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    def __eq__(self, other: object) -> bool:
        # value equality that works with numpy array fields (compares the JSON form)
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, BaseModel)
        return bool(self.model_dump(mode="json") == other.model_dump(mode="json"))

    __hash__ = None  # type: ignore[assignment]


# --------------------------------------------------------------------------------------------
# DMP
# --------------------------------------------------------------------------------------------


class PrimitiveDocument:
    """A formulation's own document of a DMP, as the library holds it (``DmpRecord.parameters``).

    The document is the formulation's (:mod:`dmp_teach.dmp.formulations`): its ``"formulation"``
    id names the registered formulation that validates it (``check``), loads it
    (``from_dict``) and says which of its keys are float arrays (``array_fields``: held here as
    read-only ``float64`` arrays, stored as ``.npy`` bytes). Storage reads nothing of it but
    what every primitive has (:class:`~dmp_teach.dmp.formulations.Primitive`: ``tau``,
    ``n_dims``, ``n_basis``, ``goal``, ``y0``, ``joint_names``); any other field is an
    attribute (``parameters.weights`` of the paper's DMP). Build one with :meth:`validate`
    (a stored document, checked as it is) or :func:`normalised_document` (a new one, stored as
    ``from_dict(document).to_dict()``).
    """

    __slots__ = ("_doc", "_primitive")

    def __init__(self, document: dict[str, Any], primitive: Primitive) -> None:
        self._doc = document
        self._primitive = primitive

    @classmethod
    def validate(cls, value: Any) -> PrimitiveDocument:
        """The document of ``value`` (a mapping, a primitive, or one of these) after its
        formulation's check; ``ValueError`` listing every problem (``"tau: ..."``; ``"; "``)."""
        if isinstance(value, cls):
            return value
        problems, document, primitive = _document_problems(value)
        if problems:
            raise ValueError("; ".join(problems))
        assert primitive is not None
        return cls(document, primitive)

    @property
    def formulation(self) -> str:
        """The id of the document's formulation."""
        return str(self._doc["formulation"])

    @property
    def n_dims(self) -> int:
        """Number of dimensions (joints)."""
        return int(self._primitive.n_dims)

    @property
    def n_basis(self) -> int:
        """Number of basis functions (the formulation's measure of its size)."""
        return int(self._primitive.n_basis)

    @property
    def tau(self) -> float:
        """Duration of the movement (s)."""
        return float(self._primitive.tau)

    @property
    def goal(self) -> FloatArray:
        """Goal, shape ``(n_dims,)``."""
        return np.asarray(self._primitive.goal, dtype=np.float64)

    @property
    def y0(self) -> FloatArray:
        """Start, shape ``(n_dims,)``."""
        return np.asarray(self._primitive.y0, dtype=np.float64)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """One name per dimension."""
        return tuple(self._primitive.joint_names)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._doc[name]
        except KeyError:
            raise AttributeError(
                f"a {self._doc.get('formulation')!r} document has no field {name!r}"
            ) from None

    def arrays(self) -> list[FloatArray]:
        """The formulation's array fields, in its ``array_fields`` order (the stored bytes)."""
        return [self._doc[k] for k in get_formulation(self.formulation).array_fields]

    def to_dmp_dict(self) -> dict[str, Any]:
        """The document, JSON-able (what the formulation's ``from_dict`` reads; what an export
        file holds). Keys in the formulation's ``to_dict()`` order; a key whose value is null
        is left out (absent and null are the same document)."""
        order = {k: i for i, k in enumerate(self._primitive.to_dict())}
        keys = sorted(self._doc, key=lambda k: order.get(k, len(order)))
        return {k: jsonable(self._doc[k]) for k in keys if self._doc[k] is not None}

    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON text of :meth:`to_dmp_dict` (sorted keys, no spaces):
        equal documents give equal hashes, whatever their formulation."""
        text = json.dumps(self.to_dmp_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PrimitiveDocument):
            return NotImplemented
        return self.to_dmp_dict() == other.to_dmp_dict()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"PrimitiveDocument({self.formulation!r}, n_dims={self.n_dims}, tau={self.tau:g})"


def _document_problems(
    value: Any,
) -> tuple[list[str], dict[str, Any], Primitive | None]:
    """The problems of a document, the document (arrays as read-only float64) and its
    primitive (``None`` when there are problems)."""
    if not isinstance(value, Mapping) and hasattr(value, "to_dict"):
        value = value.to_dict()
    if not isinstance(value, Mapping):
        return (
            [f"(document): expected a DMP document (an object), got {type(value).__name__}"],
            {},
            None,
        )
    document = dict(value)
    # documents written before formulations existed are the paper's joint DMP's
    document.setdefault("formulation", DEFAULT_FORMULATION)
    try:
        formulation = get_formulation(document["formulation"])
    except DmpTeachError as exc:
        return [f"formulation: {exc}"], document, None
    problems = list(formulation.check(document))
    if problems:
        return problems, document, None
    for key in formulation.array_fields:
        arr = np.array(document[key], dtype=np.float64)
        arr.setflags(write=False)
        document[key] = arr
    try:
        primitive = formulation.from_dict(document)
    except DmpTeachError as exc:
        return [str(exc)], document, None
    return [], document, primitive


def validate_document(value: Any, what: str, loc: str = "") -> PrimitiveDocument:
    """:meth:`PrimitiveDocument.validate`, each problem prefixed by ``loc``
    (``"parameters."``), as one :class:`~dmp_teach.errors.InvalidRecord` naming ``what``."""
    try:
        return PrimitiveDocument.validate(value)
    except ValueError as exc:
        detail = "; ".join(f"{loc}{p}" for p in str(exc).split("; "))
        raise InvalidRecord(f"{what} is invalid: {detail}") from exc


def normalised_document(value: Any, what: str) -> PrimitiveDocument:
    """:func:`validate_document`, then the formulation's own form of the document,
    ``from_dict(document).to_dict()``: what a new record stores and hashes."""
    checked = validate_document(value, what)
    return validate_document(checked._primitive.to_dict(), what)


def _parameters(value: Any) -> PrimitiveDocument:
    return PrimitiveDocument.validate(value)


#: A DMP record's ``parameters``: its formulation's own document (JSON: the document).
Parameters = Annotated[
    PrimitiveDocument,
    PlainValidator(_parameters),
    PlainSerializer(lambda p: p.to_dmp_dict(), when_used="json"),
    WithJsonSchema({"type": "object"}),
]


class DmpContext(_Record):
    """Where and why a DMP was made (the paper's "description of the context")."""

    robot_model: str | None = None
    joint_names: tuple[str, ...] = ()
    cell: str | None = None
    scenario: str | None = None
    operator_note: str = ""
    description: str = ""
    fit: dict[str, Any] | None = None
    """How the DMP was fitted: a :class:`~dmp_teach.dmp.specs.FitSpec` document and the
    ``trajectory_id`` of the recording; ``None`` when not known (records stored before it was
    kept, imports, edits, corrections: a correction's spec is its correction record's)."""

    @field_validator("fit")
    @classmethod
    def _check_fit(cls, value: dict[str, Any] | None) -> dict[str, Any] | None:
        return _checked(FitSpec.from_dict, value)


class DmpSummary(_Record):
    """A DMP without its arrays (what :meth:`Library.list_dmps` returns, fast)."""

    id: int
    name: str
    origin: Origin
    parent_id: int | None
    created_at: AwareDatetime
    n_dims: int
    n_basis: int
    tau: float
    formulation: str
    robot_model: str | None = None
    scenario: str | None = None
    operator_note: str = ""
    deleted_at: AwareDatetime | None = None


class DmpRecord(_Record):
    """A stored DMP: identity, lineage, context and parameters."""

    id: int
    name: str = Field(min_length=1)
    created_at: AwareDatetime
    parent_id: int | None = None
    origin: Origin
    context: DmpContext
    parameters: Parameters
    content_hash: str
    deleted_at: AwareDatetime | None = None

    @property
    def deleted(self) -> bool:
        """True while the record is in the trash."""
        return self.deleted_at is not None

    def to_dmp(self) -> Primitive:
        """The primitive of the record's formulation (a :class:`dmp_teach.dmp.DMP` for the
        paper's), through the formulation registry; rolls out bit-identically to the saved one."""
        return load_primitive(self.parameters.to_dmp_dict())

    def summary(self) -> DmpSummary:
        """This record without its arrays."""
        return DmpSummary(
            id=self.id,
            name=self.name,
            origin=self.origin,
            parent_id=self.parent_id,
            created_at=self.created_at,
            n_dims=self.parameters.n_dims,
            n_basis=self.parameters.n_basis,
            tau=self.parameters.tau,
            formulation=self.parameters.formulation,
            robot_model=self.context.robot_model,
            scenario=self.context.scenario,
            operator_note=self.context.operator_note,
            deleted_at=self.deleted_at,
        )


# --------------------------------------------------------------------------------------------
# Trajectories and corrections
# --------------------------------------------------------------------------------------------


class TrajectoryRecord(_Record):
    """A stored trajectory (recording, executed motion, rollout, merged trajectory)."""

    id: int
    kind: TrajectoryKind
    joint_names: tuple[str, ...]
    t: Vector
    y: Matrix
    yd: Matrix | None = None
    ydd: Matrix | None = None
    created_at: AwareDatetime
    dmp_id: int | None = None
    source: str = ""
    note: str = ""
    deleted_at: AwareDatetime | None = None

    ARRAY_FIELDS: ClassVar[tuple[str, ...]] = ("t", "y", "yd", "ydd")

    @model_validator(mode="after")
    def _check(self) -> TrajectoryRecord:
        try:
            self.to_trajectory()
        except Exception as exc:  # InvalidTrajectory: say it as a field problem
            raise ValueError(str(exc)) from exc
        return self

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def sample_rate(self) -> float:
        """Median sample rate in Hz (``nan`` for a single sample)."""
        if self.n_samples < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))

    def to_trajectory(self) -> Trajectory:
        """The :class:`~dmp_teach.dmp.Trajectory` (arrays copied, writable)."""
        return Trajectory(
            np.array(self.t),
            np.array(self.y),
            self.joint_names,
            self.kind,
            None if self.yd is None else np.array(self.yd),
            None if self.ydd is None else np.array(self.ydd),
        )


class TrajectorySummary(_Record):
    """A trajectory without its arrays."""

    id: int
    kind: TrajectoryKind
    n_samples: int
    n_dims: int
    duration: float
    created_at: AwareDatetime
    dmp_id: int | None = None
    source: str = ""
    note: str = ""
    deleted_at: AwareDatetime | None = None


class CorrectionRecord(_Record):
    """One interpreted corrective demonstration (the paper's "modify DMP" step).

    ``auto_cut`` is the automatic cut ``M = argmin_k ||y_d[k] - y_cr[0]||`` (sample index in the
    deficient trajectory); ``final_cut`` the index actually used (differs when the operator
    overrode it with a cut time); ``cut_time`` the deficient-clock time of the final cut.
    ``mark_time``/``mark_sample`` locate the separation mark in the corrective recording
    (``suggested_mark``: it was suggested, not pressed). ``gap`` is the paper's ``d_m =
    ||y_d[M_auto] - y_cr[0]||`` (rad). ``limits`` are the limits given to the smoothing QP, as
    JSON (``{"position_lower": [...], "position_upper": [...], "velocity": [...]}``). ``spec``
    is every option the correction was made with (a :class:`~dmp_teach.dmp.specs.CorrectionSpec`
    document: ``lam``, ``blend``, ``solver``, ``max_gap``, ``formulation``, limits, fit);
    ``None`` for a record stored before specs were kept.
    ``parent_dmp_id`` is ``None`` when the deficient motion did not come from a stored DMP
    (e.g. ``dmp-teach modify`` on CSV files).
    """

    id: int
    created_at: AwareDatetime
    parent_dmp_id: int | None = None
    deficient_id: int
    corrective_id: int
    mark_time: float = Field(allow_inf_nan=False)
    mark_sample: int = Field(ge=0)
    suggested_mark: bool = False
    auto_cut: int = Field(ge=0)
    final_cut: int = Field(ge=0)
    cut_time: float | None = None
    gap: float | None = None
    lam: float = Field(ge=0, allow_inf_nan=False)
    limits: dict[str, Any] | None = None
    spec: dict[str, Any] | None = None
    result_dmp_id: int | None = None
    merged_id: int | None = None
    note: str = ""

    @field_validator("spec")
    @classmethod
    def _check_spec(cls, value: dict[str, Any] | None) -> dict[str, Any] | None:
        return _checked(CorrectionSpec.from_dict, value)

    @property
    def cut_overridden(self) -> bool:
        """True when the final cut is not the automatic one."""
        return self.final_cut != self.auto_cut


class LineageStep(_Record):
    """One DMP in a lineage, with the correction that produced it from its parent (if any)."""

    dmp: DmpSummary
    correction: CorrectionRecord | None = None


# --------------------------------------------------------------------------------------------
# Sessions (the workflow's persisted state)
# --------------------------------------------------------------------------------------------


class PendingMark(_Record):
    """A separation mark pressed during a corrective demonstration not yet interpreted."""

    time: float = Field(allow_inf_nan=False)
    sample: int | None = Field(default=None, ge=0)


class SessionEvent(_Record):
    """One entry of a session's append-only history."""

    seq: int = Field(ge=1)
    at: AwareDatetime
    name: str = Field(min_length=1)
    from_state: str | None = None
    to_state: str | None = None
    data: dict[str, Any] = Field(default_factory=dict)


class SessionRecord(_Record):
    """The teaching session's persisted state.

    ``ids`` maps role names to record ids (or ``None``): e.g. ``current_dmp_id``,
    ``demonstration_id``, ``deficient_id``, ``corrective_id``. ``data`` is free JSON for the
    workflow (scenario, options ...). ``events`` is the append-only history, oldest first.
    """

    id: int
    state: str = Field(min_length=1)
    ids: dict[str, int | None] = Field(default_factory=dict)
    pending_mark: PendingMark | None = None
    data: dict[str, Any] = Field(default_factory=dict)
    created_at: AwareDatetime
    updated_at: AwareDatetime
    events: tuple[SessionEvent, ...] = ()


__all__ = [
    "DMP_FORMAT",
    "DMP_FORMAT_VERSION",
    "ORIGINS",
    "TRAJECTORY_KINDS",
    "CorrectionRecord",
    "DmpContext",
    "DmpRecord",
    "DmpSummary",
    "LineageStep",
    "Matrix",
    "Origin",
    "Parameters",
    "PendingMark",
    "PrimitiveDocument",
    "SessionEvent",
    "SessionRecord",
    "TrajectoryRecord",
    "TrajectorySummary",
    "Vector",
    "describe_validation_error",
    "normalised_document",
    "utcnow",
    "validate_document",
    "validate_record",
]
