"""Per-joint minimum and maximum of a trajectory, fast for few joints.

numpy reduces ``y.min(axis=0)`` of a C-ordered ``(N, n_dims)`` array with few columns ~5x
slower than the same reduction along contiguous rows (measured 2026-12-16, this 2-core VM:
56 µs vs 3 µs + 8 µs for the transposed copy, 2601 x 7). The fit and the correction take the
per-joint range of every recording they get, so they use :func:`column_range`; minima and
maxima are exact, so the result is bit-identical to ``y.min(axis=0)``, ``y.max(axis=0)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def column_range(y: FloatArray) -> FloatArray:
    """``[[min_k y[k, j]], [max_k y[k, j]]]`` of ``y`` (N, n_dims), shape (2, n_dims)."""
    columns = np.ascontiguousarray(np.asarray(y, dtype=float).T)
    return np.vstack([columns.min(axis=1), columns.max(axis=1)])
