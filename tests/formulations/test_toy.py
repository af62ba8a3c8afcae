"""The formulation seam, proved by a primitive that lives only in the tests.

``tests/formulations/toy.py`` (via points through a monotone cubic curve: no gains, no basis,
its own document fields) is registered by one line and then runs through the whole loop on
the MuJoCo simulation: fit a demonstration, store it, list it, correct it, execute it. The
import scan below says it needs nothing of dmp-teach but the formulation protocol module and
the Trajectory type, and no module of dmp-teach names it: nothing else changed for it.
"""

from __future__ import annotations

import ast
import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import dmp_teach
from dmp_teach.cli import main
from dmp_teach.dmp import register_formulation, unregister_formulation
from dmp_teach.storage import Library
from dmp_teach.study.scripted import run_trial
from dmp_teach.workflow.station import open_station
from tests.formulations import toy

TOY_FILE = Path(toy.__file__)
PACKAGE = Path(dmp_teach.__file__).parent


@pytest.fixture
def registered() -> Iterator[None]:
    register_formulation(toy.FORMULATION)  # the one registry line
    try:
        yield
    finally:
        unregister_formulation(toy.ID)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


def test_the_toy_imports_only_the_formulation_protocol_and_trajectory() -> None:
    ours = {m for m in _imports(TOY_FILE) if m.split(".")[0] == "dmp_teach"}
    assert ours == {"dmp_teach.dmp.formulations", "dmp_teach.dmp.trajectory"}
    # the scan sees imports: a module importing storage would be caught
    assert "dmp_teach.storage" in _imports(Path(__file__))


def test_no_module_of_dmp_teach_names_the_toy() -> None:
    names = (toy.ID, "ViaPoints", "tests.formulations", "knot_times")
    hits = [
        f"{path.relative_to(PACKAGE)}: {name}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for name in names
        if name in path.read_text()
    ]
    assert hits == []


def test_fit_store_list_correct_execute_on_the_simulation(
    registered: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "lib.sqlite3"
    with Library.open(db) as library:
        station = open_station(
            library,
            robot_options={"scenario": "A", "seed": 0},
            operator_seed=0,
            formulation=toy.ID,
        )
        assert station.driver is not None
        result = run_trial(station.driver, seed=0)
        assert result.error is None
        first, second = result.dmp_ids
        station.close()
        # store + list: both DMPs are the toy's, with its own size and duration
        listed = {s.id: s for s in library.list_dmps()}
        assert {listed[first].formulation, listed[second].formulation} == {toy.ID}
        demo = library.get_dmp(first)
        assert isinstance(demo.to_dmp(), toy.ViaPoints) and demo.parameters.n_basis == 60
        assert listed[first].tau == pytest.approx(float(demo.parameters.duration))
        # correct: the corrected DMP is the toy's fit of the stored merged trajectory
        (step,) = [s for s in library.lineage(second) if s.correction is not None]
        correction = step.correction
        assert correction is not None and correction.spec is not None
        assert correction.spec["formulation"] == toy.ID
        merged = library.get_trajectory(correction.merged_id).to_trajectory()  # type: ignore[arg-type]
        refit = toy.fit(merged)
        corrected = library.get_dmp(second).to_dmp()
        assert isinstance(corrected, toy.ViaPoints)
        np.testing.assert_array_equal(corrected.points, refit.points)
        assert corrected.duration == pytest.approx(merged.duration)
        # execute: each DMP was executed on the sim, and the robot followed its rollout
        for dmp_id in (first, second):
            planned = library.get_dmp(dmp_id).to_dmp().rollout(dt=0.004)
            runs = library.list_trajectories(dmp_id=dmp_id, kind="evaluation")
            assert len(runs) == 1, f"DMP {dmp_id} was not executed once"
            executed = library.get_trajectory(runs[0].id).to_trajectory()
            n = min(executed.n_samples, planned.n_samples)
            assert n > 0.8 * planned.n_samples  # most of the motion (a contact may stop it)
            assert np.max(np.abs(executed.y[:n] - planned.y[:n])) < 0.1  # rad
    # the command line shows and exports it like any DMP
    assert main(["library", "show", str(second), "--db", str(db)]) == 0
    assert "via points: 7 joints" in capsys.readouterr().out
    out = tmp_path / "toy.json"
    assert main(["library", "export", str(second), "--db", str(db), "-o", str(out)]) == 0
    exported = json.loads(out.read_text())
    assert exported["formulation"] == toy.ID and "knot_times" in exported
    with Library.open(tmp_path / "other.sqlite3") as other:
        back = other.import_dmp(exported).record
        assert back.content_hash == exported["library"]["exported_from"]["content_hash"]


def test_storage_refuses_a_bad_toy_document_naming_its_field(
    registered: None, tmp_path: Path
) -> None:
    t = np.linspace(0.0, 1.0, 101)
    traj = toy.Trajectory(t, np.column_stack([t, t**2]), ("a", "b"), "demonstration")
    doc = toy.fit(traj).to_dict()
    bad = dict(doc, knot_times=doc["knot_times"][::-1])
    from dmp_teach.errors import InvalidRecord

    with Library.open(tmp_path / "lib.sqlite3") as library:
        with pytest.raises(InvalidRecord, match="knot_times: expected times increasing"):
            library.add_dmp(bad, name="bad", origin="import")
        rec = library.add_dmp(doc, name="good", origin="import")
        assert library.derive_dmp(rec.id, tau=2.0).parameters.duration == 2.0
