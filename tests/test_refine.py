"""The CMA-ES refinement: local convergence, Deb's ranking, the budget, distinct starts."""

import numpy as np
import pytest

from abc_traj.refine import cmaes, distinct_best


def rosenbrock(X):
    return (100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2).sum(axis=1)


def test_follows_a_narrow_curved_valley_to_the_optimum():
    result = cmaes(rosenbrock, [-1.0, 1.5, 0.5, 0.2], [(-2, 2)] * 4, max_evals=12_000, sigma0=0.1, rng=0)
    np.testing.assert_allclose(result.x, np.ones(4), atol=1e-4)
    assert result.fun < 1e-8 and result.nfev <= 12_000


def test_constrained_optimum_on_the_boundary_stays_feasible():
    # min x1 + x2 subject to x1² + x2² <= 1: optimum at −(1, 1)/√2 on the circle.
    def func(X):
        return X.sum(axis=1), np.maximum(0.0, (X**2).sum(axis=1) - 1.0)

    result = cmaes(func, [0.5, 0.5], [(-2, 2)] * 2, max_evals=3000, rng=1)
    assert result.feasible and result.violation == 0.0
    assert result.fun == pytest.approx(-np.sqrt(2), abs=1e-4)


def test_budget_bounds_and_seed():
    calls = []

    def func(X):
        calls.append(len(X))
        assert np.all((X >= -1) & (X <= 3))
        return (X**2).sum(axis=1)

    first = cmaes(func, [2.5, 2.5, 2.5], [(-1, 3)] * 3, max_evals=95, rng=4)
    assert first.nfev == sum(calls) <= 95
    again = cmaes(lambda X: (X**2).sum(axis=1), [2.5, 2.5, 2.5], [(-1, 3)] * 3, max_evals=95, rng=4)
    np.testing.assert_array_equal(first.x, again.x)
    with pytest.raises(ValueError, match="one generation"):
        cmaes(func, [0, 0, 0], [(-1, 3)] * 3, max_evals=3)


def test_distinct_best_skips_near_duplicates_in_debs_order():
    points = np.array([[0.0, 0.0], [0.05, 0.0], [1.0, 1.0], [2.0, 2.0], [5.0, 5.0]])
    values = np.array([1.0, 0.5, 2.0, 0.1, 0.0])
    violations = np.array([0.0, 0.0, 0.0, 0.0, 3.0])  # the last is infeasible: ranked last
    chosen = distinct_best(points, values, violations, [(0, 10), (0, 10)], count=3, min_distance=0.1)
    np.testing.assert_array_equal(chosen, [[2.0, 2.0], [0.05, 0.0], [1.0, 1.0]])
