"""The one minimum-jerk profile (``dmp_teach.dmp.profiles.min_jerk``) and the hand paths on it."""

from __future__ import annotations

import numpy as np

from dmp_teach.dmp.profiles import min_jerk
from dmp_teach.sim.hand import HandPath


def test_min_jerk_is_the_quintic_with_rest_at_both_ends() -> None:
    u = np.linspace(0.0, 1.0, 2001)
    s = min_jerk(u)
    # independent: the quintic through s(0)=0, s(1)=1 with s', s'' = 0 at both ends
    a = np.linalg.solve(
        np.array(
            [
                [0, 0, 0, 0, 0, 1],
                [1, 1, 1, 1, 1, 1],
                [0, 0, 0, 0, 1, 0],
                [5, 4, 3, 2, 1, 0],
                [0, 0, 0, 2, 0, 0],
                [20, 12, 6, 2, 0, 0],
            ],
            dtype=float,
        ),
        np.array([0, 1, 0, 0, 0, 0], dtype=float),
    )
    np.testing.assert_allclose(s, np.polyval(a, u), atol=1e-12)
    np.testing.assert_allclose(s + s[::-1], 1.0, atol=1e-12)  # point symmetric about u = 1/2
    assert min_jerk(-0.5) == 0.0 and min_jerk(1.5) == 1.0  # clipped outside [0, 1]
    assert min_jerk(np.zeros((2, 3))).shape == (2, 3)


def test_hand_path_starts_and_ends_at_its_via_points() -> None:
    pts = np.array([[0.3, 0.0, 0.2], [0.3, 0.1, 0.2], [0.3, 0.1, 0.1]])
    path = HandPath(1.0, pts, np.array([0.0, 0.5]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(path.tip(1.0), pts[0])
    np.testing.assert_allclose(path.tip(path.end), pts[-1])
    assert path.end == 2.5
