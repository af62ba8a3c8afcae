"""Motion profiles shared by the simulation's operator, the tests and the benchmarks.

The minimum-jerk profile (Flash & Hogan 1985) is the time course of a point-to-point human
reaching movement,

.. math::

    s(u) = 10u^3 - 15u^4 + 6u^5, \\qquad u \\in [0, 1],

rising from ``s(0) = 0`` to ``s(1) = 1`` with zero velocity and acceleration at both ends.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def min_jerk(u: ArrayLike) -> NDArray[np.float64]:
    """Minimum-jerk profile ``s(u) = 10u^3 - 15u^4 + 6u^5`` on ``clip(u, 0, 1)``.

    Parameters
    ----------
    u : float or array, any shape
        Normalised time (``t / duration``); values outside [0, 1] are clipped.

    Returns
    -------
    array, the shape of ``u``
    """
    s = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return np.asarray(s**3 * (10.0 - 15.0 * s + 6.0 * s * s))
