"""The fit's banded normal equations against a dense design matrix built independently."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmp_teach.dmp import DMP
from dmp_teach.dmp.basis import basis_centers_widths, least_squares, normal_equations
from dmp_teach.dmp.fitting import TAIL, TAIL_FRACTION
from tests.dmp.conftest import smooth_demo


def dense_design(x: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """``psi_i(x) x / sum_j psi_j(x)`` from the definition, normalised in log space (no
    clipping, no band), shape (N, n_basis)."""
    log_psi = -((x[:, None] - centers[None, :]) ** 2) / (2.0 * widths[None, :] ** 2)
    psi = np.exp(log_psi - log_psi.max(axis=1, keepdims=True))
    return psi / psi.sum(axis=1, keepdims=True) * x[:, None]


def fit_phases(n_samples: int, alpha_x: float = math.log(100.0)) -> np.ndarray:
    """The phases a fit of ``n_samples`` uniform samples uses: the motion, then its rest."""
    x = np.exp(-alpha_x * np.linspace(0.0, 1.0, n_samples))
    n_tail = max(int(TAIL_FRACTION * n_samples), 2)
    return np.concatenate([x, np.exp(-alpha_x * (1.0 + TAIL * np.arange(1, n_tail + 1) / n_tail))])


@pytest.mark.parametrize(
    ("n_samples", "n_basis", "overlap", "order"),
    [
        (2601, 104, 1.0, "fit"),  # the default refit of a 10.4 s correction
        (2501, 50, 1.0, "fit"),
        (1500, 400, 1.0, "fit"),  # the rest's phases are far from every centre
        (800, 60, 0.3, "fit"),  # narrow bases: far rows inside the motion too
        (900, 80, 2.5, "shuffled"),  # wide bases, rows in no order
    ],
)
def test_normal_equations_equal_the_dense_products(
    n_samples: int, n_basis: int, overlap: float, order: str
) -> None:
    rng = np.random.default_rng(n_basis)
    x = fit_phases(n_samples)
    if order == "shuffled":
        x = rng.permutation(x)
    centers, widths = basis_centers_widths(n_basis, overlap=overlap)
    rhs = rng.normal(size=(x.shape[0], 3))
    phi = dense_design(x, centers, widths)
    gram, b = normal_equations(x, centers, widths, rhs)
    gram_dense = phi.T @ phi
    assert np.array_equal(gram, gram.T)
    assert np.max(np.abs(gram - gram_dense)) <= 1e-13 * np.max(np.abs(gram_dense))
    b_dense = phi.T @ rhs
    assert np.max(np.abs(b - b_dense)) <= 1e-13 * np.max(np.abs(b_dense))


def test_least_squares_equals_an_svd_solution_of_the_dense_problem() -> None:
    x = fit_phases(2601)
    centers, widths = basis_centers_widths(104)
    rhs = np.random.default_rng(3).normal(size=(x.shape[0], 7))
    ours = least_squares(x, centers, widths, rhs, 0.0)
    reference = np.linalg.lstsq(dense_design(x, centers, widths), rhs, rcond=None)[0]
    assert ours.shape == (104, 7)
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-9 * np.max(np.abs(reference)))


def test_too_few_samples_for_the_bases_still_fit_by_svd() -> None:
    """A numerically singular Gram matrix falls back to the dense SVD solve."""
    demo = smooth_demo(n_dims=2, duration=0.5, rate=50.0)  # 26 samples, 60 bases
    dmp = DMP.fit_trajectory(demo, n_basis=60, compute_rmse=False)
    assert np.all(np.isfinite(dmp.weights))
    assert dmp.reproduction_rmse(demo) < 1e-2


@pytest.mark.parametrize(
    ("n_samples", "n_basis", "overlap", "order"),
    [
        (10001, 100, 1.0, "rollout"),  # an FR3 check's 1 kHz rollout of a 10 s DMP
        (3001, 600, 1.0, "rollout"),  # many bases: a narrow band
        (2000, 60, 0.3, "fit"),  # narrow bases, far rows inside the motion
        (2500, 80, 2.5, "shuffled"),  # wide bases, rows in no order
    ],
)
def test_a_large_basis_matrix_evaluated_in_bands_is_the_full_one_bit_for_bit(
    n_samples: int, n_basis: int, overlap: float, order: str
) -> None:
    """``basis_matrix`` evaluates only the unclipped band of a large matrix; every entry, the
    clipped ones too, must be the bits of the whole-matrix evaluation (the study's results
    depend on the rollouts to the last bit), and both near the dense definition."""
    from dmp_teach.dmp.basis import _BANDED_MIN, _normalised, basis_matrix

    centers, widths = basis_centers_widths(n_basis, overlap=overlap)
    if order == "rollout":
        x = np.exp(-math.log(100.0) * 1.5 * np.linspace(0.0, 1.0, n_samples))
    else:
        x = fit_phases(n_samples)
    if order == "shuffled":
        x = np.random.default_rng(3).permutation(x)
    assert x.shape[0] * n_basis >= _BANDED_MIN
    banded = basis_matrix(x, centers, widths)
    whole = _normalised(x, centers, math.sqrt(0.5) / widths)
    assert banded.tobytes() == whole.tobytes()
    np.testing.assert_allclose(banded, dense_design(x, centers, widths), rtol=0, atol=1e-12)
