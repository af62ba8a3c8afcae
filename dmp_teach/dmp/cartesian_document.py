"""The Cartesian DMP's document: its one validator (``check``) and ``from_dict``.

The document (``docs/formats.md``, "Cartesian DMP") has the envelope ``format`` / ``version``
/ ``formulation`` and the fields of :class:`~dmp_teach.dmp.cartesian.CartesianDMP`:
``tau``, ``goal``, ``y0``, ``fitted_goal`` (poses, 7 numbers), ``q_anchor`` (4),
``alpha_z``, ``beta_z``, ``alpha_x``, ``alpha_g``, ``centers``, ``widths`` (n_basis),
``weights`` (6 x n_basis), ``amplitude`` (6), ``rotation_weight`` and the informative
``fit``. Stored quaternions were written normalised: their norm must be within
:data:`~dmp_teach.dmp.cartesian_pose.STORED_NORM_TOLERANCE` of 1, and they are used as they
are (never renormalised, so that a document loads bit-identically).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.cartesian_pose import (
    CARTESIAN_FORMULATION,
    MAX_CHART_HALF_ANGLE,
    STORED_NORM_TOLERANCE,
    chart_half_angle,
)
from dmp_teach.dmp.parameters import (
    FORMAT,
    FORMAT_VERSION,
    GAIN_RANGE,
    MAX_ABS_POSITION,
    validate_gain,
    validate_parameters,
    validate_tau,
)
from dmp_teach.errors import InvalidParameters

if TYPE_CHECKING:
    from dmp_teach.dmp.cartesian_model import CartesianDMP

FloatArray = NDArray[np.float64]

FIELDS = (
    "tau",
    "goal",
    "y0",
    "fitted_goal",
    "q_anchor",
    "alpha_z",
    "beta_z",
    "alpha_x",
    "alpha_g",
    "centers",
    "widths",
    "weights",
    "amplitude",
    "rotation_weight",
)
"""The fields every Cartesian document has (besides the envelope; ``fit`` is optional)."""
MAX_ROTATION_WEIGHT = 1e3
"""Largest ``rotation_weight`` (m/rad)."""


def _numbers(value: Any, shape: tuple[int, ...], name: str) -> FloatArray:
    if isinstance(value, str | bytes) or (
        isinstance(value, list | tuple) and any(isinstance(v, str) for v in value)
    ):
        raise InvalidParameters(f"{name} must be numbers, not text", param=name)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidParameters(f"{name} must be numbers", param=name) from exc
    if arr.shape != shape:
        raise InvalidParameters(f"{name} must have shape {shape}, got {arr.shape}", param=name)
    if not np.all(np.isfinite(arr)):
        raise InvalidParameters(f"{name} must be finite", param=name)
    return arr


def stored_quaternion(value: Any, name: str) -> FloatArray:
    """A stored unit quaternion (4,), as it is (norm within 1e-9 of 1)."""
    q = _numbers(value, (4,), name)
    norm = float(np.linalg.norm(q))
    if not abs(norm - 1.0) <= STORED_NORM_TOLERANCE:
        raise InvalidParameters(f"{name} must be a unit quaternion (norm {norm:.12g})", param=name)
    return q


def stored_pose(value: Any, name: str) -> FloatArray:
    """A stored pose (7,): finite, ``|p| <= 1e6`` m, its quaternion unit (as it is)."""
    pose = _numbers(value, (7,), name)
    if np.any(np.abs(pose[:3]) > MAX_ABS_POSITION):
        raise InvalidParameters(
            f"{name} positions must be within ±{MAX_ABS_POSITION:g} m", param=name
        )
    stored_quaternion(pose[3:], name)
    return pose


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidParameters(f"{name} must be a number, got {value!r}", param=name)
    return float(value)


def _alpha_g(value: Any) -> float:
    v = _number(value, "alpha_g")
    lo, hi = GAIN_RANGE
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InvalidParameters(f"alpha_g = {v:.3g} is outside {lo:g} … {hi:g}", param="alpha_g")
    return v


def _rotation_weight(value: Any) -> float:
    v = _number(value, "rotation_weight")
    if not (math.isfinite(v) and 0 < v <= MAX_ROTATION_WEIGHT):
        raise InvalidParameters(
            f"rotation_weight must be in (0, {MAX_ROTATION_WEIGHT:g}] m/rad, got {v!r}",
            param="rotation_weight",
        )
    return v


def _task(fields: Mapping[str, Any]) -> dict[str, Any]:
    """``weights`` (6, n_basis), ``centers``, ``widths``, ``amplitude`` through the joint
    DMP's validator (its bounds); the others of its result are not ours."""
    weights = (
        np.asarray(fields["weights"], dtype=float)
        if not isinstance(fields["weights"], str)
        else None
    )
    if weights is None or weights.ndim != 2 or weights.shape[0] != 6:
        shape = None if weights is None else weights.shape
        raise InvalidParameters(
            f"weights must have 6 rows (x, y, z, ex, ey, ez), got shape {shape}", param="weights"
        )
    checked = validate_parameters(
        {
            "tau": 1.0,
            "goal": np.zeros(6),
            "y0": np.zeros(6),
            "weights": fields["weights"],
            "centers": fields["centers"],
            "widths": fields["widths"],
            "alpha_z": 1.0,
            "beta_z": 1.0,
            "alpha_x": 1.0,
            "scaling": ("fixed",) * 6,
            "amplitude": fields["amplitude"],
        }
    )
    return {k: checked[k] for k in ("weights", "centers", "widths", "amplitude")}


def _checks(fields: Mapping[str, Any]) -> list[tuple[str, Callable[[], dict[str, Any]]]]:
    def one(name: str, fn: Callable[[Any], Any]) -> tuple[str, Callable[[], dict[str, Any]]]:
        return name, lambda: {name: fn(fields[name])}

    return [
        one("tau", validate_tau),
        one("goal", lambda v: stored_pose(v, "goal")),
        one("y0", lambda v: stored_pose(v, "y0")),
        one("fitted_goal", lambda v: stored_pose(v, "fitted_goal")),
        one("q_anchor", lambda v: stored_quaternion(v, "q_anchor")),
        one("alpha_z", lambda v: validate_gain("alpha_z", _number(v, "alpha_z"))),
        one("beta_z", lambda v: validate_gain("beta_z", _number(v, "beta_z"))),
        one("alpha_x", lambda v: validate_gain("alpha_x", _number(v, "alpha_x"))),
        one("alpha_g", _alpha_g),
        one("rotation_weight", _rotation_weight),
        ("weights", lambda: _task(fields)),
    ]


def _message(exc: InvalidParameters, field: str) -> str:
    name = str(exc.param or field)
    text = str(exc)
    text = text[len(name) :].lstrip(" :") if text.startswith(name) else text
    return f"{name}: {text}"


def checked_fields(fields: Mapping[str, Any]) -> tuple[list[str], dict[str, Any]]:
    """Every problem of the fields (``"field: what"``) and the checked values."""
    problems: list[str] = []
    out: dict[str, Any] = {}
    for name, check in _checks(fields):
        try:
            out.update(check())
        except InvalidParameters as exc:
            problems.append(_message(exc, name))
    if not problems:
        for name in ("goal", "y0", "fitted_goal"):
            pose = out[name][None, :]
            if float(chart_half_angle(pose, out["q_anchor"])[0]) > MAX_CHART_HALF_ANGLE:
                problems.append(f"{name}: its orientation is a full turn (over 342°) from q_anchor")
    return problems, out


def cartesian_problems(document: Mapping[str, Any]) -> list[str]:
    """Every problem of a Cartesian DMP document, ``"field: what"`` each (empty: valid)."""
    if not isinstance(document, Mapping):
        return [f"(document): expected an object, got {type(document).__name__}"]
    problems: list[str] = []
    if document.get("format") != FORMAT:
        problems.append(f"format: must be {FORMAT!r}, got {document.get('format')!r}")
    version = document.get("version")
    if (
        not isinstance(version, int)
        or isinstance(version, bool)
        or not 1 <= version <= FORMAT_VERSION
    ):
        problems.append(f"version: must be an integer 1 … {FORMAT_VERSION}, got {version!r}")
    if document.get("formulation") != CARTESIAN_FORMULATION:
        problems.append(
            f"formulation: must be {CARTESIAN_FORMULATION!r}, got {document.get('formulation')!r}"
        )
    missing = [name for name in FIELDS if name not in document]
    problems += [f"{name}: missing" for name in missing]
    fit = document.get("fit", {})
    if fit is not None and not isinstance(fit, Mapping):
        problems.append("fit: must be an object")
    if missing:
        return problems
    return problems + checked_fields(document)[0]


def validated_fields(dmp: CartesianDMP) -> dict[str, Any]:
    """The checked fields of a :class:`CartesianDMP` being built (``InvalidParameters``
    naming every problem)."""
    problems, fields = checked_fields({name: getattr(dmp, name) for name in FIELDS})
    if problems:
        raise InvalidParameters("; ".join(problems), param=problems[0].split(":")[0])
    return fields


def from_document(cls: type[CartesianDMP], document: Mapping[str, Any]) -> CartesianDMP:
    """``cls(**fields)`` of a valid document, else ``InvalidParameters`` naming every problem."""
    problems = cartesian_problems(document)
    if problems:
        raise InvalidParameters("; ".join(problems), param=problems[0].split(":")[0])
    fit = document.get("fit") or {}
    return cls(**{name: document[name] for name in FIELDS}, fit_info=dict(fit))
