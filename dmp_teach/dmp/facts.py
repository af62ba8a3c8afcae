"""What a fitted primitive *is*, as facts: the one source every description of a DMP reads.

:class:`DmpFacts` is what ``Primitive.facts()`` returns (the paper's DMP fills it in
:meth:`dmp_teach.dmp.DMP.facts`). The plain-text description for the command line
(``dmp-teach fit``, ``library show``) is :meth:`DmpFacts.text`; the TUI words the same facts for
its narrow panels in ``dmp_teach.ui.dmp_text``. Nothing here reads parameters twice or rounds
them: a front end that shows a DMP chooses only the words and the precision.

Symbols as in :mod:`dmp_teach.dmp.model`: ``tau`` (s), ``y0`` and ``goal`` (rad), gains
``alpha_z``, ``beta_z``, ``alpha_x``, weights ``w`` of shape ``(n_dims, n_basis)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the model imports this module
    from dmp_teach.dmp.model import DMP


@dataclass(frozen=True)
class JointFacts:
    """One joint of a primitive.

    Attributes
    ----------
    name : str
        The joint's name.
    y0, goal : float
        Start and goal (rad).
    scaling : str
        The forcing term's scaling of this joint (``"goal-start"``, ``"hoffmann2009"``,
        ``"fixed"``; ``""`` when the formulation has none).
    amplitude : float or None
        The fixed scale ``s`` of a ``"hoffmann2009"`` or ``"fixed"`` joint (``None`` for
        ``"goal-start"``, whose scale is ``goal - y0``).
    max_weight : float or None
        ``max_i |w_i|`` of this joint (``None`` when the formulation has no weights).
    """

    name: str
    y0: float
    goal: float
    scaling: str = ""
    amplitude: float | None = None
    max_weight: float | None = None


@dataclass(frozen=True)
class FitFacts:
    """How the primitive was fitted: ``method`` (``"lstsq"``, ``"lwr"``, …), the number of
    demonstration samples and the reproduction RMSE (rad; ``None`` where not measured)."""

    method: str
    n_samples: int | None = None
    rmse: float | None = None


@dataclass(frozen=True)
class DmpFacts:
    """Everything a description of a primitive may show.

    Attributes
    ----------
    formulation : str
        The registered formulation id.
    tau : float
        The movement's duration (s).
    n_basis : int
        Basis functions (or keyframes) per joint.
    joints : tuple of JointFacts, length n_dims
    alpha_z, beta_z, alpha_x : float or None
        The gains (``None`` for a formulation without them).
    fit : FitFacts or None
        How it was fitted (``None`` when not recorded).
    """

    formulation: str
    tau: float
    n_basis: int
    joints: tuple[JointFacts, ...]
    alpha_z: float | None = None
    beta_z: float | None = None
    alpha_x: float | None = None
    fit: FitFacts | None = None

    @property
    def n_dims(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints' names, in order."""
        return tuple(j.name for j in self.joints)

    @property
    def phase_at_tau(self) -> float | None:
        """The phase ``x(tau) = exp(-alpha_x)`` (how far the forcing term has faded)."""
        return None if self.alpha_x is None else math.exp(-self.alpha_x)

    def text(self) -> str:
        """The plain-text description (command line): header, gains, fit and a joint table."""
        lines = [
            f"DMP ({self.formulation}): {self.n_dims} joints, "
            f"{self.n_basis} Gaussian bases per joint",
            f"  tau     = {self.tau:.6g} s (movement duration)",
        ]
        if self.alpha_z is not None and self.beta_z is not None and self.alpha_x is not None:
            lines.append(
                f"  gains   : alpha_z = {self.alpha_z:.6g}, beta_z = {self.beta_z:.6g}, "
                f"alpha_x = {self.alpha_x:.6g} (phase at t = tau: {self.phase_at_tau:.3g})"
            )
        if self.fit is not None:
            parts = [f"method {self.fit.method}"]
            if self.fit.n_samples is not None:
                parts.append(f"{self.fit.n_samples} samples")
            if self.fit.rmse is not None:
                parts.append(f"reproduction RMSE {self.fit.rmse:.3g} rad")
            lines.append("  fit     : " + ", ".join(parts))
        width = max([len("joint"), *(len(n) for n in self.joint_names)])
        lines.append(
            f"  {'joint':<{width}}  {'y0':>10}  {'goal':>10}  {'g - y0':>10}  scaling"
            f"     {'|w| max':>9}"
        )
        for j in self.joints:
            scaling = j.scaling if j.amplitude is None else f"{j.scaling} (s = {j.amplitude:.4g})"
            weight = "" if j.max_weight is None else f"{j.max_weight:>9.4g}"
            lines.append(
                f"  {j.name:<{width}}  {j.y0:>10.5f}  {j.goal:>10.5f}  "
                f"{j.goal - j.y0:>10.5f}  {scaling:<10}  {weight}".rstrip()
            )
        return "\n".join(lines)


def dmp_facts(dmp: DMP, *, measure: bool = True) -> DmpFacts:
    """The facts of the paper's DMP (:meth:`dmp_teach.dmp.DMP.facts`, which documents
    ``measure``): its parameters as they are, the fit's record as stored."""
    raw = dmp.fit_info
    # dict.items on the mapping itself: LazyFitInfo's own reads would run the rollout
    info = dict(raw) if measure or not isinstance(raw, dict) else dict(dict.items(raw))
    fit = None
    if info:
        rmse = info.get("rmse")
        n_samples = info.get("n_samples")
        fit = FitFacts(
            method=str(info.get("method", "?")),
            n_samples=None if n_samples is None else int(n_samples),
            rmse=None if rmse is None else float(rmse),
        )
    joints = tuple(
        JointFacts(
            name=name,
            y0=float(dmp.y0[j]),
            goal=float(dmp.goal[j]),
            scaling=str(dmp.scaling[j]),
            amplitude=None if dmp.scaling[j] == "goal-start" else float(dmp.amplitude[j]),
            max_weight=float(np.max(np.abs(dmp.weights[j]))),
        )
        for j, name in enumerate(dmp.joint_names)
    )
    return DmpFacts(
        formulation=dmp.formulation,
        tau=float(dmp.tau),
        n_basis=dmp.n_basis,
        joints=joints,
        alpha_z=float(dmp.alpha_z),
        beta_z=float(dmp.beta_z),
        alpha_x=float(dmp.alpha_x),
        fit=fit,
    )
