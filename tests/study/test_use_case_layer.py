"""The study fits and corrects only through the use-case layer (issue 21 item 1, issue 22):
``dmp_teach/study/`` calls :mod:`dmp_teach.workflow.steps` (``fit_recording``,
``correct_recordings``), never the engine's fit or correction itself, so that a recording gives
the study the same DMP as the session, the CLI and ``library recompute``."""

from __future__ import annotations

import ast
from pathlib import Path

import dmp_teach.study

STUDY = Path(dmp_teach.study.__file__).parent
#: what fits or corrects, below the use-case layer: any ``.fit(…)`` / ``.fit_trajectory(…)``
#: (``DMP.fit``), ``fit_primitive(…)`` and the engine's ``correct(…)`` (a bare name or
#: ``dmp.correct``; the trial's own ``steps.correct()`` step is the operator's correction)
ENGINE_METHODS = {"fit", "fit_trajectory", "fit_primitive"}
ENGINE_FUNCTIONS = {"correct", "fit_primitive"}
ENGINE_MODULES = {"dmp", "correction", "formulations", "dmp_teach"}
ENGINE_NAMES = {"correct", "fit_primitive", "DMP", "correction", "formulations"}


def offences(source: str, name: str) -> list[str]:
    """Calls of the engine's fit/correction and imports of them in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("dmp_teach.dmp"):
            found += [f"{name}:{node.lineno} imports {a.name}" for a in node.names
                      if a.name in ENGINE_NAMES]  # fmt: skip
        if isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id in ENGINE_FUNCTIONS:
                found.append(f"{name}:{node.lineno} calls {func.id}()")
            elif isinstance(func, ast.Attribute) and (
                func.attr in ENGINE_METHODS
                or (func.attr == "correct" and getattr(func.value, "id", "") in ENGINE_MODULES)
            ):
                found.append(f"{name}:{node.lineno} calls .{func.attr}()")
    return found


def test_the_scan_finds_a_direct_fit_and_correction() -> None:
    bad = (
        "from dmp_teach.dmp import DMP, correct\n"
        "dmp = DMP.fit(t, y)\n"
        "result = correct(a, b, 1.0)\n"
        "other = formulations.fit_primitive(traj)\n"
        "again = dmp.correct(a, b, 1.0)\n"
    )
    assert len(offences(bad, "x.py")) == 6
    good = (
        "from dmp_teach.workflow.steps import fit_recording\n"
        "dmp = fit_recording(r, s).dmp\n"
        "mark = steps.correct()\n"  # the trial's step, not the engine
    )
    assert offences(good, "x.py") == []


def test_the_study_fits_and_corrects_only_through_workflow_steps() -> None:
    found = []
    for path in sorted(STUDY.glob("*.py")):
        found += offences(path.read_text(), path.name)
    assert found == [], "fit and correct through dmp_teach.workflow.steps: " + "; ".join(found)
    methods = (STUDY / "methods.py").read_text()
    assert "fit_recording" in methods and "correct_recordings" in methods
