"""The study's methods: how each one makes a new DMP from what a trial gives it.

Every method but ``reteach`` shares a trial's deficient DMP, its executed motion ``y_d`` and
the corrective recording ``y_c`` with the operator's mark; each is one builder function in
:data:`BUILDERS` (tests add variants there). ``reteach`` needs a demonstration of its own and
is run by the trial itself (:mod:`dmp_teach.study.trial`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp import Primitive, Trajectory
from dmp_teach.errors import InvalidParameters
from dmp_teach.workflow.steps import CorrectionSpec, FitSpec, correct_recordings, fit_recording

FloatArray = NDArray[np.float64]

METHODS: tuple[str, ...] = (
    "paper",
    "paper-exact",
    "goal-only",
    "append",
    "no-smoothing",
    "ycr-only",
    "reteach",
)
#: methods run only when named (not in ``all``): ``paper-shifted`` needs a Cartesian DMP
NAMED_ONLY: tuple[str, ...] = ("paper-shifted",)
#: what each method is, in words (report, --help)
METHOD_TEXT: dict[str, str] = {
    "paper": "the paper's cut, junction QP and refit (defaults: the QP may change the last "
    "0.5 s before the cut)",
    "paper-exact": "the paper's cut and refit with its QP over the whole retained part, as the "
    "paper states it (blend = inf)",
    "goal-only": "the deficient DMP with its goal set to the correction's end",
    "append": "the whole deficient recording then the whole correction, refitted",
    "no-smoothing": "the paper's cut with lam = 0 (no junction smoothing)",
    "ycr-only": "the deficient motion thrown away: a DMP of the corrective recording after the "
    "mark",
    "reteach": "a complete new demonstration under the same operator model, fitted",
    "paper-shifted": "the paper's correction, its goal then moved by the declared part offset "
    "(--hole-offset-mm; a Cartesian DMP's goal shift: --formulation cartesian only)",
}


def fit_spec(fit: dict[str, Any]) -> FitSpec:
    """How the study fits a recording: ``fit``'s options (e.g. ``n_basis``; its
    ``"formulation"``, when given, is the formulation: ``--formulation``), the recording as it
    was recorded (no rest trimmed at its ends: the study's figures since 2026-12-16)."""
    options = dict(fit)
    formulation = options.pop("formulation", None)
    return FitSpec.of(options, formulation=formulation, trim_rest=False)


def fit_dmp(recording: Trajectory, fit: dict[str, Any]) -> Primitive:
    """A recording (shape ``(N, n_dims)``) fitted through the use-case layer
    (:func:`dmp_teach.workflow.steps.fit_recording`) with :func:`fit_spec`."""
    return fit_recording(recording, fit_spec(fit)).dmp


def parse_methods(text: str) -> tuple[str, ...]:
    """``"all"``, one method name or a comma list of them → the methods to run, in the order
    given (``all``: :data:`METHODS` order; a name given twice runs once)."""
    if text.strip() == "all":
        return METHODS
    names = [part.strip() for part in text.split(",")]
    for name in names:
        if name not in METHODS + NAMED_ONLY:
            known = ", ".join(METHODS + NAMED_ONLY)
            raise InvalidParameters(
                f"unknown method {name!r}; choose from {known} (a comma list) or all",
                param="method",
            )
    return tuple(dict.fromkeys(names))


class MethodDMP(NamedTuple):
    """What a method builder returns.

    Attributes
    ----------
    dmp : Primitive
        The new DMP.
    goal : array, shape (n,), or None
        A goal override for its rollout.
    t_junction : float or None
        The junction's time on the new DMP's clock (s).
    cut : int or None
        The cut index into ``y_d``.
    correction : object or None
        The engine's correction result (:class:`dmp_teach.dmp.CorrectionResult`), when the
        method is a correction.
    """

    dmp: Primitive
    goal: FloatArray | None = None
    t_junction: float | None = None
    cut: int | None = None
    correction: Any = None


#: ``builder(dmp, deficient, corrective, mark, fit_options) -> MethodDMP`` (or a plain tuple
#: of its first fields)
MethodBuilder = Callable[[Primitive, Trajectory, Trajectory, int, dict[str, Any]], Any]


def _cut_and_refit(lam: float | None, blend: float | None = None) -> MethodBuilder:
    def build(
        dmp: Primitive,
        deficient: Trajectory,
        corrective: Trajectory,
        mark: int,
        fit: dict[str, Any],
    ) -> MethodDMP:
        spec = CorrectionSpec(lam=lam, fit=fit_spec(fit))
        if blend is not None:
            spec = CorrectionSpec(lam=lam, blend=blend, fit=spec.fit)
        t_mark = float(corrective.t[mark])
        result = correct_recordings(deficient, corrective, t_mark, spec).result
        t_junction = float(result.merged.t[result.cut_index] - result.merged.t[0])
        return MethodDMP(result.dmp, None, t_junction, int(result.cut_index), result)

    return build


def _goal_only(
    dmp: Primitive, deficient: Trajectory, corrective: Trajectory, mark: int, fit: dict[str, Any]
) -> MethodDMP:
    return MethodDMP(dmp, corrective.y[-1].copy())


def _append(
    dmp: Primitive, deficient: Trajectory, corrective: Trajectory, mark: int, fit: dict[str, Any]
) -> MethodDMP:
    h = float(np.median(np.diff(deficient.t)))
    y = np.vstack([deficient.y, corrective.y])
    t = np.arange(y.shape[0], dtype=np.float64) * h
    appended = fit_dmp(Trajectory(t, y, deficient.joint_names), fit)
    return MethodDMP(appended, None, float(deficient.t[-1] - deficient.t[0]))


def _ycr_only(
    dmp: Primitive, deficient: Trajectory, corrective: Trajectory, mark: int, fit: dict[str, Any]
) -> MethodDMP:
    t, y = corrective.t[mark:], corrective.y[mark:]
    if len(t) < 3:
        raise InvalidParameters("the corrective recording has fewer than 3 samples after the mark")
    return MethodDMP(
        fit_dmp(Trajectory(np.asarray(t - t[0], float), y, corrective.joint_names), fit)
    )


BUILDERS: dict[str, MethodBuilder] = {
    "paper": _cut_and_refit(None),
    "paper-exact": _cut_and_refit(None, math.inf),
    "ycr-only": _ycr_only,
    "no-smoothing": _cut_and_refit(0.0),
    "goal-only": _goal_only,
    "append": _append,
}


def build(
    method: str,
    dmp: Primitive,
    deficient: Trajectory,
    corrective: Trajectory,
    mark: int,
    fit: dict[str, Any],
) -> tuple[MethodDMP, float]:
    """The new DMP of ``method`` and the milliseconds it took to make."""
    builder = BUILDERS.get(method)
    if builder is None:
        raise InvalidParameters(f"unknown method {method!r}", param="method")
    t0 = time.perf_counter()
    out = MethodDMP(*builder(dmp, deficient, corrective, mark, fit))
    return out, 1e3 * (time.perf_counter() - t0)
