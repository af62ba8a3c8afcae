r"""Unit quaternions for the Cartesian DMP: product, logarithm, exponential, geodesic angle.

Convention: a quaternion is ``(w, x, y, z)`` (scalar first, as the pose CSV's
``qw, qx, qy, qz`` and movement_primitives / pytransform3d), a unit quaternion ``q`` rotates a
vector ``v`` by ``q ⊗ (0, v) ⊗ q̄`` (Hamilton product, ``q̄`` the conjugate). Arrays of
quaternions have shape ``(..., 4)``; rotation vectors shape ``(..., 3)``.

.. math::

    \exp(v) &= \bigl(\cos\|v\|,\; \tfrac{\sin\|v\|}{\|v\|}\, v\bigr), \qquad v \in \mathbb R^3 \\
    \log(q) &= \frac{\operatorname{atan2}(\|u\|, w)}{\|u\|}\, u, \qquad q = (w, u)

``exp`` maps the half rotation vector ``v = (theta / 2) n`` (angle ``theta`` about the unit
axis ``n``) to the quaternion of that rotation; :func:`log` is its inverse **without choosing
a hemisphere**: ``atan2(|u|, w)`` lies in ``[0, pi]``, so ``log(-q) != log(q)`` — a
sign-continuous path of quaternions (:func:`make_continuous`) has a continuous logarithm
until it reaches ``-1`` (a full turn of ``2 pi`` from the identity), which is what the
Cartesian DMP's chart needs. The rotation vector of ``q`` is ``2 log(q)`` (``|2 log(q)|`` is
the rotation angle when ``w >= 0``).

The geodesic angle between two orientations (:func:`angle`) is
``theta(q1, q2) = 2 atan2(|u|, |w|)`` of ``q1 ⊗ q̄2 = (w, u)``: in ``[0, pi]``, the same for
``q`` and ``-q`` (it is the sign-free distance on SO(3)).

Derivatives of the exponential (for a rollout's velocities and accelerations): with
``s = ||v||``, ``a = v · v̇``, ``S = sin(s) / s``, ``T = (s cos s - sin s) / s³`` and
``U = (3 sin s - 3 s cos s - s² sin s) / s⁵`` (summed as power series below
``s = 1``: ``S = 1 - s²/6 + …``, ``T = -1/3 + s²/30 - …``, ``U = 1/15 - s²/210 + …``):

.. math::

    \tfrac{d}{dt} \exp(v) &= \bigl(-S a,\; T a v + S \dot v\bigr) \\
    \tfrac{d^2}{dt^2} \exp(v) &= \bigl(-T a^2 - S \dot a,\;
        (U a^2 + T \dot a) v + 2 T a \dot v + S \ddot v\bigr), \qquad
        \dot a = \dot v \cdot \dot v + v \cdot \ddot v
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

_SERIES = 1.0
"""Below this ``||v||`` the power series of ``S``, ``T``, ``U`` are used."""


def multiply(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product ``p ⊗ q`` of quaternions, shapes ``(..., 4)`` (broadcast)."""
    a = np.asarray(p, dtype=float)
    b = np.asarray(q, dtype=float)
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def conjugate(q: ArrayLike) -> FloatArray:
    """``q̄ = (w, -x, -y, -z)``, shape ``(..., 4)`` (the inverse of a unit quaternion)."""
    out = np.array(q, dtype=float)
    out[..., 1:] *= -1.0
    return out


def _coefficients() -> tuple[FloatArray, FloatArray, FloatArray]:
    """Power-series coefficients in ``s²`` of ``S``, ``T``, ``U`` (highest power first, for
    ``numpy.polyval``): ``S = sum_k (-1)^k s^2k / (2k+1)!``, ``T = S'/s``, ``U = T'/s``."""
    k = np.arange(11)
    fact = np.array([math.factorial(2 * n + 1) for n in range(13)], dtype=float)
    sign = np.where(k % 2 == 1, -1.0, 1.0)
    c_s = sign / fact[k]
    n = k + 1  # T = sum_{n>=1} (-1)^n 2n s^(2n-2) / (2n+1)!
    c_t = np.where(n % 2 == 1, -1.0, 1.0) * 2 * n / fact[n]
    m = k + 2  # U = sum_{m>=2} (-1)^m 2m (2m-2) s^(2m-4) / (2m+1)!
    c_u = np.where(m % 2 == 1, -1.0, 1.0) * 2 * m * (2 * m - 2) / fact[m]
    return c_s[::-1].copy(), c_t[::-1].copy(), c_u[::-1].copy()


_S_COEF, _T_COEF, _U_COEF = _coefficients()


def _sinc(s: FloatArray) -> FloatArray:
    """``sin(s) / s`` elementwise (1 at 0; ``sin(s)/s`` has no cancellation elsewhere)."""
    small = s < 1e-4
    return np.where(small, 1.0 - s * s / 6.0, np.sin(s) / np.where(small, 1.0, s))


def _s_t_u(s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``S(s)``, ``T(s)``, ``U(s)`` of the module docstring, elementwise.

    Below ``s = 1`` ``T`` and ``U`` are their power series (11 terms, error < 1e-17): the
    closed forms cancel there (``U``'s numerator is ``s⁵ / 15`` from terms of size ``3 s``)."""
    small = s < _SERIES
    safe = np.where(small, 1.0, s)
    sin, cos = np.sin(safe), np.cos(safe)
    big_t = (safe * cos - sin) / safe**3
    big_u = (3.0 * sin - 3.0 * safe * cos - safe * safe * sin) / safe**5
    if np.any(small):
        s2 = s * s
        big_t = np.where(small, np.polyval(_T_COEF, s2), big_t)
        big_u = np.where(small, np.polyval(_U_COEF, s2), big_u)
    return _sinc(s), big_t, big_u


def exp(v: ArrayLike) -> FloatArray:
    """``exp(v) = (cos|v|, sin|v| v / |v|)``: ``(..., 3)`` -> unit quaternions ``(..., 4)``."""
    va = np.asarray(v, dtype=float)
    s = np.sqrt(np.sum(va * va, axis=-1))
    return np.concatenate([np.cos(s)[..., None], _sinc(s)[..., None] * va], axis=-1)


def log(q: ArrayLike) -> FloatArray:
    """``log(q) = atan2(|u|, w) u / |u|`` of ``q = (w, u)``: ``(..., 4)`` -> ``(..., 3)``.

    No hemisphere is chosen (``log(-q) = log(q) - pi u / |u|``); for a unit quaternion
    ``exp(log(q)) = q``. ``|log(q)|`` lies in ``[0, pi]``; it is undefined only at ``q = -1``
    (where any axis would do; ``(pi, 0, 0)`` is returned).
    """
    qa = np.asarray(q, dtype=float)
    w = qa[..., 0]
    u = qa[..., 1:]
    n = np.linalg.norm(u, axis=-1)
    half = np.arctan2(n, w)
    # half / n -> 1 / w as n -> 0 (w > 0); near w = -1 with n = 0 the axis is undefined
    small = n < 1e-12
    ratio = np.where(small, 1.0 / np.where(np.abs(w) > 0, w, 1.0), half / np.where(small, 1.0, n))
    out = ratio[..., None] * u
    antipode = small & (w < 0)
    if np.any(antipode):
        out[antipode] = np.array([np.pi, 0.0, 0.0])
    return out


def angle(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Geodesic angle (rad, in ``[0, pi]``) between the orientations ``q1`` and ``q2``
    (shapes ``(..., 4)``, broadcast); the same for ``q`` and ``-q``."""
    r = multiply(q1, conjugate(q2))
    return np.asarray(2.0 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0])))


def make_continuous(q: ArrayLike) -> FloatArray:
    """The quaternions ``q`` (shape ``(N, 4)``) with signs flipped so that consecutive ones
    have a non-negative dot product (the same orientations; the first sample keeps its sign)."""
    out = np.array(q, dtype=float)
    if out.shape[0] < 2:
        return out
    dots = np.sum(out[1:] * out[:-1], axis=1)
    flips = np.concatenate([[False], dots < 0])
    sign = np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)
    return np.asarray(out * sign[:, None])


def exp_derivatives(
    v: FloatArray, vd: FloatArray, vdd: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``exp(v)`` and its first and second time derivatives (module docstring).

    Parameters
    ----------
    v, vd, vdd : array, shape (N, 3)
        ``v(t)``, ``dv/dt``, ``d²v/dt²``.

    Returns
    -------
    q, qd, qdd : array, shape (N, 4)
    """
    s = np.linalg.norm(v, axis=-1)
    big_s, big_t, big_u = _s_t_u(s)
    a = np.sum(v * vd, axis=-1)
    ad = np.sum(vd * vd, axis=-1) + np.sum(v * vdd, axis=-1)
    q = np.concatenate([np.cos(s)[:, None], big_s[:, None] * v], axis=-1)
    qd = np.concatenate(
        [(-big_s * a)[:, None], (big_t * a)[:, None] * v + big_s[:, None] * vd], axis=-1
    )
    qdd = np.concatenate(
        [
            (-big_t * a * a - big_s * ad)[:, None],
            (big_u * a * a + big_t * ad)[:, None] * v
            + (2.0 * big_t * a)[:, None] * vd
            + big_s[:, None] * vdd,
        ],
        axis=-1,
    )
    return q, qd, qdd
