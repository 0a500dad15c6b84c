"""The constraints, one module each: checked on the rest-to-rest quintic's closed form, against the
compiled evaluation, and as they show in a plan's report and result.json."""

import numpy as np
import pytest

from abc_traj.motion.constraints import VelocityLimits, broken_intervals
from abc_traj.planning.problem import PlanningProblem

REACH_2R = 0.6096
# The first segment waits at the start (a quartic from rest to the same angle at rest is constant);
# the last is the rest-to-rest quintic of the shoulder over Δq = π/2 in T = 0.1 s, whose speed is
# Δq/T · 30 s²(1 − s)² for s = (t − 0.1)/T: at most 15/8 · Δq/T at s = 1/2.
WAIT_THEN_TURN = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])
PEAK_RAD_S = 15 / 8 * (np.pi / 2) / 0.1


def _crossing_s(limit_rad_s: float) -> tuple[float, float]:
    """The times where the quintic's speed passes ``limit_rad_s``: 30 u²(1 − u)² = limit·T/Δq."""
    product = np.sqrt(limit_rad_s * 0.1 / (np.pi / 2) / 30)  # u (1 − u)
    u = (1 - np.sqrt(1 - 4 * product)) / 2
    return 0.1 + 0.1 * u, 0.1 + 0.1 * (1 - u)


@pytest.fixture(scope="module")
def turn(arm2):
    return PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))


def test_the_urdfs_velocity_limits_are_kept_by_default_and_can_be_left_out(arm2, turn):
    np.testing.assert_array_equal(arm2.velocity_limits_rad_s, [10.0, 10.0])  # robots/planar_2r.urdf
    assert any(isinstance(c, VelocityLimits) for c in turn.constraints)
    free = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    assert not any(isinstance(c, VelocityLimits) for c in free.constraints)
    assert free.evaluate_batch(WAIT_THEN_TURN).violation[0] == 0
    with pytest.raises(ValueError, match="velocity limits need 2 positive numbers"):
        PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s=(10.0, -1.0))


def test_the_velocity_excess_is_the_quintics_peak_over_the_limit(turn):
    solution = turn.decode(WAIT_THEN_TURN)
    assert solution.peak_velocity_rad_s[0] == pytest.approx(PEAK_RAD_S, rel=1e-9)  # the middle is a sample
    assert solution.peak_velocity_rad_s[1] == pytest.approx(0.0, abs=1e-12)
    # the violation is the peak's relative excess at the samples of the optimisation: 50 a segment,
    # so the fastest are at u = 24/49 and 25/49, where u (1 − u) = 600/2401
    sampled_peak = (np.pi / 2) / 0.1 * 30 * (600 / 2401) ** 2
    assert turn.evaluate_batch(WAIT_THEN_TURN).violation[0] == pytest.approx((sampled_peak - 10) / 10, rel=1e-9)
    assert turn.dense_excess(WAIT_THEN_TURN)[0] == pytest.approx((PEAK_RAD_S - 10) / 10, rel=1e-9)


def test_a_broken_velocity_limit_is_reported_with_the_interval_where_it_is_broken(turn):
    (broken,) = turn.decode(WAIT_THEN_TURN).infeasibility
    assert broken["constraint"] == "velocity" and broken["where"] == "joint shoulder"
    assert broken["unit"] == "rad/s" and broken["limit"] == 10.0
    assert broken["amount"] == pytest.approx(PEAK_RAD_S - 10, rel=1e-9)
    assert broken["time_s"] == pytest.approx(0.15, abs=1e-12)
    (interval,) = broken["intervals"]
    start, end = _crossing_s(10.0)
    step = 0.1 / (turn.dense_samples_per_segment - 1)  # the interval is placed to the dense samples
    assert start <= interval["start_s"] < start + step and end - step < interval["end_s"] <= end
    assert interval["worst_s"] == broken["time_s"] and interval["amount"] == broken["amount"]


def test_a_slower_timing_keeps_the_limit_as_velocities_scale_with_one_over_the_stretch(turn):
    excess = turn.dense_excess(turn.time_scaled(WAIT_THEN_TURN, np.array([2.0, 2.9, 3.0])))
    np.testing.assert_allclose(excess, np.maximum(PEAK_RAD_S / np.array([2.0, 2.9, 3.0]) / 10 - 1, 0), rtol=1e-9)
    assert excess[0] > 0 and excess[1] > 0 and excess[2] == 0  # the peak 29.45 rad/s over 3 is 9.82


def test_velocity_slacks_hold_exactly_where_the_excess_is_zero(turn):
    rng = np.random.default_rng(4)
    X = rng.uniform(turn.bounds[:, 0], turn.bounds[:, 1], size=(64, turn.dim))
    evaluation = turn.evaluate_batch(X)
    (speed,) = [c for c in turn.constraints if isinstance(c, VelocityLimits)]
    excess, slacks = speed.excess(evaluation), speed.slacks(evaluation)
    assert 0 < np.count_nonzero(excess) < len(X)  # both kinds in the batch
    np.testing.assert_array_equal(excess == 0, slacks.min(axis=1) >= 0)


def test_the_compiled_evaluation_counts_the_velocity_limits_as_numpy_does(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)],
                              velocity_limits_rad_s=(3.0, np.nan))
    rng = np.random.default_rng(5)
    X = rng.uniform(problem.bounds[:, 0], problem.bounds[:, 1], size=(200, problem.dim))
    f, violation = problem.evaluate(X)
    reference = problem.evaluate_batch(X)
    assert problem.fused
    np.testing.assert_allclose(f, reference.terms.f, rtol=1e-9)  # rounding, as tests/test_fused.py says
    np.testing.assert_allclose(violation, reference.violation, rtol=1e-9, atol=1e-12)
    (speed,) = [c for c in problem.constraints if isinstance(c, VelocityLimits)]
    assert np.count_nonzero(speed.excess(reference)) > 20  # the limit of 3 rad/s matters here


def test_broken_intervals_are_the_runs_above_the_tolerance():
    t = np.linspace(0.0, 1.0, 11)
    over = np.array([0, 2, 3, 0, 0, -1, 1e-10, 5, 5, 1, 0], float)
    runs = broken_intervals(t, over, tolerance=1e-9)
    assert [(r["start_s"], r["end_s"], r["worst_s"], r["amount"]) for r in runs] == [
        (t[1], t[2], t[2], 3.0), (t[7], t[9], t[7], 5.0)]
    assert broken_intervals(t, np.zeros(11)) == []
    assert broken_intervals(t[:1], np.ones(1))[0]["start_s"] == 0.0
