"""Property-based tests (hypothesis) over random shapes, dimensions and parameters."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dmp_teach.dmp import DMP, smooth_junction

from .test_correction import dense_kkt


@st.composite
def demos(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(20, 400))
    d = draw(st.integers(1, 8))
    duration = draw(st.floats(0.2, 20.0))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n) + draw(st.floats(-5.0, 5.0))
    s = np.linspace(0.0, 1.0, n)[:, None]
    amp = rng.uniform(-1.5, 1.5, (1, d))
    wig = rng.uniform(-0.3, 0.3, (1, d))
    y = rng.uniform(-1, 1, (1, d)) + amp * (10 * s**3 - 15 * s**4 + 6 * s**5)
    y = y + wig * np.sin(np.pi * s) ** 2 * np.sin(3 * np.pi * s)
    return t, y


@settings(max_examples=25, deadline=None)
@given(demos(), st.integers(1, 60), st.sampled_from(["lstsq", "lwr"]))
def test_fit_rollout_shapes_and_round_trip(
    demo: tuple[np.ndarray, np.ndarray], n_basis: int, method: str
) -> None:
    t, y = demo
    dmp = DMP.fit(t, y, n_basis=n_basis, method=method)  # type: ignore[arg-type]
    assert dmp.weights.shape == (y.shape[1], n_basis)
    assert np.all(np.isfinite(dmp.weights))
    dt = (t[-1] - t[0]) / 97
    ro = dmp.rollout(dt=dt)
    assert ro.y.shape == (98, y.shape[1]) and ro.yd is not None and ro.ydd is not None
    assert np.all(np.isfinite(ro.y))
    np.testing.assert_allclose(ro.y[0], dmp.y0, atol=1e-12)
    again = DMP.from_dict(json.loads(json.dumps(dmp.to_dict())))
    assert np.array_equal(again.rollout(dt=dt).y, ro.y)
    st_ = dmp.stepper(dt=dt)
    ys = [st_.y] + [st_.step() for _ in range(ro.n_samples - 1)]
    np.testing.assert_allclose(
        np.array(ys), ro.y, rtol=0, atol=1e-10 * max(1.0, np.abs(ro.y).max())
    )


@settings(max_examples=30, deadline=None)
@given(
    st.integers(3, 200),
    st.integers(1, 7),
    st.floats(0.0, 1e6),
    st.integers(0, 2**32 - 1),
)
def test_qp_matches_dense_kkt(n: int, d: int, lam: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    y_dr = np.cumsum(rng.normal(0, 0.01, (n, d)), axis=0)
    y_end = y_dr[-1] + rng.normal(0, 0.02, d)
    dy_end = rng.normal(0, 0.002, d)
    y_m = smooth_junction(y_dr, y_end, dy_end, lam)
    assert y_m.shape == (n, d)
    np.testing.assert_allclose(y_m[-1], y_end, atol=1e-12)
    np.testing.assert_allclose(y_m[-1] - y_m[-2], dy_end, atol=1e-12)
    ref = dense_kkt(y_dr, y_end, dy_end, lam)
    scale = 1.0 + lam * 16.0
    np.testing.assert_allclose(y_m, ref, rtol=0, atol=1e-13 * scale + 1e-10)
