"""`dmp-teach experiment` with methods, workers, executors, JSON and the report (small)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from dmp_teach.cli import main

TIMING = {"modify_ms", "wall_s"}


def _strip(doc: dict) -> list[dict]:
    return [{k: v for k, v in t.items() if k not in TIMING} for t in doc["trials"]]


def _without_timings(doc: object) -> object:
    """``results.json`` without what differs between two runs of the same seeds: how long they
    took and the command line."""
    if isinstance(doc, dict):
        return {k: _without_timings(v) for k, v in doc.items() if k not in {*TIMING, "wall_time_s"}}
    if isinstance(doc, list):
        return [_without_timings(v) for v in doc]
    return doc


def test_results_do_not_depend_on_the_workers_or_the_executor_and_the_report_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], ray_tmpdir: Path
) -> None:
    """2 seeds x 2 methods: in this process, on 2 worker processes and on a local Ray of 2
    CPUs (issue 24: ``--executor ray`` gives the process pool's ``results.json``)."""
    base = ["experiment", "--scenario", "B", "--trials", "2", "--seed", "2"]
    base += ["--method", "append,goal-only"]
    one, two, report = tmp_path / "one.json", tmp_path / "two.json", tmp_path / "report"
    assert main([*base, "--workers", "1", "--json", str(one)]) == 0
    args = [*base, "--workers", "2", "--json", str(two), "--report", str(report)]
    assert main(args) == 0
    out, err = capsys.readouterr()
    assert "Wilson 95 %" in out and "paper (Karlsson et al. 2017): 50/50" in out
    # no terminal: the progress is a plain line per tenth of the trials (here: each of 2)
    assert "experiment: 1/2 trials, append ok" in err and "experiment: 2/2 trials" in err
    a, b = json.loads(one.read_text()), json.loads(two.read_text())
    for method, doc in a["methods"].items():
        assert _strip(doc) == _strip(b["methods"][method])
        assert doc["scenario"] == "B" and [t["seed"] for t in doc["trials"]] == [2, 3]
        assert doc["operator_noise"] == "realistic" and doc["method"] == method
        assert doc["cell"]["clearance_mm"] == pytest.approx(0.5)
        assert doc["cell"]["chamfer_mm"] == pytest.approx(1.0)
        low, high = doc["ci95"]
        assert 0.0 <= low <= doc["success_rate"] <= high <= 1.0
        for trial in doc["trials"]:
            assert set(trial) >= {"seed", "initial_success", "final_success", "collision"}
            assert set(trial) >= {"depth_mm", "peak_force_n", "effort_s", "retained_change_mm"}
    assert list(a["methods"]) == ["append", "goal-only"]
    text = (report / "report.md").read_text()
    assert "| realistic | append |" in text and "Wilson 95 %" in text
    results = json.loads((report / "results.json").read_text())
    assert [r["method"] for r in results["runs"]] == ["append", "goal-only"]
    for name in ("paths_B.png", "success.png"):
        data = (report / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    if importlib.util.find_spec("ray") is None:
        pytest.skip("the Ray part: Ray is not installed (the `ray` extra, in `dev`)")
    on_ray = tmp_path / "on-ray"
    assert main([*base, "--workers", "2", "--executor", "ray", "--report", str(on_ray)]) == 0
    err = capsys.readouterr().err
    assert "experiment: 1/2 trials, append ok" in err and "experiment: 2/2 trials" in err
    assert "Traceback" not in err and "WARNING" not in err, err
    ray_results = json.loads((on_ray / "results.json").read_text())
    assert _without_timings(ray_results) == _without_timings(results)
    assert list(ray_tmpdir.glob("ray/session_*")), "the local Ray ran where it was told"


def test_json_nests_methods_scenarios_and_noise_levels() -> None:
    from dmp_teach.cli.experiment import _json_document
    from dmp_teach.study.experiment import ExperimentRun, MethodOutcome, Trial

    trials = []
    for noise in ("ideal", "clumsy"):
        for scenario in ("A", "B"):
            t = Trial(scenario, 0, noise)
            t.outcomes = {
                m: MethodOutcome(m, final_success=m == "paper") for m in ("paper", "append")
            }
            trials.append(t)
    paper = {"A": (50, 50), "B": (50, 50)}
    run = ExperimentRun(trials, ("A", "B"), ("paper", "append"), ("ideal", "clumsy"), {}, {}, paper)
    doc = _json_document(run)
    one = doc["operator_noise"]["clumsy"]["scenarios"]["B"]["methods"]["paper"]
    assert one["scenario"] == "B" and one["operator_noise"] == "clumsy" and one["success_rate"] == 1
    assert len(one["trials"]) == 1  # the clumsy B trial only
    single = _json_document(
        ExperimentRun(trials[:1], ("A",), ("append",), ("ideal",), {}, {}, paper)
    )
    assert single["method"] == "append" and single["success_rate"] == 0


def test_bad_method_and_noise_are_usage_errors(capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (["--method", "goal"], ["--operator-noise", "sloppy"]):
        with pytest.raises(SystemExit) as info:
            main(["experiment", "--scenario", "A", *argv])
        assert info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_report_into_a_file_is_refused_before_any_trial(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "file.txt"
    target.write_text("notes\n")
    assert main(["experiment", "--scenario", "A", "--report", str(target)]) == 2
    err = capsys.readouterr().err
    assert "is a file, not a directory" in err and err.count("\n") == 1


def test_a_failed_report_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The report fails half-way (after report.md, while drawing): neither the report
    directory nor the JSON file appears, and an existing report directory keeps its files."""
    from dmp_teach.errors import OutputNotWritable
    from dmp_teach.study import report as report_module

    real = report_module.write_report

    def half_then_fail(out: Path, *args: object, **kwargs: object) -> list[Path]:
        real(out, *args, **kwargs)  # type: ignore[arg-type]
        raise OutputNotWritable("the disk is full (simulated)")

    monkeypatch.setattr(report_module, "write_report", half_then_fail)
    new, results = tmp_path / "new-report", tmp_path / "results.json"
    old = tmp_path / "old-report"
    old.mkdir()
    (old / "report.md").write_text("the earlier report\n")
    base = ["experiment", "--scenario", "A", "--trials", "1", "--seed", "17", "--workers", "1"]
    assert main([*base, "--json", str(results), "--report", str(new)]) == 2
    assert not new.exists() and not results.exists()
    assert main([*base, "--report", str(old)]) == 2
    assert (old / "report.md").read_text() == "the earlier report\n"
    assert [p.name for p in old.iterdir()] == ["report.md"]  # no staging directory left
    err = capsys.readouterr().err
    assert "the disk is full (simulated)" in err


def test_cell_options_statistics_and_effort_reach_results_json(tmp_path: Path) -> None:
    """The cell options go into results.json's cell and the trials (the hole moved by the
    offset, in a direction of the trial's own); every method carries mcnemar_p, effort_s,
    failed_corrections and its FR3 verdict."""
    report = tmp_path / "report"
    argv = ["experiment", "--scenario", "A", "--trials", "1", "--seed", "5", "--workers", "1"]
    argv += ["--method", "paper,ycr-only", "--clearance-mm", "0.4", "--friction", "0.5"]
    argv += ["--hole-offset-mm", "0.8", "--start-spread-mm", "1.0", "--report", str(report)]
    assert main(argv) == 0
    doc = json.loads((report / "results.json").read_text())
    cell = doc["cell"]
    assert (cell["clearance_mm"], cell["friction"], cell["hole_offset_mm"]) == (0.4, 0.5, 0.8)
    assert cell["chamfer_mm"] == pytest.approx(1.0) and cell["start_spread_mm"] == 1.0
    assert cell["hole_radius_mm"] == pytest.approx(9.9)
    runs = {r["method"]: r for r in doc["runs"]}
    assert runs["paper"]["mcnemar_p"] is None and 0 < runs["ycr-only"]["mcnemar_p"] <= 1
    for run in runs.values():
        assert {"effort_s", "failed_corrections", "fr3_refused", "key_presses"} <= set(run)
        trial = run["trials"][0]
        assert sum(v * v for v in trial["hole_offset_mm"]) == pytest.approx(0.64)
        assert trial["fr3_ok"] in (True, False) and trial["key_presses"] == 3
    text = (report / "report.md").read_text()
    assert "McNemar p vs paper" in text and "| (the paper) | Karlsson et al. 2017 |" in text
