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


def basis_matrix(x: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    """Normalised, phase-weighted bases ``psi_i(x) x / sum_j psi_j(x)``.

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
    d = np.multiply.outer(x, inv)
    d -= centers * inv
    d *= d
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


def least_squares(phi: FloatArray, rhs: FloatArray, regularization: float) -> FloatArray:
    """``argmin_w ||phi w - rhs||² + regularization ||w||²`` for all columns of ``rhs``.

    Normal equations on column-equilibrated ``phi`` (unit column norms) solved by Cholesky
    (0.3 ms for 2500 x 50 x 7); falls back to an SVD least-squares solve if the Gram matrix is
    numerically singular (e.g. fewer samples than bases).
    """
    # Gram matrix by a symmetric rank-k update (half the flops of phi.T @ phi)
    upper = scipy.linalg.blas.dsyrk(1.0, phi.T, trans=0)  # phi.T is Fortran-ordered: no copy
    gram_raw = np.triu(upper) + np.triu(upper, 1).T
    norms = np.sqrt(np.diag(gram_raw).copy())
    norms = np.where(norms > 0, norms, 1.0)
    gram = gram_raw / np.outer(norms, norms)
    if regularization > 0:
        gram[np.diag_indices_from(gram)] += regularization / (norms * norms)
    b = (phi.T @ rhs) / norms[:, None]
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
            v = scipy.linalg.lstsq(phi / norms, rhs, lapack_driver="gelsd", check_finite=False)[0]
    return np.asarray(v / norms[:, None])


def gaussians(x: FloatArray, centers: FloatArray, widths: FloatArray) -> FloatArray:
    d = (x[:, None] - centers[None, :]) / widths[None, :]
    return np.asarray(np.exp(-0.5 * d * d))
