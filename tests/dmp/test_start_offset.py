"""A rollout that starts away from the DMP's ``y0``: re-planned (``y0=``) or perturbed (``start=``).

The independent solution: the transformation system is linear, so ``rollout(start=q)`` is
the rollout from ``y0`` plus the homogeneous response to the initial offset ``d = q - y0``,
which for the critically damped gains (``beta_z = alpha_z / 4``) is in closed form
``d (1 + omega t) exp(-omega t)``, ``omega = alpha_z / (2 tau)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp import DMP, Trajectory
from dmp_teach.errors import InvalidParameters


def _offset(n_dims: int) -> np.ndarray:
    return 0.003 * np.cos(np.arange(n_dims) + 0.5)  # a few mrad, every joint


def test_start_is_the_closed_form_perturbation(demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(demo)
    d = _offset(dmp.n_dims)
    own = dmp.rollout(dt=0.004)
    moved = dmp.rollout(dt=0.004, start=dmp.y0 + d)
    omega = dmp.alpha_z / (2.0 * dmp.tau)
    decay = (1.0 + omega * own.t) * np.exp(-omega * own.t)
    np.testing.assert_allclose(moved.y, own.y + np.outer(decay, d), rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.y[0], dmp.y0 + d, rtol=0, atol=1e-15)
    # velocity and acceleration of the closed form
    ddecay = -omega * omega * own.t * np.exp(-omega * own.t)
    dddecay = omega * omega * (omega * own.t - 1.0) * np.exp(-omega * own.t)
    np.testing.assert_allclose(moved.yd, own.yd + np.outer(ddecay, d), rtol=0, atol=1e-10)
    np.testing.assert_allclose(moved.ydd, own.ydd + np.outer(dddecay, d), rtol=0, atol=1e-9)


def test_replanning_carries_the_offset_along_the_phase(demo: Trajectory) -> None:
    """``y0=`` (re-planned, hoffmann2009 joints): the offset is the response to the input
    ``alpha_z beta_z d x(t)``, in closed form ``K d x + (c1 + c2 t) exp(-omega t)`` with
    ``K = omega² / (omega - a)²``, ``a = alpha_x / tau``; 37 % of ``d`` at 0.4 tau and 6 % at
    0.8 tau, where ``start=`` leaves the documented 4 % and 0.05 %."""
    dmp = DMP.fit_trajectory(demo)
    assert set(dmp.scaling) == {"hoffmann2009"}
    d = _offset(dmp.n_dims)
    own = dmp.rollout(dt=0.004)
    replanned = dmp.rollout(dt=0.004, y0=dmp.y0 + d)
    perturbed = dmp.rollout(dt=0.004, start=dmp.y0 + d)
    omega, a, t = dmp.alpha_z / (2.0 * dmp.tau), dmp.alpha_x / dmp.tau, own.t
    gain = omega**2 / (omega - a) ** 2
    c1, c2 = 1.0 - gain, a * gain + omega * (1.0 - gain)
    shape = gain * np.exp(-a * t) + (c1 + c2 * t) * np.exp(-omega * t)
    # 1e-9: the rollout holds the input first-order between samples (exact for the
    # perturbation above, not for an exponential input; measured 3.9e-10 rad at 4 ms)
    np.testing.assert_allclose(replanned.y - own.y, np.outer(shape, d), rtol=0, atol=1e-9)
    k4, k8 = (round(f * (own.n_samples - 1)) for f in (0.4, 0.8))
    assert shape[k4] == pytest.approx(0.3675, abs=1e-4)
    assert shape[k8] == pytest.approx(0.0626, abs=1e-4)
    ratio = (perturbed.y - own.y) / d
    assert ratio[k4] == pytest.approx(np.full(dmp.n_dims, 6.0 * np.exp(-5.0)), rel=1e-6)
    assert ratio[k8] == pytest.approx(np.full(dmp.n_dims, 11.0 * np.exp(-10.0)), rel=1e-6)


def test_stepper_starts_where_the_rollout_does(noisy_demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(noisy_demo)
    q = dmp.y0 + _offset(dmp.n_dims)
    ro = dmp.rollout(dt=0.004, goal=dmp.goal + 0.05, start=q)
    st = dmp.stepper(dt=0.004, goal=dmp.goal + 0.05, start=q)
    ys = [st.y] + [st.step() for _ in range(ro.n_samples - 1)]
    np.testing.assert_allclose(np.array(ys), ro.y, rtol=0, atol=1e-12)
    st.reset()
    np.testing.assert_array_equal(st.y, q)


def test_bad_start_names_the_parameter(demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(demo)
    with pytest.raises(InvalidParameters) as err:
        dmp.rollout(start=np.zeros(dmp.n_dims + 1))
    assert err.value.param == "start"
    with pytest.raises(InvalidParameters):
        dmp.stepper(start=[np.nan] * dmp.n_dims)
