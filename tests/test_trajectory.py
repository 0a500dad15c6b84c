"""Via-point trajectories: boundary conditions, continuity, rest at both ends, batching."""

import numpy as np
import pytest
from numpy.polynomial import polynomial as P

from abc_traj.motion.trajectory import ViaPointTrajectory, between_samples_range


def random_batch(rng, batch=6, mp=3, n=2):
    q_start = rng.uniform(-np.pi, np.pi, (batch, n))
    via_q = rng.uniform(-np.pi, np.pi, (batch, mp, n))
    via_qd = rng.uniform(-np.pi / 4, np.pi / 4, (batch, mp, n))
    q_goal = rng.uniform(-np.pi, np.pi, (batch, n))
    times = rng.uniform(0.1, 8.0, (batch, mp + 1))
    return q_start, via_q, via_qd, q_goal, times


@pytest.fixture
def batch():
    args = random_batch(np.random.default_rng(0))
    return args, ViaPointTrajectory.from_via_points(*args)


def derivatives_at(coefficients, t):
    """Value, first and second derivative of a polynomial (numpy's own polynomial code)."""
    return (
        P.polyval(t, coefficients),
        P.polyval(t, P.polyder(coefficients)),
        P.polyval(t, P.polyder(coefficients, 2)),
    )


def test_each_segment_meets_its_boundary_values(batch):
    (q_start, via_q, via_qd, q_goal, times), traj = batch
    batch_size, mp, n = via_q.shape
    for b in range(batch_size):
        for j in range(n):
            knots = np.concatenate([[q_start[b, j]], via_q[b, :, j], [q_goal[b, j]]])
            knot_velocities = np.concatenate([[0.0], via_qd[b, :, j], [0.0]])
            previous_acceleration = 0.0
            for s in range(mp + 1):
                c = traj.coefficients[b, s, j]
                start, end = derivatives_at(c, 0.0), derivatives_at(c, times[b, s])
                assert start[0] == pytest.approx(knots[s], abs=1e-9)
                assert start[1] == pytest.approx(knot_velocities[s], abs=1e-9)
                assert start[2] == pytest.approx(previous_acceleration, abs=1e-7)
                assert end[0] == pytest.approx(knots[s + 1], abs=1e-8)
                assert end[1] == pytest.approx(knot_velocities[s + 1], abs=1e-8)
                previous_acceleration = end[2]
                if s < mp:
                    assert c[5] == 0.0  # quartic
            assert previous_acceleration == pytest.approx(0.0, abs=1e-7)  # ends at rest


def test_motion_starts_and_ends_at_rest(batch):
    (q_start, _, _, q_goal, _), traj = batch
    samples = traj.sample(20)
    np.testing.assert_allclose(samples.q[:, 0], q_start, atol=1e-12)
    np.testing.assert_allclose(samples.q[:, -1], q_goal, atol=1e-8)
    for rate in (samples.qd, samples.qdd):
        np.testing.assert_allclose(rate[:, 0], 0.0, atol=1e-9)
        np.testing.assert_allclose(rate[:, -1], 0.0, atol=1e-7)
    np.testing.assert_allclose(samples.t[:, -1], traj.duration_s, rtol=1e-12)


def test_continuity_at_via_points_by_finite_differences(batch):
    _, traj = batch
    eps = 1e-9
    boundaries = np.cumsum(traj.segment_times_s, axis=1)[:, :-1]  # (B, mp)
    for offset in range(boundaries.shape[1]):
        t = boundaries[:, offset : offset + 1]
        before = traj.evaluate(t - eps)
        after = traj.evaluate(t + eps)
        for left, right in zip(before, after, strict=True):
            # Rounding in the polynomial evaluation is ~1e-5 here; a real jump would be far larger.
            np.testing.assert_allclose(left, right, rtol=1e-6, atol=1e-4)
    # And the derivatives are what finite differences of q say they are, everywhere.
    eps = 1e-6
    t = np.linspace(0.0, traj.duration_s.min(), 400)[1:-1]
    q_minus, qd_minus, _ = traj.evaluate(t - eps)
    q_plus, qd_plus, _ = traj.evaluate(t + eps)
    _, qd, qdd = traj.evaluate(t)
    np.testing.assert_allclose((q_plus - q_minus) / (2 * eps), qd, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose((qd_plus - qd_minus) / (2 * eps), qdd, rtol=1e-5, atol=1e-3)


def test_sampling_layout_and_shared_end_points(batch):
    (_, via_q, _, _, _), traj = batch
    k = 11
    samples = traj.sample(k)
    batch_size, mp, n = via_q.shape
    assert samples.q.shape == (batch_size, (mp + 1) * (k - 1) + 1, n)
    assert np.all(np.diff(samples.t, axis=1) > 0)
    # Every via point appears once, at the end of its segment.
    for s in range(mp):
        np.testing.assert_allclose(samples.q[:, (s + 1) * (k - 1)], via_q[:, s], atol=1e-9)
    # Sampling and evaluation at the sample times agree.
    for b in range(batch_size):
        q, qd, qdd = traj[b].evaluate(samples.t[b])
        np.testing.assert_allclose(q[0], samples.q[b], atol=1e-9)
        np.testing.assert_allclose(qd[0], samples.qd[b], atol=1e-9)
        np.testing.assert_allclose(qdd[0], samples.qdd[b], atol=1e-8)


def test_batched_and_one_at_a_time_agree():
    q_start, via_q, via_qd, q_goal, times = random_batch(np.random.default_rng(1), batch=5, mp=2, n=3)
    batched = ViaPointTrajectory.from_via_points(q_start, via_q, via_qd, q_goal, times).sample(15)
    for b in range(5):
        single = ViaPointTrajectory.from_via_points(
            q_start[b], via_q[b : b + 1], via_qd[b : b + 1], q_goal[b], times[b : b + 1]
        ).sample(15)
        for name in ("t", "q", "qd", "qdd"):
            np.testing.assert_allclose(getattr(single, name)[0], getattr(batched, name)[b], rtol=1e-12, atol=1e-12)


def test_evaluation_outside_the_motion_is_at_rest(batch):
    (q_start, _, _, q_goal, _), traj = batch
    q, qd, qdd = traj.evaluate(np.array([-1.0, 1e3]))
    np.testing.assert_allclose(q[:, 0], q_start, atol=1e-12)
    np.testing.assert_allclose(q[:, 1], q_goal, atol=1e-8)
    np.testing.assert_allclose(qd[:, 1], 0.0, atol=1e-7)


def test_bad_arguments_raise():
    q_start, via_q, via_qd, q_goal, times = random_batch(np.random.default_rng(2), batch=2, mp=1)
    with pytest.raises(ValueError, match="positive"):
        ViaPointTrajectory.from_via_points(q_start, via_q, via_qd, q_goal, np.array([[1.0, 0.0], [1, 1]]))
    with pytest.raises(ValueError, match="shape"):
        ViaPointTrajectory.from_via_points(q_start, via_q, via_qd[:, :, :1], q_goal, times)
    with pytest.raises(ValueError, match="at least 2"):
        ViaPointTrajectory.from_via_points(q_start, via_q, via_qd, q_goal, times).sample(1)


def test_range_between_samples_is_exact_for_a_cubic():
    # q = t³ − t on [0, 1]: q(0) = q(1) = 0, q̇(0) = −1, q̇(1) = 2; lowest at t = 1/√3, −2/(3√3).
    q, qd = np.array([[[0.0], [0.0]]]), np.array([[[-1.0], [2.0]]])
    low, high = between_samples_range(q, qd, np.array([[1.0]]))
    assert low[0, 0, 0] == pytest.approx(-2 / (3 * np.sqrt(3)), abs=1e-15) and high[0, 0, 0] == 0.0
    # Rising straight through: the ends are the extremes, on an interval of any length.
    low, high = between_samples_range(np.array([[[0.0], [2.0]]]), np.array([[[4.0], [4.0]]]), np.array([[0.5]]))
    assert (low[0, 0, 0], high[0, 0, 0]) == (0.0, 2.0)


def test_range_between_samples_holds_the_motion_within_the_cubics_error(batch):
    _, trajectory = batch
    samples = trajectory.sample(50)
    steps = np.diff(samples.t, axis=1)
    low, high = between_samples_range(samples.q, samples.qd, steps)
    fine = trajectory.sample(50 * 40 - 39)  # 40 points per interval of the coarse grid
    q = fine.q[:, :-1].reshape(low.shape[0], low.shape[1], 40, -1)
    q = np.concatenate([q, samples.q[:, 1:, None]], axis=2)  # each interval with both of its ends
    # Hermite's error: h⁴/384 · max|q⁗|, with q⁗ = 24 a4 + 120 a5 t linear over each segment.
    a4, a5, T = trajectory.coefficients[..., 4], trajectory.coefficients[..., 5], trajectory.segment_times_s
    fourth = np.maximum(np.abs(24 * a4), np.abs(24 * a4 + 120 * a5 * T[..., None]))  # (B, S, n)
    error = steps[..., None] ** 4 / 384 * np.repeat(fourth, 49, axis=1) + 1e-12
    assert np.all(q.min(axis=2) >= low - error) and np.all(q.max(axis=2) <= high + error)
    # and a turn between the samples is found, not only the samples' own range
    turns = q.min(axis=2) < np.minimum(samples.q[:, :-1], samples.q[:, 1:]) - 1e-3
    assert turns.any()
    ends = np.minimum(samples.q[:, :-1], samples.q[:, 1:])
    np.testing.assert_array_less((low - q.min(axis=2))[turns], 0.01 * (ends - q.min(axis=2))[turns])
