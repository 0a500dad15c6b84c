"""The planning problem: decision vector, batched evaluation, decoding, bad arguments."""

import numpy as np
import pinocchio as pin
import pytest

from abc_traj.planning.planner import plan
from abc_traj.planning.problem import DENSE_FACTOR, PlanningProblem

REACH_2R, REACH_3R = 0.6096, 0.76
OBSTACLE = (0.30, -0.30, 0.05)
WAIT_THEN_TURN = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])


@pytest.fixture(scope="module")
def obstacle_2r(arm2):
    return PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[OBSTACLE], velocity_limits_rad_s="none")


def test_decision_vector_of_the_papers_2r_case(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0))
    assert problem.dim == 6  # the paper's six parameters
    np.testing.assert_allclose(problem.bounds[:2], [[-np.pi, np.pi]] * 2)
    np.testing.assert_allclose(problem.bounds[2:4], [[-np.pi / 4, np.pi / 4]] * 2)
    np.testing.assert_allclose(problem.bounds[4:], [[0.1, 8.0]] * 2)
    assert problem.names[0] == "via1_q[shoulder] (rad)" and problem.names[-1] == "T2 (s)"
    np.testing.assert_allclose(problem.q_start, [-np.pi / 2, 0], atol=1e-7)


def test_human_arm_has_the_papers_eight_parameters(arm3):
    problem = PlanningProblem(arm3, (0, -REACH_3R), (REACH_3R, 0))
    # [q1, q2, q3, q̇1, q̇2, q̇3, t1, t2] plus the goal posture z.
    assert problem.dim == 9
    assert problem.names[-1] == "z1 (rad)"
    two_via = PlanningProblem(arm3, (0, -0.5), (0.5, 0.1), via_points=2)
    assert two_via.dim == 2 * 3 * 2 + 3 + 1


def test_goal_posture_follows_z_and_reaches_the_goal(arm3):
    problem = PlanningProblem(arm3, (0, -0.5), (0.4, 0.2))
    rng = np.random.default_rng(0)
    X = rng.uniform(*problem.bounds.T, (16, problem.dim))
    evaluation = problem.evaluate_batch(X)
    tips = evaluation.chain_m[:, -1, -1]
    np.testing.assert_allclose(tips, np.broadcast_to([0.4, 0.2], tips.shape), atol=1e-6)
    assert len({tuple(np.round(q, 6)) for q in evaluation.q_goal}) == 16


def test_batched_evaluation_equals_row_by_row(obstacle_2r):
    rng = np.random.default_rng(1)
    X = rng.uniform(*obstacle_2r.bounds.T, (7, obstacle_2r.dim))
    f, violation = obstacle_2r.evaluate(X)
    assert f.shape == violation.shape == (7,)
    for row in range(7):
        f_row, v_row = obstacle_2r.evaluate(X[row])
        assert f_row[0] == pytest.approx(f[row], rel=1e-12)
        assert v_row[0] == pytest.approx(violation[row], rel=1e-12)


def test_torques_are_pinocchio_rnea_of_the_samples(obstacle_2r, arm2):
    evaluation = obstacle_2r.evaluate_batch(WAIT_THEN_TURN)
    data = arm2.model.createData()
    s = evaluation.samples
    for k in range(0, s.q.shape[1], 7):
        expected = pin.rnea(arm2.model, data, s.q[0, k], s.qd[0, k], s.qdd[0, k])
        np.testing.assert_allclose(evaluation.tau_Nm[0, k], expected, atol=1e-10)


def test_obstacle_in_the_path_is_penalised_and_infeasible(obstacle_2r):
    # The stretched turn sweeps straight through the circle at (0.3, −0.3).
    evaluation = obstacle_2r.evaluate_batch(WAIT_THEN_TURN)
    depth = evaluation.terms.penetration_m[0]
    # The stretched arm is a ray from the shoulder at angle q1; the centre is 0.3·√2 m out at −45°;
    # the links are capsules of the URDF's cylinders, radius 0.0125 m.
    nearest = 0.3 * np.sqrt(2) * np.abs(np.sin(evaluation.samples.q[0, :, 0] + np.pi / 4)).min()
    assert depth == pytest.approx(0.05 + 0.01 + 0.0125 - nearest, abs=1e-12)
    assert evaluation.terms.f[0] == pytest.approx(evaluation.terms.f_f[0] * (1 + 100 * depth))
    # The violation adds, to the depth in the inflated circle at the samples, the swept depth in
    # the true circle between them (never less than at the samples).
    swept_depth = -evaluation.swept_gaps_m[0, 0]
    assert swept_depth >= depth
    assert evaluation.violation[0] == pytest.approx(depth / 0.06 + (swept_depth - 0.01) / 0.05)
    solution = obstacle_2r.decode(WAIT_THEN_TURN)
    assert not solution.feasible
    assert solution.min_clearance_m == pytest.approx(-0.05 - 0.0125, abs=2e-3)


def test_slacks_hold_exactly_where_the_violation_is_zero_and_measure_each_constraint(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), obstacles=[OBSTACLE], torque_limits_Nm=(5.0,
                              20.0), velocity_limits_rad_s="none")
    X = np.random.default_rng(2).uniform(*problem.bounds.T, (200, problem.dim))
    f, violation, slacks, unpenalised = problem.evaluate(X, slacks=True)
    assert ((slacks.min(axis=1) >= 0) == (violation == 0)).all() and 0 < (violation == 0).sum() < 200
    # f without its penalties: f_f less the excess torque, f itself wherever the slacks hold
    terms = problem.evaluate_batch(X).terms
    np.testing.assert_allclose(unpenalised, terms.f_f - terms.f_ot, rtol=1e-12)
    np.testing.assert_allclose(unpenalised[violation == 0], f[violation == 0], rtol=1e-12)
    # The turn through the circle: each slack is its constraint's margin relative to its size.
    evaluation = problem.evaluate_batch(WAIT_THEN_TURN)
    slacks = problem.constraint_slacks(evaluation)[0]
    tau, q, n = evaluation.tau_Nm[0], evaluation.samples.q[0], evaluation.samples.q.shape[1]
    torque, joints = slacks[: 2 * n], slacks[2 * n : 6 * n]
    np.testing.assert_allclose(torque, (1 - np.abs(tau) / [5.0, 20.0]).ravel(), atol=1e-12)
    assert joints.min() == pytest.approx((np.pi - problem.joint_margin_rad - np.abs(q).max()) / (2 * np.pi))
    gaps, swept = slacks[6 * n : -1], slacks[-1]
    assert gaps.min() == pytest.approx(-evaluation.terms.penetration_m[0] / 0.06)
    assert swept == pytest.approx((evaluation.swept_gaps_m[0, 0] + 0.01) / 0.05)


def test_decode_gives_the_trajectory_and_a_dense_check(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), samples_per_segment=20, velocity_limits_rad_s="none")
    solution = problem.decode(WAIT_THEN_TURN)
    assert solution.feasible
    assert solution.min_clearance_m == np.inf
    np.testing.assert_allclose(solution.q_goal, [0, 0], atol=1e-7)
    np.testing.assert_allclose(solution.segment_times_s, [0.1, 0.1])
    dense = solution.dense.samples
    assert dense.t.shape[1] == 2 * DENSE_FACTOR * 19 + 1
    # The dense grid contains the coarse one, so its peak torque is at least the coarse peak.
    coarse = problem.evaluate_batch(WAIT_THEN_TURN).tau_Nm[0]
    assert np.all(solution.peak_torque_Nm >= np.abs(coarse).max(axis=0) - 1e-12)
    np.testing.assert_allclose(dense.q[0, 0], problem.q_start)
    np.testing.assert_allclose(dense.q[0, -1], solution.q_goal, atol=1e-9)


def test_default_goal_branch_is_nearer_the_start(arm2):
    problem = PlanningProblem(arm2, (0.2, -0.4), (0.4, 0.1))
    up, down = arm2.ik_two_link([0.4, 0.1], -1), arm2.ik_two_link([0.4, 0.1], 1)
    nearer = min((up, down), key=lambda q: np.linalg.norm(q - problem.q_start))
    np.testing.assert_allclose(problem.q_goal(np.zeros((1, 0)))[0], nearer)
    assert problem.q_start[1] >= 0
    forced = PlanningProblem(arm2, (0.2, -0.4), (0.4, 0.1), elbow=-1)
    assert forced.q_start[1] <= 0 and forced.q_goal(np.zeros((1, 0)))[0, 1] <= 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(obstacles=[(0.3, -0.3, -0.05)]), "positive"),
        (dict(obstacles=[(np.nan, -0.3, 0.05)]), "finite"),
        (dict(start=(0, np.nan), goal=(0.6, 0)), "finite"),
        (dict(start=(0, -0.3, 1), goal=(0.6, 0)), "start needs 2 numbers"),
        (dict(start=(0, -0.9), goal=(0.6, 0)), "reaches only"),
        (dict(obstacles=[(0.0, -0.3, 0.05)]), "overlaps the arm in its start pose"),
        (dict(obstacles=[(0.6, 0.0, 0.05)]), "overlaps the arm in its goal pose"),
        (dict(weights=(1, 2, 2)), "weights need 4 numbers"),
        (dict(weights={"jerk": 1.0}), "no cost term named .jerk."),
        (dict(weights={"f_q": -1.0}), "weight of f_q must be a finite number"),
        (dict(torque_limits_Nm=(45, -1)), "positive"),
        (dict(via_points=0), "via_points"),
        (dict(samples_per_segment=1), "samples_per_segment"),
        (dict(margin_m=-0.01), "margin"),
        (dict(start_q=(0, 4.0), start=None), "outside its limits"),
        (dict(start_q=(0, 0)), "not both"),
    ],
)
def test_bad_arguments_raise_clear_errors(arm2, kwargs, message):
    arguments = dict(start=(0, -REACH_2R), goal=(REACH_2R, 0))
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        PlanningProblem(arm2, **arguments)


def test_bad_decision_vectors_raise(obstacle_2r):
    with pytest.raises(ValueError, match=r"shape \(B, 6\)"):
        obstacle_2r.evaluate(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="finite"):
        obstacle_2r.evaluate(np.array([np.nan, 0, 0, 0, 1, 1]))
    with pytest.raises(ValueError, match="positive"):
        obstacle_2r.evaluate(np.array([0, 0, 0, 0, 0.0, 1]))


def test_a_link_that_jumps_over_an_obstacle_between_samples_is_caught(arm2):
    # Five samples per segment: in the quarter turn of 0.1 s the stretched arm turns about 0.5 rad
    # between two samples. A small circle half-way between two sampled arm directions is missed by
    # every sample, but the arm sweeps right through it.
    coarse = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), samples_per_segment=5)
    angles = coarse.evaluate_batch(WAIT_THEN_TURN).samples.q[0, :, 0]
    k = int(np.argmax(np.diff(angles)))
    between = 0.5 * (angles[k] + angles[k + 1])
    center = 0.45 * np.array([np.cos(between), np.sin(between)])
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), samples_per_segment=5,
                              obstacles=[(*center, 0.02)], margin_m=0.0, velocity_limits_rad_s="none")
    evaluation = problem.evaluate_batch(WAIT_THEN_TURN)
    assert evaluation.gaps_m.min() > 0.05  # every sample is well clear
    assert evaluation.terms.penetration_m[0] == 0.0  # so the paper's sampled term sees nothing
    assert evaluation.swept_gaps_m[0, 0] < -0.01  # the swept bound does
    assert evaluation.violation[0] > 0
    solution = problem.decode(WAIT_THEN_TURN)
    assert not solution.feasible and solution.min_clearance_m < 0
    (broken,) = solution.infeasibility
    assert broken["constraint"] == "obstacle" and broken["unit"] == "m"
    assert broken["amount"] >= 0.02 - 1e-9  # the arm passes through the centre: depth = radius
    assert 0.1 < broken["time_s"] < 0.2


def test_swept_gaps_never_exceed_the_gaps_between_samples(arm3):
    # Random motions and circles: the bound from K samples per segment must lie below every gap
    # seen at 100 times the sampling density.
    rng = np.random.default_rng(7)
    circles = [(*rng.uniform(-0.6, 0.6, 2), r) for r in rng.uniform(0.02, 0.08, 4)]
    circles = [c for c in circles if np.hypot(c[0], c[1] + 0.5) > c[2] + 0.3]  # clear of the start
    problem = PlanningProblem(arm3, (0, -0.5), (0.4, 0.2), obstacles=circles, via_points=2)
    X = rng.uniform(*problem.bounds.T, (40, problem.dim))
    seen = problem.evaluate_batch(X, 100 * 9 + 1).gaps_m.min(axis=(1, 2))
    for k in (4, 10, 50):
        bound = problem.evaluate_batch(X, k).swept_gaps_m
        assert np.all(bound <= seen + 1e-12)
    # At the default sampling the bound is close to the truth where the links stay clear.
    clear = seen > 0
    assert clear.sum() >= 20
    assert np.median((seen - bound)[clear]) < 0.005


def test_infeasibility_names_the_torque_joint_time_and_excess(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), torque_limits_Nm=(5.0, 20.0),
                              velocity_limits_rad_s="none")
    solution = problem.decode(WAIT_THEN_TURN)
    assert not solution.feasible
    (broken,) = solution.infeasibility
    tau = np.abs(solution.dense.tau_Nm[0, :, 0])
    assert broken["constraint"] == "torque" and broken["where"] == "joint shoulder"
    assert broken["amount"] == pytest.approx(tau.max() - 5.0)
    assert broken["time_s"] == pytest.approx(solution.dense.samples.t[0, tau.argmax()])
    assert broken["limit"] == 5.0 and broken["unit"] == "N·m"


def test_joint_limits_are_kept_a_margin_inside_at_the_samples_but_judged_at_the_true_limits(arm2):
    # The start on the shoulder's upper limit: the margin must not make it infeasible there.
    problem = PlanningProblem(arm2, start_q=(np.pi, 0.5), goal_q=(0.0, 0.0), joint_margin_rad=0.05)
    lower, upper = problem._kept_limits_rad
    np.testing.assert_allclose(lower, -np.pi + 0.05)
    np.testing.assert_allclose(upper, [np.pi, np.pi - 0.05])
    # A via point 0.02 rad inside the elbow's upper limit, at rest: within the true limits
    # everywhere (dense check), but inside the margin at the samples.
    x = np.array([1.5, np.pi - 0.02, 0.0, 0.0, 1.0, 1.0])
    evaluation = problem.evaluate_batch(x)
    assert evaluation.samples.q[0, :, 1].max() == pytest.approx(np.pi - 0.02)
    assert evaluation.limit_excess[0] == pytest.approx(0.03 / (2 * np.pi))
    assert problem.dense_excess(x)[0] == 0.0
    assert not [item for item in problem.decode(x).infeasibility if item["constraint"] == "joint_limit"]
    with pytest.raises(ValueError, match="joint margin"):
        PlanningProblem(arm2, start_q=(0, 0), goal_q=(1, 0), joint_margin_rad=-0.1)


def test_a_start_on_a_limit_left_by_rounding_alone_is_feasible(arm2):
    # The elbow starts folded at its lower limit and turns inward; the polynomial's first dense
    # sample comes out 2.3e-13 rad beyond the limit from rounding, which is not a motion.
    problem = PlanningProblem(arm2, start_q=(-1.6974697850541165, -np.pi), goal_q=(-0.83, -2.265))
    x = np.array([-1.1163229434053608, -3.0618185273769023, 0.7853981633974483, 0.07686209022758983,
                  4.1540169498002735, 0.5062839849956479])
    solution = problem.decode(x)
    beyond = -np.pi - solution.dense.samples.q[0, :, 1]
    assert 0 < beyond.max() < 1e-12
    assert solution.feasible, solution.infeasibility
    assert problem.dense_excess(x)[0] == 0  # so the timing repair leaves it alone


def test_angles_solved_from_points_take_the_short_way_round_and_given_angles_are_kept():
    from abc_traj.model.robot import PlanarArm

    arm = PlanarArm("erd:double_pendulum_simple")  # ±π joints; straight down is q1 = ±π
    reach = arm.reach_m[1]
    problem = PlanningProblem(arm, (0.0, -reach), (reach, 0.0))
    q_goal = problem.q_goal(np.zeros((1, 0)))[0]
    np.testing.assert_allclose(arm.tip_position(problem.q_start), (0.0, -reach), atol=1e-6)
    assert abs(q_goal[0] - problem.q_start[0]) == pytest.approx(np.pi / 2, abs=1e-6)  # a quarter turn, not 3/4
    given = PlanningProblem(arm, start_q=(np.pi, 0.0), goal_q=(-np.pi / 2, 0.0))
    assert given.q_start[0] == np.pi and given.q_goal(np.zeros((1, 0)))[0, 0] == -np.pi / 2


def test_a_joint_that_turns_past_its_limit_between_two_samples_is_a_violation(arm2):
    # The elbow starts on its lower limit (the joint margin cannot apply to a fixed start) and the
    # via lies there too, moving out of the range: the motion turns back between two samples.
    problem = PlanningProblem(arm2, start_q=(-np.pi / 2, -np.pi), goal_q=(0.3, -1.0), velocity_limits_rad_s="none")
    x = np.array([0.67, -np.pi, 0.069, -0.048, 6.545, 0.122])
    coarse = problem.evaluate_batch(x[None])
    assert coarse.samples.q[0, :, 1].min() >= -np.pi - 1e-12  # every sample keeps the limit
    solution = problem.decode(x)
    assert not solution.feasible
    assert [item["constraint"] for item in solution.infeasibility] == ["joint_limit"]
    past = solution.infeasibility[0]["amount"]  # found by the dense samples, in rad
    # seen between the coarse samples (their violation is relative to the joint's range)
    assert coarse.violation[0] * 2 * np.pi == pytest.approx(past, rel=0.01)
    fused = PlanningProblem(arm2, start_q=(-np.pi / 2, -np.pi), goal_q=(0.3, -1.0), fused=True,
                            velocity_limits_rad_s="none")
    np.testing.assert_allclose(fused.evaluate(x[None])[1], coarse.violation, rtol=1e-9, atol=1e-15)


def test_a_pose_that_cannot_be_held_against_gravity_is_said_before_planning(arm2):
    # The goal holds both 0.175 kg, 0.3048 m rods stretched level: g·m·(l/2 + 3l/2) at the shoulder
    # and g·m·l/2 at the elbow; hanging straight down, the start needs none.
    g, m, length = 9.81, 0.175, 0.3048
    shoulder, elbow = g * m * 2 * length, g * m * length / 2
    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), torque_limits_Nm=(0.5, 0.2))
    assert problem.no_feasible_motion == (
        f"holding the goal pose against gravity alone needs {shoulder:.4g} N·m at joint shoulder, above its "
        "limit 0.5 N·m",
        f"holding the goal pose against gravity alone needs {elbow:.4g} N·m at joint elbow, above its limit 0.2 N·m")
    assert PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), torque_limits_Nm=(1.1, 0.3)).no_feasible_motion == ()
    assert PlanningProblem(arm2, (0, -0.6096), (0.6096, 0)).no_feasible_motion == ()


def _flat_2r_facing_back(tmp_path, shoulder_limit: str):
    """The 2R arm lying flat (gravity along the joint axes), pointing along −x at q = 0, with the
    shoulder's limits ±shoulder_limit: its default goal (reach, 0) needs the shoulder at ±π."""
    from conftest import broken_2r

    from abc_traj.model.robot import PlanarArm

    shoulder = "joint[@name='shoulder']"
    return PlanarArm(broken_2r(tmp_path, (f"{shoulder}/origin", "rpy", "0 0 3.141592653589793"),
                               (f"{shoulder}/limit", "lower", f"-{shoulder_limit}"),
                               (f"{shoulder}/limit", "upper", shoulder_limit)))


def test_an_end_point_just_past_a_joint_limit_is_planned_at_the_limit(tmp_path):
    arm = _flat_2r_facing_back(tmp_path, "3.14159")  # π written to six figures: 2.7e-6 rad short of it
    reach = arm.reach_m[1]
    problem = PlanningProblem(arm, (0, -reach), (reach, 0))
    q_goal = problem.q_goal(np.zeros((1, 0)))[0]
    assert abs(q_goal[0]) == 3.14159
    np.testing.assert_allclose(arm.tip_position(q_goal), (reach, 0), atol=1e-5)
    assert plan(problem, max_evals=200, seed=0).solution.feasible


def test_an_end_point_past_a_joint_limit_is_refused_naming_the_joint_and_its_limits(tmp_path):
    from abc_traj.model.robot import PlanarArm

    arm = PlanarArm("erd:borinot_flying_arm_2")  # its default goal needs the shoulder 1 rad past its limit
    reach = arm.reach_m[1]
    with pytest.raises(ValueError, match=r"^the goal point needs joint 'flying_arm_2__j_bl_link1' at 2.677945 rad, "
                                         r"outside its limits \[-1.670796, 1.670796\] rad \(also a whole turn away\)$"):
        PlanningProblem(arm, (0, -reach), (reach, 0))
    arm = _flat_2r_facing_back(tmp_path, "3.1")
    with pytest.raises(ValueError, match=r"joint 'shoulder' at -3.141593 rad, outside its limits \[-3.1, 3.1\]"):
        PlanningProblem(arm, (0, -arm.reach_m[1]), (arm.reach_m[1], 0))


def test_a_goal_branch_past_a_joint_limit_gives_way_to_the_other(arm2, tmp_path):
    from conftest import broken_2r

    from abc_traj.model.robot import PlanarArm

    arm = PlanarArm(broken_2r(tmp_path, ("joint[@name='elbow']/limit", "upper", "0.0")))  # the elbow bends one way
    free = PlanningProblem(arm2, (0, -0.6096), (0.3, 0.2))
    assert free.q_goal(np.zeros((1, 0)))[0, 1] > 0  # the nearer branch, which this arm cannot take
    q_goal = PlanningProblem(arm, (0, -0.6096), (0.3, 0.2)).q_goal(np.zeros((1, 0)))[0]
    assert q_goal[1] < 0
    np.testing.assert_allclose(arm.tip_position(q_goal), (0.3, 0.2), atol=1e-9)
