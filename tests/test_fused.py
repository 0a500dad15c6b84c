"""The fused evaluation gives the numpy evaluation's f and violation, with Pinocchio's torques."""

import numpy as np
import pytest
from conftest import ERD_ROBOTS, HUMAN_ARM, PLANAR_2R

from abc_traj.model.robot import PlanarArm
from abc_traj.motion import fused
from abc_traj.motion.obstacles import Capsule, Circle, ConvexPolygon, Rectangle
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem

OBSTACLE = (0.30, -0.30, 0.05)
SHAPES = {  # each where a good share of the random motions pass through it
    "circle": Circle((0.3, -0.3), 0.05),
    "rectangle": Rectangle((0.3, 0.25), 0.2, 0.1, 30.0),
    "polygon": ConvexPolygon(((-0.3, 0.1), (-0.1, 0.2), (-0.2, 0.4))),
    "capsule": Capsule((-0.4, -0.2), (-0.1, -0.4), 0.04),
    "capsule with equal ends": Capsule((0.4, 0.4), (0.4, 0.4), 0.03),
}
CANDIDATES = 2000


def _reference(problem: PlanningProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """f and the violation of the numpy evaluation that the fused one replaces."""
    evaluation = problem.evaluate_batch(X)
    return evaluation.terms.f, evaluation.violation


def _random(problem: PlanningProblem, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(*problem.bounds.T, (CANDIDATES, problem.dim))


def _one_ulp_sensitivity(problem: PlanningProblem, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far the reference itself moves when every entry of X moves by one ulp, either way."""
    f, v = _reference(problem, X)
    moves = []
    for direction in (np.inf, -np.inf):
        moved = np.clip(np.nextafter(X, direction), *problem.bounds.T)
        fm, vm = _reference(problem, moved)
        moves.append((np.abs(fm - f), np.abs(vm - v)))
    return np.maximum(moves[0][0], moves[1][0]), np.maximum(moves[0][1], moves[1][1])


@pytest.fixture(scope="module")
def arms():
    return {"2R": PlanarArm(PLANAR_2R, num_threads=1), "3R": PlanarArm(HUMAN_ARM, num_threads=1)}


def _problem(arms, name, obstacles, link_radius="urdf"):
    reach = arms[name].reach_m[1]
    return PlanningProblem(arms[name], (0, -reach), (reach, 0), obstacles=obstacles, fused=True,
                           link_radius=link_radius)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["2R", "3R"])
def test_free_case_f_and_violation_unchanged_to_1e12(arms, name):
    problem = _problem(arms, name, ())
    X = _random(problem)
    f, violation = problem.evaluate(X)
    f_ref, violation_ref = _reference(problem, X)
    np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=0)
    np.testing.assert_allclose(violation, violation_ref, rtol=1e-12, atol=1e-12)
    assert (violation_ref > 0).sum() > 10  # torque and joint limits are exercised
    np.testing.assert_array_equal(problem.fitness(X), f)


@pytest.mark.slow
@pytest.mark.parametrize("name, obstacles", [("2R", [OBSTACLE]), ("3R", [OBSTACLE, (0.2, 0.2, 0.1)])])
def test_obstacle_case_unchanged_to_1e12_or_within_the_references_own_rounding(arms, name, obstacles):
    problem = _problem(arms, name, obstacles)
    X = _random(problem, seed=1)
    f, violation = problem.evaluate(X)
    f_ref, violation_ref = _reference(problem, X)
    np.testing.assert_array_equal(problem.fitness(X), f)
    assert (f_ref > problem.evaluate_batch(X).terms.f_f).sum() > CANDIDATES / 2  # most penetrate
    _assert_same_to_1e12_or_the_references_rounding(problem, X, (f, violation), (f_ref, violation_ref))


@pytest.mark.slow
@pytest.mark.parametrize("link_radius", ["none", "urdf"])
@pytest.mark.parametrize("shape", SHAPES)
def test_every_shape_with_line_and_capsule_links_unchanged_to_1e12_or_the_references_rounding(
        arms, shape, link_radius):
    problem = _problem(arms, "2R", [SHAPES[shape]], link_radius)
    assert link_radius == "none" or problem.link_radii_m.min() > 0  # the 2R's links are capsules
    X = _random(problem, seed=4)
    f, violation = problem.evaluate(X)
    reference = problem.evaluate_batch(X)
    assert 0.2 < np.mean(reference.terms.f > reference.terms.f_f) < 0.98  # both through and past it
    _assert_same_to_1e12_or_the_references_rounding(problem, X, (f, violation), (reference.terms.f,
                                                                                 reference.violation))


def _assert_same_to_1e12_or_the_references_rounding(problem, X, fused, reference):
    (f, violation), (f_ref, violation_ref) = fused, reference
    strict = np.abs(f - f_ref) <= 1e-12 * np.abs(f_ref)
    assert strict.mean() >= 0.95  # more where short segments (large coefficients) are many
    # The rest are candidates whose polynomials sum terms of 1e4..1e5 to angles of order 1, where
    # the numpy matrix product and the compiled sum round differently; there the reference itself
    # moves by about as much when its input moves by one ulp. f sums some 200 sampled terms, so a
    # few candidates in a thousand differ by a few 1e-12 relative however the input moves.
    f_noise, violation_noise = _one_ulp_sensitivity(problem, X[~strict]) if not strict.all() else (0.0, 0.0)
    assert np.all(np.abs(f - f_ref)[~strict] <= 5e-12 * np.abs(f_ref[~strict]) + 20 * f_noise)
    close = np.abs(violation - violation_ref) <= 1e-12 * np.maximum(1, violation_ref)
    assert close.mean() >= 0.95
    assert np.all(np.abs(violation - violation_ref)[~strict] <= 1e-12 * np.maximum(1, violation_ref[~strict])
                  + 20 * violation_noise)


@pytest.mark.parametrize("name, obstacles", [("2R", [OBSTACLE]), ("3R", [OBSTACLE]),
                                             ("2R", [SHAPES["rectangle"], SHAPES["capsule"]])])
def test_swept_violation_near_feasible_motions(arms, name, obstacles):
    """Slow motions around a planned one: the swept bound between samples decides feasibility."""
    problem = _problem(arms, name, obstacles)
    planned = plan(problem, max_evals=2000, seed=0, mode="feasibility").solution.x
    rng = np.random.default_rng(2)
    spread = 0.02 * (problem.bounds[:, 1] - problem.bounds[:, 0])
    X = np.clip(planned + rng.normal(size=(CANDIDATES, problem.dim)) * spread, *problem.bounds.T)
    f, violation = problem.evaluate(X)
    f_ref, violation_ref = _reference(problem, X)
    _assert_same_to_1e12_or_the_references_rounding(problem, X, (f, violation), (f_ref, violation_ref))
    np.testing.assert_array_equal(violation == 0, violation_ref == 0)  # Deb's rules see the same
    assert 0 < (violation_ref == 0).sum() < CANDIDATES  # both sides of the boundary are tested
    swept_only = problem.evaluate_batch(X)
    assert np.any((swept_only.limit_excess == 0) & (violation_ref > 0))  # the obstacle part matters


def test_continuous_joints_without_limits(tmp_path):
    urdf = tmp_path / "continuous_2r.urdf"
    urdf.write_text(PLANAR_2R.read_text().replace('type="revolute"', 'type="continuous"'))
    arm = PlanarArm(urdf, num_threads=1)
    assert arm._is_continuous.all()
    problem = PlanningProblem(arm, (0, -0.6), (0.6, 0), obstacles=[OBSTACLE], fused=True)
    X = _random(problem)[:200]
    f, violation = problem.evaluate(X)
    f_ref, violation_ref = _reference(problem, X)
    assert np.mean(np.abs(f - f_ref) <= 1e-12 * f_ref) >= 0.98
    np.testing.assert_allclose(f, f_ref, rtol=1e-9)
    np.testing.assert_allclose(violation, violation_ref, rtol=1e-9, atol=1e-12)


def test_double_pendulum_has_no_torque_limits():
    arm = PlanarArm(ERD_ROBOTS / "double_pendulum_description/urdf/double_pendulum.urdf", num_threads=1)
    problem = PlanningProblem(arm, start_q=(0.0, 0.0), goal_q=(1.0, 0.5), fused=True)
    assert np.isnan(problem.torque_limits_Nm).all()
    X = _random(problem)[:200]
    np.testing.assert_allclose(problem.evaluate(X)[0], _reference(problem, X)[0], rtol=1e-12)


def test_pinocchio_computes_every_torque(arms, monkeypatch):
    problem = _problem(arms, "2R", [OBSTACLE])
    X = _random(problem)[:5]
    samples = problem.evaluate_batch(X).samples.q.shape[1]
    calls = []
    rnea = fused.pin.rneaInParallel

    def counted(threads, pool, q, v, a):
        calls.append(q.shape)
        return rnea(threads, pool, q, v, a)

    monkeypatch.setattr(fused.pin, "rneaInParallel", counted)
    f = problem.fitness(X)
    assert calls == [(2, 5 * samples)]  # one call, every sample of every candidate
    # Torques scaled by Pinocchio change f: they are not computed anywhere else.
    monkeypatch.setattr(fused.pin, "rneaInParallel", lambda *a: 10 * rnea(*a))
    assert not np.allclose(problem.fitness(X), f)


def test_bad_candidates_are_refused_as_before(arms):
    problem = _problem(arms, "2R", ())
    X = _random(problem)[:3]
    X[1, 2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        problem.fitness(X)
    with pytest.raises(ValueError, match="shape"):
        problem.fitness(np.zeros((2, problem.dim + 1)))
    X[1, 2] = 0.0
    X[1, 4] = 0.0
    with pytest.raises(ValueError, match="positive"):
        problem.fitness(X)
    assert problem.fitness(X[0].tolist()).shape == (1,)  # one vector, as a list


@pytest.mark.parametrize("goal", [(0.76, 0.0), (0.2, 0.3), (-0.1, -0.05)])
def test_the_compiled_goal_posture_map_gives_the_posture_maps_angles(arms, goal):
    arm = arms["3R"]
    problem = PlanningProblem(arm, (0, -0.76), goal)
    assert problem.num_posture_params == 1 and problem.fused
    X = _random(problem, seed=6)
    X[:5, -1] = [0.0, np.pi / 2, -np.pi / 2, np.pi, -np.pi]  # where the map switches branch or ends
    evaluator = problem._fused_evaluator()
    compiled = np.empty((len(X), arm.n))
    fused.goal_postures(X, problem.dim - 1, evaluator.goal_point, arm.link_lengths_m, evaluator.annuli,
                        arm._link_angles_rad, arm.axis_signs, compiled)
    np.testing.assert_allclose(compiled, problem.q_goal(problem.split(X)[3]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(arm.tip_position(compiled), np.broadcast_to(goal, (len(X), 2)), atol=1e-9)


@pytest.mark.parametrize("core, message", [
    (np.array([[0.3, np.nan]]), "within ±1000 m"),
    (np.zeros((0, 2)), "within ±1000 m"),
    (np.array([[0.3, -0.3], [0.5, -0.3], [0.4, -0.3 + 1e-9]]), "at least 1e-06 m thick"),  # a sliver
    (np.array([[0.0, 0.0], [1.0, 0.0], [0.2, 0.2], [0.0, 1.0]]), "convex"),
])
def test_a_users_compiled_core_is_checked_before_the_kernels_see_it(arms, core, message):
    class Core(Circle):  # a user's shape with a compiled form of its own
        def compiled_core(self):
            return core

    with pytest.raises(ValueError, match=f"compiled form of the obstacle circle .*{message}"):
        fused.compiled_obstacles([Core((0.3, -0.3), 0.05)], 0.01)


def _many_vertices(arms):
    """A problem whose obstacles have the vertices that make the RNEA run on the helper thread."""
    return _problem(arms, "2R", [SHAPES["rectangle"], SHAPES["polygon"], SHAPES["capsule"]])


def test_the_torques_on_the_helper_thread_give_the_same_bits(arms, monkeypatch):
    problem = _many_vertices(arms)
    assert problem._fused_evaluator().vertices >= fused.OVERLAP_MIN_VERTICES
    X = _random(problem, seed=5)[:40]
    monkeypatch.setattr(fused, "_SPARE_CORE", True)
    threads = []
    rnea = fused.pin.rneaInParallel

    def recorded(*args):
        threads.append(fused.threading.current_thread().name)
        return rnea(*args)

    monkeypatch.setattr(fused.pin, "rneaInParallel", recorded)
    overlapped = problem.evaluate(X)
    monkeypatch.setattr(fused, "OVERLAP_MIN_ROWS", 10**9)
    alone = problem.evaluate(X)
    assert threads[0] != fused.threading.current_thread().name  # the helper computed the first batch's torques
    assert threads[1] == fused.threading.current_thread().name
    for a, b in zip(overlapped, alone, strict=True):
        np.testing.assert_array_equal(a, b)
    reference = _reference(problem, X)
    _assert_same_to_1e12_or_the_references_rounding(problem, X, overlapped, reference)


def test_an_error_on_the_helper_thread_reaches_the_caller(arms, monkeypatch):
    problem = _many_vertices(arms)
    X = _random(problem, seed=6)[:20]
    monkeypatch.setattr(fused, "_SPARE_CORE", True)
    expected = problem.evaluate(X)
    rnea = fused.pin.rneaInParallel

    def failing(*args):
        raise RuntimeError("no torques today")

    monkeypatch.setattr(fused.pin, "rneaInParallel", failing)
    with pytest.raises(RuntimeError, match="no torques today"):
        problem.evaluate(X)
    monkeypatch.setattr(fused.pin, "rneaInParallel", rnea)
    np.testing.assert_array_equal(problem.evaluate(X)[0], expected[0])  # the helper serves the next batch


_FORKED = {}


def _evaluate_forked(seed):
    problem = _FORKED["problem"]
    return problem.evaluate(_random(problem, seed=seed)[:20])


def test_a_forked_process_evaluates_without_its_parents_helper(arms, monkeypatch):
    """A child forked after the parent's helper thread started has no such thread: it starts its own."""
    import multiprocessing

    problem = _many_vertices(arms)
    monkeypatch.setattr(fused, "_SPARE_CORE", True)
    expected = problem.evaluate(_random(problem, seed=7)[:20])  # starts this thread's helper
    _FORKED["problem"] = problem
    with multiprocessing.get_context("fork").Pool(1) as pool:
        got = pool.apply_async(_evaluate_forked, (7,)).get(timeout=120)
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("shape", SHAPES)
def test_each_cores_bounding_circle_holds_the_core(shape):
    core = np.asarray(SHAPES[shape].compiled_core(), float).reshape(-1, 2)
    circles = fused.compiled_obstacles([SHAPES[shape]], 0.01)[-1]
    centre, radius = circles[0, :2], circles[0, 2]
    assert np.all(np.hypot(*(core - centre).T) <= radius)
    assert np.max(np.hypot(*(core - centre).T)) >= radius * (1 - 1e-9) - 1e-15  # and touches it: no looser
