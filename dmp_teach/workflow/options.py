"""The options of a teaching session, and the specs of its steps built from them once."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dmp_teach.dmp.junction import DEFAULT_BLEND_TIME
from dmp_teach.dmp.specs import CorrectionSpec, FitSpec
from dmp_teach.robot import JointLimits
from dmp_teach.workflow.poses import is_pose_formulation

__all__ = ["SessionOptions"]


@dataclass(frozen=True)
class SessionOptions:
    """Options of a :class:`TeachingSession` (all keyword arguments of its constructor).

    Attributes
    ----------
    lam : float
        Smoothing weight λ of the correction QP (paper eq. 9), in the DMP engine's scaling.
        ``None`` uses the engine's default.
    fit_options : dict
        Keyword arguments for ``DMP.fit_trajectory`` (e.g. ``n_basis``, ``method``).
    correction_limits : bool
        Pass the robot's joint position and velocity limits to the correction QP (not for a
        formulation of poses: there the joint reference is checked against them instead).
    start_from_dmp_y0 : bool
        Before an evaluation, move the robot (``robot.reset``) to the DMP's start ``y0`` and roll
        out from there (the paper's "starting in a configuration similar to (a)"). When false,
        the rollout starts from the robot's measured position and the robot is not moved: the
        DMP keeps its own ``y0`` and removes the offset at its own rate (``rollout(start=q)``,
        not a re-plan with ``y0=q``, which would carry the offset along the taught path). A
        start so far away that removing the offset would leave the arm's limits is refused
        before anything moves, naming the offset
        (:func:`~dmp_teach.workflow.limits.check_limits_away_from_start`).
    scenario : str or None
        Stored in the DMPs' context (e.g. ``"A"``).
    operator_note : str
        Stored in the DMPs' context.
    blend : float or None
        Seconds before the cut the junction blend may change (``None``: 0.5 s; ``inf``: the
        whole retained part), see :func:`dmp_teach.dmp.correct`.
    max_gap : float or None
        Largest accepted gap at the mark (``None``: 20 % of the deficient motion's extent).
    solver : {"auto", "direct", "osqp"}
        The correction QP's solver.
    formulation : str or None
        The formulation id demonstrations are fitted with (``None``: the paper's DMP); a
        correction refits with the corrected DMP's own formulation. A formulation of poses
        (the Cartesian DMP) is fitted to, and corrected with, the tool poses of the recorded
        joints (:mod:`dmp_teach.workflow.poses`).
    trim_rest : bool
        Before fitting, remove the rest at both ends of a demonstration, and at the end of the
        corrective demonstration (after the mark) before the correction
        (:func:`dmp_teach.dmp.trim_rest`: rest = joint speed <= 0.05 rad/s after smoothing or
        positions within 0.04 rad over 1 s, as a held arm; 0.2 s of rest kept). The recordings
        are saved unchanged first; only what is fitted is trimmed.
    """

    lam: float | None = None
    fit_options: dict[str, Any] = field(default_factory=dict)
    correction_limits: bool = True
    start_from_dmp_y0: bool = True
    scenario: str | None = None
    operator_note: str = ""
    trim_rest: bool = True
    blend: float | None = None
    max_gap: float | None = None
    solver: str = "auto"
    formulation: str | None = None

    def fit_spec(self, formulation: str | None = None) -> FitSpec:
        """The spec of fitting a recording (``formulation``: instead of the option's)."""
        return FitSpec.of(
            self.fit_options,
            formulation=formulation or self.formulation,
            trim_rest=self.trim_rest,
        )

    def correction_spec(self, limits: JointLimits, formulation: str | None) -> CorrectionSpec:
        """The spec of a correction on an arm with ``limits`` (given to the QP when
        ``correction_limits``), refitted with ``formulation`` (the corrected DMP's)."""
        spec = CorrectionSpec(
            lam=self.lam,
            blend=DEFAULT_BLEND_TIME if self.blend is None else self.blend,
            solver=self.solver,
            max_gap=self.max_gap,
            fit=self.fit_spec(formulation),
        )
        if not self.correction_limits or is_pose_formulation(spec.fit.formulation):
            return spec  # joint limits do not apply to a correction of poses
        return spec.with_limits(limits.lower, limits.upper, limits.velocity)
