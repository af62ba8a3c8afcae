"""The virtual operator's hand: human-like paths of the peg tip (no MuJoCo needed).

A hand path is a superposition of minimum-jerk sub-movements through via points (Flash &
Hogan),

.. math::

    p(t) = p_0 + \\sum_i (p_{i+1} - p_i)\\, s\\!\\left(\\frac{t - t_i}{T_i}\\right), \\qquad
    s(u) = 10u^3 - 15u^4 + 6u^5 \\ (u \\in [0, 1]),

where consecutive sub-movements overlap (``t_{i+1} < t_i + T_i``), giving a smooth path that
passes near, not through, the via points. Human imperfection (:func:`plan`): via points
jittered by a few millimetres, durations scaled by ±15 %, a physiological tremor (8–12 Hz,
~0.2 mm) and a slow drift (~1 Hz, ~0.5 mm).

This module needs only numpy, so the scenario modules that script the operator import it
without loading the physics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.profiles import min_jerk

FloatArray = NDArray[np.float64]

#: tcp above the peg tip when the peg points down (m).
TIP_TO_TCP = 0.0595
#: tool orientation "peg pointing straight down" (tcp frame z = world -z), as a quaternion.
DOWN_QUAT: FloatArray = np.array([0.0, 0.0, 1.0, 0.0])
_TCP_ABOVE_TIP: FloatArray = np.array([0.0, 0.0, TIP_TO_TCP])


@dataclass
class HandPath:
    """A hand script: superposed minimum-jerk sub-movements of the peg tip, plus tremor.

    Attributes
    ----------
    t0 : float
        Robot-clock time of the start (s).
    points : array, shape (n + 1, 3)
        Via points of the peg tip (world, m); ``points[0]`` is the start.
    starts, durations : arrays, shape (n,)
        Start time (relative to ``t0``) and duration of each sub-movement (s).
    tremor : array, shape (k, 5)
        Rows ``(amplitude_m, frequency_hz, phase, direction_azimuth, direction_elevation)``.
    """

    t0: float
    points: FloatArray
    starts: FloatArray
    durations: FloatArray
    tremor: FloatArray = field(default_factory=lambda: np.zeros((0, 5)))

    def __post_init__(self) -> None:
        # what every sample uses and that depends only on the fields (the operator's hand is
        # sampled once per 250 Hz tick in lead-through): computed once, the same values
        self._steps = np.diff(self.points, axis=0)
        a, f, ph, az, el = self.tremor.T
        self._tremor_terms = (
            a,
            2 * np.pi * f,
            ph,
            np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1),
        )

    @property
    def end(self) -> float:
        """Robot-clock time when the last sub-movement ends."""
        return self.t0 + float(np.max(self.starts + self.durations)) if self.starts.size else 0.0

    def tip(self, t: float) -> FloatArray:
        """Planned peg-tip position (3,) at robot time ``t`` (without tremor)."""
        u = (t - self.t0 - self.starts) / self.durations
        return np.asarray(self.points[0] + min_jerk(u) @ self._steps)

    def sample(self, ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Hand (tcp) targets at robot times ``ts`` (N,): positions (N, 3), quaternions (N, 4)."""
        ts = np.asarray(ts, dtype=float).reshape(-1)
        u = (ts[:, None] - self.t0 - self.starts[None, :]) / self.durations[None, :]
        tip = self.points[0] + min_jerk(u) @ self._steps
        if self.tremor.size:
            a, omega, ph, dirs = self._tremor_terms  # omega = 2 pi f
            amp = a * np.sin(omega * (ts[:, None] - self.t0) + ph)
            tip = tip + amp @ dirs
        pos = tip + _TCP_ABOVE_TIP
        return pos, np.repeat(DOWN_QUAT[None, :], ts.shape[0], axis=0)

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """:meth:`sample` at one time ``t``: the same element operations and the same (1, k)
        matrix products, without the (N, k) broadcasting (the lead-through asks once a tick)."""
        since = float(t) - self.t0
        u = (since - self.starts) / self.durations
        tip = self.points[0] + min_jerk(u)[None, :] @ self._steps
        if self.tremor.size:
            a, omega, ph, dirs = self._tremor_terms
            tip = tip + (a * np.sin(omega * since + ph))[None, :] @ dirs
        return (tip + _TCP_ABOVE_TIP)[0], DOWN_QUAT.copy()


def plan(
    rng: np.random.Generator,
    t0: float,
    points: FloatArray,
    durations: FloatArray,
    *,
    overlap: float = 0.3,
    jitter: float = 0.002,
    speed_spread: float = 0.15,
    tremor_mm: float = 0.2,
    delay: float = 0.0,
) -> HandPath:
    """A human-like :class:`HandPath` through ``points`` (n + 1, 3) with nominal ``durations``.

    The first point is kept exactly (it is where the hand is); the others are jittered by
    ``jitter`` m (std). Durations are scaled by ``U(1 - speed_spread, 1 + speed_spread)``;
    sub-movement ``i + 1`` starts when ``1 - overlap`` of sub-movement ``i`` has elapsed.
    """
    pts = np.array(points, dtype=float)
    pts[1:] += rng.normal(0.0, jitter, size=pts[1:].shape)
    dur = np.asarray(durations, dtype=float) * rng.uniform(
        1 - speed_spread, 1 + speed_spread, size=len(durations)
    )
    starts = np.empty_like(dur)
    t = delay
    for i, d in enumerate(dur):
        starts[i] = t
        t += d * (1.0 - overlap)
    k = 4
    tremor = np.column_stack(
        [
            np.concatenate(
                [rng.uniform(0.5, 1.0, 2) * tremor_mm * 1e-3, rng.uniform(1, 2, 2) * 2.5e-4]
            ),
            np.concatenate([rng.uniform(8, 12, 2), rng.uniform(0.5, 1.5, 2)]),
            rng.uniform(0, 2 * np.pi, k),
            rng.uniform(0, 2 * np.pi, k),
            rng.uniform(-0.6, 0.6, k),
        ]
    )
    return HandPath(t0, pts, starts, dur, tremor)
