"""DMP numerics: model, fitting, rollout, online stepping and correction interpretation.

Public names (stable): :class:`DMP`, :class:`DMPStepper`, :class:`Trajectory`, :func:`correct`,
:class:`CorrectionResult`, :class:`MarkSuggestion`, :func:`suggest_mark`, :func:`read_csv`,
:func:`write_csv`, :func:`trim_rest`, :class:`RestTrim` and the formulation registry
(:func:`register_formulation`, :func:`get_formulation`, :func:`load_primitive`,
:func:`fit_primitive`, :func:`resolve_formulation`, :class:`Formulation`,
:class:`Primitive`; see :mod:`dmp_teach.dmp.formulations`), the Cartesian DMP
(:class:`CartesianDMP`, :func:`fit_cartesian`, :data:`CARTESIAN_FORMULATION`; pose plus unit
quaternion, :mod:`dmp_teach.dmp.cartesian`), what a primitive is for its descriptions
(:class:`DmpFacts`, :class:`JointFacts`, :class:`FitFacts`; :mod:`dmp_teach.dmp.facts`),
and the one parameter validator with its bounds (:func:`validate_parameters`,
:func:`validate_tau`, :func:`validate_vector`, :func:`jsonable`;
:mod:`dmp_teach.dmp.parameters`). The formulation is documented in
:mod:`dmp_teach.dmp.model`, the correction in :mod:`dmp_teach.dmp.correction`, the smoothing
differentiator in :mod:`dmp_teach.dmp.smoothing`, the rest trimming in
:mod:`dmp_teach.dmp.rest`, the file formats in ``docs/formats.md``.
"""

from dmp_teach.dmp.cartesian import CARTESIAN_FORMULATION, CartesianDMP, fit_cartesian
from dmp_teach.dmp.correction import (
    CorrectionResult,
    MarkSuggestion,
    correct,
    default_lam,
    smooth_junction,
    smooth_junction_osqp,
    suggest_mark,
)
from dmp_teach.dmp.csvio import read_csv, write_csv
from dmp_teach.dmp.facts import DmpFacts, FitFacts, JointFacts
from dmp_teach.dmp.formulations import (
    DEFAULT_FORMULATION,
    Formulation,
    Primitive,
    fit_primitive,
    formulation_ids,
    get_formulation,
    load_primitive,
    register_formulation,
    resolve_formulation,
    unregister_formulation,
)
from dmp_teach.dmp.model import DMP, FORMAT, FORMAT_VERSION, FORMULATION, DMPStepper
from dmp_teach.dmp.parameters import (
    jsonable,
    validate_parameters,
    validate_tau,
    validate_vector,
)
from dmp_teach.dmp.ranges import RangeExcess, demonstrated_range, range_excess
from dmp_teach.dmp.rest import RestTrim, trim_rest
from dmp_teach.dmp.trajectory import (
    RECORDING_LIMITS,
    TRAJECTORY_KINDS,
    RecordingLimits,
    Trajectory,
    TrajectoryKind,
    check_recording,
)

__all__ = [
    "CARTESIAN_FORMULATION",
    "DEFAULT_FORMULATION",
    "DMP",
    "FORMAT",
    "FORMAT_VERSION",
    "FORMULATION",
    "RECORDING_LIMITS",
    "TRAJECTORY_KINDS",
    "CartesianDMP",
    "CorrectionResult",
    "DMPStepper",
    "DmpFacts",
    "FitFacts",
    "Formulation",
    "JointFacts",
    "MarkSuggestion",
    "Primitive",
    "RangeExcess",
    "RecordingLimits",
    "RestTrim",
    "Trajectory",
    "TrajectoryKind",
    "check_recording",
    "correct",
    "default_lam",
    "demonstrated_range",
    "fit_cartesian",
    "fit_primitive",
    "formulation_ids",
    "get_formulation",
    "jsonable",
    "load_primitive",
    "range_excess",
    "read_csv",
    "register_formulation",
    "resolve_formulation",
    "smooth_junction",
    "smooth_junction_osqp",
    "suggest_mark",
    "trim_rest",
    "unregister_formulation",
    "validate_parameters",
    "validate_tau",
    "validate_vector",
    "write_csv",
]
