"""Gaussian bases of the forcing term and the least-squares fit of their weights.

See :mod:`dmp_teach.dmp.model` for the formulation: ``n_basis`` Gaussians with centres equally
spaced in time over ``[0, tau]`` and mapped to phase, widths from the neighbour spacing.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.linalg.blas
from numpy.typing import NDArray

from dmp_teach.dmp.parameters import DEFAULT_ALPHA_X, DEFAULT_OVERLAP
from dmp_teach.errors import InvalidParameters

FloatArray = NDArray[np.float64]


def basis_centers_widths(
    n_basis: int, alpha_x: float = DEFAULT_ALPHA_X, overlap: float = DEFAULT_OVERLAP
) -> tuple[FloatArray, FloatArray]:
    """Centres (equally spaced in time, mapped to phase) and widths of the Gaussian bases.

    Returns
    -------
    centers, widths : array, shape (n_basis,)
        ``c_i = exp(-alpha_x i / (n_basis - 1))``; ``sigma_i = overlap (c_i - c_{i+1})``.
    """
    if n_basis < 1:
        raise InvalidParameters(f"n_basis must be at least 1 (got {n_basis})", param="n_basis")
    if not overlap > 0:
        raise InvalidParameters(f"overlap must be positive (got {overlap})", param="overlap")
    if n_basis == 1:
        return np.array([1.0]), np.array([overlap])
    s = np.arange(n_basis) / (n_basis - 1)
    centers = np.exp(-alpha_x * s)
    q = math.exp(-alpha_x / (n_basis - 1))
    spacing = centers * (1.0 - q)
    return centers, overlap * spacing


_CLIP = 300.0
_NEGLIGIBLE = 50.0
"""A basis is left out of a block of rows of the normal equations when, at every phase of the
block, it is below ``exp(-_NEGLIGIBLE)`` (2e-22) times the largest basis there: the ``n_basis``
left out then move a row's normalisation by less than ``n_basis * 2e-22`` (4e-19 for 2000
bases), below the round-off of the dense sums (1.1e-16)."""
_BLOCK_SPACINGS = 8.0
"""Rows per block of the normal equations: about this many basis spacings of samples."""


def _normalised(
    x: FloatArray, centers: FloatArray, inv: FloatArray, clip: bool = True
) -> FloatArray:
    """``psi_i(x) x / sum_j psi_j(x)`` over the given bases, shape (N, len(centers));
    ``inv = sqrt(1/2) / widths`` of those bases. ``clip=False`` skips the clipping of the
    exponents at :data:`_CLIP` (only for bases known to stay below it: the same values)."""
    d = np.multiply.outer(x, inv)
    d -= centers * inv
    d *= d
    if clip:
        # clip so that no value (nor a product of two in the Gram matrix) is subnormal:
        # subnormals made the fit's matrix products ~3x slower; exp(-300) ~ 5e-131 is negligible
        np.minimum(d, _CLIP, out=d)
    psi = np.exp(np.negative(d, out=d), out=d)
    total = psi.sum(axis=1)
    # far rows (nearest Gaussian below exp(-260)): the clipped entries would distort the
    # ratios there; elsewhere they change the normalised values by < n_basis * exp(-40)
    far = total < math.exp(40.0 - _CLIP)
    if np.any(far):
        # far from every centre all Gaussians underflow; normalise in log space there
        e = (x[far, None] - centers[None, :]) * inv
        logpsi = -e * e
        logpsi -= logpsi.max(axis=1, keepdims=True)
        psi[far] = np.exp(logpsi)
        total[far] = psi[far].sum(axis=1)
    psi *= (x / total)[:, None]
    return psi


def basis_matrix(x: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    """Normalised, phase-weighted bases ``psi_i(x) x / sum_j psi_j(x)``.

    The same values as :func:`_normalised` over every basis, bit for bit: for a large matrix
    (a rollout's, :data:`_BANDED_MIN` entries or more) the Gaussians are evaluated only in the
    band of bases that are not clipped (:data:`_CLIP`) at some phase of a block of rows, and
    every entry outside it is the clipped value ``exp(-_CLIP)`` it would have had
    (:func:`_banded`).

    Parameters
    ----------
    x : array, shape (N,)
        Phase values.
    centers, widths : array, shape (n_basis,)

    Returns
    -------
    array, shape (N, n_basis)
    """
    inv = math.sqrt(0.5) / widths
    if x.ndim != 1 or x.shape[0] * centers.shape[0] < _BANDED_MIN:
        return _normalised(x, centers, inv)
    return _banded(x, centers, inv)


_BANDED_MIN = 50_000
"""Basis matrices with at least this many entries are evaluated in bands (:func:`_banded`)."""
_BAND_SPACINGS = 4.0
"""Rows per block of :func:`_banded`: about this many basis spacings of samples."""


def _banded(x: FloatArray, centers: FloatArray, inv: FloatArray) -> FloatArray:
    """:func:`_normalised` (clipped) of every basis, shape (N, n_basis), the Gaussians
    evaluated per block of rows only for the bases ``i0 … i1 - 1`` that may be below the clip
    there.

    A basis is left out of a block when its exponent ``d = (x c_i^-1 ...)``, bounded below over
    the block's phase range ``[lo, hi]`` by ``(max(lo - c_i, c_i - hi, 0) inv_i)²``, is at
    least :data:`_CLIP` with a margin of 1e-6 relative (the bound's own rounding is ~1e-16
    relative): every value it would have had is ``exp(-_CLIP)``, which it is given. Inside
    the band the operations are those of :func:`_normalised`, element by element, and the row
    sums and the normalisation run over the whole matrix as there: the same bits."""
    n, m = x.shape[0], centers.shape[0]
    ci = centers * inv
    psi = np.empty((n, m))
    psi.fill(np.exp(np.negative(np.array([_CLIP])))[0])
    rows = max(int(_BAND_SPACINGS * n / m), 64)
    limit = _CLIP * (1.0 + 1e-6)
    for r0 in range(0, n, rows):
        xb = x[r0 : r0 + rows]
        lo, hi = float(xb.min()), float(xb.max())
        near = np.maximum(np.maximum(lo - centers, centers - hi), 0.0) * inv
        keep = np.flatnonzero(near * near < limit)
        if keep.size == 0:
            continue
        i0, i1 = int(keep[0]), int(keep[-1]) + 1
        d = np.multiply.outer(xb, inv[i0:i1])
        d -= ci[i0:i1]
        d *= d
        np.minimum(d, _CLIP, out=d)
        psi[r0 : r0 + rows, i0:i1] = np.exp(np.negative(d, out=d), out=d)
    total = psi.sum(axis=1)
    far = total < math.exp(40.0 - _CLIP)
    if np.any(far):  # as in _normalised
        e = (x[far, None] - centers[None, :]) * inv
        logpsi = -e * e
        logpsi -= logpsi.max(axis=1, keepdims=True)
        psi[far] = np.exp(logpsi)
        total[far] = psi[far].sum(axis=1)
    psi *= (x / total)[:, None]
    return psi


def _block_bases(
    x: FloatArray, starts: NDArray[np.intp], centers: FloatArray, inv: FloatArray
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]:
    """Per block of rows ``x[starts[k] : starts[k + 1]]``: the bases ``i0[k] … i1[k] - 1``
    hold every one that is not negligible (:data:`_NEGLIGIBLE`) at some phase of the block,
    and ``clip[k]`` says whether one of those may reach :data:`_CLIP`.

    Bounds over each block's phase range, with ``d_i(x)² = (x - c_i)² inv_i²`` clipped at
    :data:`_CLIP` as the bases are: at every ``x`` of the block the largest basis is at least
    ``exp(-D)``, ``D = min_j max_x d_j²``, and basis ``i`` at most ``exp(-min_x d_i²)``."""
    lo = np.minimum.reduceat(x, starts)[:, None]
    hi = np.maximum.reduceat(x, starts)[:, None]
    near = np.maximum(np.maximum(lo - centers, centers - hi), 0.0) * inv
    far = np.maximum(np.abs(lo - centers), np.abs(hi - centers)) * inv
    far *= far
    floor = np.minimum(np.min(far, axis=1), _CLIP)
    keep = np.minimum(near * near, _CLIP) <= floor[:, None] + _NEGLIGIBLE  # (blocks, n_basis)
    i0 = np.argmax(keep, axis=1)
    i1 = centers.shape[0] - np.argmax(keep[:, ::-1], axis=1)
    # a margin for the rounding of the bound: where it is below 0.999 _CLIP, no value is
    # clipped and skipping the clipping changes none
    clip = np.max(np.where(keep, far, 0.0), axis=1) >= 0.999 * _CLIP
    return i0, i1, clip


def normal_equations(
    x: FloatArray, centers: FloatArray, widths: FloatArray, rhs: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``Phi^T Phi`` and ``Phi^T rhs`` of the basis matrix ``Phi`` (:func:`basis_matrix`) at
    the phases ``x`` (N,), without forming ``Phi``.

    ``Phi`` is banded up to negligible entries: each Gaussian is non-negligible only near its
    centre. The rows are taken in blocks of about :data:`_BLOCK_SPACINGS` basis spacings of
    samples; each block's normalised bases are computed only for the bases that are not
    negligible there (:func:`_block_bases`; the normalisation is the same to round-off) and
    its products are added into the matching sub-blocks. Work: ``N x band`` instead of
    ``N x n_basis`` Gaussians and ``N x band²`` instead of ``N x n_basis²`` products
    (measured for the default refit of a 10.4 s correction, 104 bases on 2861 phases: 14
    blocks, 36 bases wide on average, 34 % of the Gaussians and 16 % of the products). Equal
    to the dense products to round-off (measured: 3.5e-16 of the largest entry; the fitted
    weights of the benchmark's fits moved by < 5e-13 of their largest, their rollouts by
    < 3e-15 rad).

    Parameters
    ----------
    x : array, shape (N,)
        Phases (any order; blocks of neighbouring samples are narrowest when sorted).
    centers, widths : array, shape (n_basis,)
    rhs : array, shape (N, n_dims)

    Returns
    -------
    gram : array, shape (n_basis, n_basis)
        Symmetric.
    b : array, shape (n_basis, n_dims)
    """
    inv = math.sqrt(0.5) / widths
    n_basis = centers.shape[0]
    upper = np.zeros((n_basis, n_basis))
    b = np.zeros((n_basis, rhs.shape[1]))
    rows = max(int(_BLOCK_SPACINGS * x.shape[0] / n_basis), 32)
    starts = np.arange(0, x.shape[0], rows)
    first, last, clip = _block_bases(x, starts, centers, inv)
    for start, i0, i1, clipped in zip(starts, first, last, clip, strict=True):
        rows_k = slice(start, start + rows)
        phi = _normalised(x[rows_k], centers[i0:i1], inv[i0:i1], bool(clipped))
        # symmetric rank-k update (half the flops of phi.T @ phi); phi.T is Fortran-ordered
        upper[i0:i1, i0:i1] += scipy.linalg.blas.dsyrk(1.0, phi.T, trans=0)
        b[i0:i1] += scipy.linalg.blas.dgemm(1.0, phi.T, rhs[rows_k])
    return np.triu(upper) + np.triu(upper, 1).T, b


def least_squares(
    x: FloatArray,
    centers: FloatArray,
    widths: FloatArray,
    rhs: FloatArray,
    regularization: float,
) -> FloatArray:
    """``argmin_w ||Phi w - rhs||² + regularization ||w||²`` for all columns of ``rhs``
    (N, n_dims), ``Phi`` the basis matrix at phases ``x`` (N,); returns (n_basis, n_dims).

    Normal equations (:func:`normal_equations`) on column-equilibrated ``Phi`` (unit column
    norms) solved by Cholesky; falls back to an SVD least-squares solve on ``Phi`` if the Gram
    matrix is numerically singular (e.g. fewer samples than bases).
    """
    gram_raw, b_raw = normal_equations(x, centers, widths, rhs)
    norms = np.sqrt(np.diag(gram_raw).copy())
    norms = np.where(norms > 0, norms, 1.0)
    gram = gram_raw / np.outer(norms, norms)
    if regularization > 0:
        gram[np.diag_indices_from(gram)] += regularization / (norms * norms)
    b = b_raw / norms[:, None]
    try:
        factor = scipy.linalg.cho_factor(gram, check_finite=False)
        v = scipy.linalg.cho_solve(factor, b, check_finite=False)
        ok = bool(np.all(np.isfinite(v))) and float(np.min(np.diag(factor[0]))) > 1e-7
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        if regularization > 0:
            v = scipy.linalg.solve(gram, b, assume_a="sym")
        else:
            phi = basis_matrix(x, centers, widths)
            v = scipy.linalg.lstsq(phi / norms, rhs, lapack_driver="gelsd", check_finite=False)[0]
    return np.asarray(v / norms[:, None])


def gaussians(x: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    d = (x[:, None] - centers[None, :]) / widths[None, :]
    return np.asarray(np.exp(-0.5 * d * d))
