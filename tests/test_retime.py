"""The time-optimal reference: toppra on a plan's path with Pinocchio's RNEA, re-checked densely."""

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from conftest import PLANAR_2R, REPO

from abc_traj.model.robot import PlanarArm
from abc_traj.planning.problem import PlanningProblem
from abc_traj.planning.retime import RetimeError, time_optimal

# The free-workspace 2R optimum: wait 0.1 s at the start, turn stretched in 0.1 s.
KNOWN_OPTIMUM_X = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])


def test_stretched_turn_without_gravity_is_bang_bang_at_the_binding_limit():
    """Without gravity, a stretched quarter turn (elbow held at 0) needs τ = M(0) q̈ with
    q̇ = 0 terms vanishing for the elbow (sin q2 = 0): the fastest timing accelerates at
    α = min_j τ_j / M_j1 for half the angle and brakes for the other, T = 2 √(θ / α)."""
    arm = PlanarArm(PLANAR_2R, gravity=[0.0, 0.0, 0.0])
    problem = PlanningProblem(arm, (0, -0.6096), (0.6096, 0), velocity_limits_rad_s="none")  # torques alone
    reference = time_optimal(problem, problem.decode(KNOWN_OPTIMUM_X))
    inertia = pin.crba(arm.model, arm.model.createData(), np.zeros(2))
    alpha = np.min(problem.torque_limits_Nm / np.abs(inertia[:, 0]))
    expected = 2 * np.sqrt((np.pi / 2) / alpha)
    assert reference.duration_s == pytest.approx(expected, rel=0.01)
    assert reference.plan_duration_s == pytest.approx(0.2)
    assert reference.saved_s == pytest.approx(0.2 - reference.duration_s)
    assert reference.feasible and reference.within_torque_limits and not reference.speed_bound_reached
    np.testing.assert_allclose(reference.q_rad[[0, -1]], [[-np.pi / 2, 0.0], [0.0, 0.0]], atol=1e-9)
    np.testing.assert_allclose(reference.q_rad[:, 1], 0.0, atol=1e-9)  # the same path: elbow stays put
    np.testing.assert_allclose(reference.qd_rad_s[[0, -1]], 0.0, atol=1e-6)  # rest to rest


def test_an_unlimited_joint_has_no_time_optimal_timing(arm2):
    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), torque_limits_Nm=[45.0, np.nan])
    with pytest.raises(RetimeError, match="elbow have no torque limit"):
        time_optimal(problem, problem.decode(KNOWN_OPTIMUM_X))


@pytest.mark.slow
def test_retime_keeps_the_torque_limits_at_the_dense_check(tmp_path, arm2):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "plan.py"), str(PLANAR_2R), "--obstacle", "0.30", "-0.30", "0.05",
         "--evals", "600", "--retime", "--no-replay", "--quiet", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert "time-optimal" in proc.stdout and "retimed: the outputs show the time-optimal motion" in proc.stdout
    document = json.loads((out / "result.json").read_text())
    reference = document["time_optimal"]
    assert reference["applied"] and reference["within_torque_limits"] and reference["within_joint_limits"]
    retimed = {k: np.array(v) for k, v in document["retimed_samples"].items()}
    assert len(retimed["t"]) == len(document["samples"]["t"])  # the plan's dense check density
    assert retimed["t"][-1] == pytest.approx(reference["duration_s"])
    # Independently of the package: Pinocchio's RNEA on every retimed sample, against the limits.
    model = pin.buildModelFromUrdf(str(PLANAR_2R))
    data = model.createData()
    samples = zip(retimed["q"], retimed["qd"], retimed["qdd"], strict=True)
    tau = np.array([pin.rnea(model, data, q, qd, qdd) for q, qd, qdd in samples])
    np.testing.assert_allclose(tau, retimed["tau"], atol=1e-9)
    assert np.all(np.abs(tau) <= np.array(document["scenario"]["torque_limits"]))
    # the retimed motion follows the plan's path: every retimed pose is close to one of the plan's
    plan_q = np.array(document["samples"]["q"])
    gaps = np.min(np.linalg.norm(retimed["q"][:, None] - plan_q[None], axis=2), axis=1)
    assert gaps.max() < 0.01
    # its clearance is re-checked too: brute force, 100 points along every link at every sample,
    # each link a capsule of the URDF's cylinder radius
    assert document["scenario"]["link_radii_m"] == [0.0125, 0.0125]
    chain = arm2.chain_points(retimed["q"])
    s = np.linspace(0, 1, 100)[None, None, :, None]
    points = chain[:, :-1, None] + s * (chain[:, 1:, None] - chain[:, :-1, None])
    brute = np.linalg.norm(points - [0.30, -0.30], axis=-1).min() - 0.05 - 0.0125
    assert brute >= reference["min_clearance"] - 1e-9 and brute - reference["min_clearance"] < 1e-3
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(table[:, 0], retimed["t"], rtol=1e-9)


@pytest.mark.slow
def test_the_retimed_motion_resampled_100_times_as_densely_as_its_check_breaks_nothing_it_reports_kept(arm2):
    """Every constraint of the retimed motion itself, at 100 × the check's density in each of
    toppra's grid intervals: torques, joint limits, the capsule links' clearance and coal's on the
    URDF's collision geometry; each reported peak and clearance is what the motion does, at the
    time on the retimed clock where it does it."""
    from abc_traj.motion.collision import exact_clearance
    from abc_traj.motion.obstacles import link_gaps
    from abc_traj.planning.planner import plan
    from abc_traj.planning.retime import CHECK_BETWEEN

    problem = PlanningProblem(arm2, (0, -0.6096), (0.6096, 0), obstacles=[(0.30, -0.30, 0.05)])
    planned = plan(problem, max_evals=300, seed=0)
    reference = time_optimal(problem, planned.solution)
    assert reference.feasible and reference.feasible_without_coal and reference.infeasibility == ()
    grid = reference.timing._ts  # toppra's grid points' times
    inside = np.linspace(0.0, 1.0, 100 * (CHECK_BETWEEN + 2), endpoint=False)
    t = np.append((grid[:-1, None] + np.diff(grid)[:, None] * inside).ravel(), grid[-1])
    q, qd, qdd = reference.state_at(t)
    peak = np.abs(arm2.inverse_dynamics(q, qd, qdd)).max(axis=0)
    speed = np.abs(qd).max(axis=0)
    assert np.all(peak <= problem.torque_limits_Nm) and np.all(speed <= problem.velocity_limits_rad_s)
    # what it reports is what it does: no sample above the reported peaks (to 1e-6), none far below
    assert np.all(peak <= reference.peak_torque_Nm * (1 + 1e-6))
    assert np.all(speed <= reference.peak_velocity_rad_s * (1 + 1e-6))
    np.testing.assert_allclose(reference.peak_torque_Nm, peak, rtol=1e-4)
    np.testing.assert_allclose(reference.peak_velocity_rad_s, speed, rtol=1e-4)
    assert np.all((q >= arm2.position_lower_rad) & (q <= arm2.position_upper_rad))
    capsules = link_gaps(arm2.chain_points(q), problem.obstacles, 0.0, problem.link_radii_m).min(axis=(1, 2))
    assert 0 < reference.min_clearance_m - 1e-9 <= capsules.min() <= reference.min_clearance_m
    assert t[capsules.argmin()] == pytest.approx(reference.min_clearance_time_s, abs=1e-4)
    # coal's distance is never below the capsules' gap: only where that is below coal's reported
    # minimum can coal find less
    exact = reference.exact_clearance
    near = capsules <= exact.clearance_m
    resampled = exact_clearance(arm2, problem.obstacles, q[near], t[near])
    assert 0 < exact.clearance_m - 1e-9 <= resampled.clearance_m <= exact.clearance_m
    assert resampled.time_s == pytest.approx(exact.time_s, abs=1e-4)
    # on the retimed clock, not the plan's: the plan passes closest far later
    assert exact.time_s < reference.duration_s < planned.exact_clearance.time_s
