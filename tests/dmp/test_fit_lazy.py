"""The default fit does no rollout: the reproduction RMSE is computed when first read."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmp_teach.dmp import DMP
from tests.dmp.conftest import smooth_demo


def test_fit_rolls_out_only_when_the_rmse_is_read(monkeypatch: pytest.MonkeyPatch) -> None:
    demo = smooth_demo(n_dims=3, duration=4.0)
    calls: list[float] = []
    rollout = DMP.rollout

    def counting(self: DMP, *args: object, **kwargs: object) -> object:
        calls.append(1.0)
        return rollout(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(DMP, "rollout", counting)
    dmp = DMP.fit_trajectory(demo)
    assert calls == []  # the fit itself: no rollout
    rmse = dmp.fit_info["rmse"]
    assert len(calls) == 1
    # against an independent computation of the same RMSE
    y = rollout(dmp, dt=demo.sample_period).y
    assert rmse == pytest.approx(float(np.sqrt(np.mean((y - demo.y) ** 2))), rel=1e-12)
    assert dmp.fit_info["rmse"] == rmse and len(calls) == 1  # computed once
    assert "rmse" in json.loads(json.dumps(dmp.to_dict()))["fit"]
    assert "reproduction RMSE" in dmp.summary()
    assert "rmse" not in DMP.fit_trajectory(demo, compute_rmse=False).fit_info
