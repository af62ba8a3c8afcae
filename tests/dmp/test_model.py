"""DMP fit, rollout, stepping and serialisation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmp_teach.dmp import DMP, Trajectory
from dmp_teach.errors import InvalidParameters, InvalidTrajectory

from .conftest import smooth_demo


def test_fit_reproduces_demonstration(demo: Trajectory) -> None:
    dmp = DMP.fit(demo.t, demo.y, joint_names=demo.joint_names)
    ro = dmp.rollout(dt=demo.sample_period)
    assert ro.kind == "rollout"
    assert ro.n_samples == demo.n_samples
    np.testing.assert_allclose(ro.t, demo.t - demo.t[0], atol=1e-9)
    rmse = float(np.sqrt(np.mean((ro.y - demo.y) ** 2)))
    assert rmse < 2e-4
    assert dmp.fit_info["rmse"] == pytest.approx(rmse)
    assert dmp.tau == pytest.approx(demo.duration)
    np.testing.assert_allclose(dmp.goal, demo.y[-1], atol=1e-6)
    np.testing.assert_allclose(dmp.y0, demo.y[0], atol=1e-6)


def test_stepper_equals_batch_rollout(noisy_demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(noisy_demo)
    goal = dmp.goal + 0.1
    ro = dmp.rollout(dt=0.004, goal=goal, tau=8.0)
    st = dmp.stepper(dt=0.004, goal=goal, tau=8.0)
    ys = [st.y] + [st.step() for _ in range(ro.n_samples - 1)]
    np.testing.assert_allclose(np.array(ys), ro.y, rtol=0, atol=1e-12)


def test_json_round_trip_is_bit_identical(noisy_demo: Trajectory) -> None:
    dmp = DMP.fit_trajectory(noisy_demo, n_basis=30)
    d = json.loads(json.dumps(dmp.to_dict()))
    assert d["format"] == "dmp-teach/dmp" and d["version"] == 1
    again = DMP.from_dict(d)
    a, b = dmp.rollout(), again.rollout()
    assert np.array_equal(a.y, b.y) and np.array_equal(a.ydd, b.ydd)
    assert again.joint_names == noisy_demo.joint_names


def test_from_dict_names_bad_field() -> None:
    d = DMP.fit_trajectory(smooth_demo(n_dims=2)).to_dict()
    bad = dict(d, tau=-1.0)
    with pytest.raises(InvalidParameters, match="'tau'"):
        DMP.from_dict(bad)
    del bad["tau"]
    with pytest.raises(InvalidParameters, match="'tau' is missing"):
        DMP.from_dict(bad)
    with pytest.raises(InvalidParameters, match="'goal'"):
        DMP.from_dict(dict(d, goal=[0.0]))


def test_too_few_samples() -> None:
    with pytest.raises(InvalidTrajectory, match="at least"):
        DMP.fit([0.0, 0.1, 0.2], [[0.0], [0.1], [0.2]])
