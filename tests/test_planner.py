"""The planner: the default method's feasibility repair, its budget, and the paper's method kept."""

import numpy as np
import pytest

from abc_traj.planning import hybrid
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem

REACH_2R = 0.6096


@pytest.fixture(scope="module")
def horizontal_2r():
    from conftest import PLANAR_2R

    from abc_traj.model.robot import PlanarArm

    # Gravity along the joint axes: the arm moves in a horizontal plane, only inertia costs torque.
    return PlanarArm(PLANAR_2R, gravity=np.array([0.0, -9.81, 0.0]))


@pytest.mark.slow
def test_default_plan_rides_a_torque_limit_and_stays_feasible(horizontal_2r):
    # Tight limits on a horizontal arm: the fastest motion is limited by torque alone, so the
    # optimum rides a limit; the dense check must still find every torque within it.
    problem = PlanningProblem(horizontal_2r, (0, -REACH_2R), (REACH_2R, 0), torque_limits_Nm=(3.0, 1.0))
    result = plan(problem, max_evals=4000, seed=3)
    solution = result.solution
    assert result.method == "hybrid" and result.optimizer.nfev <= 4000
    assert solution.feasible, solution.infeasibility
    ratio = solution.peak_torque_Nm / problem.torque_limits_Nm
    assert ratio.max() <= 1.0 and ratio.max() > 0.9  # on the limit, not far below it


def test_the_papers_method_is_the_plain_abc_and_spends_the_budget_exactly(arm2):
    from abc_traj.optimize import abc

    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)])
    result = plan(problem, method="paper", max_evals=600, seed=5)
    direct = abc.minimize(problem.fitness, problem.bounds, colony_size=10, max_evals=600, rng=5, vectorized=True)
    np.testing.assert_array_equal(result.solution.x, direct.x)
    assert result.optimizer.nfev == 600 and result.time_scale == 1.0


@pytest.mark.slow
def test_default_plan_is_reproducible_and_reports_its_phases(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)])
    first, again = (plan(problem, max_evals=2000, seed=11) for _ in range(2))
    np.testing.assert_array_equal(first.solution.x, again.solution.x)
    history = first.optimizer.history_fun
    assert len(history) == first.optimizer.nfev - first.repair_nfev
    assert first.optimizer.polish_nfev > 0  # the CMA-ES refinement ran
    assert first.solution.feasible


@pytest.mark.parametrize("kwargs", [dict(mode="penalty"), dict(update="sequential"), dict(polish=True),
                                    dict(method="greedy")])
def test_options_of_the_papers_abc_are_refused_with_the_default(arm2, kwargs):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    with pytest.raises(ValueError, match="method"):
        plan(problem, max_evals=200, **kwargs)


def test_any_registered_or_given_minimiser_plans_on_every_constraint(arm2):
    from scipy.optimize import OptimizeResult

    from abc_traj.optimize import registry as optimisers

    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    result = plan(problem, method="scipy DE", max_evals=600, seed=1)
    assert result.method == "scipy DE" and result.optimizer.nfev <= 600
    assert result.optimizer.violation == 0 and result.solution.terms.f == pytest.approx(result.optimizer.fun)
    # the best so far never worsens in Deb's order: the violation falls, then f among feasible points
    f, v = result.optimizer.history_fun, result.optimizer.history_violation
    assert np.all(np.diff(v) <= 0) and np.all(np.diff(f[v == 0]) <= 0)

    def corner(func, bounds, *, max_evals, seed):  # a minimiser of our own: the lower corner
        x = np.asarray(bounds, float)[:, 0]
        return OptimizeResult(x=x, fun=float(func(x[None])[0]), nfev=1)

    own = plan(problem, method=corner, max_evals=10, seed=0)
    assert own.method == "corner" and own.optimizer.history_nfev[-1] == 1
    np.testing.assert_array_equal(own.solution.x, problem.bounds[:, 0])
    assert own.solution.terms.f == pytest.approx(problem.fitness(problem.bounds[:, 0][None])[0])
    assert "scipy DE" in optimisers.available() and "random search" in optimisers.names()
    with pytest.raises(ValueError, match="colony_size"):
        plan(problem, method="scipy DE", colony_size=10)
    with pytest.raises(ValueError, match="unknown method 'simplex'"):
        plan(problem, method="simplex")
    with pytest.raises(KeyError, match="no optimiser named"):
        optimisers.get("simplex")


def test_a_named_variant_of_the_papers_abc_is_the_paper_with_its_settings(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    named = plan(problem, method="sequential", max_evals=300, seed=2)
    spelled = plan(problem, method="paper", update="sequential", max_evals=300, seed=2)
    assert (named.method, named.update, named.mode) == ("paper", "sequential", "penalty")
    np.testing.assert_array_equal(named.solution.x, spelled.solution.x)
    assert not np.array_equal(named.solution.x, plan(problem, method="paper", max_evals=300, seed=2).solution.x)
    with pytest.raises(ValueError, match="'sequential' is a variant of the paper's ABC already"):
        plan(problem, method="sequential", polish=True, max_evals=300)


def test_the_result_says_which_evaluation_ran_and_why_not_the_compiled_one(arm2):
    from abc_traj.motion.cost import TERMS, CostTerm, register_term
    from abc_traj.planning.planner import result_dict

    compiled = plan(PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)]),
                    method="paper", max_evals=200, seed=0)
    assert result_dict(compiled)["optimizer"]["evaluation"] == "compiled"
    assert result_dict(compiled)["optimizer"]["evaluation_note"] is None
    register_term(CostTerm("test_peak_speed", "rad/s", "peak joint speed", 0.0,
                           lambda motion: np.abs(motion.qd_rad_s).max(axis=(1, 2))))
    try:
        problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), weights={"test_peak_speed": 0.5})
        document = result_dict(plan(problem, method="paper", max_evals=200, seed=0))
        assert document["optimizer"]["evaluation"] == "numpy"
        assert document["optimizer"]["evaluation_note"] == "the cost term 'test_peak_speed' has no compiled form"
    finally:
        TERMS.pop("test_peak_speed")


@pytest.mark.slow
def test_a_plan_is_the_same_bits_whatever_the_blas_threads():
    # Without one BLAS thread while planning this plan's x differed in its last bits between
    # OPENBLAS_NUM_THREADS=1 and 2 (the polish's least squares are split across threads).
    import os
    import subprocess
    import sys

    from conftest import HUMAN_ARM

    script = ("from abc_traj.model.robot import PlanarArm; from abc_traj.planning.problem import PlanningProblem; "
              "from abc_traj.planning.planner import plan; "
              f"arm = PlanarArm({str(HUMAN_ARM)!r}); "
              "p = PlanningProblem(arm, (0, -0.76), (0.76, 0), obstacles=[(0.3, -0.3, 0.05)]); "
              "print(plan(p, max_evals=4000, seed=0).solution.x.tobytes().hex())")
    runs = [subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                           env={**os.environ, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads}).stdout
            for threads in ("1", "2")]
    assert runs[0] == runs[1] and len(runs[0].strip()) == 2 * 8 * 9  # nine float64s, bit for bit


@pytest.mark.slow
def test_a_registered_optimiser_keeps_the_velocity_limits_the_papers_fitness_has_no_term_for(arm2):
    # The free 2R case's optimum under the paper's fitness turns the shoulder at 29.5 rad/s; the
    # URDF allows 10. DE on that fitness ends there; on the constrained one, within the limit.
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    assert np.all(problem.velocity_limits_rad_s == 10.0)
    result = plan(problem, method="scipy DE", max_evals=20_000, seed=0)
    assert result.solution.feasible and result.solution.peak_velocity_rad_s.max() <= 10.0
    fastest = problem.decode(np.array([-np.pi / 2, 0, 0, 0, 0.1, 0.1]))  # the paper's optimum (docs/RESULTS.md)
    assert fastest.peak_velocity_rad_s.max() > 29 and not fastest.feasible
    assert result.solution.terms.f > fastest.terms.f


@pytest.mark.parametrize("method", ["hybrid", "paper", "scipy DE"])
def test_a_time_limit_stops_the_search_with_the_best_plan_so_far(arm2, method):
    from abc_traj.planning.planner import result_dict

    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)])
    budget = 10_000_000  # far more than fits in the time: the time limit ends the search
    result = plan(problem, method=method, max_evals=budget, seed=0, time_limit_s=0.3)
    assert result.stopped_by_time and result.optimizer.nfev < budget
    # the timing repair that follows has a share of the evaluations made, not of the budget
    assert result.repair_nfev <= hybrid.repair_evaluations(result.optimizer.nfev - result.repair_nfev)
    assert np.isfinite(result.solution.terms.f) and len(result.solution.x) == problem.dim
    document = result_dict(result)["optimizer"]
    assert document["time_limit_s"] == 0.3 and document["stopped_by_time"] is True


def test_a_time_limit_that_is_not_reached_leaves_the_plan_as_it_is(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    limited = plan(problem, method="paper", max_evals=1000, seed=2, time_limit_s=1e5)
    assert not limited.stopped_by_time and limited.optimizer.nfev == 1000
    np.testing.assert_array_equal(limited.solution.x, plan(problem, method="paper", max_evals=1000, seed=2).solution.x)
    with pytest.raises(ValueError, match="the time limit must be a positive number of seconds"):
        plan(problem, time_limit_s=0.0)
