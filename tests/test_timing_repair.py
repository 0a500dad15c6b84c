"""The timing repair: the same path, slowed down just enough to keep the torque limits."""

import numpy as np

from abc_traj.planning.problem import PlanningProblem
from abc_traj.planning.timing_repair import stretch_timing

REACH_2R = 0.6096
WAIT_THEN_TURN = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])


def test_stretching_the_timing_keeps_the_path_and_brings_the_torques_within_the_limits(arm2):
    free = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    peak = free.decode(WAIT_THEN_TURN).peak_torque_Nm
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), torque_limits_Nm=0.8 * peak,
                              velocity_limits_rad_s="none")
    assert problem.dense_excess(WAIT_THEN_TURN)[0] > 0
    x, scale, nfev = stretch_timing(problem, WAIT_THEN_TURN, 400)
    assert 1.0 < scale < 1.5 and nfev <= 400
    assert problem.dense_excess(x)[0] == 0  # within every limit at the dense check
    np.testing.assert_allclose(x[4:], WAIT_THEN_TURN[4:] * scale)
    # The same path: the stretched motion at time s·t is the original at t.
    original = problem.decode(WAIT_THEN_TURN).trajectory
    stretched = problem.decode(x).trajectory
    t = np.linspace(0.0, 0.2, 41)
    np.testing.assert_allclose(stretched.evaluate(scale * t)[0], original.evaluate(t)[0], atol=1e-9)
    # and nearly the smallest such stretch: 0.1 % less fails
    slower = problem.time_scaled(WAIT_THEN_TURN, [1 + 0.999 * (scale - 1)])
    assert problem.dense_excess(slower)[0] > 0


def test_stretching_is_not_done_when_nothing_is_broken_or_nothing_helps(arm2):
    problem = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), velocity_limits_rad_s="none")
    assert stretch_timing(problem, WAIT_THEN_TURN, 400)[1:] == (1.0, 10)
    # A limit below what gravity alone needs at the start: no timing can keep it.
    held = PlanningProblem(arm2, (0, -REACH_2R), (REACH_2R, 0), torque_limits_Nm=(1e-3, 1e-3),
                           velocity_limits_rad_s="none")
    x, scale, _ = stretch_timing(held, WAIT_THEN_TURN, 400)
    assert scale == 1.0 and np.array_equal(x, WAIT_THEN_TURN)
