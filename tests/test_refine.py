"""The CMA-ES refinement and the SLSQP and Nelder–Mead polish: local convergence, Deb's ranking,
the budget, distinct starts."""

import numpy as np
import pytest

from abc_traj.optimize.refine import cmaes, distinct_best, nelder_mead, slsqp


def rosenbrock(X):
    return (100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2).sum(axis=1)


def test_follows_a_narrow_curved_valley_to_the_optimum():
    result = cmaes(rosenbrock, [-1.0, 1.5, 0.5, 0.2], [(-2, 2)] * 4, max_evals=12_000, sigma0=0.1, rng=0)
    np.testing.assert_allclose(result.x, np.ones(4), atol=1e-4)
    assert result.fun < 1e-8 and result.nfev <= 12_000


def circle_constrained(X):
    """min x1 + x2 subject to x1² + x2² <= 1: optimum −(1, 1)/√2, on the circle."""
    return X.sum(axis=1), np.maximum(0.0, (X**2).sum(axis=1) - 1.0)


@pytest.mark.parametrize("penalty", [None, 100.0])
def test_constrained_optimum_on_the_boundary_stays_feasible(penalty):
    # Ranked by f + 100·violation, candidates just outside the circle rank by value too and the
    # search straddles the boundary; either way the point returned is feasible.
    result = cmaes(circle_constrained, [0.5, 0.5], [(-2, 2)] * 2, max_evals=3000, penalty=penalty, rng=1)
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


def test_restarts_stop_where_the_budget_left_is_too_short_for_one():
    # With restart_generations = 20, a restart begins only if 20 generations of its population
    # fit; the rest is left for the caller.
    calls = []

    def sphere(X):
        calls.append(len(X))
        return (X**2).sum(axis=1)

    result = cmaes(sphere, [0.5] * 5, [(-1, 1)] * 5, max_evals=3000, tol_step=1e-3, population_growth=2.0,
                   restart_generations=20, rng=0)
    assert result.nrestart >= 2 and result.nfev == sum(calls) < 3000
    assert result.nfev + 20 * 2 * max(calls) > 3000  # the next restart, twice the population, did not fit


@pytest.mark.parametrize("penalty", [None, 100.0])
def test_nelder_mead_polish_reaches_an_optimum_on_a_constraint(penalty):
    calls = []

    def func(X):
        calls.append(len(X))
        return circle_constrained(X)

    # A polish: from a point inside the circle, 10° round it from the optimum, as a sampled
    # search leaves one whose steps collapsed near the boundary.
    angle = np.radians(235.0)
    start = 0.98 * np.array([np.cos(angle), np.sin(angle)])
    result = nelder_mead(func, start, [(-2, 2)] * 2, max_evals=400, penalty=penalty)
    assert result.feasible and result.nfev == sum(calls) <= 400
    assert result.fun == pytest.approx(-np.sqrt(2), abs=1e-8)


def test_nelder_mead_from_an_infeasible_start_first_seeks_feasibility():
    # Without a penalty an infeasible start minimises the violation alone: it ends on the circle
    # (violation 0), not at the lower value outside it.
    result = nelder_mead(circle_constrained, [1.5, 1.5], [(-2, 2)] * 2, max_evals=300)
    assert result.violation == 0.0 and result.feasible


def test_nelder_mead_keeps_to_the_bounds_and_the_budget():
    def func(X):
        assert np.all((X >= 0.5) & (X <= 3))
        return (X**2).sum(axis=1)

    result = nelder_mead(func, [2.0, 2.0, 2.0], [(0.5, 3)] * 3, max_evals=150)
    assert result.nfev == 150  # restarted until the budget is spent
    np.testing.assert_allclose(result.x, [0.5, 0.5, 0.5], atol=1e-6)


def circle_with_slacks(X, slacks=False):
    """circle_constrained, and with ``slacks`` also its slack 1 − x1² − x2² (B, 1) and its
    objective x1 + x2, smooth across the circle where the values are not (a kink as a penalty has)."""
    f, v = circle_constrained(X)
    penalised = f + 10.0 * v
    if not slacks:
        return penalised, v
    return penalised, v, 1.0 - (X**2).sum(axis=1, keepdims=True), f


def test_slsqp_reaches_a_vertex_of_active_constraints_in_a_few_gradients():
    # min x1 + x2 on the disc and above the line x2 = −0.5: the optimum is a vertex, where f rises
    # linearly every way round it (sampled searches and simplices crawl there).
    def func(X, slacks=False):
        out = circle_with_slacks(X, slacks)
        below = np.maximum(0.0, -0.5 - X[:, 1])
        if not slacks:
            return out[0] + 10.0 * below, out[1] + below
        return out[0] + 10.0 * below, out[1] + below, np.column_stack([out[2], X[:, 1] + 0.5]), out[3]

    vertex = np.array([-np.sqrt(0.75), -0.5])
    result = slsqp(func, [0.3, 0.2], [(-2, 2)] * 2, max_evals=60)
    assert result.feasible and result.violation == 0.0 and result.nfev <= 60
    np.testing.assert_allclose(result.x, vertex, atol=1e-7)


def test_slsqp_keeps_its_solution_feasible_a_margin_inside():
    result = slsqp(circle_with_slacks, [0.5, 0.5], [(-2, 2)] * 2, max_evals=100, slack_margin=1e-6)
    assert result.feasible and result.violation == 0.0
    # the optimum on the circle of radius √(1 − 1e-6): f = −√2 · √(1 − 1e-6)
    assert result.fun == pytest.approx(-np.sqrt(2 * (1 - 1e-6)), abs=1e-9)


def test_slsqp_keeps_to_the_bounds_and_the_budget():
    # The optimum is the corner (0.5, 0.5) of the bounds; the difference steps there go inwards.
    calls = []

    def func(X, slacks=False):
        assert np.all((X >= 0.5) & (X <= 3))
        calls.append(len(X))
        f = (X**2).sum(axis=1)
        return (f, np.zeros(len(X)), np.ones((len(X), 1)), f) if slacks else (f, np.zeros(len(X)))

    result = slsqp(func, [3.0, 3.0, 3.0], [(0.5, 3)] * 3, max_evals=9)
    assert result.nfev == sum(calls) <= 9  # one gradient (4) and what its line search affords
    result = slsqp(func, [3.0, 3.0, 3.0], [(0.5, 3)] * 3, max_evals=200)
    np.testing.assert_allclose(result.x, [0.5, 0.5, 0.5], atol=1e-8)
    assert result.nfev < 200  # converged before the budget


def test_distinct_best_skips_near_duplicates_in_debs_order():
    points = np.array([[0.0, 0.0], [0.05, 0.0], [1.0, 1.0], [2.0, 2.0], [5.0, 5.0]])
    values = np.array([1.0, 0.5, 2.0, 0.1, 0.0])
    violations = np.array([0.0, 0.0, 0.0, 0.0, 3.0])  # the last is infeasible: ranked last
    chosen = distinct_best(points, values, violations, [(0, 10), (0, 10)], count=3, min_distance=0.1)
    np.testing.assert_array_equal(chosen, [[2.0, 2.0], [0.05, 0.0], [1.0, 1.0]])


def test_distinct_best_measures_a_periodic_coordinate_the_short_way_round():
    # the second point is the first a period on; the third is near the first across the cut at ±π
    points = np.array([[0.5, 1.0], [0.5 + 2 * np.pi, 1.0], [-np.pi + 0.1, 1.0], [np.pi - 0.1, 1.0], [3.0, 9.0]])
    values, violations = np.arange(5.0), np.zeros(5)
    bounds = [(-2 * np.pi, 2 * np.pi), (0, 10)]
    plain = distinct_best(points, values, violations, bounds, count=5, min_distance=0.1)
    assert len(plain) == 5  # on the line every point is far from every other
    cyclic = distinct_best(points, values, violations, bounds, count=5, min_distance=0.1, periods=[2 * np.pi, 0])
    np.testing.assert_array_equal(cyclic, points[[0, 2, 4]])
