"""A held arm is rest: holding still before finishing does not stretch the motion (issue 10.3).

On the simulated cell through :mod:`dmp_teach.workflow` (station, session, virtual operator):
the operator holds the arm still for 10 s before the demonstration, after it and after the
corrective demonstration before finishing. Pressing the key after ``h`` seconds of a hold
records exactly the first ``h`` seconds of it (the simulation is deterministic), so every hold
from 0 to 10 s is that recording cut ``10 - h`` s earlier, processed as the session processes
it (:func:`dmp_teach.dmp.trim_rest`, then the fit or ``correct``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dmp_teach.dmp import DMP, Trajectory, correct, trim_rest
from dmp_teach.storage import Library
from dmp_teach.workflow.station import open_station

HOLD = 10.0
HOLDS = (0.0, 1.0, 2.5, 4.0, 6.0, 8.0, 10.0)


def _cut_end(traj: Trajectory, seconds: float) -> Trajectory:
    keep = traj.t <= traj.t[-1] - seconds + 1e-9
    return traj.slice(0, int(np.count_nonzero(keep)))


def _cut_start(traj: Trajectory, seconds: float) -> Trajectory:
    return traj.slice(int(np.count_nonzero(traj.t < traj.t[0] + seconds - 1e-9)), traj.n_samples)


@pytest.mark.parametrize(("scenario", "seed"), [("A", 3), ("A", 1), ("B", 8), ("B", 2)])
def test_holding_still_changes_tau_by_less_than_0_3_s(
    scenario: str, seed: int, tmp_path: Path
) -> None:
    with Library.open(tmp_path / "lib.sqlite3") as library:
        station = open_station(
            library, robot_options={"scenario": scenario, "seed": seed}, operator_seed=seed
        )
        session, driver, robot = station.session, station.driver, station.session.robot
        assert driver is not None
        robot.reset(driver.operator.start_configuration())
        session.start_demonstration()
        robot.advance(HOLD)  # held still before demonstrating
        driver.operator.demonstrate(deficient=True)
        robot.advance(HOLD)  # ... and after, before finishing
        session.finish_demonstration()
        demo = session.demonstration
        session.evaluate()
        mark = driver.correct()
        mark_time = float(session.mark_time)
        robot.advance(HOLD)  # held still after the correction, before finishing
        session.finish_correction()
        assert session.dmp is not None and session.correction is not None
        tau_held = session.dmp.tau
        deficient, corrective = session.deficient, session.corrective
        station.close()
    assert demo is not None and deficient is not None and corrective is not None

    # the demonstration: holds of h at the start and at the end
    taus = []
    for h0 in HOLDS:
        for h1 in (0.0, HOLD):
            rec = _cut_start(_cut_end(demo, HOLD - h1), HOLD - h0)
            taus.append(DMP.fit_trajectory(trim_rest(rec)[0]).tau)
    assert max(taus) - min(taus) < 0.3, taus
    # the correction: holds of h before finishing (the tail after the mark is trimmed)
    corr_taus = []
    for h in HOLDS:
        rec = _cut_end(corrective, HOLD - h)
        tail, _ = trim_rest(rec.slice(mark), start=False)  # as the workflow trims it
        corr_taus.append(correct(deficient, rec.slice(0, mark + tail.n_samples), mark_time).dmp.tau)
    assert max(corr_taus) - min(corr_taus) < 0.3, corr_taus
    assert tau_held == pytest.approx(corr_taus[-1], abs=0.05)  # the workflow did the same
