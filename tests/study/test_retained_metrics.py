"""The retained part's two measures against independent solutions: sample by sample
(``retained_change_mm``) and off the approved path (``retained_offpath_mm``)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from dmp_teach.dmp import Trajectory
from dmp_teach.study.metrics import retained_change_mm, retained_offpath_mm
from dmp_teach.workflow.junction import distance_to_path


class _TipIsTheJoints:
    """A robot whose peg tip is its three joint values (m): the paths are what the test
    writes."""

    def site_positions(self, q: np.ndarray, site: str) -> np.ndarray:
        assert site == "peg_tip"
        return np.asarray(q, dtype=float)


def _trajectory(points: np.ndarray, dt: float = 0.004) -> Trajectory:
    return Trajectory(t=dt * np.arange(len(points), dtype=np.float64), y=points)


def _brute_distance(p: np.ndarray, path: np.ndarray, per_segment: int = 2000) -> float:
    """Distance of ``p`` to the polyline ``path`` by sampling every segment densely."""
    s = np.linspace(0.0, 1.0, per_segment)[:, None]
    dense = np.vstack([a + s * (b - a) for a, b in itertools.pairwise(path)])
    return float(np.linalg.norm(dense - p, axis=1).min())


def test_distance_to_a_polyline_matches_dense_sampling() -> None:
    rng = np.random.default_rng(5)
    theta = np.linspace(0.0, np.pi, 400)  # a half circle of radius 0.2 m, 1.6 mm a segment
    path = np.column_stack([0.2 * np.cos(theta), 0.2 * np.sin(theta), 0.01 * theta])
    points = path[rng.integers(0, len(path), 50)] + rng.normal(0.0, 0.01, (50, 3))
    got = distance_to_path(points, path)
    want = np.array([_brute_distance(p, path) for p in points])
    assert got.shape == (50,)
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_distance_between_the_vertices_of_a_coarse_straight_path() -> None:
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    points = np.array([[0.5, 0.3, 0.0], [1.5, 0.0, -0.2], [-1.0, 0.0, 0.0], [2.0, 1.0, 0.0]])
    np.testing.assert_allclose(distance_to_path(points, path), [0.3, 0.2, 1.0, 1.0])


def _line(n: int, speed: float = 0.1, dt: float = 0.004) -> np.ndarray:
    x = speed * dt * np.arange(n)
    return np.column_stack([x, np.zeros(n), np.zeros(n)])


def test_a_retimed_motion_on_the_approved_path_changes_sample_by_sample_not_off_the_path() -> None:
    robot = _TipIsTheJoints()
    deficient = _trajectory(_line(1000))  # 0.4 m at 0.1 m/s
    cut = 800
    k = np.arange(1000)
    # the same line up to the cut's point, early and then slow (as the junction QP's velocity
    # condition times the blended part), then on as before
    x = np.where(k <= cut, deficient.y[cut, 0] * np.sin(0.5 * np.pi * k / cut), 0.4 * k / 1000)
    retimed = _trajectory(np.column_stack([x, np.zeros(1000), np.zeros(1000)]))
    by_sample = retained_change_mm(robot, retimed, deficient, cut)
    kk = np.arange(cut + 1)
    assert by_sample == pytest.approx(1e3 * np.abs(x[kk] - 0.4 * kk / 1000).max(), rel=1e-9)
    assert by_sample > 50.0
    assert retained_offpath_mm(robot, retimed, deficient, cut) < 1e-6
    # running ahead, past the retained part's end by the cut's sample, is off the retained
    # path by that much (along the line)
    ahead = 0.4 * np.sin(np.linspace(0.0, np.pi / 2, 1000))
    early = _trajectory(np.column_stack([ahead, np.zeros(1000), np.zeros(1000)]))
    assert retained_offpath_mm(robot, early, deficient, cut) == pytest.approx(
        1e3 * (ahead[cut] - deficient.y[cut, 0]), abs=1e-6
    )


def test_a_bump_beside_the_approved_path_is_its_height_off_the_path() -> None:
    robot = _TipIsTheJoints()
    line = _line(1000)
    deficient = _trajectory(line)
    bumped = line.copy()
    k = np.arange(1000)
    bumped[:, 1] = 0.007 * np.exp(-0.5 * ((k - 700) / 30.0) ** 2)  # 7 mm beside, at sample 700
    cut = 900
    assert retained_offpath_mm(robot, _trajectory(bumped), deficient, cut) == pytest.approx(
        7.0, abs=1e-6
    )
    # a bump after the cut is not in the retained part
    late = line.copy()
    late[:, 1] = 0.007 * np.exp(-0.5 * ((k - 980) / 5.0) ** 2)
    assert retained_offpath_mm(robot, _trajectory(late), deficient, cut) < 1e-3
