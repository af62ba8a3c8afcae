r"""The junction smoothing QP of the correction (Karlsson et al., ICRA 2017, eq. (3)).

``y_m`` solves, per joint (the joints decouple),

.. math::

    \min_{y_m} \; \|y_{dr} - y_m\|^2 + \lambda \|D_2 y_m\|^2 \quad \text{s.t.}\quad
    y_m[M] = y_{cr}[0], \quad y_m[M] - y_m[M-1] = y_{cr}[1] - y_{cr}[0]

with ``D_2`` the second-difference matrix (per sample, not divided by ``h²``) and optionally
``lower <= y_m <= upper`` (joint position limits, rad) and ``|y_m[k+1] - y_m[k]| <= max_step``.

Solvers
-------
The two equality constraints fix the last two samples (``y_m[M] = y_cr[0]``,
``y_m[M-1] = y_cr[0] - (y_cr[1] - y_cr[0])``), so without inequalities the QP is the
unconstrained banded least-squares problem ``(I + lam D_2^T D_2)_{ff} u = b`` in the ``M - 1``
free samples: one symmetric positive-definite pentadiagonal system with the same matrix for
every joint, solved by one banded Cholesky factorisation for all joints at once
(``scipy.linalg.solveh_banded``, O(M)). The equality constraints hold exactly.

With position/velocity limits the problem goes to OSQP (same elimination, inequality rows
``I`` and first differences, objective scaled by ``1 / (1 + lam)``), set up once and updated per
joint (same matrices, new ``q, l, u``), warm-started from the clipped direct solution. Its
tolerances are deliberate: ADMM runs to ``eps_abs = eps_rel = 1e-7`` (:data:`OSQP_EPS`), and
the result is then refined to the exact optimum from OSQP's primal and dual solution. (On this
ill-conditioned problem, ``cond ~ 16 lam``, OSQP's own polishing fails often — and prints to
the C stdout — and ADMM alone converges slowly; its default 1e-3 leaves the solution ~3e-4 rad
off.) The refinement:

* position limits only: a primal-dual active-set (semismooth Newton) iteration whose every
  step is a banded Cholesky solve of the free samples (if it cycles, a primal active-set
  method with the same banded solves finishes);
* with velocity limits: an active-set iteration on the KKT system (sparse LU).

Either way the limits hold to 1e-12; on convergence the multipliers have the right signs (the
exact optimum). A refinement that has not converged after its iteration cap returns its best
primal-feasible iterate and reports ``converged = False``.
``solver="auto"`` first solves directly and sends only the joints whose direct solution violates
a limit to OSQP (a feasible direct solution is optimal for the constrained problem as well).
With a ``window`` the same holds for the window's free samples (one more step-limit row: from
the kept sample before the window to its first free one); the correction uses it first and
solves over the whole retained part only when no blend within the window meets the limits.

The blend window and the smoothing weight ``lam``
-------------------------------------------------
Solved over the whole retained part (``window=None``), the QP moves *every* retained sample:
its reach is set by ``lam ** 0.25`` samples and by the junction's offset and slope. Measured
with ``lam = (0.2 s / h) ** 4`` on 250 Hz, 7-joint pairs (the deficient a DMP rollout, the
corrective back along its last 30 %, a pause, a minimum-jerk new ending): the first sample moved
by 24–70 mrad and samples changed by more than 1 mrad up to 5.6 s before the cut
(2026-12-16, this 2-core VM). The correction therefore solves the same QP (the same objective
and both equality constraints) over a **window**: only the samples at most ``blend`` seconds
before the cut are free (:func:`blend_window`: ``window = round(blend / h) - 1`` of them before
the two fixed junction samples), the earlier ones are kept, and position and first difference
are continuous at the window's start (its two preceding samples enter the second differences).
By default ``blend`` = :data:`DEFAULT_BLEND_TIME` = 0.5 s (``correct(blend=...)``) and
``lam = (blend / h) ** 4`` (:func:`default_lam`), so that the smoother's reach equals the window
and the blend is within 1 % of the smoothest (minimum ``||D_2 y_m||²``, ``lam -> inf``) path
between the two boundary states; over the whole part the default stays ``(0.2 s / h) ** 4``.

Measured on the pairs above (``tests/dmp/junction_pairs.py``, seeds 0–5, 2026-12-16, this
2-core VM): the first sample and every sample more than 0.5 s before the cut unchanged
(0 mrad); samples that move by more than 1 mrad start 0.45–0.47 s before the cut (**the real
blend width**). The largest second difference of the merged trajectory within ±0.5 s of the
junction is 1.1–2.8x the deficient recording's own for seeds 1–5 and 3.8x for seed 0 (with the
earlier 0.4 s window and ``(0.2 s / h) ** 4``: 1.3–4.8x, seeds 0 and 5 above 3x). The excess of
seed 0 is not in the operator's data (the retained corrective part is at rest: its own second
differences are 0.002x the deficient's) but in the junction itself: the deficient motion
arrives at the cut at 0.46 rad/s (joint 3, whose own peak acceleration is 1.1 rad/s²) and must
be at rest at the junction, within the window. The paper's objective cannot do better than its
``lam -> inf`` limit, the discrete cubic between the boundary states (3.8x over 0.5 s); only a
different objective could (the minimax-acceleration blend over 0.5 s, a linear programme, needs
2.35x). ``tests/dmp/test_junction_window.py`` asserts both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from dmp_teach.dmp.active_set import refine_active_set, refine_box
from dmp_teach.errors import CorrectionError, InvalidParameters

FloatArray = NDArray[np.float64]

DEFAULT_BLEND_TIME = 0.5
"""Seconds before the cut that the correction's junction blend may change (the window)."""
DEFAULT_LAM_TIME = 0.2
"""``default_lam`` = ``(DEFAULT_LAM_TIME / h) ** 4`` when the QP covers the whole retained part."""
OSQP_EPS = 1e-7
"""OSQP ADMM tolerance (``eps_abs = eps_rel``) before the exact active-set refinement."""


def default_lam(sample_period: float, blend_time: float = DEFAULT_LAM_TIME) -> float:
    """``(blend_time / sample_period) ** 4``: the smoother's reach is ~``blend_time`` s.

    The correction's default for its window is ``blend_time = blend``; for the whole retained
    part (no window) ``DEFAULT_LAM_TIME`` = 0.2 s, whose real reach is far wider (module
    docstring)."""
    return float((blend_time / sample_period) ** 4)


def blend_window(blend_time: float, sample_period: float) -> int:
    """Free samples of the windowed QP for a blend of ``blend_time`` seconds (at least 1).

    The free samples are ``y_m[M - window - 1 : M - 1]``, so the earliest one lies
    ``(window + 1) * sample_period`` ~ ``blend_time`` before the cut (:func:`window_time`)."""
    return max(round(blend_time / sample_period) - 1, 1)


def window_time(window: int, sample_period: float) -> float:
    """Seconds before the cut of the earliest sample a ``window``-sample blend may change."""
    return (window + 1) * sample_period


# --------------------------------------------------------------------------------------------
# the smoothing QP
# --------------------------------------------------------------------------------------------


def _dtd_bands(n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Bands of ``D_2^T D_2`` for ``n`` samples: diagonal (n,), first (n-1,), second (n-2,)."""
    i = np.arange(n)
    r_max = n - 3  # rows of D_2 are 0 … n-3

    def valid(r: NDArray[np.int_]) -> FloatArray:
        return ((r >= 0) & (r <= r_max)).astype(float)

    diag = valid(i) + 4.0 * valid(i - 1) + valid(i - 2)
    j = np.arange(n - 1)
    off1 = -2.0 * valid(j) - 2.0 * valid(j - 1)
    k = np.arange(max(n - 2, 0))
    off2 = valid(k)
    return diag, off1, off2


def _check_qp_inputs(y_dr: FloatArray, y_end: FloatArray, dy_end: FloatArray, lam: float) -> None:
    if y_dr.ndim != 2 or y_dr.shape[0] < 3:
        raise CorrectionError(
            f"the retained deficient part needs at least 3 samples, got {y_dr.shape[0]}; "
            "mark a later point of the corrective recording or give a later cut time"
        )
    if y_end.shape != (y_dr.shape[1],) or dy_end.shape != (y_dr.shape[1],):
        raise InvalidParameters("y_end and dy_end must have one value per joint")
    if not (math.isfinite(lam) and lam >= 0):
        raise InvalidParameters(f"lam must be a finite number >= 0, got {lam!r}")


def smooth_junction(
    y_dr: FloatArray,
    y_end: FloatArray,
    dy_end: FloatArray,
    lam: float,
    window: int | None = None,
) -> FloatArray:
    """Solve the equality-constrained smoothing QP directly (banded Cholesky).

    Parameters
    ----------
    y_dr : array, shape (n, n_dims)
        Retained deficient part, ``n = M + 1 >= 3``.
    y_end : array, shape (n_dims,)
        ``y_cr[0]``: the required last sample.
    dy_end : array, shape (n_dims,)
        ``y_cr[1] - y_cr[0]``: the required last per-sample difference.
    lam : float
        Weight of the second differences.
    window : int, optional
        Only the last ``window`` samples before the two fixed junction samples are free; the
        earlier ones stay ``y_dr`` (the QP with the extra equalities ``y_m[k] = y_dr[k]``,
        ``k < n - 2 - window``, so position and first difference are continuous at the
        window's start). ``None``: every sample is free (the paper's QP as written).

    Returns
    -------
    y_m : array, shape (n, n_dims)
    """
    _check_qp_inputs(y_dr, y_end, dy_end, lam)
    n = y_dr.shape[0]
    fixed = np.vstack([y_end - dy_end, y_end])  # samples n-2, n-1
    if window is not None and n - 2 - int(window) >= 2:
        return _smooth_window(y_dr, fixed, lam, int(window))
    m = n - 2
    diag, off1, off2 = _dtd_bands(n)
    rhs = y_dr[:m].copy()
    # coupling of the free samples with the fixed ones: (D^T D)[i, m] and [i, m+1]
    if m >= 2:
        rhs[m - 2] -= lam * off2[m - 2] * fixed[0]
    rhs[m - 1] -= lam * (off1[m - 1] * fixed[0] + off2[m - 1] * fixed[1])
    ab = np.zeros((3, m))
    ab[2] = 1.0 + lam * diag[:m]
    if m >= 2:
        ab[1, 1:] = lam * off1[: m - 1]
    if m >= 3:
        ab[0, 2:] = lam * off2[: m - 2]
    u = scipy.linalg.solveh_banded(ab, rhs, check_finite=False)
    return np.vstack([u, fixed])


Bands = tuple[FloatArray, FloatArray, FloatArray]
"""``(I + lam D^T D)_ff`` of the free samples: diagonal (m,), first (m-1,), second (m-2,)."""


def _window_system(
    y_dr: FloatArray, fixed: FloatArray, lam: float, window: int
) -> tuple[int, Bands, FloatArray]:
    """``(a, bands, b)`` of the windowed QP: only ``y_m[a : n-2]`` free (``a = n - 2 - window
    >= 2``), which minimise ``u^T (I + lam (D^T D)_ff) u - 2 b^T u`` with ``b`` (window, n_dims).

    On the segment ``v = y_m[a-2:]`` (length ``L = window + 4``) the first two samples are
    ``y_dr``'s and the last two the junction's; ``b = y_dr_f - lam (D^T D)_{f,fixed} v_fixed``.
    """
    n = y_dr.shape[0]
    a = n - 2 - window
    seg = y_dr[a - 2 :]
    length = seg.shape[0]
    v = np.zeros_like(seg)
    v[:2] = seg[:2]
    v[-2:] = fixed
    diag, off1, off2 = _dtd_bands(length)
    hv = diag[:, None] * v
    hv[:-1] += off1[:, None] * v[1:]
    hv[1:] += off1[:, None] * v[:-1]
    hv[:-2] += off2[:, None] * v[2:]
    hv[2:] += off2[:, None] * v[:-2]
    rhs = seg[2:-2] - lam * hv[2:-2]
    return a, (1.0 + lam * diag[2:-2], lam * off1[2:-2], lam * off2[2:-2]), rhs


def _whole_system(y_dr: FloatArray, fixed: FloatArray, lam: float) -> tuple[Bands, FloatArray]:
    """``(bands, b)`` of the QP over the whole part: ``y_m[: n-2]`` free, ``b`` (n-2, n_dims)."""
    n = y_dr.shape[0]
    m = n - 2
    diag, off1, off2 = _dtd_bands(n)
    b = y_dr[:m].copy()
    b[m - 2] -= lam * off2[m - 2] * fixed[0]
    b[m - 1] -= lam * (off1[m - 1] * fixed[0] + off2[m - 1] * fixed[1])
    return (1.0 + lam * diag[:m], lam * off1[: m - 1], lam * off2[: m - 2]), b


def _smooth_window(y_dr: FloatArray, fixed: FloatArray, lam: float, window: int) -> FloatArray:
    """The windowed QP (:func:`_window_system`) by banded Cholesky, shape (n, n_dims)."""
    n = y_dr.shape[0]
    a, (diag, off1, off2), rhs = _window_system(y_dr, fixed, lam, window)
    ab = np.zeros((3, window))
    ab[2] = diag
    if window >= 2:
        ab[1, 1:] = off1
    if window >= 3:
        ab[0, 2:] = off2
    out = np.array(y_dr, dtype=float)
    out[a : n - 2] = scipy.linalg.solveh_banded(ab, rhs, check_finite=False)
    out[n - 2 :] = fixed
    return out


def _osqp_matrices(
    bands: Bands, position: bool, velocity: bool, left: bool
) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """Upper triangle of ``P = 2 (I + lam D^T D)_ff`` and ``A`` for the ``m`` free samples.

    ``A`` stacks ``I`` (position rows, if ``position``) and the first differences ``D_1`` plus
    the row of the last free sample (its step to the fixed ``y_m[M-1]``, if ``velocity``),
    and with ``left`` (a window) the row of the first free sample (its step from the kept
    sample before it).
    """
    m = bands[0].shape[0]
    p = sp.diags(
        [2.0 * bands[0], 2.0 * bands[1], 2.0 * bands[2]], [0, 1, 2], shape=(m, m), format="csc"
    )
    blocks = []
    if position:
        blocks.append(sp.identity(m, format="csc"))
    if velocity:
        blocks.append(sp.diags([-np.ones(m - 1), np.ones(m - 1)], [0, 1], shape=(m - 1, m)))
        blocks.append(sp.csc_matrix((np.ones(1), (np.zeros(1), np.array([m - 1]))), shape=(1, m)))
        if left:
            blocks.append(sp.csc_matrix((np.ones(1), (np.zeros(1), np.zeros(1))), shape=(1, m)))
    a = sp.vstack(blocks, format="csc")
    return sp.csc_matrix(p), sp.csc_matrix(a)


def smooth_junction_osqp(
    y_dr: FloatArray,
    y_end: FloatArray,
    dy_end: FloatArray,
    lam: float,
    *,
    position_limits: tuple[ArrayLike, ArrayLike] | None = None,
    max_step: ArrayLike | None = None,
    joints: Sequence[int] | None = None,
    eps: float = OSQP_EPS,
    warm: FloatArray | None = None,
    window: int | None = None,
) -> tuple[FloatArray, dict[str, Any]]:
    """Solve the smoothing QP with inequality limits by OSQP.

    Parameters
    ----------
    y_dr, y_end, dy_end, lam
        As for :func:`smooth_junction`.
    position_limits : (lower, upper), each shape (n_dims,), optional
        ``lower <= y_m <= upper`` (rad).
    max_step : array, shape (n_dims,), optional
        ``|y_m[k+1] - y_m[k]| <= max_step`` (rad per sample).
    joints : sequence of int, optional
        Solve only these joints (the others' free samples are returned as NaN); default all.
    eps : float
        OSQP ``eps_abs`` and ``eps_rel`` for the ADMM phase; the active-set refinement
        then solves the KKT system of the active set exactly.
    warm : array, shape (n, n_dims), optional
        Warm start (default: the direct solution without limits, clipped to the bounds).
    window : int, optional
        As for :func:`smooth_junction`: only the last ``window`` samples before the junction
        are free (at least 3, and ``n - 2 - window >= 2``); the limits apply to them (the
        kept samples are ``y_dr``'s, checked by the caller). ``None``: every sample is free.

    Returns
    -------
    y_m : array, shape (n, n_dims)
    info : dict
        ``iterations`` (OSQP ADMM, total), ``refinements`` (exact active-set iterations,
        total), ``converged`` (all refinements converged), ``status`` per joint.

    Raises
    ------
    CorrectionError
        When the limits are infeasible (the required junction itself violates them, or no
        blend within the window can meet them).
    """
    _check_qp_inputs(y_dr, y_end, dy_end, lam)
    n, n_dims = y_dr.shape
    if n - 2 < 3 or (window is not None and (window < 3 or n - 2 - window < 2)):
        raise CorrectionError(
            f"the retained deficient part needs at least 5 samples with limits, got {n}"
            if window is None or n - 2 < 3
            else f"a blend window of {window} samples does not fit {n} retained samples"
        )
    big = 1e30
    lower = np.full(n_dims, -big)
    upper = np.full(n_dims, big)
    if position_limits is not None:
        lower = np.asarray(position_limits[0], dtype=float).reshape(n_dims)
        upper = np.asarray(position_limits[1], dtype=float).reshape(n_dims)
    step = np.full(n_dims, big) if max_step is None else np.asarray(max_step, float).reshape(n_dims)
    fixed = np.vstack([y_end - dy_end, y_end])
    _check_limits_feasible(fixed, dy_end, lower, upper, step)
    if position_limits is None and max_step is None:
        raise InvalidParameters("smooth_junction_osqp needs position_limits or max_step")
    if window is None:
        a, left = 0, None
        bands, b = _whole_system(y_dr, fixed, lam)
    else:
        a, bands, b = _window_system(y_dr, fixed, lam, window)
        left = y_dr[a - 1]
    problem = _OsqpJunction(
        bands,
        b,
        (fixed[0], left),
        lam,
        (
            (lower, upper) if position_limits is not None else None,
            step if max_step is not None else None,
        ),
        eps,
    )
    if warm is None:
        warm = smooth_junction(y_dr, y_end, dy_end, lam, window)
    out = np.full((n, n_dims), np.nan)
    out[:a] = y_dr[:a]
    out[n - 2 :] = fixed
    for j in range(n_dims) if joints is None else joints:
        out[a : n - 2, j] = problem.solve_joint(j, np.clip(warm[a : n - 2, j], lower[j], upper[j]))
    return out, problem.info()


class _OsqpJunction:
    """The junction QP of all joints as one OSQP problem, solved joint by joint.

    The ``m`` free samples of every joint share ``P`` and ``A``; per joint only ``q``, ``l``,
    ``u`` change (``solver.update``). Each OSQP solution is then refined exactly
    (:mod:`dmp_teach.dmp.active_set`).
    """

    def __init__(
        self,
        bands: Bands,
        b: FloatArray,
        neighbours: tuple[FloatArray, FloatArray | None],
        lam: float,
        limits: tuple[tuple[FloatArray, FloatArray] | None, FloatArray | None],
        eps: float,
    ) -> None:
        """``bands`` and ``b`` (m, n_dims) of the free samples' QP; ``neighbours``: the fixed
        samples after the last free one (``y_m[M-1]``) and before the first (a window's kept
        sample, or None), shape (n_dims,) each, for the step limits; ``limits``: the position
        box and the step limit (either None)."""
        box, step = limits
        self.m = bands[0].shape[0]
        self.bands, self.b, self.neighbours = bands, b, neighbours
        self.box, self.step, self.eps = box, step, eps
        left = neighbours[1] is not None
        p, self.a = _osqp_matrices(bands, box is not None, step is not None, left)
        # scale the objective so that P has entries of order 1 (helps ADMM; same minimiser)
        self.cost = 1.0 / (1.0 + lam)
        self.p = sp.csc_matrix(p * self.cost)
        self.solver: osqp.OSQP | None = None
        self.iterations = 0
        self.refinements = 0
        self.converged = True
        self.status: list[str] = []

    def _bounds(self, j: int) -> tuple[FloatArray, FloatArray]:
        m = self.m
        lo_parts: list[FloatArray] = []
        hi_parts: list[FloatArray] = []
        if self.box is not None:
            lo_parts.append(np.full(m, self.box[0][j]))
            hi_parts.append(np.full(m, self.box[1][j]))
        if self.step is not None:
            s, f = self.step[j], self.neighbours[0][j]
            lo_parts += [np.full(m - 1, -s), np.array([f - s])]
            hi_parts += [np.full(m - 1, s), np.array([f + s])]
            left = self.neighbours[1]
            if left is not None:
                lo_parts.append(np.array([left[j] - s]))
                hi_parts.append(np.array([left[j] + s]))
        return np.concatenate(lo_parts), np.concatenate(hi_parts)

    def _osqp(self, q: FloatArray, lo: FloatArray, hi: FloatArray) -> osqp.OSQP:
        if self.solver is None:
            self.solver = osqp.OSQP()
            self.solver.setup(
                self.p,
                q,
                self.a,
                lo,
                hi,
                verbose=False,
                eps_abs=self.eps,
                eps_rel=self.eps,
                # OSQP's polishing prints to the C stdout when it finds no active set (which
                # would garble the TUI) and fails often here; we refine exactly instead
                polishing=False,
                max_iter=100_000,
            )
        else:
            self.solver.update(q=q, l=lo, u=hi)
        return self.solver

    def solve_joint(self, j: int, x0: FloatArray) -> FloatArray:
        """The exact optimum of joint ``j``'s free samples, shape (m,)."""
        b = np.ascontiguousarray(self.b[:, j])
        q = -2.0 * self.cost * b
        lo, hi = self._bounds(j)
        solver = self._osqp(q, lo, hi)
        solver.warm_start(x=x0, y=np.zeros(self.a.shape[0]))
        res = solver.solve(raise_error=False)
        self.iterations += int(res.info.iter)
        self.status.append(str(res.info.status))
        if res.info.status_val not in (1, 2) or res.x is None or not np.all(np.isfinite(res.x)):
            raise CorrectionError(
                f"the smoothing QP with limits could not be solved for joint {j + 1} "
                f"(OSQP: {res.info.status}); check that the limits contain the recordings"
            )
        x = np.asarray(res.x, dtype=float)
        duals = np.asarray(res.y, dtype=float)
        if self.step is None and self.box is not None:
            # position limits only: exact banded primal-dual active set from OSQP's duals
            x, n_iter, ok = refine_box(
                *self.bands,
                b,
                float(self.box[0][j]),
                float(self.box[1][j]),
                x,
                duals / (2.0 * self.cost),
            )
        else:
            x, n_iter, ok = refine_active_set(self.p, self.cost, self.a, lo, hi, q, x, duals)
        self.refinements += n_iter
        self.converged = self.converged and ok
        return x

    def info(self) -> dict[str, Any]:
        """``iterations``, ``refinements``, ``converged``, ``status`` (per joint)."""
        return {
            "iterations": self.iterations,
            "refinements": self.refinements,
            "converged": self.converged,
            "status": self.status,
        }


def _check_limits_feasible(
    fixed: FloatArray, dy_end: FloatArray, lower: FloatArray, upper: FloatArray, step: FloatArray
) -> None:
    if np.any(lower > upper):
        j = int(np.flatnonzero(lower > upper)[0])
        raise InvalidParameters(f"position limits of joint {j + 1}: lower > upper")
    if np.any(step < 0):
        raise InvalidParameters("velocity limits must be >= 0")
    for row, what in ((fixed[1], "y_cr[0]"), (fixed[0], "y_cr[0] - (y_cr[1] - y_cr[0])")):
        bad = np.flatnonzero((row < lower - 1e-12) | (row > upper + 1e-12))
        if bad.size:
            j = int(bad[0])
            raise CorrectionError(
                f"the junction {what} = {row[j]:.6g} rad of joint {j + 1} lies outside its "
                f"position limits [{lower[j]:.6g}, {upper[j]:.6g}]: no modified trajectory "
                "can satisfy the limits"
            )
    bad = np.flatnonzero(np.abs(dy_end) > step + 1e-12)
    if bad.size:
        j = int(bad[0])
        raise CorrectionError(
            f"the corrective recording's first step {dy_end[j]:.3g} rad of joint {j + 1} "
            f"exceeds its velocity limit ({step[j]:.3g} rad per sample)"
        )


def constraint_violation(
    y_m: FloatArray,
    position_limits: tuple[ArrayLike, ArrayLike] | None,
    max_step: ArrayLike | None,
) -> float:
    """Largest violation (rad) of the position and per-sample step limits by ``y_m`` (n, d)."""
    v = 0.0
    if position_limits is not None:
        lo = np.asarray(position_limits[0], float)
        hi = np.asarray(position_limits[1], float)
        v = max(v, float(np.max(lo - y_m)), float(np.max(y_m - hi)))
    if max_step is not None:
        v = max(v, float(np.max(np.abs(np.diff(y_m, axis=0)) - np.asarray(max_step, float))))
    return max(v, 0.0)
