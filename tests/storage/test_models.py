"""The pydantic records: validation names the bad field; JSON round trips are exact."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmp_teach.dmp.document import DmpParameters
from dmp_teach.errors import InvalidRecord
from dmp_teach.storage.models import (
    SessionRecord,
    TrajectoryRecord,
    validate_record,
)

from .conftest import dmp_doc


def test_parameters_accept_the_document_and_give_it_back_unchanged() -> None:
    doc = dmp_doc()
    params = validate_record(DmpParameters, doc, "doc")
    assert params.to_dmp_dict() == doc
    assert params.n_dims == 3 and params.n_basis == 8
    assert params.weights.dtype == np.float64 and params.weights.shape == (3, 8)
    assert not params.weights.flags.writeable


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-1e100, 1e100, width=64), min_size=4, max_size=4))  # |w| <= 1e100
def test_float_values_round_trip_bit_exactly_through_json(values: list[float]) -> None:
    doc = dmp_doc(n_dims=2, n_basis=2)
    doc["weights"] = [values[:2], values[2:]]
    params = validate_record(DmpParameters, doc, "doc")
    back = validate_record(DmpParameters, json.loads(json.dumps(params.to_dmp_dict())), "doc")
    assert back.weights.tobytes() == np.asarray(doc["weights"], dtype=np.float64).tobytes()
    assert back.content_hash() == params.content_hash()


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"tau": -1.0}, "tau"),
        ({"tau": "fast"}, "tau"),
        ({"weights": [1.0, 2.0, 3.0]}, "weights"),
        ({"goal": [1.0, 2.0]}, "goal"),
        ({"goal": ["a", "b", "c"]}, "goal"),
        ({"y0": [1.0, float("nan"), 2.0]}, "y0"),
        ({"centers": [[1.0], [2.0, 3.0]]}, "centers"),
        ({"widths": [0.0] * 8}, "widths"),
        ({"joint_names": ["a", "a", "b"]}, "joint_names"),
        ({"joint_names": ["a"]}, "joint_names"),
        ({"format": "other"}, "format"),
        ({"version": 2}, "version"),
        ({"tua": 1.0}, "tua"),
        ({"tau": 1e-12}, "tau"),  # the DMP's own bounds (dmp_teach.dmp.parameters)
        ({"tau": 1e300}, "tau"),
        ({"alpha_z": 1e300}, "alpha_z"),
        ({"goal": [1e308, 0.0, 0.0]}, "goal"),
        ({"weights": [[1e101] * 8] * 3}, "weights"),
        ({"weights": [[0.0] * 2001] * 3}, "n_basis"),
        ({"formulation": "cartesian"}, "formulation"),
    ],
)
def test_invalid_parameters_name_the_field(change: dict[str, object], field: str) -> None:
    doc = dmp_doc()
    doc.update(change)
    with pytest.raises(InvalidRecord, match=field):
        validate_record(DmpParameters, doc, "the document")


def test_missing_field_is_named() -> None:
    doc = dmp_doc()
    del doc["alpha_z"]
    with pytest.raises(InvalidRecord, match=r"alpha_z: Field required"):
        validate_record(DmpParameters, doc, "the document")


def test_booleans_are_not_numbers() -> None:
    doc = dmp_doc(n_dims=2)
    doc["goal"] = [True, False]
    with pytest.raises(InvalidRecord, match="goal"):
        validate_record(DmpParameters, doc, "doc")


def test_trajectory_record_checks_consistency() -> None:
    base = {
        "id": 1,
        "kind": "demonstration",
        "joint_names": ["a", "b"],
        "t": [0.0, 0.1, 0.2],
        "y": [[0, 0], [1, 1], [2, 2]],
        "created_at": "2026-01-01T00:00:00+00:00",
    }
    rec = validate_record(TrajectoryRecord, base, "t")
    assert rec.sample_rate == pytest.approx(10.0)
    with pytest.raises(InvalidRecord, match="increasing"):
        validate_record(TrajectoryRecord, {**base, "t": [0.0, 0.2, 0.1]}, "t")
    with pytest.raises(InvalidRecord, match="kind"):
        validate_record(TrajectoryRecord, {**base, "kind": "dance"}, "t")
    with pytest.raises(InvalidRecord, match="created_at"):
        validate_record(TrajectoryRecord, {**base, "created_at": "2026-01-01T00:00:00"}, "t")


def test_session_record_validates_ids_and_mark() -> None:
    base = {
        "id": 1,
        "state": "idle",
        "created_at": "2026-01-01T00:00:00+00:00",
        "updated_at": "2026-01-01T00:00:00+00:00",
    }
    assert validate_record(SessionRecord, base, "s").ids == {}
    with pytest.raises(InvalidRecord, match=r"ids\.current_dmp_id"):
        validate_record(SessionRecord, {**base, "ids": {"current_dmp_id": "x"}}, "s")
    with pytest.raises(InvalidRecord, match=r"pending_mark\.time"):
        validate_record(SessionRecord, {**base, "pending_mark": {"time": "later"}}, "s")
