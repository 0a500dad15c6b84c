"""Tests of the generic Artificial Bee Colony minimiser (abc_traj.optimize.abc)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import Bounds, OptimizeResult

from abc_traj.optimize.abc import ABCSolver, deb_better, minimize, selection_probabilities
from abc_traj_studies.benchmark_functions import FUNCTIONS, minimizer
from abc_traj_studies.benchmark_functions import bounds as bench_bounds

MODES = ("batch", "sequential")


class Recorder:
    """Objective wrapper that records every evaluated point, value and call shape."""

    def __init__(self, f, vectorized: bool):
        self.f = f
        self.vectorized = vectorized
        self.points: list[np.ndarray] = []
        self.values: list[float] = []
        self.shapes: list[tuple[int, ...]] = []

    def __call__(self, X):
        X = np.array(X, dtype=float)
        self.shapes.append(X.shape)
        rows = X if self.vectorized else X[None, :]
        y = np.asarray(self.f(rows), dtype=float).reshape(-1)
        self.points.extend(rows.copy())
        self.values.extend(y.tolist())
        return y if self.vectorized else float(y[0])

    @property
    def n(self) -> int:
        return len(self.points)


def sphere_shifted(X):
    return ((np.asarray(X) - 0.3) ** 2).sum(axis=-1)


# ---------------------------------------------------------------------------
# Quality at D = 10, colony 20, 50 000 evaluations, median over seeds 0..4.
# Measured with this implementation, seeds 0..4, median batch / sequential
# (worst of the 5 runs in brackets):
#   sphere      5.4e-114 / 5.2e-119
#   rosenbrock  0.44     / 0.42      (3.9 / 1.2)
#   rastrigin   0        / 0         (every run exactly 0)
#   griewank    7.4e-3   / 1.0e-2    (0.012 / 0.015)
#   ackley      1.0e-14  / 6.7e-15
# (25 seeds, scripts/bench.py: rosenbrock 0.30, griewank 1.5e-8 / 6.8e-7.)
# The thresholds leave headroom (x10 on Rosenbrock, x3 on the worst Griewank
# run). A broken move (e.g. phi in [0, 1) instead of [-1, 1): medians 0.14,
# 57, 2.2, 0.26, 0.38) fails all five. Subtle deviations such as k == i,
# uniform onlooker choice or no scouts hardly move these medians; the
# structural tests further down catch them.
THRESHOLDS = {
    "sphere": 1e-10,
    "rosenbrock": 5.0,
    "rastrigin": 1e-3,
    "griewank": 0.05,
    "ackley": 1e-8,
}


@pytest.mark.slow
@pytest.mark.parametrize("update", MODES)
@pytest.mark.parametrize("name", list(THRESHOLDS))
def test_quality_d10(name, update):
    f, _ = FUNCTIONS[name]
    assert f(minimizer(name, 10)) == pytest.approx(0.0, abs=1e-12)
    finals = []
    for seed in range(5):
        res = minimize(
            f, bench_bounds(name, 10), colony_size=20, max_evals=50_000,
            vectorized=True, update=update, rng=seed,
        )
        assert res.nfev == 50_000
        finals.append(res.fun)
    assert np.median(finals) < THRESHOLDS[name], finals


# ---------------------------------------------------------------------------
# Evaluation counts and budgets
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("vectorized", [True, False])
@pytest.mark.parametrize("update", MODES)
def test_evaluation_count_formula(update, vectorized):
    rec = Recorder(sphere_shifted, vectorized)
    res = minimize(rec, [(-1, 1)] * 3, colony_size=8, max_iter=150, limit=5,
                   vectorized=vectorized, update=update, rng=3)
    SN = 4
    assert res.nit == 150
    assert res.nscout > 0
    assert rec.n == res.nfev == SN + res.nit * 2 * SN + res.nscout
    assert res.message.startswith("Maximum number of cycles")


@pytest.mark.parametrize("update", MODES)
@pytest.mark.parametrize("budget", [5, 6, 9, 37, 1001])
def test_max_evals_exact(update, budget):
    rec = Recorder(sphere_shifted, True)
    res = minimize(rec, [(-1, 1)] * 2, colony_size=10, max_evals=budget,
                   limit=3, vectorized=True, update=update, rng=0)
    assert res.nfev == rec.n == budget
    assert res.history_fun.shape == (budget,)
    assert np.array_equal(res.history_nfev, np.arange(1, budget + 1))
    assert "function evaluations" in res.message


def test_max_iter_and_max_evals_first_wins():
    res = minimize(sphere_shifted, [(-1, 1)] * 2, colony_size=10, max_iter=3,
                   max_evals=10_000, vectorized=True, rng=0)
    assert res.nit == 3
    res = minimize(sphere_shifted, [(-1, 1)] * 2, colony_size=10, max_iter=10_000,
                   max_evals=77, vectorized=True, rng=0)
    assert res.nfev == 77


def test_default_budget():
    res = minimize(sphere_shifted, [(-1, 1)] * 2, vectorized=True, rng=0)
    assert res.nfev == 20_000


def test_call_shapes():
    for update, expected in (("batch", (5, 2)), ("sequential", (1, 2))):
        rec = Recorder(sphere_shifted, True)
        minimize(rec, [(-1, 1)] * 2, colony_size=10, max_iter=20,
                 limit=10**9, vectorized=True, update=update, rng=0)
        assert rec.shapes[0] == (5, 2)  # initial food sources, one call
        assert set(rec.shapes[1:]) == {expected}
    rec = Recorder(sphere_shifted, False)
    minimize(rec, [(-1, 1)] * 2, colony_size=10, max_iter=5, rng=0)
    assert set(rec.shapes) == {(2,)}


# ---------------------------------------------------------------------------
# Bounds, moves, neighbours
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("update", MODES)
def test_bounds_never_left(update):
    low = np.array([-1.0, 0.0, 10.0, -3.0])
    high = np.array([1.0, 0.5, 10.001, 7.0])
    # pulls dims 0,1 to their lower bound and dims 2,3 to their upper bound
    rec = Recorder(lambda X: X[:, 0] + X[:, 1] - 50 * X[:, 2] - X[:, 3], True)
    res = minimize(rec, np.stack([low, high], 1), colony_size=10, max_evals=3000,
                   limit=5, vectorized=True, update=update, rng=1)
    P = np.array(rec.points)
    assert np.all(P >= low) and np.all(P <= high)
    # the clamping really happened: the optimum on the bounds is reached
    assert np.allclose(res.x, [low[0], low[1], high[2], high[3]])


def _replay(solver: ABCSolver, rec: Recorder, cycles: int, update: str):
    """Re-derive every cycle from the recorded candidates and check that each
    candidate changes exactly one coordinate of its parent (so k != i) and that
    greedy selection reproduces the solver's population."""
    SN = solver.food_number
    for _ in range(cycles):
        pop = solver.population.copy()
        vals = solver.values.copy()
        trials = solver.trials.copy()
        n0 = rec.n
        solver.step()
        cand = np.array(rec.points[n0:])
        fc = np.array(rec.values[n0:])
        assert len(cand) == 2 * SN  # limit is huge: no scouts
        for phase in (0, 1):
            start = pop.copy()  # population at the phase start (batch parents)
            for b in range(SN):
                x, fx = cand[phase * SN + b], fc[phase * SN + b]
                parents = start if update == "batch" else pop
                diff = (x != parents).sum(axis=1)
                if phase == 0:
                    i = b
                    assert diff[i] == 1, "employed candidate must change exactly one coordinate"
                else:
                    hits = np.flatnonzero(diff == 1)
                    assert hits.size == 1, "onlooker candidate must change one coordinate of one source"
                    i = int(hits[0])
                j = int(np.flatnonzero(x != parents[i])[0])
                # v_j = x_ij + phi (x_ij - x_kj) with phi in [-1, 1) and k != i
                others = [k for k in range(SN) if k != i]
                phis = [(x[j] - parents[i, j]) / (parents[i, j] - parents[k, j]) for k in others]
                assert any(-1.0 - 1e-12 <= p < 1.0 + 1e-12 for p in phis)
                if fx < vals[i]:  # greedy selection, trial counter reset
                    pop[i], vals[i], trials[i] = x, fx, 0
                else:
                    trials[i] += 1
        np.testing.assert_array_equal(pop, solver.population)
        np.testing.assert_array_equal(vals, solver.values)
        np.testing.assert_array_equal(trials, solver.trials)


@pytest.mark.parametrize("update", MODES)
def test_one_dimension_per_move_and_k_not_i(update):
    rec = Recorder(sphere_shifted, True)
    solver = ABCSolver(rec, [(-5, 5)] * 4, colony_size=8, limit=10**9,
                       vectorized=True, update=update, rng=11)
    _replay(solver, rec, cycles=60, update=update)


def test_neighbour_is_never_the_source_itself():
    # With SN = 2 the only admissible neighbour of source 0 is source 1 and
    # vice versa, and on a flat function the sources never change. Every
    # candidate must then differ from one source in exactly one coordinate, by
    # at most |x_0j - x_1j|. If k == i were allowed, about half the candidates
    # would repeat their parent exactly.
    rec = Recorder(lambda X: np.zeros(len(X)), True)
    solver = ABCSolver(rec, [(-1e6, 1e6)] * 3, colony_size=4, limit=10**9,
                       vectorized=True, rng=5)
    pop = solver.population.copy()
    n0 = rec.n
    for _ in range(200):
        solver.step()
    np.testing.assert_array_equal(solver.population, pop)
    assert rec.n - n0 == 200 * 4
    gap = np.abs(pop[0] - pop[1])
    for x in rec.points[n0:]:
        diff = (x != pop).sum(axis=1)
        assert diff.min() == 1
        i = int(np.argmin(diff))
        j = int(np.flatnonzero(x != pop[i])[0])
        assert 0 < abs(x[j] - pop[i, j]) <= gap[j]


def test_onlookers_follow_eq2_probabilities():
    # The initial sources get the values 0, 1, 3, 9; every later point is worse
    # (1e9), so the population and the probabilities p = F / sum F never change.
    # Each onlooker's source is recovered from its one-coordinate move.
    init = iter([0.0, 1.0, 3.0, 9.0])

    def f(X):
        return np.array([next(init, 1e9) for _ in range(len(X))])

    rec = Recorder(f, True)
    solver = ABCSolver(rec, [(-1, 1)] * 3, colony_size=8, limit=10**9,
                       vectorized=True, rng=0)
    pop = solver.population.copy()
    counts = np.zeros(4)
    cycles = 500
    for _ in range(cycles):
        n0 = rec.n
        solver.step()
        for x in rec.points[n0 + 4:]:  # the onlooker candidates
            counts[int(np.argmin((x != pop).sum(axis=1)))] += 1
    F = 1.0 / (1.0 + np.array([0.0, 1.0, 3.0, 9.0]))
    # p = [0.541, 0.270, 0.135, 0.054]; binomial sd <= 0.012 for 2000 draws.
    # Uniform choice (0.25 each) or the C code's 0.9 F/max F + 0.1 weights
    # ([0.485, 0.267, 0.158, 0.092] normalised) are far outside the tolerance.
    np.testing.assert_allclose(counts / counts.sum(), F / F.sum(), atol=0.03)


# ---------------------------------------------------------------------------
# Scouts
# ---------------------------------------------------------------------------
def test_no_scouts_with_huge_limit():
    res = minimize(lambda X: np.ones(len(X)), [(0, 1)] * 3, colony_size=10,
                   max_iter=300, limit=10**9, vectorized=True, rng=0)
    assert res.nscout == 0
    assert res.nfev == 5 + 300 * 10


def test_no_scouts_with_infinite_limit():
    res = minimize(lambda X: np.ones(len(X)), [(0, 1)] * 3, colony_size=10,
                   max_iter=50, limit=float("inf"), vectorized=True, rng=0)
    assert res.nscout == 0


@pytest.mark.parametrize("update", MODES)
def test_limit_one_on_flat_function_scouts_every_cycle(update):
    # Nothing ever improves, so after every cycle the trial counters have grown
    # by 2*SN in total; the largest is >= 2 > limit = 1: exactly one scout per
    # cycle, never more.
    res = minimize(lambda X: np.ones(len(X)), [(0, 1)] * 3, colony_size=10,
                   max_iter=40, limit=1, vectorized=True, update=update, rng=0)
    assert res.nscout == res.nit == 40


@pytest.mark.parametrize("limit", [3, 7, 20])
@pytest.mark.parametrize("update", MODES)
def test_scout_rule_on_flat_function(limit, update):
    # On a flat function every bee fails, so sum(trials) grows by exactly 2*SN
    # per cycle before the scout phase; from that the counter of a scouted
    # source is recovered and the rule "highest counter, only if > limit" is
    # checked cycle by cycle.
    rec = Recorder(lambda X: np.full(len(X), 2.5), True)
    solver = ABCSolver(rec, [(0, 1)] * 3, colony_size=8, limit=limit,
                       vectorized=True, update=update, rng=limit)
    SN = solver.food_number
    first_scout = None
    for cycle in range(1, 80):
        before = solver.trials.copy()
        ns, n0 = solver.nscout, rec.n
        solver.step()
        after = solver.trials
        if solver.nscout == ns:  # no scout
            assert after.sum() == before.sum() + 2 * SN
            assert after.max() <= limit
            assert rec.n - n0 == 2 * SN
        else:
            assert solver.nscout == ns + 1
            assert rec.n - n0 == 2 * SN + 1
            zeros = np.flatnonzero(after == 0)  # all others got >= 1 this cycle
            assert zeros.size == 1
            zero = zeros[0]
            pre = before.sum() + 2 * SN - after.sum()  # counter of the scouted source
            assert pre > limit
            assert pre >= after.max()
            # the new source is the last evaluated point and sits in the population
            np.testing.assert_array_equal(solver.population[zero], rec.points[-1])
            first_scout = first_scout or cycle
    # the employed phase alone adds 1 per cycle: the first scout comes no later
    # than cycle limit + 1, and no earlier than (limit + 1) / (SN + 1)
    assert first_scout is not None
    assert (limit + 1) / (SN + 1) <= first_scout <= limit + 1


def test_best_is_kept_when_its_source_is_abandoned():
    rec = Recorder(sphere_shifted, True)
    res = minimize(rec, [(-5, 5)] * 3, colony_size=6, max_evals=3000, limit=1,
                   vectorized=True, rng=2)
    assert res.nscout > 100
    k = int(np.argmin(rec.values))
    assert res.fun == rec.values[k]
    np.testing.assert_array_equal(res.x, rec.points[k])
    # the history is the running minimum of everything evaluated
    np.testing.assert_array_equal(res.history_fun, np.minimum.accumulate(rec.values))


# ---------------------------------------------------------------------------
# Determinism, callback, result object
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("update", MODES)
def test_determinism(update):
    kw = dict(colony_size=10, max_evals=2000, vectorized=True, update=update)
    a = minimize(FUNCTIONS["rastrigin"][0], [(-5.12, 5.12)] * 4, rng=42, **kw)
    b = minimize(FUNCTIONS["rastrigin"][0], [(-5.12, 5.12)] * 4, rng=42, **kw)
    c = minimize(FUNCTIONS["rastrigin"][0], [(-5.12, 5.12)] * 4, rng=43, **kw)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.fun == b.fun and a.nfev == b.nfev and a.nscout == b.nscout
    np.testing.assert_array_equal(a.history_fun, b.history_fun)
    assert not np.array_equal(a.x, c.x)
    assert not np.array_equal(a.history_fun, c.history_fun)


def test_vectorized_and_plain_calls_give_the_same_run():
    for update in MODES:
        a = minimize(sphere_shifted, [(-2, 2)] * 3, max_evals=1500, rng=7,
                     vectorized=True, update=update)
        b = minimize(lambda x: float(sphere_shifted(x)), [(-2, 2)] * 3,
                     max_evals=1500, rng=7, update=update)
        np.testing.assert_array_equal(a.x, b.x)
        assert a.fun == b.fun


def test_generator_rng_accepted():
    a = minimize(sphere_shifted, [(-2, 2)] * 3, max_evals=500, vectorized=True,
                 rng=np.random.default_rng(9))
    b = minimize(sphere_shifted, [(-2, 2)] * 3, max_evals=500, vectorized=True, rng=9)
    np.testing.assert_array_equal(a.x, b.x)


@pytest.mark.parametrize("stop", ["true", "stopiteration"])
def test_callback_stops(stop):
    seen = []

    def cb(intermediate_result):
        assert isinstance(intermediate_result, OptimizeResult)
        seen.append((intermediate_result.nit, intermediate_result.nfev, intermediate_result.fun))
        if intermediate_result.nit == 4:
            if stop == "true":
                return True
            raise StopIteration
        return None

    res = minimize(sphere_shifted, [(-1, 1)] * 2, colony_size=10, max_evals=10_000,
                   limit=10**9, vectorized=True, callback=cb, rng=0)
    assert [s[0] for s in seen] == [1, 2, 3, 4]
    assert res.nit == 4 and res.nfev == 5 + 4 * 10
    assert res.success is False
    assert "callback" in res.message
    # fun never increases between callbacks
    funs = [s[2] for s in seen]
    assert all(b <= a for a, b in itertools.pairwise(funs))


def test_result_fields_and_history():
    res = minimize(sphere_shifted, [(-1, 1)] * 2, colony_size=10, max_evals=600,
                   vectorized=True, rng=0)
    for key in ("x", "fun", "nfev", "nit", "success", "message", "violation",
                "history_nfev", "history_fun", "nscout"):
        assert key in res
    assert res.success is True and res.violation == 0.0
    assert res.history_fun.ndim == 1 and res.history_fun.size == res.nfev
    assert np.all(np.diff(res.history_fun) <= 0)
    assert res.history_fun[-1] == res.fun == sphere_shifted(res.x)


def test_solver_attributes_and_step():
    solver = ABCSolver(sphere_shifted, [(-1, 1)] * 3, colony_size=12, max_iter=5,
                       vectorized=True, rng=0)
    assert solver.nfev == 6 and solver.nit == 0
    assert solver.population.shape == (6, 3) and solver.values.shape == (6,)
    assert solver.limit == 6 * 3  # default SN * D
    np.testing.assert_allclose(solver.values, sphere_shifted(solver.population))
    r = solver.step()
    assert solver.nit == 1 and solver.nfev == 6 + 12 + solver.nscout
    assert r.fun == solver.best_fun <= solver.values.min()
    assert solver.trials.shape == (6,) and solver.violations.shape == (6,)
    res = solver.solve()
    assert res.nit == 5
    before = solver.nfev
    solver.step()  # done: no-op
    assert solver.nfev == before


def test_nan_treated_as_worst():
    def f(X):
        y = sphere_shifted(X)
        y[X[:, 0] > 0.5] = np.nan
        return y

    res = minimize(f, [(-1, 1)] * 2, max_evals=2000, vectorized=True, rng=0)
    assert np.isfinite(res.fun) and res.fun < 1e-6
    assert np.all(np.isfinite(res.history_fun[5:]))


# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bounds",
    [
        [(0, np.inf)],
        [(-np.inf, 1), (0, 1)],
        [(0, np.nan)],
        [(1, 1)],
        [(0, 1), (2, 1)],
        [(0, 1, 2)],
        [0, 1],
        [],
        [[(0, 1)]],
        [(0, 1), (0,)],
        "ab",
    ],
)
def test_bad_bounds(bounds):
    with pytest.raises(ValueError):
        minimize(sphere_shifted, bounds, vectorized=True, max_iter=1)


def test_scipy_bounds_accepted():
    res = minimize(sphere_shifted, Bounds([-1, -1], [1, 1]), vectorized=True, max_evals=200, rng=0)
    assert res.x.shape == (2,)
    for bad in (Bounds([0, 0], [1, -1]), Bounds([0, 0], [1, np.inf])):
        with pytest.raises(ValueError):
            minimize(sphere_shifted, bad, vectorized=True, max_iter=1)


@pytest.mark.parametrize("kw", [
    dict(colony_size=3), dict(colony_size=2), dict(colony_size=11), dict(colony_size=10.0),
    dict(colony_size=True), dict(colony_size=0),
    dict(update="parallel"), dict(update="Batch"),
    dict(limit=0), dict(limit=2.5), dict(limit=-1),
    dict(max_iter=0), dict(max_iter=1.5),
    dict(max_evals=0), dict(max_evals=4, colony_size=10),
])
def test_bad_parameters(kw):
    with pytest.raises(ValueError):
        minimize(sphere_shifted, [(-1, 1)] * 2, vectorized=True, **kw)


def test_bad_update_message():
    with pytest.raises(ValueError, match="update must be one of"):
        ABCSolver(sphere_shifted, [(-1, 1)], update="parallel")


@pytest.mark.parametrize("func, vectorized", [
    (lambda X: np.zeros((len(X), 1)), True),
    (lambda X: np.zeros(len(X) + 1), True),
    (lambda X: 0.0, True),
    (lambda x: np.zeros(2), False),
    (lambda x: "abc", False),
    (lambda X: np.array(["a"] * len(X)), True),
    (lambda x: None, False),
    (lambda X: (np.zeros(len(X)),), True),
])
def test_bad_func_output(func, vectorized):
    with pytest.raises(RuntimeError):
        minimize(func, [(-1, 1)] * 2, vectorized=vectorized, max_iter=2)


def test_inconsistent_tuple_output():
    calls = {"n": 0}

    def f(X):
        calls["n"] += 1
        y = np.zeros(len(X))
        return (y, y) if calls["n"] == 1 else y

    with pytest.raises(RuntimeError, match="tuple"):
        minimize(f, [(-1, 1)] * 2, vectorized=True, max_iter=2)


# ---------------------------------------------------------------------------
# Constraints: Deb's rules
# ---------------------------------------------------------------------------
def test_deb_rules_pairs():
    # (f_a, v_a, f_b, v_b, a better than b?)
    cases = [
        (10.0, 0.0, 1.0, 0.1, True),     # feasible beats infeasible whatever f
        (1.0, 0.1, 10.0, 0.0, False),
        (5.0, 0.2, -5.0, 0.3, True),     # both infeasible: lower violation
        (-5.0, 0.3, 5.0, 0.2, False),
        (1.0, 0.0, 2.0, 0.0, True),      # both feasible: lower f
        (2.0, 0.0, 1.0, 0.0, False),
        (1.0, 0.0, 1.0, 0.0, False),     # tie is no win
        (1.0, 0.5, 2.0, 0.5, False),     # equal violation: f does not matter
        (2.0, -3.0, 1.0, 0.0, False),    # negative violation counts as feasible
        (1.0, -3.0, 2.0, 0.0, True),
        (np.nan, 0.0, 1.0, 0.0, False),  # NaN is the worst
        (1.0, 0.0, np.nan, 0.0, True),
    ]
    for fa, va, fb, vb, want in cases:
        assert deb_better(fa, va, fb, vb) is want, (fa, va, fb, vb)
    fa, va, fb, vb, want = map(np.array, zip(*cases, strict=True))
    np.testing.assert_array_equal(deb_better(fa, va, fb, vb), want.astype(bool))


def test_selection_probabilities():
    p = selection_probabilities([0.0, 1.0, 3.0, -1.0])
    F = np.array([1.0, 0.5, 0.25, 2.0])
    np.testing.assert_allclose(p, F / F.sum())
    # all feasible: identical to eq. 2
    np.testing.assert_allclose(selection_probabilities([0.0, 1.0, 3.0], [0, -1, 0]),
                               selection_probabilities([0.0, 1.0, 3.0]))
    # mixed: every feasible source above every infeasible one; less violation, more weight
    p = selection_probabilities([1e6, 0.0, 0.0, 0.0], [0.0, 1.0, 2.0, 3.0])
    assert p.sum() == pytest.approx(1.0)
    assert p[0] > p[1] > p[2] > p[3] >= 0
    # all +inf: uniform; a -inf value takes everything
    np.testing.assert_allclose(selection_probabilities([np.inf] * 4), 0.25)
    np.testing.assert_allclose(selection_probabilities([0.0, -np.inf, 1.0]), [0, 1, 0])


@pytest.mark.parametrize("update", MODES)
def test_constrained_optimum_on_boundary(update):
    # minimise x1 + x2 on [-2, 2]^2 subject to x1^2 + x2^2 <= 1:
    # optimum -sqrt(2) at (-1, -1)/sqrt(2), on the curved constraint boundary.
    # Measured (seeds 0..4, 10 000 evaluations): f - f* between 3e-4 and 2.3e-3.
    def f(X):
        return X.sum(axis=1), np.maximum(0.0, (X ** 2).sum(axis=1) - 1.0)

    for seed in range(3):
        res = minimize(f, [(-2, 2), (-2, 2)], colony_size=20, max_evals=10_000,
                       vectorized=True, update=update, rng=seed)
        assert res.violation == 0.0 and res.feasible and res.success
        assert "feasible" in res.message
        assert (res.x ** 2).sum() <= 1.0
        assert res.fun == pytest.approx(-np.sqrt(2), abs=1e-2)
        np.testing.assert_allclose(res.x, [-np.sqrt(0.5)] * 2, atol=0.05)


def test_constrained_with_violation_callable_and_plain_func():
    # minimise x1 + x2 on [0, 2]^2 outside the unit circle: optimum 1 at (1, 0) or (0, 1)
    res = minimize(lambda x: float(x.sum()), [(0, 2), (0, 2)], colony_size=20,
                   max_evals=10_000, rng=0,
                   violation=lambda x: max(0.0, 1.0 - float(x @ x)))
    assert res.feasible and res.violation == 0.0
    assert res.fun == pytest.approx(1.0, abs=1e-3)
    assert res.history_violation.shape == res.history_fun.shape
    # history in Deb's order: violation never increases
    assert np.all(np.diff(res.history_violation) <= 0)


def test_infeasible_problem_reports_failure():
    res = minimize(lambda X: (X.sum(axis=1), 1.0 + X[:, 0] ** 2), [(-1, 1)] * 2,
                   max_evals=2000, vectorized=True, rng=0)
    assert not res.feasible and res.success is False
    assert "No feasible point" in res.message
    assert res.violation == pytest.approx(1.0, abs=1e-6)  # least violation at x1 = 0
    assert abs(res.x[0]) < 1e-3


# ---------------------------------------------------------------- polish
def test_polish_stays_inside_the_budget_and_in_bounds():
    rec = Recorder(FUNCTIONS["rosenbrock"][0], vectorized=True)
    res = minimize(rec, [(-30, 30)] * 10, colony_size=20, max_evals=20_000, rng=0,
                   vectorized=True, polish=0.2)
    assert res.nfev == rec.n <= 20_000
    assert 0 < res.polish_nfev <= 4_000
    assert len(res.history_fun) == res.nfev
    assert np.all(np.diff(res.history_fun) <= 0)
    points = np.array(rec.points)
    assert points.min() >= -30 and points.max() <= 30
    assert res.fun == min(rec.values)
    assert "Nelder-Mead polish" in res.message


def test_polish_improves_rosenbrock_at_equal_budget():
    f, (low, high) = FUNCTIONS["rosenbrock"]
    plain, polished = [], []
    for seed in range(5):
        kw = dict(colony_size=20, max_evals=20_000, rng=seed, vectorized=True)
        plain.append(minimize(f, [(low, high)] * 10, **kw).fun)
        polished.append(minimize(f, [(low, high)] * 10, polish=True, **kw).fun)
    # Measured: plain median ~1, polished median ~1e-20 (the valley floor is found locally).
    assert np.median(polished) < 1e-6 < np.median(plain)


def test_polish_off_is_the_plain_algorithm():
    kw = dict(colony_size=10, max_evals=3_000, rng=4, vectorized=True)
    a = minimize(sphere_shifted, [(-5, 5)] * 4, **kw)
    b = minimize(sphere_shifted, [(-5, 5)] * 4, polish=False, **kw)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.polish_nfev == 0 and a.nfev == 3_000


def test_polish_with_constraints_keeps_the_best_feasible():
    def func(X):
        return X.sum(axis=1), np.maximum(0.0, (X**2).sum(axis=1) - 1.0)  # inside the unit disk

    kw = dict(vectorized=True, max_evals=4_000, rng=1)
    plain = minimize(func, [(-2.0, 2.0)] * 2, **kw)
    res = minimize(func, [(-2.0, 2.0)] * 2, polish=True, **kw)
    assert res.feasible and res.violation == 0.0
    # The optimum lies on the boundary, at x = −(1, 1)/√2.
    assert res.fun == pytest.approx(-np.sqrt(2), abs=1e-4)
    assert res.fun <= plain.fun


@pytest.mark.parametrize("polish", [1.0, -0.1, "yes", 1.5])
def test_bad_polish_raises(polish):
    with pytest.raises(ValueError, match="polish"):
        minimize(sphere_shifted, [(-1, 1)] * 2, max_evals=100, polish=polish)


def test_polish_needs_an_evaluation_budget():
    with pytest.raises(ValueError, match="polish needs max_evals"):
        minimize(sphere_shifted, [(-1, 1)] * 2, max_iter=10, polish=True)


def test_the_optimiser_core_imports_nothing_from_the_robot_side():
    """abc.py and the modules it is made of (optimize/colony, objective, polish, rules, variants)
    import the standard library, numpy, scipy, each other and the plan defaults (config, which
    imports nothing of the package)."""
    import ast
    from pathlib import Path

    import abc_traj.optimize

    folder = Path(abc_traj.optimize.__file__).parent
    core = {"abc", "colony", "objective", "polish", "rules", "variants"}
    assert {p.stem for p in folder.glob("*.py")} >= core
    for name in sorted(core):
        tree = ast.parse((folder / f"{name}.py").read_text())
        froms = [node for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
        imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
        imported |= {node.module for node in froms if node.level == 0}
        relative = {(node.level, node.module) for node in froms if node.level}
        assert relative <= {(1, m) for m in core} | {(2, "config")}, name
        allowed = {"__future__", "collections", "dataclasses", "inspect", "math", "numbers", "typing", "numpy", "scipy"}
        assert {m.split(".")[0] for m in imported} <= allowed, name


@pytest.mark.parametrize("value", [np.nan, np.inf])
@pytest.mark.parametrize("update", ["batch", "sequential"])
def test_a_function_with_no_finite_value_is_not_a_success(value, update):
    res = minimize(lambda X: np.full(len(X), value), [(-1, 1)] * 3, max_evals=200, vectorized=True,
                   update=update, rng=0)
    assert not res.success
    assert "No finite function value" in res.message
    assert res.nfev == 200
