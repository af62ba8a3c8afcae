"""`dmp-teach experiment --sweep NAME=a:b:step` (issue 22 item 5): the spec, the mark delay,
results.json's ``sweep`` and the figure; bad specs are one line naming the names and format."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dmp_teach.cli import main
from dmp_teach.errors import InvalidParameters
from dmp_teach.study import experiment as ex
from dmp_teach.study.sweep import MAX_VALUES, parse_sweep

NAMES = ("clearance-mm", "chamfer-mm", "friction", "start-spread-mm", "hole-offset-mm")


def test_a_spec_gives_its_values_from_a_to_b() -> None:
    sweep = parse_sweep("mark-delay-s=-1:1:0.5")
    assert (sweep.name, sweep.option) == ("mark-delay-s", "mark_delay_s")
    assert sweep.values == (-1.0, -0.5, 0.0, 0.5, 1.0)
    assert parse_sweep("clearance-mm=0.1:0.5:0.1").values == (0.1, 0.2, 0.3, 0.4, 0.5)
    assert parse_sweep("hole-offset-mm=0:2.5:1").values == (0.0, 1.0, 2.0)  # b not on the grid
    assert parse_sweep("--friction=0.4:0.4:1").values == (0.4,)


@pytest.mark.parametrize(
    "spec",
    [
        "mark-delay=-1:1:1",  # unknown name
        "delay",  # no '='
        "mark-delay-s=-1:1",  # two numbers
        "mark-delay-s=a:b:c",
        "mark-delay-s=0:1:0",  # step 0
        "mark-delay-s=1:-1:0.5",  # b < a
        "mark-delay-s=0:inf:1",
        f"clearance-mm=0:{MAX_VALUES}:1",  # 51 values
    ],
)
def test_a_bad_spec_is_one_line_naming_the_names_and_the_format(
    spec: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(InvalidParameters) as info:
        parse_sweep(spec)
    text = str(info.value)
    assert "\n" not in text and "NAME=a:b:step" in text and repr(spec) in text
    assert all(name in text for name in (*NAMES, "mark-delay-s"))
    assert main(["experiment", "--trials", "1", "--sweep", spec]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dmp-teach: error: --sweep takes NAME=a:b:step")


def test_a_swept_value_out_of_its_range_or_given_twice_is_refused_before_any_trial(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["experiment", "--trials", "1", "--sweep", "mark-delay-s=-6:0:3"]) == 2
    assert "--mark-delay-s must be from -5 to 5 s, got -6" in capsys.readouterr().err
    args = ["experiment", "--trials", "1", "--mark-delay-s", "1", "--sweep", "mark-delay-s=0:1:1"]
    assert main(args) == 2
    assert "both set it" in capsys.readouterr().err
    assert main(["experiment", "--trials", "1", "--sweep", "clearance-mm=-1:0:1"]) == 2
    assert "clearance" in capsys.readouterr().err


def test_the_mark_delay_moves_only_the_mark_the_methods_are_given() -> None:
    """The operator's motion is the same; the mark is that many samples (250 Hz) later."""
    spec = ex.TrialSpec("A", 1, "realistic", ("paper",))
    plain = ex.run_trial(spec)
    late = ex.run_trial(
        ex.TrialSpec("A", 1, "realistic", ("paper",), cell=(("mark_delay_s", 0.4),))
    )
    assert plain.mark_sample == plain.operator_mark_sample is not None
    assert late.operator_mark_sample == plain.operator_mark_sample
    assert late.mark_sample == plain.mark_sample + 100
    assert late.correction_summary == plain.correction_summary  # the same corrective motion
    assert late.cut_index != plain.cut_index  # and the cut follows the mark


def test_a_sweep_writes_every_value_into_results_json_and_draws_success_against_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report, out = tmp_path / "report", tmp_path / "out.json"
    args = ["experiment", "--scenario", "A", "--method", "paper,goal-only", "--trials", "1"]
    args += ["--seed", "1", "--workers", "1", "--sweep", "mark-delay-s=-0.4:0.4:0.4"]
    assert main([*args, "--report", str(report), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "== mark-delay-s = -0.4 ==" in text and "## Sweep of mark-delay-s" in text
    doc = json.loads((report / "results.json").read_text())
    assert json.loads(out.read_text())["sweep"] == doc["sweep"]
    sweep = doc["sweep"]
    assert sweep["name"] == "mark-delay-s" and sweep["values"] == [-0.4, 0.0, 0.4]
    assert [p["value"] for p in sweep["points"]] == [-0.4, 0.0, 0.4]
    pressed = set()
    for point in sweep["points"]:
        assert [(r["scenario"], r["method"]) for r in point["runs"]] == [
            ("A", "paper"),
            ("A", "goal-only"),
        ]
        for run in point["runs"]:
            assert run["cell"]["mark_delay_s"] == point["value"]
            (trial,) = run["trials"]
            assert trial["seed"] == 1
            assert trial["mark_sample"] == trial["operator_mark_sample"] + round(
                point["value"] / 0.004
            )
            pressed.add(trial["operator_mark_sample"])
            assert run["mcnemar_p"] is None or run["method"] == "goal-only"
    assert len(pressed) == 1  # the same trial at every value
    assert "mark_delay_s" not in doc["cell"]  # it is the sweep's, per value
    md = (report / "report.md").read_text()
    assert "| method | -0.4 | 0 | 0.4 |" in md and "## mark-delay-s = 0.4" in md
    png = (report / "sweep_mark-delay-s.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert sorted(p.name for p in report.iterdir()) == [
        "report.md",
        "results.json",
        "sweep_mark-delay-s.png",
    ]
