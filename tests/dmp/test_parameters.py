"""The one validator of DMP parameters: the same bounds for the constructor, files and storage."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import DMP, validate_tau
from dmp_teach.dmp.document import DmpParameters
from dmp_teach.errors import InvalidParameters, InvalidRecord
from dmp_teach.storage.models import validate_record
from tests.dmp.conftest import smooth_demo


def _doc() -> dict[str, object]:
    doc = DMP.fit_trajectory(smooth_demo(n_dims=2, duration=2.0)).to_dict()
    return json.loads(json.dumps(doc))


@pytest.mark.parametrize(
    ("field", "value", "param", "text"),
    [
        ("tau", 1e-12, "tau", "outside 0.01 … 3600 s"),
        ("tau", 1e300, "tau", "outside 0.01 … 3600 s"),
        ("alpha_z", 1e300, "alpha_z", "outside 0.001 … 1000"),
        ("beta_z", 5000.0, "beta_z", "outside 0.001 … 1000"),
        ("alpha_x", 1e4, "alpha_x", "outside 0.001 … 100"),
        ("goal", [1e308, 0.0], "goal", "within ±1e+06"),
        ("y0", [0.0, float("nan")], "y0", "finite"),
        ("weights", [[1e101] * 50] * 2, "weights", "within ±1e+100"),
        ("weights", [[0.0] * 2001] * 2, "n_basis", "at most 2000"),
    ],
)
def test_one_validator_for_constructor_file_and_storage(
    field: str, value: object, param: str, text: str
) -> None:
    doc = _doc()
    doc[field] = value
    with pytest.raises(InvalidParameters, match=re.escape(text)) as info:
        DMP.from_dict(doc)  # a file / import
    assert info.value.param == param
    assert "--" not in str(info.value)  # no CLI flag in the core's words
    with pytest.raises(InvalidRecord, match=re.escape(text)):
        validate_record(DmpParameters, doc, "doc")  # the library
    fields = DMP.from_dict(_doc()).__dict__ | {field: value}
    if field == "weights" and param == "n_basis":
        return  # centers/widths no longer match: the constructor names that first
    with pytest.raises(InvalidParameters, match=re.escape(text)):
        DMP(**fields)  # the constructor (fit, with_goal, with_tau)


def test_messages_stay_short_and_do_not_blame_dt() -> None:
    dmp = DMP.fit_trajectory(smooth_demo(n_dims=2, duration=2.0))
    for tau in (1e-12, 1e300):
        with pytest.raises(InvalidParameters) as info:
            dmp.rollout(tau=tau)
        assert "dt" not in str(info.value) and len(str(info.value)) < 120
        with pytest.raises(InvalidParameters):
            dmp.with_tau(tau)
    with pytest.raises(InvalidParameters) as info:
        dmp.rollout(duration=1e300)
    assert len(str(info.value)) < 200 and "e+" in str(info.value)  # no 300-digit count
    with pytest.raises(InvalidParameters, match="within"):
        dmp.with_goal([1e308, 0.0])
    assert validate_tau(2.5) == 2.5
    assert np.isfinite(dmp.rollout(tau=3600.0, dt=0.1).y).all()


def test_the_cli_names_the_option_of_an_engine_parameter(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dmp_teach.cli import main
    from dmp_teach.dmp import write_csv

    write_csv(tmp_path / "demo.csv", smooth_demo(n_dims=2, duration=2.0))
    argv = ["fit", str(tmp_path / "demo.csv"), "-o", str(tmp_path / "d.json"), "--basis", "5000"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "n_basis must be at most 2000" in err and "(option --basis)" in err
