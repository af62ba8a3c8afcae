"""``bench/same_results.py``: two study results equal except for their timings."""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest

_PATH = Path(__file__).resolve().parents[2] / "bench" / "same_results.py"


def _module() -> Any:
    spec = importlib.util.spec_from_file_location("same_results", _PATH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


RESULTS: dict[str, Any] = {
    "command": "dmp-teach experiment --report a",
    "wall_time_s": 12.5,
    "scenarios": {
        "C": {
            "methods": {
                "paper": {
                    "successes": 1,
                    "mcnemar_p": None,
                    "trials": [
                        {"seed": 4, "ok": True, "modify_ms": 3.2, "depth_mm": 27.125},
                        {"seed": 5, "ok": False, "modify_ms": 2.9, "depth_mm": 3.5},
                    ],
                }
            }
        }
    },
}


def test_results_that_differ_only_in_timings_are_the_same(tmp_path: Path) -> None:
    same = _module()
    other = copy.deepcopy(RESULTS)
    other["wall_time_s"], other["command"] = 99.0, "dmp-teach experiment --report b"
    for trial in other["scenarios"]["C"]["methods"]["paper"]["trials"]:
        trial["modify_ms"] *= 3
    assert same.differences(RESULTS, other) == []
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(RESULTS))
    b.write_text(json.dumps(other))
    assert same.main([str(a), str(b)]) == 0


@pytest.mark.parametrize(
    ("change", "where"),
    [
        (
            lambda d: d["scenarios"]["C"]["methods"]["paper"]["trials"][1].update(
                depth_mm=3.5000000000000004
            ),
            "trials[1].depth_mm",
        ),
        (lambda d: d["scenarios"]["C"]["methods"]["paper"].update(successes=1.0), "successes"),
        (lambda d: d["scenarios"]["C"]["methods"]["paper"]["trials"].pop(), "2 items != 1 items"),
        (lambda d: d["scenarios"]["C"]["methods"]["paper"].pop("mcnemar_p"), "only in old"),
    ],
)
def test_any_other_difference_is_found_to_the_last_bit(change: Any, where: str) -> None:
    same = _module()
    other = copy.deepcopy(RESULTS)
    change(other)
    found = same.differences(RESULTS, other)
    assert len(found) == 1 and where in found[0]
