"""The "never comes near" guard is relative to the recording's own scale."""

from __future__ import annotations

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory, correct, suggest_mark
from dmp_teach.dmp.marks import default_max_gap
from dmp_teach.errors import CorrectionError
from tests.dmp.conftest import scenario_a_pair


def _scaled(traj: Trajectory, factor: float) -> Trajectory:
    return Trajectory(traj.t, traj.y * factor, traj.joint_names, traj.kind)


@pytest.mark.parametrize("factor", [1.0, 1000.0, 0.01])  # rad, "mm", a small part in "m"
def test_the_same_motion_in_any_unit_gets_the_same_verdicts(factor: float) -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=3)
    d, c = _scaled(deficient, factor), _scaled(corrective, factor)
    extent = float(np.linalg.norm(np.ptp(d.y, axis=0)))  # independent: the box diagonal
    assert default_max_gap(d) == pytest.approx(0.2 * extent)
    res = correct(d, c, mark)
    assert res.cut_index == correct(deficient, corrective, mark).cut_index
    assert suggest_mark(d, c).index == suggest_mark(deficient, corrective).index
    # a corrective recording offset by half the extent never comes near: refused in any unit
    far = Trajectory(c.t, c.y + 0.5 * extent, c.joint_names, "corrective")
    with pytest.raises(CorrectionError, match=r"20 % of the deficient trajectory's extent") as e:
        correct(d, far, mark)
    assert e.value.param == "max_gap" and "allow a larger max_gap" in str(e.value)
    # ... unless the caller allows it
    assert correct(d, far, mark, max_gap=extent).gap <= extent


def test_values_near_the_float_limit_are_one_clear_error() -> None:
    deficient, corrective, mark, _ = scenario_a_pair(n_dims=2)
    huge = Trajectory(corrective.t, corrective.y * 1e308, corrective.joint_names, "corrective")
    with pytest.raises(CorrectionError, match="beyond ±1e"):
        correct(deficient, huge, mark)  # was an IndexError in the "never near" message
    with pytest.raises(CorrectionError, match="beyond ±1e"):
        suggest_mark(_scaled(deficient, 1e307), _scaled(corrective, 1e307))
