"""A test-only movement primitive: a smooth via-point curve (not shipped, not a DMP).

It is deliberately parameterised unlike the paper's DMP: no gains, no basis functions, no
forcing term. A fit keeps the demonstration at ``n_points`` equally spaced times (``points``,
shape ``(n_points, n_dims)``: one row per time, where the DMP's weights have one row per
joint) and a rollout is the monotone cubic (PCHIP) curve through them, over ``duration``
seconds. A new goal or start bends the curve by a linear blend ``y + (1 - s) * (y0' - y0) +
s * (g' - g)`` in the phase ``s = t / duration``.

Its document has its own fields (``"duration"``, ``"joints"``, ``"knot_times"``,
``"points"``) inside the common envelope (``"format"``, ``"version"``, ``"formulation"``).
It imports nothing of dmp-teach but the formulation protocol module and the Trajectory type:
``tests/formulations/test_toy.py`` checks that by an import scan, and that it is registered
by one line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from dmp_teach.dmp.formulations import DmpFacts, Formulation, InvalidParameters, JointFacts
from dmp_teach.dmp.trajectory import Trajectory

ID = "test-via-points"
_FIELDS = {"format", "version", "formulation", "joints", "duration", "knot_times", "points"}


@dataclass(frozen=True)
class ViaPoints:
    """The primitive: ``points`` (``(n_points, n_dims)``) at ``knot_times * duration``."""

    duration: float
    knot_times: NDArray[np.float64]  # (n_points,) from 0 to 1
    points: NDArray[np.float64]  # (n_points, n_dims)
    joints: tuple[str, ...]
    fit_info: Mapping[str, Any] = ()  # type: ignore[assignment]

    formulation = ID

    @property
    def n_dims(self) -> int:
        return int(self.points.shape[1])

    @property
    def n_basis(self) -> int:
        return int(self.points.shape[0])

    @property
    def tau(self) -> float:
        return self.duration

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.joints

    @property
    def y0(self) -> NDArray[np.float64]:
        return np.array(self.points[0])

    @property
    def goal(self) -> NDArray[np.float64]:
        return np.array(self.points[-1])

    def rollout(
        self,
        dt: float = 0.004,
        goal: ArrayLike | None = None,
        y0: ArrayLike | None = None,
        tau: float | None = None,
        *,
        duration: float | None = None,
        start: ArrayLike | None = None,
    ) -> Trajectory:
        span = self.duration if tau is None else float(tau)
        total = span if duration is None else float(duration)
        t = np.arange(math.floor(total / dt + 1e-9) + 1) * dt
        s = np.clip(t / span, 0.0, 1.0)
        y = np.asarray(PchipInterpolator(self.knot_times, self.points, axis=0)(s), float)
        first = self.y0 if y0 is None else np.asarray(y0, float)
        if start is not None:
            first = np.asarray(start, float)
        last = self.goal if goal is None else np.asarray(goal, float)
        y = y + np.outer(1.0 - s, first - self.y0) + np.outer(s, last - self.goal)
        return Trajectory(
            np.asarray(t, np.float64), np.asarray(y, np.float64), self.joints, "rollout"
        )

    def with_goal(self, goal: ArrayLike) -> ViaPoints:
        g = np.asarray(goal, float)
        s = self.knot_times[:, None]
        return replace(self, points=self.points + s * (g - self.goal))

    def with_tau(self, tau: float) -> ViaPoints:
        return replace(self, duration=float(tau))

    def summary(self) -> str:
        return f"via points: {self.n_dims} joints, {self.n_basis} points, {self.duration:g} s"

    def facts(self, *, measure: bool = True) -> DmpFacts:
        joints = tuple(
            JointFacts(name, float(a), float(b))
            for name, a, b in zip(self.joints, self.y0, self.goal, strict=True)
        )
        return DmpFacts(ID, self.duration, self.n_basis, joints)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": "dmp-teach/dmp",
            "version": 1,
            "formulation": ID,
            "joints": list(self.joints),
            "duration": self.duration,
            "knot_times": self.knot_times.tolist(),
            "points": self.points.tolist(),
        }


def fit(traj: Trajectory, *, n_points: int = 60) -> ViaPoints:
    """The demonstration ``traj`` (``(N, n_dims)``) kept at ``n_points`` equally spaced times."""
    if n_points < 2:
        raise InvalidParameters(f"n_points must be at least 2, got {n_points}", param="n_points")
    s = (traj.t - traj.t[0]) / traj.duration
    knots = np.linspace(0.0, 1.0, n_points)
    points = np.column_stack([np.interp(knots, s, traj.y[:, j]) for j in range(traj.n_dims)])
    return ViaPoints(float(traj.duration), knots, points, tuple(traj.joint_names))


def check(doc: Mapping[str, Any]) -> list[str]:
    """Every problem of a via-point document, ``"field: what"`` each."""
    problems = [f"{k}: unknown field" for k in sorted(set(doc) - _FIELDS)]
    problems += [f"{k}: missing" for k in sorted(_FIELDS - set(doc))]
    if problems:
        return problems
    if doc["format"] != "dmp-teach/dmp" or doc["version"] != 1:
        problems.append("format: expected 'dmp-teach/dmp' version 1")
    duration = doc["duration"]
    if not isinstance(duration, int | float) or not 0.01 <= duration <= 3600:
        problems.append(f"duration: expected seconds in 0.01 … 3600, got {duration!r}")
    try:
        knots = np.asarray(doc["knot_times"], dtype=float)
        points = np.asarray(doc["points"], dtype=float)
    except (TypeError, ValueError):
        return [*problems, "points: expected numbers"]
    ends = knots.ndim == 1 and knots.size >= 2 and knots[0] == 0.0 and knots[-1] == 1.0
    if not ends or np.any(np.diff(knots) <= 0):
        problems.append("knot_times: expected times increasing from 0 to 1")
    joints = doc["joints"]
    if not isinstance(joints, list | tuple) or not joints or len(set(joints)) != len(joints):
        problems.append("joints: expected distinct names")
    elif points.shape != (knots.size, len(joints)) or not np.all(np.isfinite(points)):
        problems.append("points: expected finite numbers, one row per knot, one column per joint")
    return problems


def from_dict(doc: Mapping[str, Any]) -> ViaPoints:
    """The primitive of a valid document (:func:`check`); else ``InvalidParameters``."""
    problems = check(doc)
    if problems:
        raise InvalidParameters("; ".join(problems))
    return ViaPoints(
        float(doc["duration"]),
        np.asarray(doc["knot_times"], dtype=float),
        np.asarray(doc["points"], dtype=float),
        tuple(doc["joints"]),
    )


FORMULATION = Formulation(
    id=ID,
    fit=fit,
    from_dict=from_dict,
    check=check,
    description="via points through a monotone cubic curve (test only)",
    array_fields=("knot_times", "points"),
)
"""What the test registers (``register_formulation(toy.FORMULATION)``)."""
