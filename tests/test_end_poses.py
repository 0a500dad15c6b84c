"""The end poses: start and goal joint angles from points or angles (abc_traj.planning.end_poses)."""

import numpy as np
import pytest

from abc_traj.model.robot import wrap_angle
from abc_traj.planning.end_poses import end_poses, walled_off
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem
from abc_traj_studies.random_scenes import random_scene


def test_a_two_link_arm_reaches_its_points_on_the_elbow_branch_asked_for(arm2):
    # Closed form: for a tip at distance d, cos(q2) = (d² − l1² − l2²) / (2 l1 l2), the sign of q2
    # the branch; the tip of both poses is at the point.
    l1, l2 = arm2.link_lengths_m
    start, goal = np.array([0.2, -0.4]), np.array([0.4, 0.1])
    for elbow in (1, -1):
        q_start, q_goal = end_poses(arm2, start, goal, None, None, elbow, (), 0.01, np.zeros(2))
        for point, q in ((start, q_start), (goal, q_goal)):
            bend = np.arccos((point @ point - l1**2 - l2**2) / (2 * l1 * l2))
            assert wrap_angle(q[1] - arm2.axis_signs[1] * elbow * bend) == pytest.approx(0, abs=1e-9)
            np.testing.assert_allclose(arm2.tip_position(q), point, atol=1e-12)


def test_angles_given_are_kept_and_refused_outside_the_limits(arm2):
    q_start, q_goal = end_poses(arm2, None, None, (0.1, 0.2), (0.3, -0.4), None, (), 0.01, np.zeros(2))
    np.testing.assert_array_equal(q_start, [0.1, 0.2])
    np.testing.assert_array_equal(q_goal, [0.3, -0.4])
    upper = arm2.position_upper_rad[1]
    with pytest.raises(ValueError, match="the goal angle .* of joint 'elbow' is outside its limits"):
        end_poses(arm2, None, None, (0.1, 0.2), (0.3, upper + 0.1), None, (), 0.01, np.zeros(2))


def test_an_arm_of_three_joints_leaves_a_goal_points_posture_free(arm3):
    q_start, q_goal = end_poses(arm3, np.array([0.0, -0.76]), np.array([0.76, 0.0]), None, None, None, (), 0.01,
                                np.zeros(3))
    assert q_goal is None
    np.testing.assert_allclose(arm3.tip_position(q_start), [0.0, -0.76], atol=1e-9)


def test_a_goal_branch_walled_off_from_the_start_gives_way_to_the_other(tmp_path):
    """In random scene 1600338967 (two links, three circles) the circles wall the goal's nearer
    elbow branch off from the start; the problem takes the other one, and a plan reaches it."""
    scene = random_scene(1600338967, tmp_path)
    problem = scene.problem()
    arm, q_start = problem.arm, problem.q_start
    nearer, other = sorted((arm.ik_two_link(problem.goal_point, b) for b in (1, -1)),
                           key=lambda q: np.linalg.norm(wrap_angle(q - q_start)))
    assert walled_off(arm, q_start, [nearer, other], problem.obstacles, problem.margin_m,
                      problem.link_radii_m) == [True, False]
    np.testing.assert_allclose(problem.q_goal(np.zeros((1, 0)))[0], other)
    without_circles = PlanningProblem(arm, scene.start, scene.goal)
    np.testing.assert_allclose(without_circles.q_goal(np.zeros((1, 0)))[0], nearer)
    result = plan(problem, max_evals=6000, seed=0)
    assert result.solution.feasible

