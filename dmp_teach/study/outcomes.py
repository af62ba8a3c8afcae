"""What a trial of the study records: each method's outcome and the trial's shared part."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass
class MethodOutcome:
    """One method's result in one trial (the per-trial metrics of the JSON)."""

    method: str
    final_success: bool = False
    collision: bool = False
    collision_bodies: list[str] = field(default_factory=list)
    first_hit: str | None = None
    depth_mm: float = float("nan")
    lateral_mm: float = float("nan")
    tilt_deg: float = float("nan")
    peak_force_n: float = float("nan")
    jammed: bool = False
    path_length_m: float = float("nan")
    duration_s: float = float("nan")
    junction_acc: float | None = None
    junction_jerk: float | None = None
    retained_change_mm: float | None = None
    retained_change_before_blend_mm: float | None = None
    retained_offpath_mm: float | None = None
    effort_s: float = float("nan")
    effort_m: float = float("nan")
    effort_ending_s: float = float("nan")
    key_presses: int = 0
    demonstration_ok: bool | None = None
    fr3_ok: bool | None = None
    fr3_violation: str | None = None
    modify_ms: float = float("nan")
    summary: str = ""
    error: str | None = None

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (NaN becomes ``None``)."""
        out: dict[str, Any] = {}
        for key, value in self.__dict__.items():
            if isinstance(value, float) and not math.isfinite(value):
                value = None
            out[key] = value
        return out


@dataclass
class Trial:
    """One trial: the shared part and every method's outcome.

    ``paths`` (only when asked for) holds the peg-tip paths (N, 3) for the figures:
    ``deficient``, ``corrective`` and ``resulting:<method>``. ``correction_ok`` is the
    corrective demonstration's own outcome (its ending inserted the peg); a method that
    used a failed correction (or, for ``reteach``, a failed new demonstration) counts as a
    *failed correction* (``MethodOutcome.demonstration_ok`` False). ``mark_sample`` is the
    mark the methods were given, ``operator_mark_sample`` the one the operator pressed (they
    differ under the ``mark_delay_s`` option).
    """

    scenario: str
    seed: int
    noise: str
    initial_success: bool = False
    initial_summary: str = ""
    mark_sample: int | None = None
    operator_mark_sample: int | None = None
    cut_index: int | None = None
    correction_ok: bool | None = None
    correction_summary: str = ""
    hole_offset_m: FloatArray | None = None
    outcomes: dict[str, MethodOutcome] = field(default_factory=dict)
    paths: dict[str, FloatArray] = field(default_factory=dict)
    target: FloatArray | None = None
    error: str | None = None
    wall_s: float = 0.0

    def ok(self, method: str) -> bool:
        """The experiment's success criterion for ``method`` in this trial."""
        o = self.outcomes.get(method)
        return bool(
            self.error is None
            and o is not None
            and o.error is None
            and not self.initial_success
            and o.final_success
        )

    def to_json(self, method: str) -> dict[str, Any]:
        """The ``trials`` entry of ``method`` (today's keys plus the metrics)."""
        o = self.outcomes.get(method, MethodOutcome(method, error=self.error))
        doc = {
            "seed": self.seed,
            "initial_success": self.initial_success,
            "final_success": bool(o.final_success),
            "collision": bool(o.collision),
            "modify_ms": None if not math.isfinite(o.modify_ms) else o.modify_ms,
            "ok": self.ok(method),
            "initial_summary": self.initial_summary,
            "mark_sample": self.mark_sample,
            "operator_mark_sample": self.operator_mark_sample,
            "cut_index": self.cut_index,
            "correction_ok": self.correction_ok,
            "correction_summary": self.correction_summary,
            "hole_offset_mm": None
            if self.hole_offset_m is None
            else [1e3 * float(v) for v in self.hole_offset_m],
        }
        doc.update({k: v for k, v in o.to_json().items() if k not in ("method",)})
        doc["final_summary"] = doc.pop("summary")
        doc["error"] = self.error or o.error
        return doc
