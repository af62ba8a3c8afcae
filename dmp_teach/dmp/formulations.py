"""The registry of movement-primitive formulations, keyed by the formulation id that is stored.

Every persisted primitive document (``DMP.to_dict()``, a library record, an exported file)
carries a ``"formulation"`` id. This module maps that id to what the rest of dmp-teach needs to
handle the primitive without knowing its equations:

* ``fit(traj, **options)`` — a primitive fitted to a :class:`~dmp_teach.dmp.Trajectory`
  (``correct()`` refits the merged trajectory through it);
* ``from_dict(document)`` — the primitive back from its document (storage's ``to_dmp()``);
* ``check(document)`` — the problems of a document's parameters, as ``"field: what"``
  strings (an empty list: valid). Storage validates every stored and imported record with it;
* ``array_fields`` — the document's keys that hold float arrays (storage keeps them as binary
  ``.npy`` bytes, in this order; every other key is stored as JSON). Storage stores the
  formulation's own document, ``from_dict(document).to_dict()``, and nothing else of it: the
  common metadata (name, context, lineage, content hash, times) is storage's;
* its geometry: ``distance(points, point)`` — how far recorded samples are from a point, which
  places the correction's cut ``M = argmin_k distance(y_d, y_cr[0])[k]`` (default Euclidean);
  ``junction_space`` — the space in which the junction is smoothed (``"euclidean"``: the
  recorded coordinates as they are, the only one the smoothing QP has); ``reference`` — the
  reference type a robot executes from its rollout (``"joint"``: joint positions, what
  :meth:`dmp_teach.robot.Robot.execute` takes; ``"pose"``: tool poses, turned into joint
  positions by the robot's inverse kinematics first).

The fitted object satisfies :class:`Primitive` (rollout, stepper, ``to_dict``, ``tau``, ``goal``
...). The joint-space DMP of the paper (:mod:`dmp_teach.dmp.model`) is registered here under
:data:`~dmp_teach.dmp.model.FORMULATION`; a new formulation (e.g. a Cartesian DMP with
quaternions) is one module that builds a :class:`Formulation` and one
:func:`register_formulation` line (``docs/DESIGN.md``, "How to add a DMP formulation", lists
what it must provide). This module exports every type a formulation needs (:class:`Primitive`,
:class:`~dmp_teach.dmp.facts.DmpFacts`, :class:`~dmp_teach.dmp.facts.JointFacts`,
:class:`~dmp_teach.errors.InvalidParameters`), so a formulation imports nothing else of
dmp-teach but :class:`~dmp_teach.dmp.Trajectory`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp.facts import DmpFacts, JointFacts
from dmp_teach.dmp.model import DMP, FORMULATION
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import InvalidParameters

__all__ = [
    "DEFAULT_FORMULATION",
    "JUNCTION_SPACES",
    "REFERENCE_TYPES",
    "DmpFacts",
    "Formulation",
    "InvalidParameters",
    "JointFacts",
    "Primitive",
    "euclidean_distance",
    "fit_primitive",
    "formulation_ids",
    "get_formulation",
    "load_primitive",
    "register_formulation",
    "resolve_formulation",
    "unregister_formulation",
]

DEFAULT_FORMULATION = FORMULATION
"""The formulation ``fit`` and ``correct()`` use unless told otherwise."""


def euclidean_distance(
    points: NDArray[np.float64], point: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``||points[k] - point||`` per row: ``(N, n_dims)``, ``(n_dims,)`` -> ``(N,)``."""
    return np.asarray(np.sqrt(np.sum((points - point) ** 2, axis=1)), float)


@runtime_checkable
class Primitive(Protocol):
    """What the workflow, storage and the front ends use of a fitted primitive.

    Shapes: ``goal``, ``y0`` ``(n_dims,)``; ``rollout(...)`` returns a
    :class:`~dmp_teach.dmp.Trajectory` of shape ``(n, n_dims)``.
    """

    @property
    def formulation(self) -> str: ...

    @property
    def n_dims(self) -> int: ...

    @property
    def n_basis(self) -> int: ...

    @property
    def tau(self) -> float: ...

    @property
    def goal(self) -> NDArray[np.float64]: ...

    @property
    def y0(self) -> NDArray[np.float64]: ...

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def fit_info(self) -> Mapping[str, Any]: ...

    def rollout(
        self,
        dt: float = ...,
        goal: ArrayLike | None = ...,
        y0: ArrayLike | None = ...,
        tau: float | None = ...,
        *,
        duration: float | None = ...,
        start: ArrayLike | None = ...,
    ) -> Trajectory: ...

    def with_goal(self, goal: ArrayLike) -> Primitive: ...

    def with_tau(self, tau: float) -> Primitive: ...

    def to_dict(self) -> dict[str, Any]: ...

    def summary(self) -> str: ...

    def facts(self, *, measure: bool = ...) -> DmpFacts:
        """What the primitive is (:class:`~dmp_teach.dmp.facts.DmpFacts`): the one source
        of every description of it (``summary()`` words it for the command line);
        ``measure=False``: nothing costly is computed for it (a lazy reproduction error)."""
        ...


@dataclass(frozen=True)
class Formulation:
    """One registered formulation.

    Attributes
    ----------
    id : str
        The id stored in every document of this formulation.
    fit : callable
        ``fit(traj, **options) -> Primitive``.
    from_dict : callable
        ``from_dict(document) -> Primitive``; raises
        :class:`~dmp_teach.errors.InvalidParameters` naming the bad field.
    check : callable
        ``check(document) -> list[str]``: problems of the document's parameters
        (``"weights: must be finite"``); empty when valid.
    description : str
        One line for people (``library show``, docs).
    distance : callable
        ``distance(points, point)``: shape ``(N, n_dims)`` and ``(n_dims,)`` to ``(N,)``, the
        correction's measure of "nearest" (the cut ``M`` and the gap ``d_m``); default
        :func:`euclidean_distance`.
    junction_space : str
        Where the junction is smoothed; ``"euclidean"`` (the recorded coordinates) is the one
        the smoothing QP solves, and :func:`~dmp_teach.dmp.correct` refuses another.
    reference : str
        What a robot executes from the rollout; ``"joint"`` (joint positions) is what every
        robot's ``execute`` takes, ``"pose"`` (tool poses) goes through the robot's inverse
        kinematics first; the workflow refuses another before anything moves.
    array_fields : tuple of str
        The document's keys holding float arrays, every one present in every valid document
        (an optional array goes in the JSON part, as a list). Storage writes them as ``.npy``
        bytes in this order and reads them back by it, so the tuple is part of the stored
        format: change it only with a new formulation id.
    alias : str
        A short name the command line accepts for the id (``"cartesian"``); ``""`` for none.
    """

    id: str
    fit: Callable[..., Primitive]
    from_dict: Callable[[Mapping[str, Any]], Primitive]
    check: Callable[[Mapping[str, Any]], list[str]]
    description: str = ""
    distance: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] = (
        euclidean_distance
    )
    junction_space: str = "euclidean"
    reference: str = "joint"
    array_fields: tuple[str, ...] = ()
    alias: str = ""


_REGISTRY: dict[str, Formulation] = {}

#: The junction spaces the correction's smoothing QP can solve in: ``"euclidean"`` (the
#: recorded coordinates as they are) and ``"pose-tangent"`` (poses ``x, y, z, qw, qx, qy, qz``:
#: the QP solves on the position and the rotation vector in the tangent space at the
#: junction's orientation, :mod:`dmp_teach.dmp.cartesian_junction`).
JUNCTION_SPACES = ("euclidean", "pose-tangent")
#: The reference types robots execute: ``"joint"`` as it is (:meth:`dmp_teach.robot.Robot.execute`),
#: ``"pose"`` (the Cartesian DMP's) through the robot's inverse kinematics
#: (:class:`dmp_teach.robot.SupportsPoseKinematics`; refused before anything moves on a robot
#: without one); any other ``reference`` is refused before anything moves.
REFERENCE_TYPES = ("joint", "pose")


def register_formulation(formulation: Formulation, *, replace: bool = False) -> None:
    """Add ``formulation`` to the registry (``replace=True`` to overwrite an existing id)."""
    if not isinstance(formulation.id, str) or not formulation.id:
        raise InvalidParameters("a formulation id must be a non-empty string", param="id")
    if formulation.id in _REGISTRY and not replace:
        raise InvalidParameters(
            f"formulation {formulation.id!r} is already registered", param="formulation"
        )
    _REGISTRY[formulation.id] = formulation


def unregister_formulation(formulation_id: str) -> None:
    """Remove a formulation (tests that register their own use it to clean up)."""
    if formulation_id == DEFAULT_FORMULATION:
        raise InvalidParameters("the default formulation cannot be unregistered")
    _REGISTRY.pop(formulation_id, None)


def formulation_ids() -> tuple[str, ...]:
    """The registered ids, in registration order."""
    return tuple(_REGISTRY)


def get_formulation(formulation_id: object) -> Formulation:
    """The registered formulation with this id.

    Raises
    ------
    InvalidParameters
        (``param="formulation"``) naming the registered ids when there is none.
    """
    found = _REGISTRY.get(formulation_id) if isinstance(formulation_id, str) else None
    if found is None:
        known = ", ".join(repr(k) for k in _REGISTRY)
        raise InvalidParameters(
            f"unknown DMP formulation {formulation_id!r} (this dmp-teach knows {known})",
            param="formulation",
        )
    return found


def resolve_formulation(name: object) -> str:
    """The registered id of ``name``: an id, or a formulation's ``alias`` (``"cartesian"``);
    :class:`~dmp_teach.errors.InvalidParameters` naming the known ones otherwise."""
    if isinstance(name, str) and name not in _REGISTRY:
        for formulation in _REGISTRY.values():
            if formulation.alias and formulation.alias == name:
                return formulation.id
    return get_formulation(name).id


def load_primitive(document: Mapping[str, Any]) -> Primitive:
    """The primitive of a document, by its ``"formulation"`` id (see :func:`get_formulation`)."""
    if not isinstance(document, Mapping):
        raise InvalidParameters(f"a DMP must be a JSON object, got {type(document).__name__}")
    return get_formulation(document.get("formulation")).from_dict(document)


def fit_primitive(traj: Trajectory, formulation: str | None = None, **options: Any) -> Primitive:
    """Fit ``traj`` (shape ``(N, n_dims)``) with a registered formulation (default
    :data:`DEFAULT_FORMULATION`); ``options`` go to its ``fit``."""
    return get_formulation(formulation or DEFAULT_FORMULATION).fit(traj, **options)


def _check_joint_dmp(document: Mapping[str, Any]) -> list[str]:
    from dmp_teach.dmp.document import joint_dmp_problems  # pydantic: only when storage asks

    return joint_dmp_problems(document)


register_formulation(
    Formulation(
        id=FORMULATION,
        fit=DMP.fit_trajectory,
        from_dict=DMP.from_dict,
        check=_check_joint_dmp,
        description="joint-space discrete DMP of Karlsson et al. 2017 (Ijspeert et al. 2013)",
        array_fields=("goal", "y0", "centers", "widths", "weights", "amplitude"),
        alias="joint",
    )
)
