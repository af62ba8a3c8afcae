"""The correction of a Cartesian DMP in task space (dmp_teach.dmp.cartesian_junction).

Against independent pieces: the cut from the pose distance computed with scipy's rotations,
the smoothing QP re-solved by the joint engine's own banded solver on tangent coordinates
computed by scipy (``Rotation.as_rotvec`` of ``R R_j^-1``), and the joint engine's retained-part
guarantees (the start and every sample more than the blend before the cut unchanged, bit for
bit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dmp_teach.dmp import CARTESIAN_FORMULATION, CartesianDMP, Trajectory, correct
from dmp_teach.dmp import quaternion as quat
from dmp_teach.dmp.cartesian_pose import DEFAULT_ROTATION_WEIGHT
from dmp_teach.dmp.junction import DEFAULT_BLEND_TIME, blend_window, default_lam, smooth_junction
from dmp_teach.errors import InvalidParameters
from tests.dmp.cartesian_data import pose_pair

H = 0.004


def _rot(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(q, scalar_first=True)


@pytest.fixture(scope="module")
def pair() -> tuple[Trajectory, Trajectory, float]:
    return pose_pair()


def _tangent(poses: np.ndarray, base: np.ndarray) -> np.ndarray:
    """``[p, rho * rotvec(R R_j^-1)]`` by scipy."""
    rel = (_rot(poses[:, 3:]) * _rot(base).inv()).as_rotvec()
    return np.column_stack([poses[:, :3], DEFAULT_ROTATION_WEIGHT * rel])


def test_cut_and_blend_in_task_space(pair: tuple[Trajectory, Trajectory, float]) -> None:
    deficient, corrective, mark = pair
    res = correct(deficient, corrective, mark, formulation=CARTESIAN_FORMULATION)
    # the cut: argmin of the pose distance to y_cr[0] (scipy's geodesic angle)
    y_cr0 = corrective.y[res.mark_index]
    dp = np.linalg.norm(deficient.y[:, :3] - y_cr0[:3], axis=1)
    theta = (_rot(deficient.y[:, 3:]).inv() * _rot(y_cr0[3:])).magnitude()
    dist = np.sqrt(dp**2 + (DEFAULT_ROTATION_WEIGHT * theta) ** 2)
    assert res.cut_index == int(np.argmin(dist)) and abs(res.cut_index - 2000) <= 3
    assert res.gap == pytest.approx(float(dist.min()), abs=1e-12)
    np.testing.assert_array_equal(res.y_cr[0], y_cr0)  # the recorded sample, as it is
    # retained-part guarantees: the start and every sample more than the blend before the cut
    # are the recorded poses, bit for bit; the blend reaches back at most 0.5 s
    kept = deficient.t[: res.cut_index + 1] < res.cut_time - DEFAULT_BLEND_TIME
    assert kept.sum() > 1800
    np.testing.assert_array_equal(res.y_m[kept], deficient.y[: res.cut_index + 1][kept])
    np.testing.assert_array_equal(res.merged.y[0], deficient.y[0])
    assert not np.array_equal(res.y_m[-3], res.y_dr[-3])  # the blend did move the junction
    # on the sphere: unit quaternions, sign-continuous, ending at the corrective recording
    q = res.merged.y[:, 3:]
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-9
    assert np.min(np.sum(q[1:] * q[:-1], axis=1)) > 0
    assert quat.angle(res.merged.y[-1, 3:], corrective.y[-1, 3:]) < 1e-12
    # the QP in the tangent space at the junction: the engine's banded solver on scipy's
    # coordinates gives the same blend, and the junction's position and step are the
    # corrective ones there
    base = y_cr0[3:]
    c_dr = _tangent(res.y_dr, base)
    c_cr = _tangent(res.y_cr[:2], base)
    window = blend_window(DEFAULT_BLEND_TIME, H)
    lam = default_lam(H, (window + 1) * H)
    assert res.lam == pytest.approx(lam)
    expected = smooth_junction(c_dr, c_cr[0], c_cr[1] - c_cr[0], lam, window)
    np.testing.assert_allclose(_tangent(res.y_m, base), expected, atol=1e-10)
    got = _tangent(res.merged.y[res.cut_index - 1 : res.cut_index + 2], base)
    np.testing.assert_allclose(got[2] - got[1], got[1] - got[0], atol=1e-10)
    # the refit is Cartesian and reproduces the merged motion
    assert isinstance(res.dmp, CartesianDMP)
    ro = res.dmp.rollout()
    n = min(ro.n_samples, res.merged.n_samples)
    assert np.sqrt(np.mean((ro.y[:n, :3] - res.merged.y[:n, :3]) ** 2)) < 2e-4
    assert np.sqrt(np.mean(quat.angle(ro.y[:n, 3:], res.merged.y[:n, 3:]) ** 2)) < 2e-3


def test_whole_part_and_suggested_mark(pair: tuple[Trajectory, Trajectory, float]) -> None:
    deficient, corrective, _ = pair
    res = correct(deficient, corrective, None, formulation=CARTESIAN_FORMULATION, blend=math.inf)
    # where the backward motion along the deficient one ends (in the chart's coordinates)
    assert res.suggestion is not None and abs(res.suggestion.deficient_index - 2000) <= 5
    assert abs(res.mark_index - 399) <= 15
    assert math.isinf(res.blend)
    q = res.merged.y[:, 3:]
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-9
    assert np.min(np.sum(q[1:] * q[:-1], axis=1)) > 0


def test_joint_limits_are_refused_for_poses(pair: tuple[Trajectory, Trajectory, float]) -> None:
    deficient, corrective, mark = pair
    with pytest.raises(InvalidParameters, match="do not apply to a correction of poses"):
        correct(
            deficient,
            corrective,
            mark,
            formulation=CARTESIAN_FORMULATION,
            position_limits=(-np.ones(7), np.ones(7)),
        )


def test_a_corrective_recording_at_another_rate_is_resampled_on_the_sphere(
    pair: tuple[Trajectory, Trajectory, float],
) -> None:
    deficient, corrective, mark = pair
    every = np.arange(0, corrective.n_samples, 2)  # 125 Hz
    slow = Trajectory(corrective.t[every], corrective.y[every], corrective.joint_names)
    res = correct(deficient, slow, mark, formulation=CARTESIAN_FORMULATION)
    assert res.y_cr.shape[0] == round((slow.t[-1] - res.mark_time) / 0.004) + 1
    np.testing.assert_array_equal(res.y_cr[0], slow.y[res.mark_index])
    np.testing.assert_array_equal(res.merged.y[-1, :3], slow.y[-1, :3])
    assert quat.angle(res.merged.y[-1, 3:], slow.y[-1, 3:]) < 1e-15
    q = res.merged.y[:, 3:]
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-9
    assert np.min(np.sum(q[1:] * q[:-1], axis=1)) > 0
    # the spline in the tangent chart passes through the recorded samples (every other one)
    knots = slow.y[res.mark_index :]
    np.testing.assert_allclose(res.y_cr[::2, :3], knots[:, :3], atol=1e-12)
    assert quat.angle(res.y_cr[::2, 3:], knots[:, 3:]).max() < 1e-9
