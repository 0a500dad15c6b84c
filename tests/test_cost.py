"""Cost terms on motions whose values are known by hand."""

import numpy as np
import pytest

from abc_traj.motion.cost import (
    PAPER_TERMS,
    PAPER_WEIGHTS,
    combine,
    excess_torque,
    joint_travel,
    obstacle_factor,
    path_length,
)
from abc_traj.planning.problem import PlanningProblem

REACH = 0.6096
MASS, LENGTH, G = 0.175, 0.3048, 9.81
# The 2R waits at the start for 0.1 s, then turns stretched to the goal in 0.1 s.
WAIT_THEN_TURN = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])


@pytest.fixture(scope="module")
def free_2r(arm2):
    return PlanningProblem(arm2, (0, -REACH), (REACH, 0))


def test_joint_travel_counts_every_direction_change():
    q = np.array([[[0.0, 0.0], [0.5, -0.1], [1.0, 0.3], [0.2, 0.3]]])
    assert joint_travel(q)[0] == pytest.approx(0.5 + 0.5 + 0.8 + 0.1 + 0.4)


def test_monotone_single_joint_motion_travels_its_distance(free_2r):
    terms = free_2r.evaluate_batch(WAIT_THEN_TURN).terms
    assert terms.f_q[0] == pytest.approx(np.pi / 2, abs=1e-12)
    assert terms.t_T[0] == pytest.approx(0.2)


def test_path_length_of_the_stretched_turn_converges_to_the_arc(free_2r):
    arc = REACH * np.pi / 2
    errors = [arc - free_2r.evaluate_batch(WAIT_THEN_TURN, k).terms.f_c[0] for k in (10, 50, 200, 2000)]
    assert all(e >= 0 for e in errors)  # chords never exceed the arc
    assert errors == sorted(errors, reverse=True)
    assert errors[-1] < 1e-6


def test_path_length_of_a_straight_line():
    tip = np.stack([np.linspace(0, 3, 7), np.linspace(0, 4, 7)], axis=-1)[None]
    assert path_length(tip)[0] == pytest.approx(5.0)


def test_excess_torque_of_a_static_hold_with_low_limits(arm2):
    """The arm held horizontal: τ = gravity only, m g L (1/2 + 3/2) and m g L / 2."""
    still = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0])
    limits = np.array([1.0, 0.1])
    problem = PlanningProblem(arm2, start_q=[0, 0], goal_q=[0, 0], torque_limits_Nm=limits)
    evaluation = problem.evaluate_batch(still)
    shoulder, elbow = 2 * MASS * G * LENGTH, MASS * G * LENGTH / 2
    np.testing.assert_allclose(np.abs(evaluation.tau_Nm[0]), np.broadcast_to([shoulder, elbow], (99, 2)), atol=1e-9)
    assert evaluation.terms.f_ot[0] == pytest.approx((shoulder - 1.0) + (elbow - 0.1), abs=1e-9)
    # The constraint violation measures the same excess relative to each limit.
    assert evaluation.violation[0] == pytest.approx((shoulder - 1.0) / 1.0 + (elbow - 0.1) / 0.1, abs=1e-9)
    # No limit given (NaN) means no excess for that joint.
    assert excess_torque(evaluation.tau_Nm, np.array([np.nan, 0.1]))[0] == pytest.approx(elbow - 0.1)


def test_obstacle_factor_falls_as_penetration_grows():
    depth = np.linspace(0, 0.2, 50)
    factor = obstacle_factor(depth)
    assert factor[0] == 1.0
    assert np.all(np.diff(factor) < 0)
    assert obstacle_factor(0.01) == pytest.approx(1 / 2)  # κ = 100 / m


def test_weighted_sum_and_obstacle_division():
    values = {"f_ot": np.array([1.0]), "f_q": np.array([2.0]), "f_c": np.array([3.0]), "t_T": np.array([4.0])}
    terms = combine(values, np.array([0.02]), dict(zip(PAPER_TERMS, PAPER_WEIGHTS, strict=True)))
    assert terms.f_f[0] == pytest.approx(1 + 2 * 2 + 2 * 3 + 4)
    assert terms.f[0] == pytest.approx(terms.f_f[0] * 3)
    assert PAPER_WEIGHTS == (1, 2, 2, 1)


def test_known_optimum_of_the_free_2r(free_2r):
    """Wait for the shortest first segment, then turn stretched in the shortest last one."""
    terms = free_2r.evaluate_batch(WAIT_THEN_TURN).terms
    assert terms.f_ot[0] == 0.0
    assert terms.f[0] == pytest.approx(5.2565, abs=1e-4)
    # Moving any parameter off it, within bounds, costs more.
    rng = np.random.default_rng(0)
    lower, upper = free_2r.bounds.T
    for _ in range(200):
        x = np.clip(WAIT_THEN_TURN + rng.normal(0, 0.05, 6) * (upper - lower) / 10, lower, upper)
        if not np.allclose(x, WAIT_THEN_TURN):
            assert free_2r.fitness(x)[0] > terms.f[0]


def test_sampling_converges_on_the_default_case(free_2r):
    """At the known optimum and at sane motions (within the torque limits, under a turn of joint
    travel), f at K = 50 and at 4K agree to 0.5 %. Random decision vectors are mostly wild: a
    short quartic hands a large acceleration to a long quintic, which then swings through tens
    of radians, and such swings need more samples."""
    rng = np.random.default_rng(1)
    lower, upper = free_2r.bounds.T
    X = rng.uniform(lower, upper, (4000, 6))
    terms = free_2r.evaluate_batch(X).terms
    X = np.vstack([WAIT_THEN_TURN, X[(terms.f_ot == 0) & (terms.f_q < 2 * np.pi)][:40]])
    assert len(X) > 20
    coarse = free_2r.evaluate_batch(X, 50).terms.f
    fine = free_2r.evaluate_batch(X, 200).terms.f
    assert np.all(np.abs(fine - coarse) / fine < 0.005)
