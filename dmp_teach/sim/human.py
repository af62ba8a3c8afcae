"""The operator's imperfection: noise levels, reaction times, and finding the hole by feel.

A person leading a robot arm by hand does not retrace a path exactly, does not press a button
at an exact instant, sees where things are only to a few millimetres and finds a tight hole by
feel. :class:`OperatorNoise` says how imperfect the virtual operator is; three levels are built
in (:data:`NOISE_LEVELS`, chosen with ``--operator-noise``). The same model teaches the
demonstrations, leads the corrections and re-teaches.

==========================  ====================  ====================  ====================
quantity                    ``ideal``             ``realistic``         ``clumsy``
==========================  ====================  ====================  ====================
lateral error, lead-back    3 mm (std)            10 mm (std)           20 mm (std)
sub-movement durations      ×U(0.85, 1.15)        ×U(0.7, 1.3)          ×U(0.5, 1.5)
reaction time (ex-Gaussian  μ 170, σ 20, τ 20 ms  μ 190, σ 25, τ 40 ms  μ 210, σ 40, τ 100 ms
μ + σ·N + Exp(τ))           (mean 190 ms)         (mean 230 ms)         (mean 310 ms)
pause at the turn           U(0.2, 0.4) s         U(0.0, 0.3) s         U(0.0, 0.2) s
visual error (per axis)     1.5 mm (std)          3 mm (std)            5 mm (std)
tremor (8–12 Hz)            0.2 mm                0.2 mm                0.5 mm
felt position noise         0.05 mm               0.1 mm                0.2 mm
==========================  ====================  ====================  ====================

Where the numbers come from, and what is assumed:

* **Reaction time** (positive, right-skewed): simple visual reaction times average 231 ms
  (213 ms corrected for the hardware's delays) over 1469 adults of 18-65 in Woods et al.,
  "Factors influencing the latency of simple reaction time", Front. Hum. Neurosci. 9:131
  (2015); about 190 ms for young adults in the older literature (Galton; Welford 1980, as
  reviewed by Kosinski, "A literature review on reaction time", Clemson University). Reaction
  time distributions are fitted by an ex-Gaussian (Luce 1986; Heathcote 1996); the split of
  the realistic mean into μ = 190 ms and τ = 40 ms, and the clumsy level's longer tail (an
  operator also leading the arm with the other hand: a dual task), are this model's
  assumptions. Draws are clipped to 0.1–1.0 s. The operator stops the hand one reaction time
  after seeing the tool reach the good part and presses the mark another, independent,
  reaction time after seeing it: so the press comes during the stop, the pause, or (when it
  is the slower of the two) after the hand has moved on.
* **Visual error**: where a person sees a thing in the cell (the tool, a hole, a slot's edge)
  from about an arm's length: a few millimetres (assumed; a hole seen through the gripper from
  above the arm). One error per look for the tool while leading back, one per trial for a
  fixed thing.
* **Lateral error and speed** of leading an arm back "approximately along the faulty path"
  (the paper's words): assumed, a hand guiding a 7-joint arm holds a path to about a
  centimetre; pauses between sub-movements U(0, 0.3) s with probability 1/3 (assumed).
* **Tremor**: physiological tremor is 8–12 Hz, 0.1–0.5 mm.
* **Feel**: the hand feels the arm through the handle: its own position (relative, with a
  small noise) and the push back of a surface (the handle's spring stretching). It never reads
  where the case top is: the search starts where it first feels resistance, the drop is felt
  relative to that height, and it pushes the peg until the depth it wants below where it
  first touched (or until the hole's floor stops it).

**Inserting by feel** (:class:`FeelInsertion`): nobody aims a peg into a hole with 0.5 mm
clearance by sight. The hand moves above where it sees the hole (``APPROACH_HEIGHT`` above
where it sees the case top), lowers the peg until it feels resistance (the peg rests on the
case: the hand is ``PRESS_DEPTH`` below the peg, so the handle's spring presses it down), then
searches round where it believes the centre is in a hand-drawn spiral (pitch about
``SEARCH_PITCH`` = 2 mm, ×U(0.75, 1.25) per trial, with a 0.3 mm wobble: less than twice the
capture radius of clearance + chamfer = 1.5 mm; tangential speed ``SEARCH_SPEED`` = 15 mm/s),
still pressing. When it feels the peg drop (``DROP_DEPTH`` below where it touched) the hand
stops searching, lets the hole guide it sideways and pushes the peg down, then holds. A search
that reaches ``SEARCH_LIMIT`` from the believed centre gives up (the demonstration then ends
on the case top).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dmp_teach.dmp.profiles import min_jerk
from dmp_teach.sim.hand import DOWN_QUAT, TIP_TO_TCP, HandPath

FloatArray = NDArray[np.float64]


#: the hand lowers the peg at this speed (m/s) above and into the hole
LOWER_SPEED = 0.025
#: hand target this far below the peg tip while pressing (m): the weld spring's push
PRESS_DEPTH = 0.0015
#: the peg has dropped into the hole when its tip is this far below the case top (m)
DROP_DEPTH = 0.002
#: the spiral search: pitch (m per turn), tangential speed (m/s), give-up radius (m)
SEARCH_PITCH = 0.002
SEARCH_SPEED = 0.015
SEARCH_LIMIT = 0.015
#: the hand starts lowering this high above the case top (m)
APPROACH_HEIGHT = 0.012
#: after reaching the depth the hand holds still this long (s)
HOLD_TIME = 0.5
#: the tremor's angular frequency (rad/s: 9 Hz) and the tcp above the peg tip (m, world)
_TREMOR_OMEGA = 2 * np.pi * 9.0
_TCP_ABOVE_TIP = np.array([0.0, 0.0, TIP_TO_TCP])


@dataclass(frozen=True)
class OperatorNoise:
    """How imperfect the virtual operator is (see the module docstring for the levels and
    their sources).

    Attributes
    ----------
    name : str
        ``"ideal"``, ``"realistic"`` or ``"clumsy"`` (written into every result).
    lateral_m : float
        Std of the lead-back via points' deviation perpendicular to the path (m).
    speed_spread : float
        Sub-movement durations are scaled by ``U(1 - speed_spread, 1 + speed_spread)``.
    rt_mu_s, rt_sigma_s, rt_tau_s : float
        The ex-Gaussian reaction time ``mu + sigma N(0, 1) + Exp(tau)`` (s), clipped to
        0.1–1.0 s (:meth:`reaction_time`).
    pause_s : tuple of float
        The pause at the turn of a correction, ``U(low, high)`` (s).
    visual_m : float
        Std per axis of where the operator sees a thing in the cell (m), clipped at two.
    tremor_mm : float
        Amplitude of the 8–12 Hz physiological tremor (mm).
    feel_mm : float
        Std of the hand's felt position, per control tick (mm).
    """

    name: str
    lateral_m: float
    speed_spread: float
    rt_mu_s: float
    rt_sigma_s: float
    rt_tau_s: float
    pause_s: tuple[float, float]
    visual_m: float
    tremor_mm: float
    feel_mm: float

    def reaction_time(self, rng: np.random.Generator) -> float:
        """One reaction time (s): ex-Gaussian, clipped to 0.1–1.0 s."""
        rt = self.rt_mu_s + self.rt_sigma_s * rng.normal() + rng.exponential(self.rt_tau_s)
        return float(np.clip(rt, 0.1, 1.0))

    def to_json(self) -> dict[str, Any]:
        """The level's parameters, for results and reports."""
        return {
            "name": self.name,
            "lateral_mm": 1e3 * self.lateral_m,
            "speed_spread": self.speed_spread,
            "reaction_mu_ms": 1e3 * self.rt_mu_s,
            "reaction_sigma_ms": 1e3 * self.rt_sigma_s,
            "reaction_tau_ms": 1e3 * self.rt_tau_s,
            "pause_s": list(self.pause_s),
            "visual_mm": 1e3 * self.visual_m,
            "tremor_mm": self.tremor_mm,
            "feel_mm": self.feel_mm,
        }


NOISE_LEVELS: dict[str, OperatorNoise] = {
    "ideal": OperatorNoise("ideal", 0.003, 0.15, 0.17, 0.02, 0.02, (0.2, 0.4), 0.0015, 0.2, 0.05),
    "realistic": OperatorNoise(
        "realistic", 0.010, 0.3, 0.19, 0.025, 0.04, (0.0, 0.3), 0.003, 0.2, 0.1
    ),
    "clumsy": OperatorNoise("clumsy", 0.020, 0.5, 0.21, 0.04, 0.10, (0.0, 0.2), 0.005, 0.5, 0.2),
}
DEFAULT_NOISE = "realistic"


def noise_level(name: str) -> OperatorNoise:
    """The level called ``name``; :class:`~dmp_teach.errors.InvalidParameters` otherwise."""
    from dmp_teach.errors import InvalidParameters

    try:
        return NOISE_LEVELS[name]
    except KeyError:
        known = ", ".join(NOISE_LEVELS)
        raise InvalidParameters(
            f"unknown operator noise level {name!r}; choose one of {known}", param="noise"
        ) from None


def clipped_normal(rng: np.random.Generator, std: float, size: Any = None) -> Any:
    """``N(0, std)`` clipped at two standard deviations (0 when ``std`` is 0)."""
    if std <= 0:
        return np.zeros(size) if size is not None else 0.0
    return np.clip(rng.normal(0.0, std, size), -2 * std, 2 * std)


def lateral_jitter(rng: np.random.Generator, points: FloatArray, std: float) -> FloatArray:
    """``points`` (n, 3) with the inner ones moved perpendicular to the path by ``N(0, std)``.

    The first point (where the hand is) and the last one are kept; the deviation of each inner
    point is a normal vector with the component along the local path direction removed.
    """
    pts = np.asarray(points, dtype=float)
    out = pts.copy()
    if std <= 0 or len(out) < 3:
        return out
    for i in range(1, len(out) - 1):
        d = pts[i + 1] - pts[i - 1]
        d = d / (np.linalg.norm(d) + 1e-12)
        e = clipped_normal(rng, std, 3)
        out[i] += e - d * float(e @ d)
    return out


#: a pause follows a lead-back sub-movement with this probability; its length U(0, PAUSE_MAX)
PAUSE_CHANCE = 1 / 3
PAUSE_MAX = 0.3


def with_pauses(
    rng: np.random.Generator, points: FloatArray, durations: FloatArray, *, overlap: float
) -> tuple[FloatArray, FloatArray]:
    """Via points (m + 1, 3) and durations (m,) of a hand path with pauses: after each inner
    sub-movement, with probability :data:`PAUSE_CHANCE`, the hand stays where it is for
    ``U(0, PAUSE_MAX)`` s (a sub-movement that goes nowhere, long enough that the previous one
    has ended when it ends, given the plan's ``overlap``)."""
    pts, dur = [points[0]], []
    for i in range(len(durations)):
        pts.append(points[i + 1])
        dur.append(float(durations[i]))
        if i < len(durations) - 1 and rng.random() < PAUSE_CHANCE:
            pause = float(rng.uniform(0.0, PAUSE_MAX))
            pts.append(points[i + 1])
            dur.append((pause + overlap * float(durations[i])) / (1.0 - overlap))
    return np.asarray(pts, dtype=float), np.asarray(dur, dtype=float)


class FeelInsertion:
    """A hand script that inserts the peg by feel (module docstring), from ``start_tip``.

    Parameters
    ----------
    robot : object
        The cell: ``site_position("peg_tip")`` (3,) is where the arm is; the hand feels it
        through the handle, with ``feel_mm`` noise (the decisions are relative to where the
        peg first touched, never to the cell's true geometry).
    t0 : float
        Robot-clock time at which the script starts (s).
    start_tip : array, shape (3,)
        Peg-tip position where the hand is at ``t0``.
    aim : array, shape (2,)
        Where the operator believes the hole's centre is (world x, y).
    seen_top : float
        Where the operator sees the case top (m): the approach starts above it and a peg that
        went in without touching is pushed ``depth`` below it.
    depth : float
        How deep to push the peg (m below where it first touched).
    rng : numpy.random.Generator
        For the tremor's phases, the search's shape and the felt noise.
    tremor_mm : float
        Tremor amplitude (mm, 9 Hz).
    feel_mm : float
        Std of the felt position per control tick (mm).
    speed : float
        Speed of the move to above the aim (m/s).

    Attributes
    ----------
    phase : str
        ``"move"``, ``"lower"``, ``"search"``, ``"push"``, ``"hold"`` or ``"gave up"``.
    done_at : float or None
        Robot time at which the script is finished (hold ended or gave up).
    search_s : float
        Time spent searching (s).
    touched_z : float or None
        The felt height where the peg first met resistance (m).
    """

    def __init__(
        self,
        robot: Any,
        t0: float,
        start_tip: FloatArray,
        aim: FloatArray,
        *,
        seen_top: float,
        depth: float,
        rng: np.random.Generator,
        tremor_mm: float = 0.0,
        feel_mm: float = 0.0,
        speed: float = 0.12,
    ) -> None:
        self.robot = robot
        self.t0 = float(t0)
        self.p0 = np.asarray(start_tip, dtype=float).copy()
        self.aim = np.asarray(aim, dtype=float)[:2].copy()
        self.seen_top = float(seen_top)
        self.depth = float(depth)
        self.above = np.array([self.aim[0], self.aim[1], seen_top + APPROACH_HEIGHT])
        self.move_s = max(0.8, float(np.linalg.norm(self.above - self.p0)) / speed)
        self.phase = "move"
        self.done_at: float | None = None
        self.search_s = 0.0
        self.touched_z: float | None = None
        self._z = float(self.above[2])
        self._xy = self.aim.copy()
        self._theta = 0.0
        self._last_t = self.t0
        self._hold_until = np.inf
        self._tremor = 1e-3 * float(tremor_mm)
        self._phases = rng.uniform(0.0, 2 * np.pi, 3)
        self._pitch = SEARCH_PITCH * float(rng.uniform(0.75, 1.25))
        self._wobble = (float(rng.uniform(0.0, 2 * np.pi)), float(rng.uniform(0.8, 1.6)))
        self._feel = np.random.default_rng(int(rng.integers(2**32)))
        self._feel_m = 1e-3 * float(feel_mm)

    def _bottom(self) -> float:
        """How far down the hand pushes: ``depth`` below where the peg touched (or below
        where the case top is seen, when it went in without touching)."""
        top = self.touched_z if self.touched_z is not None else self.seen_top
        return top - self.depth

    def _step(self, t: float, dt: float, tip: FloatArray) -> FloatArray:
        """Advance the phase machine by ``dt`` and return the peg-tip target (3,)."""
        if self.phase == "move":
            u = (t - self.t0) / self.move_s
            if u < 1.0:
                return self.p0 + float(min_jerk(u)) * (self.above - self.p0)
            self.phase = "lower"
        if self.phase == "lower":
            self._z -= LOWER_SPEED * dt
            if self._z < tip[2] - PRESS_DEPTH:  # resistance: the peg rests on something
                if tip[2] < self.seen_top - 0.015:  # far below the top: the hole's floor
                    self.phase, self._hold_until = "hold", t + HOLD_TIME
                    self._z = float(tip[2])
                else:
                    self.touched_z = float(tip[2])
                    self.phase, self._z = "search", float(tip[2]) - PRESS_DEPTH
            elif self._z <= self._bottom():  # went in without touching, deep enough
                self.phase, self._hold_until = "hold", t + HOLD_TIME
        elif self.phase == "search":
            self.search_s += dt
            pitch = self._pitch
            radius = pitch * self._theta / (2 * np.pi)
            self._theta += SEARCH_SPEED * dt / max(radius, pitch)
            phase, rate = self._wobble
            radius = pitch * self._theta / (2 * np.pi) + 0.0003 * np.sin(rate * self._theta + phase)
            self._xy = self.aim + radius * np.array([np.cos(self._theta), np.sin(self._theta)])
            self._z = min(self._z, float(tip[2]) - PRESS_DEPTH)
            assert self.touched_z is not None
            if tip[2] < self.touched_z - DROP_DEPTH:  # felt the drop
                self.phase, self._xy = "push", tip[:2].copy()
            elif radius > SEARCH_LIMIT:
                self.phase, self.done_at = "gave up", t
                self._z = float(tip[2])
        elif self.phase == "push":
            self._xy = 0.9 * self._xy + 0.1 * tip[:2]  # the hole guides the hand sideways
            self._z = max(self._z - LOWER_SPEED * dt, self._bottom())
            stopped = self._z < tip[2] - 3 * PRESS_DEPTH  # the floor holds the peg
            if self._z <= self._bottom() + 1e-9 or stopped:
                self.phase, self._hold_until = "hold", t + HOLD_TIME
        elif self.phase == "hold" and t >= self._hold_until and self.done_at is None:
            self.done_at = t
        return np.array([self._xy[0], self._xy[1], self._z])

    def shift(self, late: float) -> None:
        """Start ``late`` seconds later than planned (before it has been evaluated)."""
        self.t0 += late
        self._last_t += late

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Hand (tcp) target at robot time ``t``: position (3,), quaternion (4,)."""
        dt = max(0.0, float(t) - self._last_t)
        self._last_t = float(t)
        tip = np.asarray(self.robot.site_position("peg_tip"), dtype=float)
        if self._feel_m:
            tip = tip + self._feel.normal(0.0, self._feel_m, 3)
        target = self._step(float(t), dt, tip)
        if self._tremor:
            target = target + self._tremor * np.sin(_TREMOR_OMEGA * (t - self.t0) + self._phases)
        return target + _TCP_ABOVE_TIP, DOWN_QUAT.copy()


def started_at(script: Any, now: float) -> Any:
    """``script`` (planned from its own start time) made to start at robot time ``now``.

    A script is planned at the robot time its planner read (``HandPath.t0``,
    ``FeelInsertion.t0``); in realtime mode the physics thread goes on while the operator's
    thread plans and installs it, so without this shift the hand would start part-way along its
    path and pull the arm there within a few ticks (measured under load: a DMP fitted to such a
    demonstration at 4.6-5.9 rad/s on joint 3, refused by the velocity limit). A script that
    does not start in the past, or that has no start time, is returned unchanged (in stepped
    mode the clock stands still between planning and installing, so nothing changes there).
    """
    if isinstance(script, PathThenFeel):
        late = now - script.path.t0 if isinstance(script.path, HandPath) else 0.0
        if late > 1e-9:
            script.feel.shift(late)
            return PathThenFeel(
                dataclasses.replace(script.path, t0=script.path.t0 + late), script.feel
            )
        return script
    if isinstance(script, HandPath) and now - script.t0 > 1e-9:
        return dataclasses.replace(script, t0=now)
    if isinstance(script, FeelInsertion) and now - script.t0 > 1e-9:
        script.shift(now - script.t0)
    return script


def run_until_done(robot: Any, hand: Any, *, limit_s: float = 30.0) -> None:
    """Let the lead-through run until ``hand.done_at`` is set (or ``limit_s`` of robot time)."""
    t_end = robot.time + limit_s
    while hand.done_at is None and robot.time < t_end:
        robot.advance(0.1)


class PathThenFeel:
    """A hand script: ``path`` (any hand script with an ``end`` time), then ``feel``.

    ``feel`` must start where ``path`` ends (its ``start_tip`` and ``t0`` = ``path.end``).
    """

    def __init__(self, path: Any, feel: FeelInsertion) -> None:
        self.path = path
        self.feel = feel
        self._path_end = path.end  # asked every tick; the path is not changed once planned

    @property
    def done_at(self) -> float | None:
        """When the insertion is finished (robot time), or ``None``."""
        return self.feel.done_at

    def __call__(self, t: float) -> tuple[FloatArray, FloatArray]:
        """Hand (tcp) target at robot time ``t``."""
        if t < self._path_end:
            pos, quat = self.path(t)
            return np.asarray(pos, dtype=float), np.asarray(quat, dtype=float)
        return self.feel(t)
