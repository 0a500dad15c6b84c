"""The default planner's parts: its settings, launches, the launch face and the ε level."""

import subprocess
import sys

import numpy as np
import pytest

from abc_traj.planning.hybrid import HYBRID, EpsilonLevel, HybridSettings, LaunchFace, launched, waits
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem

REACH_2R = 0.6096


@pytest.mark.parametrize("keep_velocity", [True, False])
def test_a_launch_hands_the_second_segment_the_acceleration_of_a_shortest_first_one(arm2, keep_velocity):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    x = np.array([-0.4, 1.2, 0.5, -0.3, 0.7, 0.9])
    moved = launched(problem, x, keep_velocity)
    v = x[2:4] if keep_velocity else np.zeros(2)
    np.testing.assert_array_equal(moved[:4], [*problem.q_start, *v])
    assert moved[4] == problem.bounds[4, 0] == 0.1 and moved[5] == pytest.approx(0.7 + 0.9 - 0.1)
    samples = problem.decode(moved).dense.samples
    at_via = int(np.argmin(np.abs(samples.t[0] - 0.1)))
    assert samples.t[0, at_via] == pytest.approx(0.1) and samples.t[0, -1] == pytest.approx(1.6)
    # q = a3 t³ + a4 t⁴ from rest with no acceleration, back at the start at T with velocity v:
    # a3 = −v/T², a4 = v/T³, so the second segment starts with acceleration 6 v / T.
    np.testing.assert_allclose(samples.q[0, at_via], problem.q_start, atol=1e-12)
    np.testing.assert_allclose(samples.qdd[0, at_via], 6 * v / 0.1, atol=1e-9)


def test_the_wait_snaps_put_the_first_via_on_the_start_for_the_shortest_first_segment(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    x = np.array([-0.4, 1.2, 0.5, -0.3, 0.7, 0.9])
    at_rest, moving, unshifted = waits(problem, x)
    np.testing.assert_array_equal(at_rest, launched(problem, x, False))
    np.testing.assert_array_equal(moving, launched(problem, x, True))
    # the third: at rest, and the second segment keeps its own 0.9 s instead of taking T1's 0.6 s more
    np.testing.assert_array_equal(unshifted, [*problem.q_start, 0, 0, 0.1, 0.9])
    assert problem.decode(unshifted).dense.samples.t[0, -1] == pytest.approx(1.0)


def test_epsilon_level_forgives_small_violations_early_and_none_at_the_end():
    violations = np.array([0.0, 0.1, 0.2, 0.4, 0.8])
    level = EpsilonLevel(lambda X: (np.ones(len(X)), violations[: len(X)].copy()), evals=20, power=2.0)
    _, first = level(np.zeros((5, 1)))
    epsilon0 = violations[1]  # the best fifth of five: the second best
    np.testing.assert_allclose(first, np.maximum(violations - epsilon0, 0.0))
    assert first[1] == 0.0  # within the tolerance: counts as feasible
    _, second = level(np.zeros((5, 1)))  # after 5 of 20 evaluations: ε0 (1 − 1/4)²
    np.testing.assert_allclose(second, np.maximum(violations - epsilon0 * 0.75**2, 0.0))
    for _ in range(3):
        _, last = level(np.zeros((5, 1)))
    np.testing.assert_array_equal(last, violations)  # after 20 evaluations: the plain rules



def test_a_point_of_the_launch_face_hands_the_second_segment_its_acceleration(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    face = LaunchFace(problem, reach=0.025)
    assert face.bounds.shape == (5, 2)
    np.testing.assert_allclose(face.bounds[:2, 1], 12 * 0.025 * 2 * np.pi / 0.1**2)  # ±12 s w / T²
    a, v = np.array([40.0, -25.0]), np.array([0.3, -0.5])
    x = face.to_x(np.array([[*a, *v, 0.8]]))[0]
    assert x[4] == problem.bounds[4, 0] == 0.1 and x[5] == 0.8
    samples = problem.decode(x).dense.samples
    at_via = int(np.argmin(np.abs(samples.t[0] - 0.1)))
    assert samples.t[0, at_via] == pytest.approx(0.1)
    # q = q0 + a3 t³ + a4 t⁴ from rest with no acceleration: v = 3 a3 T² + 4 a4 T³ and
    # a = 6 a3 T + 12 a4 T² give D = q(T) − q0 = a3 T³ + a4 T⁴ = v T / 2 − a T² / 12.
    np.testing.assert_allclose(samples.q[0, at_via], problem.q_start + v * 0.05 - a * 0.01 / 12, atol=1e-12)
    np.testing.assert_allclose(samples.qd[0, at_via], v, atol=1e-9)
    np.testing.assert_allclose(samples.qdd[0, at_via], a, atol=1e-7)


def test_the_launch_face_wraps_the_periodic_posture_parameter_onto_its_circle(arm3):
    # a goal inside the reach, so that the posture matters (at full reach every z is the straight arm)
    problem = PlanningProblem(arm3, (0, -0.76), (0.5, 0.1), velocity_limits_rad_s="none")
    face = LaunchFace(problem, 0.025)
    assert face.periods[-1] == 2 * np.pi and not face.periods[:-1].any()
    y = np.array([[0.1, 0.2, 0.3, 0.1, -0.1, 0.2, 0.9, 1.5 * np.pi]])
    x = face.to_x(y)[0]
    assert x[problem.layout.posture.start] == pytest.approx(-0.5 * np.pi, abs=1e-15)
    np.testing.assert_array_equal(problem.decode(x).q_goal, problem.q_goal(np.array([[-0.5 * np.pi]]))[0])


@pytest.mark.parametrize("periodic", [True, False])
def test_refinements_cross_the_cut_of_the_posture_circle_and_the_problem_sees_only_its_box(monkeypatch, periodic):
    from abc_traj.motion.decision import DecisionLayout
    from abc_traj_studies.experiments import problem_of

    # a random 4-link scene whose good plans have z1 at ±π, where the problem's box cuts the circle
    problem = problem_of("random 3869115933")
    z1 = problem.layout.posture.start
    beyond, seen = [], []
    wrapped, evaluate = DecisionLayout.wrapped, problem.evaluate
    monkeypatch.setattr(DecisionLayout, "wrapped",
                        lambda self, X: beyond.append(np.abs(np.asarray(X)[..., z1]) > np.pi) or wrapped(self, X))
    monkeypatch.setattr(problem, "evaluate", lambda X, **options: seen.append(np.array(X)) or evaluate(X, **options))
    result = plan(problem, max_evals=3000, seed=0, settings=HybridSettings(periodic_posture=periodic))
    crossed = int(sum(np.sum(b) for b in beyond))
    points = np.concatenate(seen)
    assert (points >= problem.bounds[:, 0]).all() and (points <= problem.bounds[:, 1]).all()
    if periodic:
        assert crossed > 0 and result.feasible and abs(result.solution.z[0]) > 3.1
    else:
        assert crossed == 0


def test_without_a_periodic_entry_the_setting_changes_nothing(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    plans = [plan(problem, max_evals=2000, seed=3, settings=HybridSettings(periodic_posture=periodic))
             for periodic in (True, False)]
    np.testing.assert_array_equal(plans[0].solution.x, plans[1].solution.x)


def test_the_launch_face_search_finds_the_2r_optimum_that_lies_on_it(arm2):
    # The free 2R optimum waits 0.1 s at the start (docs/RESULTS.md): a point of the face with a = v = 0.
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    result = plan(problem, max_evals=4000, seed=1, settings=HybridSettings(face_share=0.9))
    assert result.optimizer.nfev <= 4000 and result.feasible
    assert result.solution.terms.f == pytest.approx(5.25652, abs=2e-3)
    history = result.optimizer.history_fun
    assert len(history) == result.optimizer.nfev - result.repair_nfev and np.all(np.diff(history) <= 0)
    # Both colonies count as colony, not as refinement: 30 % of each search's budget (the box gets
    # 10 % of the 3750 left after the repair's 250, the face 90 %).
    colonies = result.optimizer.nfev - result.repair_nfev - result.optimizer.polish_nfev
    assert int(0.3 * 375) + int(0.3 * 3375) - 20 <= colonies <= int(0.3 * 375) + int(0.3 * 3375)


@pytest.mark.parametrize("own_finish", [0.0, 0.5, 1.0])
def test_the_rest_of_the_search_goes_to_the_search_with_the_better_plan(arm2, own_finish):
    # The free 2R optimum lies on the launch face (a = v = 0), so the face search has the better plan.
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    result = plan(problem, max_evals=4000, seed=0, settings=HybridSettings(own_finish=own_finish))
    spent = result.optimizer.search_nfev
    assert sum(spent.values()) == result.optimizer.nfev - result.repair_nfev
    face = int(HYBRID.face_share * (4000 - 250))  # each search's budget, once the repair's 250 are kept
    box = 4000 - 250 - face
    if own_finish == 1:  # each search to its own end; the face gets at most what the box leaves unspent
        assert spent["box"] <= box and spent["launch face"] <= face + (box - spent["box"])
    else:  # the box's last refinement is over 30 % of its budget (colony 30 %, four refinements of 6 % before
        # it): it gives (1 − own_finish) of that away
        given = (1 - own_finish) * 0.3 * box
        assert spent["box"] < box - given and spent["launch face"] > face + given
    assert result.solution.terms.f == pytest.approx(5.25652, abs=2e-3)


@pytest.mark.parametrize("generations", [0, 20])
def test_the_finish_leaves_a_restart_too_short_to_run_to_the_polish(arm2, generations):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)],
                              velocity_limits_rad_s="none")
    result = plan(problem, max_evals=6000, seed=0,
                  settings=HybridSettings(polish_generations=generations, slsqp_steps=0))
    optimizer = result.optimizer
    search_evals = 6000 - 250
    if generations:  # the polish has what the restarts left: less than 20 generations of the next one
        assert 0 < optimizer.nelder_mead_nfev < 20 * 9 * 2 ** 6
        assert sum(optimizer.search_nfev.values()) == search_evals
    else:  # restarts to the end, the last one cut short by the budget
        assert optimizer.nelder_mead_nfev == 0 and sum(optimizer.search_nfev.values()) > search_evals - 9 * 2**6
    assert result.feasible and optimizer.slsqp_nfev == 0
    assert f"SLSQP 0 and Nelder–Mead {optimizer.nelder_mead_nfev}," in optimizer.message


def test_the_polish_brings_the_2r_obstacle_plan_onto_its_optimum_vertex(arm2):
    # At the best-known optimum (docs/RESULTS.md) three bounds and the clearance at one sample are
    # active and f rises linearly away from it; the finish's CMA-ES stops 1e-5 to 1e-4 above it.
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)], link_radius="none",
                              velocity_limits_rad_s="none")
    result = plan(problem, max_evals=20_000, seed=1)
    optimizer = result.optimizer
    assert 7 < optimizer.slsqp_nfev <= 5 * (problem.dim + 1)  # a gradient at least, within its share
    assert f"SLSQP {optimizer.slsqp_nfev} and Nelder–Mead {optimizer.nelder_mead_nfev}," in optimizer.message
    assert sum(optimizer.search_nfev.values()) == 20_000 - 400  # all but the timing repair's 2 %
    # feasible at the dense check with the links as lines, as the paper's case plans them
    assert result.solution.feasible and result.solution.terms.f == pytest.approx(14.67805003, abs=1e-6)


@pytest.mark.slow
def test_the_polish_snaps_the_free_2r_plan_onto_its_waiting_optimum(arm2):
    # The optimum (docs/RESULTS.md) waits at the start for the shortest first segment and turns the
    # shoulder alone in the shortest second: x = [−π/2, 0, 0, 0, 0.1, 0.1]. Around it f is nearly
    # flat (the joint travel has a kink at the via), and without the snaps this run ends 6e-9 above.
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), link_radius="none", velocity_limits_rad_s="none")
    snapped = plan(problem, max_evals=20_000, seed=0)
    assert snapped.optimizer.snap_nfev == 3 and "polish by wait snaps 3, SLSQP" in snapped.optimizer.message
    # After the snap, the last steps (Nelder–Mead, the timing repair) still move the point by
    # 1e-11 to 1e-9, amounts that follow the floating-point order of the sums (machine, threads);
    # 1e-8 allows that and is still far below the 2e-5 at which the run without the snaps ends.
    optimum = np.array([-np.pi / 2, 0, 0, 0, 0.1, 0.1])
    np.testing.assert_allclose(snapped.solution.x, optimum, rtol=0, atol=1e-8)
    unsnapped = plan(problem, max_evals=20_000, seed=0, settings=HybridSettings(wait_snaps=False))
    assert unsnapped.optimizer.snap_nfev == 0
    assert np.abs(unsnapped.solution.x - optimum).max() > 1e-6  # so the tolerance above tells them apart
    assert unsnapped.solution.terms.f > snapped.solution.terms.f


def test_settings_parse_from_text_and_name_what_differs():
    settings = HybridSettings.parse("starts=6, sigma=0.1, launch_velocities=false")
    assert (settings.starts, settings.sigma, settings.launch_velocities) == (6, 0.1, (False,))
    assert settings.label() == "starts=6, launch_velocities=false, sigma=0.1"
    assert HybridSettings.parse(settings.label()) == settings
    assert HybridSettings.parse("launch_velocities=").launch_velocities == ()
    assert HybridSettings.parse("") == HYBRID and HYBRID.label() == ""
    unsnapped = HybridSettings.parse("wait_snaps=False")
    assert not unsnapped.wait_snaps and unsnapped.label() == "wait_snaps=false"


@pytest.mark.parametrize("text, message", [
    ("stars=6", "not a hybrid setting: 'stars=6'"),
    ("starts", "not a hybrid setting"),
    ("starts=six", "starts takes a whole number, not 'six'"),
    ("launch_velocities=yes", "true or false"),
    ("wait_snaps=yes", "wait_snaps takes true or false, not 'yes'"),
    ("face_share=1", "out of range: face_share"),
    ("own_finish=1.5", "out of range: own_finish"),
    ("penalty=-1", "out of range: penalty"),
    ("polish_generations=-1", "out of range: polish_generations"),
    ("slsqp_steps=-1", "out of range: slsqp_steps"),
    ("colony=1, sigma=0", "out of range: sigma, colony"),
])
def test_settings_that_cannot_be_are_refused_by_name(text, message):
    with pytest.raises(ValueError, match=message):
        HybridSettings.parse(text)


def test_settings_belong_to_the_default_planner(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    with pytest.raises(ValueError, match="method='hybrid'"):
        plan(problem, method="paper", max_evals=200, settings=HYBRID)


def test_the_study_script_compares_the_default_with_a_variant(tmp_path):
    from conftest import REPO

    page = tmp_path / "study.md"
    command = [sys.executable, str(REPO / "scripts" / "study_planner.py"), "--scenes", "1", "--seeds", "1",
               "--evals", "400", "--processes", "1", "--methods", "hybrid (default)", "--out", str(page)]
    done = subprocess.run([*command, "--variant", "starts=3, face_share=0.3"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = [line for line in page.read_text().splitlines() if line.startswith("| hybrid")]
    assert [row.split(" | ")[0] for row in rows] == ["| hybrid (default)", "| hybrid [starts=3, face_share=0.3]"]
    refused = subprocess.run([*command, "--variant", "stars=2"], capture_output=True, text=True)
    assert refused.returncode == 2 and "not a hybrid setting: 'stars=2'" in refused.stderr
    assert "Traceback" not in refused.stderr
    unknown = subprocess.run([*command, "--methods", "ABC batch, penalty (paper)", "simplex"],
                             capture_output=True, text=True)
    assert unknown.returncode == 2 and "not ['simplex']" in unknown.stderr


@pytest.mark.parametrize("max_evals", [12, 60, 300, 1000])
def test_small_budgets_are_kept_with_or_without_the_face(arm2, max_evals):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[(0.3, -0.3, 0.05)])
    result = plan(problem, max_evals=max_evals, seed=0)
    assert result.optimizer.nfev <= max_evals and len(result.optimizer.history_fun) <= max_evals


def test_progress_shows_the_best_feasible_f_and_nothing_while_none_is_feasible():
    from scipy.optimize import OptimizeResult

    from abc_traj.planning.hybrid import feasible_value, reporter

    seen = []
    report = reporter(lambda nfev, best: seen.append((nfev, best)))
    for nfev, fun, violation in ((10, 120.0, 0.5), (20, 130.0, 0.2), (30, 40.0, 0.0)):
        report(OptimizeResult(nfev=nfev, fun=fun, violation=violation))
    assert seen[2] == (30, 40.0) and all(np.isnan(best) for _, best in seen[:2])
    assert feasible_value(5.0, 0.0) == 5.0 and np.isnan(feasible_value(5.0, 1e-9))
