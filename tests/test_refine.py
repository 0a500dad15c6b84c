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


@pytest.mark.parametrize("penalty", [None, 100.0])
def test_constrained_optimum_on_the_boundary_stays_feasible(penalty):
    # min x1 + x2 subject to x1² + x2² <= 1: optimum at −(1, 1)/√2 on the circle. Ranked by
    # f + 100·violation, candidates just outside the circle rank by value too and the search
    # straddles the boundary; either way the point returned is feasible.
    def func(X):
        return X.sum(axis=1), np.maximum(0.0, (X**2).sum(axis=1) - 1.0)

    result = cmaes(func, [0.5, 0.5], [(-2, 2)] * 2, max_evals=3000, penalty=penalty, rng=1)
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


@pytest.mark.parametrize("growth, sizes", [(1.0, {8}), (2.0, {8, 16, 32, 64, 128})])
def test_restarts_grow_the_population_as_ipop_does(growth, sizes):
    # A sphere in 5-D converges to a step of 1e-3 quickly, so there are many restarts, each (IPOP)
    # with growth times the candidates of the one before (λ = 4 + ⌊3 ln 5⌋ = 8 at first).
    calls = []

    def sphere(X):
        calls.append(len(X))
        return (X**2).sum(axis=1)

    result = cmaes(sphere, [0.5] * 5, [(-1, 1)] * 5, max_evals=3000, tol_step=1e-3, population_growth=growth, rng=0)
    assert result.nrestart >= 3 and result.nfev == sum(calls) <= 3000
    assert calls == sorted(calls) and set(calls) == sizes
    assert result.fun < 1e-5


def test_distinct_best_skips_near_duplicates_in_debs_order():
    points = np.array([[0.0, 0.0], [0.05, 0.0], [1.0, 1.0], [2.0, 2.0], [5.0, 5.0]])
    values = np.array([1.0, 0.5, 2.0, 0.1, 0.0])
    violations = np.array([0.0, 0.0, 0.0, 0.0, 3.0])  # the last is infeasible: ranked last
    chosen = distinct_best(points, values, violations, [(0, 10), (0, 10)], count=3, min_distance=0.1)
    np.testing.assert_array_equal(chosen, [[2.0, 2.0], [0.05, 0.0], [1.0, 1.0]])
