"""The joint DMP's document schema: what its formulation validates and stores.

:class:`DmpParameters` is the document of :meth:`dmp_teach.dmp.DMP.to_dict` as a pydantic
model (``"format": "dmp-teach/dmp"``, ``"version": 1``, ``"formulation":
"ijspeert2013-goal-scaled"``): the joint DMP's formulation (:mod:`dmp_teach.dmp.formulations`)
checks every document storage is given or reads with it, so a bad field is named with every
other one (``tau: Input should be greater than 0; goal: Field required``). Other formulations
bring their own check; nothing outside this module and the formulation names these fields.

Shapes (``n_dims`` joints, ``n_basis`` basis functions): ``goal``, ``y0``, ``amplitude``:
``(n_dims,)``; ``weights``: ``(n_dims, n_basis)``; ``centers``, ``widths``: ``(n_basis,)``;
``y_range`` (optional): ``(2, n_dims)``.

Arrays are held as read-only ``numpy.ndarray`` of ``float64``; in JSON mode
(``model_dump(mode="json")``) they become nested lists whose float values round-trip exactly.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    ValidationError,
    WithJsonSchema,
    model_validator,
)

from dmp_teach.dmp.parameters import FORMULATION, parameters_from_document
from dmp_teach.errors import InvalidParameters

FloatArray = NDArray[np.float64]

# --------------------------------------------------------------------------------------------
# numpy array fields
# --------------------------------------------------------------------------------------------


def _array_validator(ndim: int) -> Callable[[Any], FloatArray]:
    def validate(value: Any) -> FloatArray:
        if isinstance(value, np.ndarray):
            arr = value
        else:
            try:
                arr = np.asarray(value)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"expected a {ndim}-D array of numbers (ragged lists?)") from exc
        if arr.dtype.kind not in "fiu" or arr.dtype == np.bool_:
            raise ValueError(f"expected a {ndim}-D array of numbers, got {arr.dtype} values")
        if arr.ndim != ndim:
            raise ValueError(f"expected a {ndim}-D array of numbers, got shape {arr.shape}")
        arr = np.ascontiguousarray(arr, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise ValueError("contains NaN or infinite values")
        arr.setflags(write=False)
        return arr

    return validate


def _array_to_json(arr: FloatArray) -> Any:
    return arr.tolist()


_NUMBER_LIST: dict[str, Any] = {"type": "array", "items": {"type": "number"}}

#: A 1-D float64 array field (JSON: a list of numbers).
Vector = Annotated[
    FloatArray,
    PlainValidator(_array_validator(1)),
    PlainSerializer(_array_to_json, when_used="json"),
    WithJsonSchema(_NUMBER_LIST),
]
#: A 2-D float64 array field (JSON: a list of lists of numbers).
Matrix = Annotated[
    FloatArray,
    PlainValidator(_array_validator(2)),
    PlainSerializer(_array_to_json, when_used="json"),
    WithJsonSchema({"type": "array", "items": _NUMBER_LIST}),
]


def describe_validation_error(exc: ValidationError) -> str:
    """One line naming every bad field: ``tau: Input should be greater than 0; goal: ...``."""
    parts = []
    for err in exc.errors(include_url=False):
        loc = ".".join(str(p) for p in err["loc"]) or "(document)"
        msg = str(err["msg"]).removeprefix("Value error, ")
        parts.append(f"{loc}: {msg}")
    return "; ".join(parts)


class DmpParameters(BaseModel):
    """The DMP's parameters: exactly the DMP JSON document of ``DMP.to_dict()``.

    ``DmpParameters.model_validate(dmp.to_dict())`` accepts every document the DMP engine
    writes, and :meth:`to_dmp_dict` gives it back unchanged, so ``DMP.from_dict`` of it rolls
    out bit-identically (floats are kept as float64, never re-rounded). Field meanings: the
    module docstring of :mod:`dmp_teach.dmp.model`; ``scaling``/``amplitude`` per joint
    (``"goal-start"`` = the paper's ``g - y0`` scaling, ``"fixed"`` = scaled by the
    demonstrated amplitude, for joints whose goal equals their start); ``fit`` is
    informative (method, samples, RMSE). Unknown keys are refused (a typo is named).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    format: Literal["dmp-teach/dmp"] = "dmp-teach/dmp"
    version: Literal[1] = 1
    formulation: str = FORMULATION
    joint_names: tuple[str, ...]
    tau: float = Field(gt=0, allow_inf_nan=False)
    goal: Vector
    y0: Vector
    alpha_z: float = Field(gt=0, allow_inf_nan=False)
    beta_z: float = Field(gt=0, allow_inf_nan=False)
    alpha_x: float = Field(gt=0, allow_inf_nan=False)
    centers: Vector
    widths: Vector
    weights: Matrix
    scaling: tuple[Literal["goal-start", "fixed", "hoffmann2009"], ...]
    amplitude: Vector
    fit: dict[str, Any] = Field(default_factory=dict)
    y_range: Matrix | None = None

    @model_validator(mode="after")
    def _check_shapes(self) -> DmpParameters:
        # the DMP engine's own bounds (dmp_teach.dmp.parameters): one validator, shared with
        # DMP.from_dict, so the library accepts exactly what the DMP engine accepts
        document: dict[str, Any] = {name: getattr(self, name) for name in type(self).model_fields}
        document["joint_names"] = list(self.joint_names)
        document["scaling"] = list(self.scaling)
        try:
            parameters_from_document(document, FORMULATION)
        except InvalidParameters as exc:
            raise ValueError(str(exc)) from exc
        return self

    def __eq__(self, other: object) -> bool:
        # value equality that works with numpy array fields (compares the JSON form)
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, BaseModel)
        return bool(self.model_dump(mode="json") == other.model_dump(mode="json"))

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_dims(self) -> int:
        """Number of joints."""
        return int(self.weights.shape[0])

    @property
    def n_basis(self) -> int:
        """Number of basis functions per joint."""
        return int(self.weights.shape[1])

    def to_dmp_dict(self) -> dict[str, Any]:
        """The DMP JSON document (JSON-able; what ``DMP.from_dict`` reads).

        ``y_range`` is left out when absent (DMPs fitted before it existed keep their exact
        document and content hash)."""
        doc = self.model_dump(mode="json")
        if doc.get("y_range") is None:
            doc.pop("y_range", None)
        return doc

    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON document: equal parameters give equal hashes."""
        text = json.dumps(self.to_dmp_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def joint_dmp_problems(document: Mapping[str, Any]) -> list[str]:
    """Every problem of a joint DMP document, ``"field: what"`` each (empty: valid)."""
    try:
        DmpParameters.model_validate(dict(document))
    except ValidationError as exc:
        return describe_validation_error(exc).split("; ")
    return []


__all__ = [
    "DmpParameters",
    "Matrix",
    "Vector",
    "describe_validation_error",
    "joint_dmp_problems",
]
