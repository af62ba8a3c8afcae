"""One source of truth: the stored parameters are exactly ``DMP.to_dict()``, and a reloaded DMP
rolls out bit-identically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import DMP, FORMAT_VERSION
from dmp_teach.dmp.document import DmpParameters
from dmp_teach.storage import Library
from dmp_teach.storage.models import validate_record


def _demo(seed: int = 0, n_dims: int = 7, n: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 6.0, n)
    phase = rng.random(n_dims) * np.pi
    y = np.sin(np.outer(t / 6.0 * np.pi, np.ones(n_dims)) + phase) * rng.random(n_dims)
    y[:, 0] = 0.3 * np.sin(t / 6.0 * 2 * np.pi)  # returns to its start: "fixed" scaling
    return t, y + 0.001 * rng.normal(size=y.shape)


@pytest.fixture(scope="module")
def fitted() -> DMP:
    t, y = _demo()
    # the paper's scaling (so a "fixed" joint is covered); the default scheme: test below
    return DMP.fit(
        t, y, n_basis=40, joint_names=[f"joint{i}" for i in range(1, 8)], scaling="paper"
    )


def test_parameters_model_accepts_exactly_to_dict(fitted: DMP) -> None:
    assert FORMAT_VERSION == 1  # bump DmpParameters.version together with the engine's
    doc = fitted.to_dict()
    assert "fixed" in doc["scaling"]
    params = validate_record(DmpParameters, doc, "fit output")
    assert params.to_dmp_dict() == json.loads(json.dumps(doc))
    assert set(DmpParameters.model_fields) == set(doc)


def test_parameters_model_accepts_the_default_scaling_and_y_range(fitted: DMP) -> None:
    demo = fitted.rollout(dt=0.004)
    dmp = DMP.fit_trajectory(demo)  # Hoffmann et al.'s scaling, y_range persisted
    doc = dmp.to_dict()
    assert set(doc["scaling"]) == {"hoffmann2009"} and "y_range" in doc
    params = validate_record(DmpParameters, doc, "fit output")
    assert params.to_dmp_dict() == json.loads(json.dumps(doc))
    assert set(DmpParameters.model_fields) == set(doc)


def test_reloaded_dmp_rolls_out_bit_identically(tmp_path: Path, fitted: DMP) -> None:
    before = fitted.rollout(dt=0.004)
    path = tmp_path / "lib.sqlite3"
    with Library.open(path) as lib:
        rid = lib.add_dmp(fitted, name="demo", origin="demonstration").id
    with Library.open(path) as lib:
        again = lib.get_dmp(rid).to_dmp()
    after = again.rollout(dt=0.004)
    assert after.t.tobytes() == before.t.tobytes()
    assert after.y.tobytes() == before.y.tobytes()
    assert after.yd is not None and before.yd is not None
    assert after.yd.tobytes() == before.yd.tobytes()
    g = np.asarray(fitted.goal) + 0.05
    assert again.rollout(0.004, goal=g, tau=3.0).y.tobytes() == (
        fitted.rollout(0.004, goal=g, tau=3.0).y.tobytes()
    )
    assert again.scaling == fitted.scaling and again.fit_info == fitted.fit_info


def test_export_file_is_a_dmp_file(tmp_path: Path, fitted: DMP) -> None:
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        rid = lib.add_dmp(fitted, name="demo", origin="demonstration").id
        doc = json.loads(json.dumps(lib.export_dmp(rid)))
    reread = DMP.from_dict(doc)  # the DMP engine reads an export as it is
    assert reread.rollout(0.004).y.tobytes() == fitted.rollout(0.004).y.tobytes()


def test_derive_uses_the_engines_goal_and_tau_change(tmp_path: Path, fitted: DMP) -> None:
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        base = lib.add_dmp(fitted, name="demo", origin="demonstration")
        goal = np.asarray(fitted.goal) - 0.1
        new = lib.derive_dmp(base.id, goal=goal, tau=4.5, name="slower", note="shift")
        assert new.parent_id == base.id and new.origin == "manual_edit"
        assert new.name == "slower" and new.context.operator_note == "shift"
        expected = fitted.with_goal(goal).with_tau(4.5).rollout(0.004)
        assert new.to_dmp().rollout(0.004).y.tobytes() == expected.y.tobytes()
        assert lib.get_dmp(base.id).parameters.tau == fitted.tau  # the old one stays
        assert [s.dmp.id for s in lib.lineage(new.id)] == [base.id, new.id]


def test_correction_result_is_stored_with_its_dmp_and_merged(tmp_path: Path, fitted: DMP) -> None:
    from dmp_teach.dmp import Trajectory, correct

    deficient = fitted.rollout(0.004).with_kind("deficient")
    y_d, n = deficient.y, deficient.n_samples
    k = int(0.6 * n)
    back = y_d[::-1][: n - k]  # lead the arm back along the faulty path to sample k
    new_goal = y_d[-1] + 0.05
    ramp = np.linspace(0.0, 1.0, 400)[:, None]
    forward = y_d[k] + ramp * (new_goal - y_d[k])
    y_c = np.vstack([back, forward[1:]])
    t_c = np.arange(y_c.shape[0]) * 0.004
    corrective = Trajectory(t_c, y_c, fitted.joint_names, "corrective")
    mark_time = float(t_c[back.shape[0] - 1])
    result = correct(deficient, corrective, mark_time, lam=100.0)
    with Library.open(tmp_path / "lib.sqlite3") as lib:
        parent = lib.add_dmp(fitted, name="demo", origin="demonstration")
        d = lib.add_trajectory(deficient, dmp_id=parent.id)
        c = lib.add_trajectory(corrective)
        rec = lib.add_correction_result(
            result, deficient_id=d.id, corrective_id=c.id, parent_dmp_id=parent.id
        )
        assert rec.auto_cut == result.auto_cut_index and rec.final_cut == result.cut_index
        assert rec.mark_sample == result.mark_index and rec.lam == 100.0
        assert rec.gap == pytest.approx(result.gap) and not rec.suggested_mark
        new = lib.get_dmp(rec.result_dmp_id or 0)
        assert new.origin == "correction" and new.parent_id == parent.id
        assert new.to_dmp().rollout(0.004).y.tobytes() == result.dmp.rollout(0.004).y.tobytes()
        merged = lib.get_trajectory(rec.merged_id or 0)
        assert merged.kind == "merged" and merged.y.tobytes() == result.merged.y.tobytes()
        steps = lib.lineage(new.id)
        assert [s.dmp.id for s in steps] == [parent.id, new.id]
        assert steps[1].correction == rec
        # a correction of motions that did not come from a stored DMP (files)
        orphan = lib.add_correction_result(result, deficient_id=d.id, corrective_id=c.id)
        assert orphan.parent_dmp_id is None
        assert lib.get_dmp(orphan.result_dmp_id or 0).name == "corrected DMP"
