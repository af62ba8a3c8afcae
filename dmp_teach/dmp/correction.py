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
3. ``y_m`` solves the convex QP (per joint; the joints decouple)

   .. math::

       \min_{y_m} \; \|y_{dr} - y_m\|^2 + \lambda \|D_2 y_m\|^2 \quad \text{s.t.}\quad
       y_m[M] = y_{cr}[0], \quad y_m[M] - y_m[M-1] = y_{cr}[1] - y_{cr}[0]

   with ``D_2`` the ``(M-1) x (M+1)`` second-difference matrix (per-sample, not divided by
   ``h²``) and optionally ``lower <= y_m <= upper`` (joint position limits, rad) and
   ``|y_m[k+1] - y_m[k]| <= v_max * h`` (joint velocity limits in rad/s times the deficient
   recording's sample period ``h``).
4. ``merged = [y_m; y_cr[1:]]`` with times ``t_d[:M+1]`` continuing at ``h``; a new DMP is
   fitted to it.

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
  step is a banded Cholesky solve of the free samples;
* with velocity limits: an active-set iteration on the KKT system (sparse LU).

Either way the limits hold to 1e-12; on convergence the multipliers have the right signs (the
exact optimum). A refinement that has not converged after its iteration cap returns its best
primal-feasible iterate and reports ``converged = False``.
``solver="auto"`` first solves directly and sends only the joints whose direct solution violates
a limit to OSQP (a feasible direct solution is optimal for the constrained problem as well).

Smoothing weight ``lam``
------------------------
The junction blend spreads over roughly ``lam ** 0.25`` samples (the cut-off of the
second-difference smoother is ``2 arcsin(lam ** -0.25 / 2)`` rad/sample). The default
``lam = None`` chooses ``lam = (blend_time / h) ** 4`` with :data:`DEFAULT_BLEND_TIME` = 0.2 s,
i.e. ``lam = 50**4 = 6.25e6`` at 250 Hz, so that the blend takes about 0.2 s at any sample rate.

Mark suggestion
---------------
Without a mark, :func:`suggest_mark` proposes the end of the backward motion along ``y_d``:
for every corrective sample the nearest deficient sample index is found (k-d tree); among the
corrective samples within ``max_gap`` of ``y_d``, the one that reached *furthest back* along
``y_d`` (smallest nearest index; of several, the one closest to ``y_d``) is the suggestion.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.spatial import cKDTree

from dmp_teach.dmp._blas import one_blas_thread
from dmp_teach.dmp.formulations import DEFAULT_FORMULATION, Primitive, fit_primitive
from dmp_teach.dmp.smoothing import is_uniform
from dmp_teach.dmp.trajectory import Trajectory
from dmp_teach.errors import CorrectionError, InvalidParameters

FloatArray = NDArray[np.float64]

DEFAULT_BLEND_TIME = 0.2
"""Seconds over which the default ``lam`` spreads the junction blend."""
DEFAULT_MAX_GAP = 0.2
"""rad: largest joint-space distance between ``y_cr[0]`` and ``y_d`` that is accepted."""
OSQP_EPS = 1e-7
"""OSQP ADMM tolerance (``eps_abs = eps_rel``) before the exact active-set refinement."""
Solver = Literal["auto", "direct", "osqp"]


def default_lam(sample_period: float, blend_time: float = DEFAULT_BLEND_TIME) -> float:
    """``(blend_time / sample_period) ** 4``: a junction blend of about ``blend_time`` s."""
    return float((blend_time / sample_period) ** 4)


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
    y_dr: FloatArray, y_end: FloatArray, dy_end: FloatArray, lam: float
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

    Returns
    -------
    y_m : array, shape (n, n_dims)
    """
    _check_qp_inputs(y_dr, y_end, dy_end, lam)
    n = y_dr.shape[0]
    m = n - 2
    fixed = np.vstack([y_end - dy_end, y_end])  # samples n-2, n-1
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


def _osqp_problem(
    n: int, lam: float, position: bool, velocity: bool
) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """Upper triangle of ``P = 2 (I + lam D^T D)_ff`` and ``A`` for ``m = n - 2`` free samples.

    ``A`` stacks ``I`` (position rows, if ``position``) and the first differences ``D_1`` plus
    the row of the last free sample (its step to the fixed ``y_m[M-1]``, if ``velocity``).
    """
    m = n - 2
    diag, off1, off2 = _dtd_bands(n)
    p = sp.diags(
        [2.0 * (1.0 + lam * diag[:m]), 2.0 * lam * off1[: m - 1], 2.0 * lam * off2[: m - 2]],
        [0, 1, 2],
        shape=(m, m),
        format="csc",
    )
    blocks = []
    if position:
        blocks.append(sp.identity(m, format="csc"))
    if velocity:
        blocks.append(sp.diags([-np.ones(m - 1), np.ones(m - 1)], [0, 1], shape=(m - 1, m)))
        blocks.append(sp.csc_matrix((np.ones(1), (np.zeros(1), np.array([m - 1]))), shape=(1, m)))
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
        Solve only these joints (the others are returned as NaN); default all.
    eps : float
        OSQP ``eps_abs`` and ``eps_rel`` for the ADMM phase; the active-set refinement
        then solves the KKT system of the active set exactly.
    warm : array, shape (n, n_dims), optional
        Warm start (default: the direct solution without limits, clipped to the bounds).

    Returns
    -------
    y_m : array, shape (n, n_dims)
    info : dict
        ``iterations`` (OSQP ADMM, total), ``refinements`` (exact active-set iterations,
        total), ``converged`` (all refinements converged), ``status`` per joint.

    Raises
    ------
    CorrectionError
        When the limits are infeasible (the required junction itself violates them).
    """
    _check_qp_inputs(y_dr, y_end, dy_end, lam)
    n, n_dims = y_dr.shape
    m = n - 2
    if m < 3:
        raise CorrectionError(
            f"the retained deficient part needs at least 5 samples with limits, got {n}"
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
    p, a = _osqp_problem(n, lam, position_limits is not None, max_step is not None)
    # scale the objective so that P has entries of order 1 (helps ADMM; same minimiser)
    cost = 1.0 / (1.0 + lam)
    p = sp.csc_matrix(p * cost)
    _diag, off1, off2 = _dtd_bands(n)
    if warm is None:
        warm = smooth_junction(y_dr, y_end, dy_end, lam)
    out = np.full((n, n_dims), np.nan)
    out[m:] = fixed
    solver: osqp.OSQP | None = None
    band_d = 1.0 + lam * _diag[:m]
    band_1 = lam * off1[: m - 1]
    band_2 = lam * off2[: m - 2]
    converged = True
    iterations = 0
    refinements = 0
    status: list[str] = []
    for j in range(n_dims) if joints is None else joints:
        b = y_dr[:m, j].copy()
        b[m - 2] -= lam * off2[m - 2] * fixed[0, j]
        b[m - 1] -= lam * (off1[m - 1] * fixed[0, j] + off2[m - 1] * fixed[1, j])
        q = -2.0 * cost * b
        lo_parts: list[FloatArray] = []
        hi_parts: list[FloatArray] = []
        if position_limits is not None:
            lo_parts.append(np.full(m, lower[j]))
            hi_parts.append(np.full(m, upper[j]))
        if max_step is not None:
            lo_parts += [np.full(m - 1, -step[j]), np.array([fixed[0, j] - step[j]])]
            hi_parts += [np.full(m - 1, step[j]), np.array([fixed[0, j] + step[j]])]
        lo = np.concatenate(lo_parts)
        hi = np.concatenate(hi_parts)
        if solver is None:
            solver = osqp.OSQP()
            solver.setup(
                p,
                q,
                a,
                lo,
                hi,
                verbose=False,
                eps_abs=eps,
                eps_rel=eps,
                # OSQP's polishing prints to the C stdout when it finds no active set (which
                # would garble the TUI) and fails often here; we refine exactly instead
                polishing=False,
                max_iter=100_000,
            )
        else:
            solver.update(q=q, l=lo, u=hi)
        x0 = np.clip(warm[:m, j], lower[j], upper[j])
        solver.warm_start(x=x0, y=np.zeros(a.shape[0]))
        res = solver.solve(raise_error=False)
        iterations += int(res.info.iter)
        status.append(str(res.info.status))
        if res.info.status_val not in (1, 2) or res.x is None or not np.all(np.isfinite(res.x)):
            raise CorrectionError(
                f"the smoothing QP with limits could not be solved for joint {j + 1} "
                f"(OSQP: {res.info.status}); check that the limits contain the recordings"
            )
        x = np.asarray(res.x, dtype=float)
        if max_step is None:
            # position limits only: exact banded primal-dual active set from OSQP's duals
            x, n_iter, ok = _refine_box(
                band_d,
                band_1,
                band_2,
                b,
                float(lower[j]),
                float(upper[j]),
                x,
                np.asarray(res.y, dtype=float) / (2.0 * cost),
            )
            refinements += n_iter
            converged = converged and ok
        else:
            x, n_iter, ok = _refine_active_set(
                p, cost, a, lo, hi, q, x, np.asarray(res.y, dtype=float)
            )
            refinements += n_iter
            converged = converged and ok
        out[:m, j] = x
    return out, {
        "iterations": iterations,
        "refinements": refinements,
        "converged": converged,
        "status": status,
    }


def _solve_fixed(
    diag: FloatArray, off1: FloatArray, off2: FloatArray, b: FloatArray, fixed: dict[int, float]
) -> FloatArray:
    """Minimise ``u^T H u / 2 - b^T u`` with some ``u_i`` fixed; ``H`` pentadiagonal SPD.

    ``H`` is given by its bands (``diag`` (m,), ``off1`` (m-1,), ``off2`` (m-2,)). The free
    variables keep a banded system (a principal submatrix of a banded matrix), solved by a
    banded Cholesky factorisation.
    """
    m = diag.shape[0]
    u = np.zeros(m)
    if fixed:
        idx = np.fromiter(fixed.keys(), dtype=np.intp)
        u[idx] = np.fromiter(fixed.values(), dtype=float)
    free_mask = np.ones(m, dtype=bool)
    free_mask[list(fixed)] = False
    free = np.flatnonzero(free_mask)
    if free.size == 0:
        return u
    # right-hand side: b_F - H_{F,X} u_X
    hu = diag * u
    hu[:-1] += off1 * u[1:]
    hu[1:] += off1 * u[:-1]
    hu[:-2] += off2 * u[2:]
    hu[2:] += off2 * u[:-2]
    rhs = b[free] - (hu[free] - diag[free] * u[free])
    k = free.size
    ab = np.zeros((3, k))
    ab[2] = diag[free]
    if k >= 2:
        d1 = np.diff(free)
        f0 = free[:-1]
        ab[1, 1:] = np.where(d1 == 1, off1[np.minimum(f0, m - 2)], 0.0) + np.where(
            d1 == 2, off2[np.minimum(f0, max(m - 3, 0))], 0.0
        )
    if k >= 3:
        d2 = free[2:] - free[:-2]
        ab[0, 2:] = np.where(d2 == 2, off2[np.minimum(free[:-2], max(m - 3, 0))], 0.0)
    u[free] = scipy.linalg.solveh_banded(ab, rhs, check_finite=False)
    return u


def _refine_box(
    diag: FloatArray,
    off1: FloatArray,
    off2: FloatArray,
    b: FloatArray,
    lo: float,
    hi: float,
    u0: FloatArray,
    lam0: FloatArray,
    max_iter: int = 100,
) -> tuple[FloatArray, int, bool]:
    """Exact ``min u^T H u / 2 - b^T u`` s.t. ``lo <= u <= hi``: primal-dual active set.

    The semismooth-Newton primal-dual active-set method (Hintermüller, Ito, Kunisch 2002) on
    the KKT conditions ``H u - b + mu = 0``, ``mu = max(0, mu + c (u - hi)) +
    min(0, mu + c (u - lo))``, started from OSQP's ``(u0, lam0)``: each iteration fixes the
    predicted active variables at their bound, solves the banded system of the free ones and
    recomputes the multipliers, until the active sets repeat (then the KKT conditions hold
    exactly). Returns ``(u, iterations, converged)``; ``u`` is clipped feasible in any case.
    """
    c = float(np.mean(diag))
    u = u0.copy()
    mu = lam0.copy()
    previous: tuple[bytes, bytes] | None = None
    for it in range(1, max_iter + 1):
        up = mu + c * (u - hi) > 0
        down = (mu + c * (u - lo) < 0) & ~up
        key = (np.packbits(up).tobytes(), np.packbits(down).tobytes())
        if key == previous:
            return u, it, True
        previous = key
        fixed = {int(i): hi for i in np.flatnonzero(up)}
        fixed.update({int(i): lo for i in np.flatnonzero(down)})
        u = _solve_fixed(diag, off1, off2, b, fixed)
        g = diag * u - b
        g[:-1] += off1 * u[1:]
        g[1:] += off1 * u[:-1]
        g[:-2] += off2 * u[2:]
        g[2:] += off2 * u[:-2]
        mu = np.where(up | down, -g, 0.0)
    return np.clip(u, lo, hi), max_iter, False


def _refine_active_set(
    p: sp.csc_matrix,
    cost: float,
    a: sp.csc_matrix,
    lo: FloatArray,
    hi: FloatArray,
    q: FloatArray,
    x: FloatArray,
    y: FloatArray,
    max_iter: int = 60,
) -> tuple[FloatArray, int, bool]:
    """Exact solution from OSQP's approximate one by a primal-dual active-set iteration.

    Minimises ``x^T P x / 2 + q^T x`` subject to ``lo <= A x <= hi`` (``P`` given by its upper
    triangle, as OSQP holds it). Semismooth Newton on the KKT conditions, started from OSQP's
    ``(x, y)``: the predicted active rows ``mu + c (A x - hi) > 0`` (upper) and
    ``mu + c (A x - lo) < 0`` (lower) become equalities, the KKT system
    ``[P, A_w^T; A_w, 0]`` is solved exactly (sparse LU) for ``x`` and their multipliers, and
    the prediction is repeated until the active sets repeat and ``x`` is feasible (1e-12).

    Returns
    -------
    x : array, shape (m,)
        The optimum; if not converged, the best primal-feasible iterate (or OSQP's ``x``
        clipped to feasibility of the bounds it violates least).
    iterations : int
    converged : bool
    """
    m = x.shape[0]
    a_csr = sp.csr_matrix(a)
    p_full = sp.csc_matrix(sp.triu(p) + sp.triu(p, 1).T)
    c = float(np.mean(p_full.diagonal()))
    mu = y.copy()
    best: FloatArray | None = None
    previous: tuple[bytes, bytes] | None = None
    for it in range(1, max_iter + 1):
        ax = a_csr @ x
        up = mu + c * (ax - hi) > 0
        down = (mu + c * (ax - lo) < 0) & ~up
        key = (np.packbits(up).tobytes(), np.packbits(down).tobytes())
        feasible = bool(np.all(ax <= hi + 1e-12) and np.all(ax >= lo - 1e-12))
        if feasible:
            best = x
            if key == previous:
                return x, it, True
        previous = key
        rows = np.flatnonzero(up | down)
        if rows.size:
            aw = a_csr[rows]
            rhs_c = np.where(up[rows], hi[rows], lo[rows])
            kkt = sp.bmat([[p_full, aw.T], [aw, None]], format="csc")
            sol = scipy.sparse.linalg.spsolve(kkt, np.concatenate([-q, rhs_c]))
            if not np.all(np.isfinite(sol)):
                break  # dependent active rows: stop with the best feasible iterate
            x = np.asarray(sol[:m])
            mu = np.zeros_like(mu)
            mu[rows] = sol[m:]
        else:
            x = np.asarray(scipy.sparse.linalg.spsolve(p_full, -q))
            mu = np.zeros_like(mu)
    if best is not None:
        return best, max_iter, False
    raise CorrectionError(
        "the smoothing QP with limits did not converge (active-set refinement); "
        "check that the limits are consistent with the recordings"
    )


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


# --------------------------------------------------------------------------------------------
# mark suggestion
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MarkSuggestion:
    """A *suggested* separation mark (the operator did not give one).

    Attributes
    ----------
    index : int
        Sample index in the corrective recording.
    time : float
        Its timestamp (s, corrective recording's clock).
    deficient_index : int
        The nearest deficient sample (how far back along ``y_d`` the operator went).
    distance : float
        Joint-space distance (rad) between the two.
    reason : str
        One line explaining the suggestion.
    """

    index: int
    time: float
    deficient_index: int
    distance: float
    reason: str


def _nearest(y_d: FloatArray, points: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
    dist, idx = cKDTree(y_d).query(points, k=1)
    return np.asarray(dist, float), np.asarray(idx, np.intp)


def _never_near_error(
    deficient: Trajectory, corrective: Trajectory, max_gap: float, what: str
) -> CorrectionError:
    dist, idx = _nearest(deficient.y, corrective.y)
    k = int(np.argmin(dist))
    return CorrectionError(
        f"{what}: the corrective recording never comes within {max_gap:.3g} rad of the deficient "
        f"trajectory (closest approach {dist[k]:.3g} rad, at t = {corrective.t[k]:.3f} s of the "
        f"corrective recording, near t = {deficient.t[idx[k]]:.3f} s of the deficient one); lead "
        "the arm back along the deficient motion before demonstrating the new ending"
    )


def suggest_mark(
    deficient: Trajectory, corrective: Trajectory, *, max_gap: float = DEFAULT_MAX_GAP
) -> MarkSuggestion:
    """Suggest a separation mark: where the backward motion along ``y_d`` ends.

    Parameters
    ----------
    deficient : Trajectory
        ``y_d``, shape (K, n_dims).
    corrective : Trajectory
        ``y_c``, shape (L, n_dims), same joints.
    max_gap : float
        Corrective samples farther than this (rad) from ``y_d`` are not "along" it.

    Raises
    ------
    CorrectionError
        If no corrective sample (except the last) comes within ``max_gap`` of ``y_d``.
    """
    _check_pair(deficient, corrective)
    dist, idx = _nearest(deficient.y, corrective.y[:-1])
    near = dist <= max_gap
    if not np.any(near):
        raise _never_near_error(deficient, corrective, max_gap, "cannot suggest a mark")
    deepest = int(np.min(idx[near]))
    candidates = np.flatnonzero(near & (idx == deepest))
    k = int(candidates[np.argmin(dist[candidates])])
    return MarkSuggestion(
        index=k,
        time=float(corrective.t[k]),
        deficient_index=deepest,
        distance=float(dist[k]),
        reason=(
            f"suggested mark t = {corrective.t[k]:.3f} s: the backward motion along the deficient "
            f"trajectory ends there (nearest deficient sample t = {deficient.t[deepest]:.3f} s, "
            f"{dist[k]:.3g} rad away)"
        ),
    )


# --------------------------------------------------------------------------------------------
# the whole correction
# --------------------------------------------------------------------------------------------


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
        The smoothing weight used.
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
        lines.append(
            f"gap d_m = {self.gap:.4g} rad; lam = {self.lam:.4g}; solver {self.solver}; "
            f"merged {self.merged.n_samples} samples ({self.merged.duration:.3f} s)"
        )
        tm = self.timings_ms
        lines.append(
            f"time: cut {tm.get('cut', 0):.2f} ms, QP {tm.get('qp', 0):.2f} ms, "
            f"fit {tm.get('fit', 0):.2f} ms, total {tm.get('total', 0):.2f} ms"
        )
        return "\n".join(lines)


def _check_pair(deficient: Trajectory, corrective: Trajectory) -> None:
    deficient.check_compatible(corrective, "the deficient and corrective recordings")
    if deficient.n_samples < 3:
        raise CorrectionError(
            f"the deficient recording needs at least 3 samples, got {deficient.n_samples}"
        )
    if corrective.n_samples < 2:
        raise CorrectionError(
            f"the corrective recording needs at least 2 samples, got {corrective.n_samples}"
        )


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
    max_gap: float = DEFAULT_MAX_GAP,
    solver: Solver = "auto",
    formulation: str | None = None,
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
        Smoothing weight ``lam``; default ``(0.2 s / h) ** 4`` (:func:`default_lam`).
    cut_time : float, optional
        Override the automatic cut: ``y_dr`` ends at (includes) the deficient sample nearest
        this time (deficient clock).
    position_limits : (lower, upper), each array-like of shape (n_dims,), optional
        Joint position limits (rad) for ``y_m``.
    velocity_limits : array-like, shape (n_dims,), optional
        Joint velocity limits in **rad/s**; enforced per sample as
        ``|y_m[k+1] - y_m[k]| <= velocity_limits * h`` with ``h`` the deficient recording's
        (median) sample period.
    max_gap : float
        Largest accepted distance (rad) between ``y_cr[0]`` and the deficient trajectory.
    solver : {"auto", "direct", "osqp"}
        ``"auto"``: direct banded solve, OSQP only for joints whose direct solution violates
        a limit; ``"osqp"``: OSQP for every joint when limits are given; ``"direct"``: no
        limits allowed.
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
    _check_pair(deficient, corrective)
    if solver not in ("auto", "direct", "osqp"):
        raise InvalidParameters(f"solver must be 'auto', 'direct' or 'osqp', got {solver!r}")
    if not (math.isfinite(max_gap) and max_gap > 0):
        raise InvalidParameters(f"max_gap must be a positive number of rad, got {max_gap!r}")
    h = deficient.sample_period
    n_dims = deficient.n_dims

    suggestion: MarkSuggestion | None = None
    if mark_time is None:
        suggestion = suggest_mark(deficient, corrective, max_gap=max_gap)
        mark_index = suggestion.index
    else:
        mark = float(mark_time)
        hc = corrective.sample_period
        if not math.isfinite(mark):
            raise CorrectionError(f"the mark time must be a finite number, got {mark_time!r}")
        if mark < corrective.t[0] - 0.5 * hc or mark > corrective.t[-1] + 0.5 * hc:
            raise CorrectionError(
                f"the mark t = {mark:.4g} s is outside the corrective recording "
                f"({corrective.t[0]:.4g} … {corrective.t[-1]:.4g} s)"
            )
        mark_index = corrective.nearest_sample(mark)
        if mark_index >= corrective.n_samples - 1:
            raise CorrectionError(
                f"the mark t = {mark:.4g} s is at the last sample of the corrective recording; "
                "nothing of the corrective motion would be kept (mark an earlier point)"
            )
    t_cr, y_cr = _retained_corrective(corrective, mark_index, h)

    dist = np.sqrt(np.sum((deficient.y - y_cr[0]) ** 2, axis=1))
    auto_cut = int(np.argmin(dist))
    gap = float(dist[auto_cut])
    if gap > max_gap:
        if _min_gap(deficient, corrective) > max_gap:
            raise _never_near_error(deficient, corrective, max_gap, "cannot correct")
        raise CorrectionError(
            f"the corrective sample at the mark (t = {corrective.t[mark_index]:.3f} s) is "
            f"{gap:.3g} rad from the nearest deficient sample (limit {max_gap:.3g} rad); mark a "
            "point where the arm was back on the deficient motion"
        )
    if cut_time is None:
        cut = auto_cut
    else:
        ct = float(cut_time)
        if not (math.isfinite(ct) and deficient.t[0] - 0.5 * h <= ct <= deficient.t[-1] + 0.5 * h):
            raise CorrectionError(
                f"the cut time t = {cut_time!r} s is outside the deficient recording "
                f"({deficient.t[0]:.4g} … {deficient.t[-1]:.4g} s)"
            )
        cut = deficient.nearest_sample(ct)
    if cut < 2:
        raise CorrectionError(
            f"the cut falls at deficient sample {cut} (t = {deficient.t[cut]:.3f} s): almost "
            "nothing of the deficient motion would be kept; record a new demonstration instead"
        )
    y_dr = deficient.y[: cut + 1]
    lam_used = default_lam(h) if lam is None else float(lam)
    if not (math.isfinite(lam_used) and lam_used >= 0):
        raise InvalidParameters(f"lam must be a finite number >= 0, got {lam!r}")
    t_cut = time.perf_counter()

    y_end = y_cr[0]
    dy_end = y_cr[1] - y_cr[0]
    limits: tuple[FloatArray, FloatArray] | None = None
    if position_limits is not None:
        limits = (
            _limit_vector(position_limits[0], n_dims, "lower position limits"),
            _limit_vector(position_limits[1], n_dims, "upper position limits"),
        )
    max_step = None
    if velocity_limits is not None:
        max_step = _limit_vector(velocity_limits, n_dims, "velocity limits") * h
    has_limits = limits is not None or max_step is not None
    if solver == "direct" and has_limits:
        raise InvalidParameters("solver 'direct' cannot enforce limits; use 'auto' or 'osqp'")
    used = "direct"
    info: dict[str, Any] = {}
    if not has_limits:
        y_m = smooth_junction(y_dr, y_end, dy_end, lam_used)
    elif solver == "osqp":
        y_m, info = smooth_junction_osqp(
            y_dr, y_end, dy_end, lam_used, position_limits=limits, max_step=max_step
        )
        used = "osqp"
    else:
        y_m = smooth_junction(y_dr, y_end, dy_end, lam_used)
        bad = _violating_joints(y_m, limits, max_step)
        if bad:
            y_o, info = smooth_junction_osqp(
                y_dr,
                y_end,
                dy_end,
                lam_used,
                position_limits=limits,
                max_step=max_step,
                joints=bad,
            )
            y_m[:, bad] = y_o[:, bad]
            used = "direct+osqp"
    violation = constraint_violation(y_m, limits, max_step) if has_limits else 0.0
    t_qp = time.perf_counter()

    merged_y = np.vstack([y_m, y_cr[1:]])
    t_d = deficient.t[: cut + 1]
    merged_t = np.concatenate([t_d, t_d[-1] + h * np.arange(1, y_cr.shape[0])])
    merged = Trajectory(merged_t, merged_y, deficient.joint_names, "merged")
    formulation = formulation or DEFAULT_FORMULATION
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
        lam=lam_used,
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


def _min_gap(deficient: Trajectory, corrective: Trajectory) -> float:
    dist, _ = _nearest(deficient.y, corrective.y)
    return float(np.min(dist))


def _limit_vector(value: ArrayLike, n_dims: int, what: str) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameters(f"{what} must be numbers") from exc
    if arr.ndim == 0:
        arr = np.full(n_dims, float(arr))
    if arr.shape != (n_dims,):
        raise InvalidParameters(f"{what} must have {n_dims} values (one per joint)")
    if np.any(np.isnan(arr)):
        raise InvalidParameters(f"{what} must not be NaN")
    return arr


def _violating_joints(
    y_m: FloatArray, limits: tuple[FloatArray, FloatArray] | None, max_step: FloatArray | None
) -> list[int]:
    bad = np.zeros(y_m.shape[1], dtype=bool)
    if limits is not None:
        bad |= np.any(y_m < limits[0], axis=0) | np.any(y_m > limits[1], axis=0)
    if max_step is not None:
        bad |= np.any(np.abs(np.diff(y_m, axis=0)) > max_step, axis=0)
    return [int(j) for j in np.flatnonzero(bad)]
