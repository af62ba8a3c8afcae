"""Exact refinement of OSQP's approximate solution of the junction QP with limits.

OSQP (ADMM) stops near the optimum; these primal-dual active-set iterations (semismooth Newton,
Hintermüller, Ito, Kunisch 2002) start from its primal and dual solution and solve the KKT
system of the predicted active set exactly until the active set repeats.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg
from numpy.typing import NDArray

from dmp_teach.errors import CorrectionError

FloatArray = NDArray[np.float64]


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


def refine_box(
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
    exactly). ``H`` is not an M-matrix, so the iteration can cycle (seen on a blend window
    whose limit binds at a few samples: active sets of 1 and 3 samples alternating); when an
    earlier active set comes back, :func:`primal_active_set_box` finishes from the clipped
    iterate. Returns ``(u, iterations, converged)``; ``u`` is clipped feasible in any case.
    """
    c = float(np.mean(diag))
    u = u0.copy()
    mu = lam0.copy()
    previous: tuple[bytes, bytes] | None = None
    seen: set[tuple[bytes, bytes]] = set()
    for it in range(1, max_iter + 1):
        up = mu + c * (u - hi) > 0
        down = (mu + c * (u - lo) < 0) & ~up
        key = (np.packbits(up).tobytes(), np.packbits(down).tobytes())
        if key == previous:
            return u, it, True
        if key in seen:  # a cycle
            x, n_iter, ok = primal_active_set_box(diag, off1, off2, b, lo, hi, np.clip(u, lo, hi))
            return x, it + n_iter, ok
        seen.add(key)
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


def primal_active_set_box(
    diag: FloatArray,
    off1: FloatArray,
    off2: FloatArray,
    b: FloatArray,
    lo: float,
    hi: float,
    u0: FloatArray,
    max_iter: int | None = None,
) -> tuple[FloatArray, int, bool]:
    """Exact ``min u^T H u / 2 - b^T u`` s.t. ``lo <= u <= hi`` by a primal active-set method.

    Nocedal & Wright (2006), Algorithm 16.3, from the feasible ``u0`` (m,): the working set
    holds the variables fixed at a bound; each iteration minimises over the others (a banded
    solve) and moves towards that minimiser as far as the bounds allow, adding the blocking
    variable; at the working set's minimiser the variable with the most negative multiplier
    leaves it. The objective decreases monotonically, so no active set repeats (finite
    convergence, unlike the primal-dual iteration). Returns ``(u, iterations, converged)``.
    """
    m = diag.shape[0]
    max_iter = 10 * m + 10 if max_iter is None else max_iter
    u = np.clip(u0, lo, hi)
    work = {int(i): hi for i in np.flatnonzero(u >= hi)}
    work.update({int(i): lo for i in np.flatnonzero(u <= lo)})
    tol = 1e-10 * max(1.0, float(np.max(np.abs(b))))
    for it in range(1, max_iter + 1):
        target = _solve_fixed(diag, off1, off2, b, work)
        p = target - u
        if np.max(np.abs(p)) <= 1e-14 * max(1.0, float(np.max(np.abs(u)))):
            g = diag * u - b
            g[:-1] += off1 * u[1:]
            g[1:] += off1 * u[:-1]
            g[:-2] += off2 * u[2:]
            g[2:] += off2 * u[:-2]
            if not work:
                return u, it, True
            idx = np.fromiter(work.keys(), dtype=np.intp)
            at_hi = np.fromiter((v == hi for v in work.values()), dtype=bool)
            mult = np.where(at_hi, -g[idx], g[idx])  # >= 0 at the optimum
            k = int(np.argmin(mult))
            if mult[k] >= -tol:
                return u, it, True
            del work[int(idx[k])]
            continue
        free = np.ones(m, dtype=bool)
        free[list(work)] = False
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(p > 0, (hi - u) / p, np.where(p < 0, (lo - u) / p, np.inf))
        room = np.where(free, room, np.inf)
        j = int(np.argmin(room))
        if room[j] >= 1.0:
            u = target
        else:
            u = u + max(room[j], 0.0) * p
            work[j] = hi if p[j] > 0 else lo
            u[j] = work[j]
        u = np.clip(u, lo, hi)
    return u, max_iter, False


def refine_active_set(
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
