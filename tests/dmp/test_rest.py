"""trim_rest: only the rest at the ends goes, with a margin; checked against analytic motions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmp_teach.dmp import DMP, RestTrim, Trajectory, trim_rest
from dmp_teach.dmp.rest import (
    RANGE_WINDOW,
    REST_MARGIN,
    REST_RANGE,
    REST_SPEED,
    REST_WINDOW,
    joint_speed,
)
from dmp_teach.errors import InvalidParameters

RATE = 250.0


def padded_min_jerk(
    rest0: float, motion: float, rest1: float, amp: np.ndarray, *, noise: float = 0.0, seed: int = 0
) -> tuple[Trajectory, float, float]:
    """Rest, a minimum-jerk motion of ``amp`` (n_dims,) rad lasting ``motion`` s, rest.

    Returns the trajectory and the motion's start and end times.
    """
    n = round((rest0 + motion + rest1) * RATE) + 1
    t = np.arange(n) / RATE
    u = np.clip((t - rest0) / motion, 0.0, 1.0)[:, None]
    y = 0.3 + amp[None, :] * (10 * u**3 - 15 * u**4 + 6 * u**5)
    if noise:
        y = y + np.random.default_rng(seed).normal(0.0, noise, y.shape)
    return Trajectory(t, y), rest0, rest0 + motion


def true_speed(t: np.ndarray, t_a: float, t_b: float, amp: np.ndarray) -> np.ndarray:
    """Analytic max_j |dy_j/dt| of the padded minimum-jerk motion."""
    u = np.clip((t - t_a) / (t_b - t_a), 0.0, 1.0)
    return np.max(np.abs(amp)) / (t_b - t_a) * 30 * u**2 * (1 - u) ** 2


def test_rest_at_both_ends_is_trimmed_to_the_margin() -> None:
    amp = np.array([0.8, -0.4, 0.2])
    traj, t_a, t_b = padded_min_jerk(3.0, 2.0, 2.5, amp, noise=1e-4)
    out, info = trim_rest(traj)
    assert isinstance(info, RestTrim) and info.moving and info.changed
    # where the true speed exceeds the threshold, everything is kept
    v = true_speed(traj.t, t_a, t_b, amp)
    fast = traj.t[v > REST_SPEED]
    assert out.t[0] <= fast[0] and out.t[-1] >= fast[-1]
    # and no more than the margin (+ half the smoothing window, which widens the motion) of rest
    slack = REST_MARGIN + REST_WINDOW / 2 + 2 / RATE
    assert out.t[0] >= fast[0] - slack and out.t[-1] <= fast[-1] + slack
    assert info.trimmed_start_s == pytest.approx(out.t[0], abs=1e-12)
    assert info.trimmed_end_s == pytest.approx(traj.t[-1] - out.t[-1], abs=1e-12)
    assert 2.4 < info.trimmed_start_s < 3.0 and 1.9 < info.trimmed_end_s < 2.5
    # a plain slice: same timestamps, samples, joints and kind
    np.testing.assert_array_equal(out.t, traj.t[info.start : info.stop])
    np.testing.assert_array_equal(out.y, traj.y[info.start : info.stop])
    assert out.joint_names == traj.joint_names and out.kind == traj.kind
    assert info.describe() == (
        f"trimmed {info.trimmed_start_s:.1f} s of rest at the start and "
        f"{info.trimmed_end_s:.1f} s at the end"
    )


def test_trimming_shortens_tau_and_keeps_the_start_and_goal() -> None:
    amp = np.array([0.6, 0.3])
    traj, _, _ = padded_min_jerk(1.5, 2.0, 4.0, amp, noise=5e-5)
    out, _ = trim_rest(traj)
    full = DMP.fit_trajectory(traj)
    short = DMP.fit_trajectory(out)
    assert full.tau == pytest.approx(7.5, abs=1e-9)
    assert short.tau < 2.9
    np.testing.assert_allclose(short.goal, full.goal, atol=1e-3)
    np.testing.assert_allclose(short.y0, full.y0, atol=1e-3)


def test_a_pause_in_the_middle_is_kept() -> None:
    t = np.arange(round(7.0 * RATE) + 1) / RATE
    u1 = np.clip((t - 1.0) / 1.5, 0, 1)
    u2 = np.clip((t - 4.5) / 1.5, 0, 1)  # 2 s pause between the two motions
    s = lambda u: 10 * u**3 - 15 * u**4 + 6 * u**5  # noqa: E731
    traj = Trajectory(t, (0.5 * s(u1) - 0.3 * s(u2))[:, None])
    out, info = trim_rest(traj)
    assert out.t[0] < 1.0 and out.t[-1] > 6.0
    assert np.all(np.diff(out.t) < 1.5 / RATE)  # contiguous: nothing cut out of the middle
    assert info.trimmed_start_s > 0.5 and info.trimmed_end_s > 0.5


def test_only_the_asked_end_is_trimmed() -> None:
    traj, _, _ = padded_min_jerk(2.0, 1.0, 2.0, np.array([0.5, 0.5]))
    tail, info = trim_rest(traj, start=False)
    assert info.start == 0 and tail.t[0] == traj.t[0] and info.trimmed_end_s > 1.5
    assert info.describe().endswith("s of rest at the end")
    _, info = trim_rest(traj, end=False)
    assert info.stop == traj.n_samples and info.trimmed_start_s > 1.5
    assert info.describe().endswith("s of rest at the start")


def test_no_motion_short_recordings_and_bad_options() -> None:
    still = Trajectory(np.arange(500) / RATE, np.full((500, 2), 0.2))
    out, info = trim_rest(still)
    assert out is still and not info.moving and not info.changed
    assert "nothing trimmed" in info.describe()
    short = Trajectory(np.arange(6) / RATE, np.linspace(0, 1, 6)[:, None])
    out, info = trim_rest(short)
    assert out is short and not info.changed
    moving, _, _ = padded_min_jerk(0.0, 2.0, 0.0, np.array([1.0]))
    out, info = trim_rest(moving)
    assert out is moving and info.moving and info.describe() == "no rest to trim"
    for bad in ({"speed_threshold": -1.0}, {"margin": float("nan")}, {"min_samples": 1}):
        with pytest.raises(InvalidParameters):
            trim_rest(moving, **bad)  # type: ignore[arg-type]


def test_a_held_arm_swaying_faster_than_the_speed_threshold_is_rest() -> None:
    """1 Hz sway of ±10 mrad (0.063 rad/s peak, above REST_SPEED) after a motion: rest."""
    amp = np.array([0.6, -0.3])
    traj, _, t_b = padded_min_jerk(1.0, 2.0, 8.0, amp, noise=1e-4)
    sway = 0.010 * np.sin(2 * np.pi * 1.0 * np.clip(traj.t - t_b, 0, None))[:, None]
    held = Trajectory(traj.t, traj.y + sway)
    assert joint_speed(held)[held.t > t_b + 1].max() > REST_SPEED  # the old rule saw motion
    out, info = trim_rest(held)
    assert out.t[-1] <= t_b + REST_MARGIN + RANGE_WINDOW / 2 + 0.05
    assert info.trimmed_end_s > 7.0
    # without the range test, the sway would have been kept as motion
    _, old = trim_rest(held, range_threshold=0.0)
    assert old.trimmed_end_s < 0.5


def test_never_fewer_than_min_samples() -> None:
    # a blip of motion much shorter than min_samples, with no margin
    traj, _, _ = padded_min_jerk(1.0, 0.02, 1.0, np.array([0.05]))
    out, info = trim_rest(traj, margin=0.0, window=0.0, min_samples=40)
    assert out.n_samples == 40 and info.moving
    v = joint_speed(traj, 0.0)
    k = np.flatnonzero(v > REST_SPEED)
    assert info.start <= k[0] and info.stop > k[-1]


def test_jittery_timestamps() -> None:
    amp = np.array([0.7, -0.2])
    traj, _, _ = padded_min_jerk(2.0, 2.0, 2.0, amp, noise=5e-5)
    rng = np.random.default_rng(4)
    t = traj.t + rng.uniform(-0.3, 0.3, traj.n_samples) / RATE
    jit = Trajectory(t, traj.y)
    out, info = trim_rest(jit)
    np.testing.assert_array_equal(out.t, t[info.start : info.stop])
    assert 1.5 < info.trimmed_start_s < 2.0 and 1.5 < info.trimmed_end_s < 2.0


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.0, 4.0),
    st.floats(0.3, 4.0),
    st.floats(0.0, 4.0),
    st.lists(st.floats(-1.5, 1.5), min_size=1, max_size=7),
    st.floats(0.01, 0.2),
    st.floats(0.0, 0.5),
    st.integers(0, 2**31 - 1),
)
def test_properties(
    rest0: float,
    motion: float,
    rest1: float,
    amp_list: list[float],
    threshold: float,
    margin: float,
    seed: int,
) -> None:
    amp = np.array(amp_list)
    traj, t_a, t_b = padded_min_jerk(rest0, motion, rest1, amp, noise=2e-5, seed=seed)
    out, info = trim_rest(traj, speed_threshold=threshold, margin=margin)
    n = traj.n_samples
    assert 0 <= info.start < info.stop <= n
    assert out.n_samples == info.stop - info.start >= min(n, 10)
    np.testing.assert_array_equal(out.t, traj.t[info.start : info.stop])
    np.testing.assert_array_equal(out.y, traj.y[info.start : info.stop])
    # every sample whose smoothed speed exceeds the threshold while the positions span more
    # than REST_RANGE over the centred RANGE_WINDOW (computed here sample by sample) is kept ...
    v = joint_speed(traj)
    half = round(RANGE_WINDOW / traj.sample_period) // 2
    span = np.array(
        [np.ptp(traj.y[max(k - half, 0) : k + half + 1], axis=0).max() for k in range(n)]
    )
    moving = np.flatnonzero((v > threshold) & (span > REST_RANGE))
    assert info.moving == bool(moving.size)
    if moving.size:
        assert info.start <= moving[0] and info.stop > moving[-1]
        # ... with at most `margin` of rest before and after it
        if out.n_samples > 10:
            assert traj.t[moving[0]] - out.t[0] <= margin + 1.5 / RATE
            assert out.t[-1] - traj.t[moving[-1]] <= margin + 1.5 / RATE
    # ... and where the true motion is clearly faster than the threshold, nothing is cut
    # (a motion smaller than REST_RANGE is a held arm's sway: rest)
    fast = np.flatnonzero(
        (true_speed(traj.t, t_a, t_b, amp) > 1.5 * threshold + 0.01) & (span > 1.5 * REST_RANGE)
    )
    if fast.size:
        assert info.start <= fast[0] and info.stop > fast[-1]
