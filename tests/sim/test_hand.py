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


def test_one_hand_target_is_the_sampled_one_bit_for_bit() -> None:
    """The lead-through asks the hand once a tick (``path(t)``); those bits must be the ones
    ``sample`` gives for the same single time (the study's results depend on them), tremor and
    all, and near the definition ``p0 + sum_i (p_{i+1} - p_i) s(u_i)`` plus the tremor."""
    from dmp_teach.sim.hand import TIP_TO_TCP, plan

    rng = np.random.default_rng(7)
    for k in (1, 3, 6):
        path = plan(rng, 2.5, rng.normal(0.0, 0.2, (k + 1, 3)), rng.uniform(0.3, 1.5, k))
        for t in path.t0 + rng.uniform(-0.2, path.end - path.t0 + 0.3, 40):
            pos, quat = path(t)
            row, quats = path.sample(np.array([t]))
            assert pos.tobytes() == row[0].tobytes() and quat.tobytes() == quats[0].tobytes()
            u = np.clip((t - path.t0 - path.starts) / path.durations, 0.0, 1.0)
            s = 10 * u**3 - 15 * u**4 + 6 * u**5
            a, f, ph, az, el = path.tremor.T
            dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)
            tremor = (a * np.sin(2 * np.pi * f * (t - path.t0) + ph)) @ dirs
            want = path.points[0] + s @ np.diff(path.points, axis=0) + tremor
            np.testing.assert_allclose(pos, want + np.array([0.0, 0.0, TIP_TO_TCP]), atol=1e-12)
