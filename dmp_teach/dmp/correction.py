r"""Interpretation of a corrective demonstration (Karlsson et al., ICRA 2017).

Given the deficient trajectory ``y_d`` (what the DMP did, shape ``(K, n_dims)``), the
corrective demonstration ``y_c`` (the operator leads the arm back along ``y_d`` and then along
the right ending) and the separation mark (a time in ``y_c``):

1. ``y_cr = y_c[mark:]`` — the retained corrective part starts at the sample nearest the mark
   (resampled by a cubic spline onto ``round(duration / h) + 1`` samples spanning it exactly,
   ``h`` the deficient recording's sample period, when the corrective recording has another or
   a non-uniform period, so that per-sample differences mean the same in both).
2. ``M = argmin_k ||y_d[k] - y_cr[0]||`` (Euclidean distance in joint space; the *automatic
   cut*), or the sample nearest ``cut_time`` when given; ``y_dr = y_d[:M+1]``.
3. ``y_m`` solves the convex QP of :mod:`dmp_teach.dmp.junction` (per joint; the joints decouple)

   .. math::

       \min_{y_m} \; \|y_{dr} - y_m\|^2 + \lambda \|D_2 y_m\|^2 \quad \text{s.t.}\quad
       y_m[M] = y_{cr}[0], \quad y_m[M] - y_m[M-1] = y_{cr}[1] - y_{cr}[0]

   with ``D_2`` the ``(M-1) x (M+1)`` second-difference matrix (per-sample, not divided by
   ``h²``) and optionally ``lower <= y_m <= upper`` (joint position limits, rad) and
   ``|y_m[k+1] - y_m[k]| <= v_max * h`` (joint velocity limits in rad/s times the deficient
   recording's sample period ``h``).
4. ``merged = [y_m; y_cr[1:]]`` with times ``t_d[:M+1]`` continuing at ``h``; a new DMP is
   fitted to it.

The mark suggestion is :mod:`dmp_teach.dmp.marks`, the QP and its solvers
:mod:`dmp_teach.dmp.junction`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp import cartesian_junction as chart_poses
from dmp_teach.dmp._blas import one_blas_thread
from dmp_teach.dmp.cartesian_pose import POSE_NAMES
from dmp_teach.dmp.formulations import (
    DEFAULT_FORMULATION,
    JUNCTION_SPACES,
    Primitive,
    fit_primitive,
    get_formulation,
)
from dmp_teach.dmp.junction import (
    DEFAULT_BLEND_TIME,
    blend_window,
    constraint_violation,
    default_lam,
    smooth_junction,
    smooth_junction_osqp,
    window_time,
)
from dmp_teach.dmp.marks import (
    DEFAULT_MAX_GAP,
    MarkSuggestion,
    check_pair,
    nearest,
    never_near_error,
    resolve_max_gap,
    suggest_mark,
)
from dmp_teach.dmp.smoothing import is_uniform
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import CorrectionError, InvalidParameters

FloatArray = NDArray[np.float64]
Solver = Literal["auto", "direct", "osqp"]

__all__ = [
    "DEFAULT_MAX_GAP",
    "CorrectionResult",
    "MarkSuggestion",
    "Solver",
    "correct",
    "default_lam",
    "smooth_junction",
    "smooth_junction_osqp",
    "suggest_mark",
]


@dataclass(frozen=True, eq=False)
class CorrectionResult:
    """Everything the correction produced (enough to draw the paper's zoomed figure).

    Attributes
    ----------
    dmp : Primitive
        The modified DMP, fitted to ``merged`` (by the formulation ``correct()`` was given).
    merged : Trajectory
        kind ``"merged"``: ``y_m`` then ``y_cr[1:]``, shape (M + L_r, n_dims).
    cut_index : int
        ``M``: last retained deficient sample (the automatic cut or the one nearest
        ``cut_time``).
    auto_cut_index : int
        The automatic ``M = argmin_k ||y_d[k] - y_cr[0]||``.
    mark_index : int
        Corrective sample where ``y_cr`` starts.
    mark_time, cut_time : float
        Their timestamps (corrective / deficient clocks).
    suggested : bool
        True when the mark was *suggested* (no ``mark_time`` given); see ``suggestion``.
    suggestion : MarkSuggestion or None
    y_dr, y_m : array, shape (M + 1, n_dims)
        Retained deficient part and its smoothed version.
    y_cr : array, shape (L_r, n_dims)
        Retained corrective part (on the deficient sample period).
    t_dr, t_cr : array
        Timestamps of ``y_dr`` (deficient clock) and ``y_cr`` (corrective clock).
    gap : float
        ``||y_d[M_auto] - y_cr[0]||`` (rad), the paper's ``d_m``.
    lam : float
        The smoothing weight used (by default ``(blend / h) ** 4`` over the window,
        ``(0.2 s / h) ** 4`` over the whole retained part).
    blend : float
        Seconds before the cut of the earliest sample the QP's window may change (``inf``:
        the whole retained part).
    solver : str
        ``"direct"``, ``"osqp"`` or ``"direct+osqp"``.
    max_violation : float
        Largest limit violation of ``y_m`` (0 without limits).
    timings_ms : dict
        ``cut``, ``qp``, ``fit``, ``total`` in milliseconds.
    solver_info : dict
        With limits: OSQP ``iterations``, ``refinements``, ``converged``, ``status``.
    """

    dmp: Primitive
    merged: Trajectory
    cut_index: int
    auto_cut_index: int
    mark_index: int
    mark_time: float
    cut_time: float
    suggested: bool
    suggestion: MarkSuggestion | None
    y_dr: FloatArray
    y_m: FloatArray
    y_cr: FloatArray
    t_dr: FloatArray
    t_cr: FloatArray
    gap: float
    lam: float
    solver: str
    max_violation: float
    blend: float = math.inf
    timings_ms: dict[str, float] = field(default_factory=dict)
    solver_info: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """A few human-readable lines about the correction."""
        lines = []
        if self.suggestion is not None:
            lines.append(self.suggestion.reason + " (a SUGGESTION — check it)")
        lines.append(
            f"mark: corrective sample {self.mark_index} (t = {self.mark_time:.3f} s); "
            f"cut: deficient sample {self.cut_index} (t = {self.cut_time:.3f} s"
            + (", automatic)" if self.cut_index == self.auto_cut_index else ", given)")
        )
        unit = "m (pose distance)" if self.merged.joint_names == POSE_NAMES else "rad"
        lines.append(
            f"gap d_m = {self.gap:.4g} {unit}; lam = {self.lam:.4g}; blend {self.blend:.3g} s; "
            f"solver {self.solver}; "
            f"merged {self.merged.n_samples} samples ({self.merged.duration:.3f} s)"
        )
        tm = self.timings_ms
        lines.append(
            f"time: cut {tm.get('cut', 0):.2f} ms, QP {tm.get('qp', 0):.2f} ms, "
            f"fit {tm.get('fit', 0):.2f} ms, total {tm.get('total', 0):.2f} ms"
        )
        return "\n".join(lines)


def _retained_corrective(corrective: Trajectory, k: int, h: float) -> tuple[FloatArray, FloatArray]:
    """``y_c[k:]`` on the period ``h`` (resampled only if its own period differs)."""
    t = corrective.t[k:]
    y = corrective.y[k:]
    if t.shape[0] >= 2:
        hc = float(np.median(np.diff(t)))
        if abs(hc - h) <= 1e-3 * h and is_uniform(t):
            return t, y
    n = round((t[-1] - t[0]) / h) + 1
    if n < 2:
        raise CorrectionError(
            "the retained corrective part is shorter than one deficient sample period; "
            "mark an earlier point of the corrective recording"
        )
    # n samples spanning exactly the retained part (period within h/(2(n-1)) of h), so that
    # the merged trajectory ends exactly where the corrective recording ends
    t_new = np.linspace(t[0], t[-1], n)
    if t.shape[0] >= 4:
        from scipy.interpolate import CubicSpline  # imported when first needed

        y_new = CubicSpline(t, y, axis=0)(t_new)
    else:
        y_new = np.column_stack([np.interp(t_new, t, y[:, j]) for j in range(y.shape[1])])
    y_new[0] = y[0]
    y_new[-1] = y[-1]
    return t_new, np.asarray(y_new, float)


@one_blas_thread
def correct(
    deficient: Trajectory,
    corrective: Trajectory,
    mark_time: float | None = None,
    *,
    lam: float | None = None,
    cut_time: float | None = None,
    position_limits: tuple[ArrayLike, ArrayLike] | None = None,
    velocity_limits: ArrayLike | None = None,
    max_gap: float | None = DEFAULT_MAX_GAP,
    solver: Solver = "auto",
    formulation: str | None = None,
    blend: float | None = None,
    **fit_options: Any,
) -> CorrectionResult:
    """Interpret a corrective demonstration and fit the modified DMP (module docstring).

    Parameters
    ----------
    deficient : Trajectory
        ``y_d``: the executed (deficient) motion, shape (K, n_dims), K >= 3.
    corrective : Trajectory
        ``y_c``: the corrective demonstration, same joints (names and count).
    mark_time : float or None
        Separation mark, a time on the corrective recording's clock; ``y_cr`` starts at the
        sample nearest it. ``None``: use :func:`suggest_mark` (``result.suggested`` is True).
    lam : float, optional
        Smoothing weight ``lam``; default ``(blend / h) ** 4`` over the blend window and
        ``(0.2 s / h) ** 4`` when the whole retained part is solved (:func:`default_lam`).
    cut_time : float, optional
        Override the automatic cut: ``y_dr`` ends at (includes) the deficient sample nearest
        this time (deficient clock).
    position_limits : (lower, upper), each array-like of shape (n_dims,), optional
        Joint position limits (rad) for ``y_m``.
    velocity_limits : array-like, shape (n_dims,), optional
        Joint velocity limits in **rad/s**; enforced per sample as
        ``|y_m[k+1] - y_m[k]| <= velocity_limits * h`` with ``h`` the deficient recording's
        (median) sample period.
    max_gap : float, optional
        Largest accepted distance between ``y_cr[0]`` and the deficient trajectory, in the
        recordings' unit; default 20 % of the deficient trajectory's extent
        (:func:`~dmp_teach.dmp.marks.default_max_gap`), so that it means the same for joint
        angles in rad and a Cartesian recording in mm or m.
    solver : {"auto", "direct", "osqp"}
        ``"auto"``: direct banded solve, OSQP only for joints whose direct solution violates
        a limit; ``"osqp"``: OSQP for every joint when limits are given; ``"direct"``: no
        limits allowed.
    blend : float, optional
        Seconds before the cut that the junction blend may change (the QP's window, default
        :data:`~dmp_teach.dmp.junction.DEFAULT_BLEND_TIME` = 0.5 s); ``math.inf`` solves the
        QP over the whole retained part as the paper writes it. Limits are enforced within the
        window too; only when no blend within it meets them (e.g. the kept motion itself is
        faster than a velocity limit) is the QP with limits solved over the whole part.
    formulation : str, optional
        Id of the registered formulation (:mod:`dmp_teach.dmp.formulations`) the merged
        trajectory is refitted with; default the paper's joint-space DMP. Pass the deficient
        DMP's ``formulation`` to keep it.
    **fit_options
        Passed to that formulation's ``fit`` (for the paper's DMP: ``n_basis``, ``method``,
        gains, ... of :meth:`DMP.fit_trajectory`).

    Returns
    -------
    CorrectionResult

    Raises
    ------
    InvalidTrajectory
        Mismatched joints (count or names).
    CorrectionError
        Mark outside the corrective recording or at its last sample, cut time outside the
        deficient recording, a corrective recording that never comes near ``y_d``,
        infeasible limits, too short retained parts.
    """
    t_start = time.perf_counter()
    check_pair(deficient, corrective)
    if solver not in ("auto", "direct", "osqp"):
        raise InvalidParameters(
            f"solver must be 'auto', 'direct' or 'osqp', got {solver!r}", param="solver"
        )
    formulation = formulation or DEFAULT_FORMULATION
    geometry = get_formulation(formulation)
    if geometry.junction_space not in JUNCTION_SPACES:
        raise InvalidParameters(
            f"formulation {formulation!r} smooths its junction in {geometry.junction_space!r} "
            f"space; the correction's smoothing QP solves in {', '.join(JUNCTION_SPACES)} only",
            param="formulation",
        )
    chart = _chart(geometry.junction_space, deficient, position_limits, velocity_limits)
    view_d, view_c = (
        (deficient, corrective) if chart is None else _views(chart, deficient, corrective)
    )
    max_gap = resolve_max_gap(view_d, max_gap)
    h = deficient.sample_period
    mark_index, suggestion = _mark_index(view_d, view_c, mark_time, max_gap)
    if chart is not None:  # the tangent space at the junction's orientation
        chart = chart.at(corrective.y[mark_index])
        view_d, view_c = _views(chart, deficient, corrective)
    t_cr, c_cr = _retained_corrective(view_c, mark_index, h)
    y_cr = (
        c_cr
        if chart is None
        else chart_poses.retained_poses(chart, corrective, mark_index, t_cr, c_cr)
    )
    dist = geometry.distance(deficient.y, y_cr[0])
    cut, auto_cut, gap = _cut_index(view_d, view_c, mark_index, dist, cut_time, max_gap)
    y_dr = deficient.y[: cut + 1]
    if lam is not None and not (math.isfinite(float(lam)) and float(lam) >= 0):
        raise InvalidParameters(f"lam must be a finite number >= 0, got {lam!r}", param="lam")
    t_cut = time.perf_counter()

    window = _window(blend, h, y_dr.shape[0])
    lams = _lams(lam, window, h)
    limits, max_step = _limits(position_limits, velocity_limits, deficient.n_dims, h)
    c_dr = view_d.y[: cut + 1]
    y_m, used, info, windowed = _smooth(c_dr, c_cr, lams, limits, max_step, solver, window)
    has_limits = limits is not None or max_step is not None
    violation = constraint_violation(y_m, limits, max_step) if has_limits else 0.0
    if chart is not None:
        y_m = chart_poses.smoothed_poses(chart, y_dr, c_dr, y_m)
    t_qp = time.perf_counter()

    t_d = deficient.t[: cut + 1]
    merged_y = np.vstack([y_m, y_cr[1:]])
    merged = Trajectory(
        np.concatenate([t_d, t_d[-1] + h * np.arange(1, y_cr.shape[0])]),
        merged_y if chart is None else chart_poses.continuous_poses(merged_y),
        deficient.joint_names,
        "merged",
    )
    if formulation == DEFAULT_FORMULATION:
        fit_options.setdefault("compute_rmse", False)
    dmp = fit_primitive(merged, formulation, **fit_options)
    t_fit = time.perf_counter()
    return CorrectionResult(
        dmp=dmp,
        merged=merged,
        cut_index=cut,
        auto_cut_index=auto_cut,
        mark_index=mark_index,
        mark_time=float(corrective.t[mark_index]),
        cut_time=float(deficient.t[cut]),
        suggested=suggestion is not None,
        suggestion=suggestion,
        y_dr=y_dr,
        y_m=y_m,
        y_cr=y_cr,
        t_dr=t_d,
        t_cr=t_cr,
        gap=gap,
        lam=lams[0] if windowed else lams[1],
        blend=window_time(window, h) if windowed and window else math.inf,
        solver=used,
        max_violation=violation,
        solver_info=info,
        timings_ms={
            "cut": 1e3 * (t_cut - t_start),
            "qp": 1e3 * (t_qp - t_cut),
            "fit": 1e3 * (t_fit - t_qp),
            "total": 1e3 * (t_fit - t_start),
        },
    )


def _chart(
    space: str,
    deficient: Trajectory,
    position_limits: object,
    velocity_limits: object,
) -> chart_poses.PoseTangentChart | None:
    """``None`` for the ``"euclidean"`` junction space; for ``"pose-tangent"`` the chart at the
    deficient motion's last orientation (the mark suggestion's; the QP's is at the junction).
    Joint limits are refused there: they do not apply to poses."""
    if space == "euclidean":
        return None
    if position_limits is not None or velocity_limits is not None:
        raise InvalidParameters(
            "joint position and velocity limits do not apply to a correction of poses "
            f"(junction space {space!r}); correct without them",
            param="position_limits" if position_limits is not None else "velocity_limits",
        )
    return chart_poses.PoseTangentChart.at(deficient.y[-1])


def _views(
    chart: chart_poses.PoseTangentChart, deficient: Trajectory, corrective: Trajectory
) -> tuple[Trajectory, Trajectory]:
    """Both recordings in the chart's coordinates (shape ``(N, 6)``)."""
    return chart.view(deficient), chart.view(corrective)


def _mark_index(
    deficient: Trajectory, corrective: Trajectory, mark_time: float | None, max_gap: float
) -> tuple[int, MarkSuggestion | None]:
    """The corrective sample where ``y_cr`` starts (the given mark, or a suggested one)."""
    if mark_time is None:
        suggestion = suggest_mark(deficient, corrective, max_gap=max_gap)
        return suggestion.index, suggestion
    mark = float(mark_time)
    hc = corrective.sample_period
    if not math.isfinite(mark):
        raise CorrectionError(
            f"the mark time must be a finite number, got {mark_time!r}", param="mark_time"
        )
    if mark < corrective.t[0] - 0.5 * hc or mark > corrective.t[-1] + 0.5 * hc:
        raise CorrectionError(
            f"the mark t = {mark:.4g} s is outside the corrective recording "
            f"({corrective.t[0]:.4g} … {corrective.t[-1]:.4g} s)",
            param="mark_time",
        )
    mark_index = corrective.nearest_sample(mark)
    if mark_index >= corrective.n_samples - 1:
        raise CorrectionError(
            f"the mark t = {mark:.4g} s is at the last sample of the corrective recording; "
            "nothing of the corrective motion would be kept (mark an earlier point)",
            param="mark_time",
        )
    return mark_index, None


def _cut_index(
    deficient: Trajectory,
    corrective: Trajectory,
    mark_index: int,
    dist: FloatArray,
    cut_time: float | None,
    max_gap: float,
) -> tuple[int, int, float]:
    """``(cut, auto_cut, gap)``: the final and automatic cut ``M`` and ``d_m`` (rad), from
    ``dist`` (shape ``(K,)``): each deficient sample's distance to ``y_cr[0]``."""
    h = deficient.sample_period
    auto_cut = int(np.argmin(dist))
    gap = float(dist[auto_cut])
    if gap > max_gap:
        if _min_gap(deficient, corrective) > max_gap:
            raise never_near_error(deficient, corrective, max_gap, "cannot correct")
        raise CorrectionError(
            f"the corrective sample at the mark (t = {corrective.t[mark_index]:.3f} s) is "
            f"{gap:.3g} from the nearest deficient sample (limit {max_gap:.3g}); mark a point "
            "where the arm was back on the deficient motion, or allow a larger max_gap",
            param="mark_time",
        )
    cut = auto_cut
    if cut_time is not None:
        ct = float(cut_time)
        if not (math.isfinite(ct) and deficient.t[0] - 0.5 * h <= ct <= deficient.t[-1] + 0.5 * h):
            raise CorrectionError(
                f"the cut time t = {cut_time!r} s is outside the deficient recording "
                f"({deficient.t[0]:.4g} … {deficient.t[-1]:.4g} s)",
                param="cut_time",
            )
        cut = deficient.nearest_sample(ct)
    if cut < 2:
        raise CorrectionError(
            f"the cut falls at deficient sample {cut} (t = {deficient.t[cut]:.3f} s): almost "
            "nothing of the deficient motion would be kept; record a new demonstration instead"
        )
    return cut, auto_cut, gap


def _lams(lam: float | None, window: int | None, h: float) -> tuple[float, float]:
    """``lam`` over the window and over the whole part: the given one, or the defaults
    ``(blend / h) ** 4`` and ``(0.2 s / h) ** 4``."""
    if lam is not None:
        return float(lam), float(lam)
    lam_window = default_lam(h, window_time(window, h)) if window is not None else math.nan
    return lam_window, default_lam(h)


def _window(blend: float | None, h: float, n_retained: int) -> int | None:
    """Free samples of the junction QP for ``blend`` seconds (None: the whole part, also when
    the window would cover all of the ``n_retained`` samples but the first two)."""
    b = DEFAULT_BLEND_TIME if blend is None else blend
    try:
        b = float(b)
    except (TypeError, ValueError) as exc:
        raise InvalidParameters(f"blend must be seconds, got {blend!r}", param="blend") from exc
    if math.isnan(b) or b <= 0:
        raise InvalidParameters(
            f"blend must be a positive number of seconds (or inf), got {blend!r}", param="blend"
        )
    if math.isinf(b):
        return None
    window = blend_window(b, h)
    return window if n_retained - 2 - window >= 2 else None


def _limits(
    position_limits: tuple[ArrayLike, ArrayLike] | None,
    velocity_limits: ArrayLike | None,
    n_dims: int,
    h: float,
) -> tuple[tuple[FloatArray, FloatArray] | None, FloatArray | None]:
    """Position limits ``(lower, upper)`` and the per-sample step limit ``v_max h``."""
    limits: tuple[FloatArray, FloatArray] | None = None
    if position_limits is not None:
        limits = (
            _limit_vector(position_limits[0], n_dims, "lower position limits"),
            _limit_vector(position_limits[1], n_dims, "upper position limits"),
        )
    max_step = None
    if velocity_limits is not None:
        max_step = _limit_vector(velocity_limits, n_dims, "velocity limits") * h
    return limits, max_step


def _smooth(
    y_dr: FloatArray,
    y_cr: FloatArray,
    lams: tuple[float, float],
    limits: tuple[FloatArray, FloatArray] | None,
    max_step: FloatArray | None,
    solver: Solver,
    window: int | None = None,
) -> tuple[FloatArray, str, dict[str, Any], bool]:
    """``(y_m, solver used, solver info, windowed)``: the junction QP, with limits if given.

    With a ``window`` the QP is solved over its samples with ``lams[0]`` (``windowed`` True),
    with limits by :func:`_windowed_with_limits`; ``window=None``, and limits that no blend
    within the window meets, solve it over the whole retained part with ``lams[1]``."""
    lam_window, lam = lams
    y_end = y_cr[0]
    dy_end = y_cr[1] - y_cr[0]
    has_limits = limits is not None or max_step is not None
    if solver == "direct" and has_limits:
        raise InvalidParameters(
            "solver 'direct' cannot enforce limits; use 'auto' or 'osqp'", param="solver"
        )
    if not has_limits:
        if window is None:
            return smooth_junction(y_dr, y_end, dy_end, lam), "direct", {}, False
        return smooth_junction(y_dr, y_end, dy_end, lam_window, window), "direct", {}, True
    if window is not None:
        found = _windowed_with_limits(y_dr, y_cr, lam_window, limits, max_step, solver, window)
        if found is not None:
            return *found, True
    if solver == "osqp":
        y_m, info = smooth_junction_osqp(
            y_dr, y_end, dy_end, lam, position_limits=limits, max_step=max_step
        )
        return y_m, "osqp", info, False
    y_m = smooth_junction(y_dr, y_end, dy_end, lam)
    bad = _violating_joints(y_m, limits, max_step)
    if not bad:
        return y_m, "direct", {}, False
    y_o, info = smooth_junction_osqp(
        y_dr, y_end, dy_end, lam, position_limits=limits, max_step=max_step, joints=bad
    )
    y_m[:, bad] = y_o[:, bad]
    return y_m, "direct+osqp", info, False


def _windowed_with_limits(
    y_dr: FloatArray,
    y_cr: FloatArray,
    lam: float,
    limits: tuple[FloatArray, FloatArray] | None,
    max_step: FloatArray | None,
    solver: Solver,
    window: int,
) -> tuple[FloatArray, str, dict[str, Any]] | None:
    """The windowed QP with limits: direct where that meets them (``solver="auto"``), OSQP for
    the other joints, over the window only; None when no blend within the window meets the
    limits (OSQP finds none, or the kept samples before it violate them)."""
    y_end, dy_end = y_cr[0], y_cr[1] - y_cr[0]
    y_w = smooth_junction(y_dr, y_end, dy_end, lam, window)
    bad = (
        _violating_joints(y_w, limits, max_step) if solver == "auto" else list(range(y_w.shape[1]))
    )
    if not bad:
        return y_w, "direct", {}
    if window < 3:
        return None
    try:
        y_o, info = smooth_junction_osqp(
            y_dr,
            y_end,
            dy_end,
            lam,
            position_limits=limits,
            max_step=max_step,
            joints=bad,
            warm=y_w,
            window=window,
        )
    except CorrectionError:
        return None
    y_w[:, bad] = y_o[:, bad]
    if constraint_violation(y_w, limits, max_step) > 1e-9:
        return None
    return y_w, "osqp" if solver == "osqp" else "direct+osqp", info


def _min_gap(deficient: Trajectory, corrective: Trajectory) -> float:
    dist, _ = nearest(deficient.y, corrective.y)
    return float(np.min(dist))


def _limit_vector(value: ArrayLike, n_dims: int, what: str) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameters(f"{what} must be numbers", param=_limit_param(what)) from exc
    if arr.ndim == 0:
        arr = np.full(n_dims, float(arr))
    if arr.shape != (n_dims,):
        raise InvalidParameters(
            f"{what} must have {n_dims} values (one per joint)", param=_limit_param(what)
        )
    if np.any(np.isnan(arr)):
        raise InvalidParameters(f"{what} must not be NaN", param=_limit_param(what))
    return arr


def _limit_param(what: str) -> str:
    return "velocity_limits" if what.startswith("velocity") else "position_limits"


def _violating_joints(
    y_m: FloatArray, limits: tuple[FloatArray, FloatArray] | None, max_step: FloatArray | None
) -> list[int]:
    bad = np.zeros(y_m.shape[1], dtype=bool)
    if limits is not None:
        bad |= np.any(y_m < limits[0], axis=0) | np.any(y_m > limits[1], axis=0)
    if max_step is not None:
        bad |= np.any(np.abs(np.diff(y_m, axis=0)) > max_step, axis=0)
    return [int(j) for j in np.flatnonzero(bad)]
