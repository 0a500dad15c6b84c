"""A time-optimal reference for a plan: the fastest timing of its path under the same torque limits.

The plan's geometric path — the joint-space curve its motion traces, whatever its timing — is
handed to toppra (time-optimal path parameterisation by reachability analysis) with a
``JointTorqueConstraint`` whose inverse dynamics is Pinocchio's RNEA. toppra returns the fastest
rest-to-rest timing along that path whose torques stay within the limits at its grid points;
between them they are re-checked, as the plan is, at a dense sampling (torques, joint limits,
obstacles). Where the dense check finds a torque over its limit, toppra runs again with the
limits tightened a little, until the dense check holds.

The path is parameterised by its length in joint space (rad), so that the parts where the plan
rests (e.g. a wait at the start) take no time and the parameterisation has no singular points.
Torque limits alone leave toppra's problem badly conditioned where the path's inertia term
vanishes (its reachable sets become unbounded), so a joint-speed bound far above what the
torques allow is added; the result says whether that bound was reached.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..motion.obstacles import clearance
from .problem import PlanningProblem, Solution

__all__ = ["RetimeError", "TimeOptimal", "time_optimal", "TIGHTENING"]

TIGHTENING = (1.0, 0.998, 0.995, 0.99, 0.98, 0.95, 0.9)
"""Factors on the torque limits given to toppra, tried in turn until the dense check holds."""
SPEED_BOUNDS_RAD_S = (200.0, 100.0, 50.0)
"""Joint-speed bounds tried in turn (the first with which toppra succeeds is kept)."""
_MIN_STEP_RAD = 1e-9  # path samples closer than this (joint-space length) are one point
_PATH_SAMPLES = 4000  # samples of the plan's trajectory that measure its path's length


class RetimeError(RuntimeError):
    """No time-optimal timing can be given (the message says why in one sentence)."""


@dataclass(frozen=True)
class TimeOptimal:
    """The time-optimal timing of a plan's path and its dense re-check.

    ``t_s`` (N,), ``q_rad``, ``qd_rad_s``, ``qdd_rad_s2``, ``tau_Nm`` (N, n) and ``chain_m``
    (N, n + 1, 2) are the retimed motion at the dense check's samples.
    """

    duration_s: float
    plan_duration_s: float
    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    tau_Nm: np.ndarray
    chain_m: np.ndarray
    peak_torque_Nm: np.ndarray  # (n,)
    torque_limit_factor: float  # toppra ran with the torque limits times this
    speed_bound_rad_s: float  # and with this bound on every joint speed
    speed_bound_reached: bool  # True if that bound, not the torques, limits the timing somewhere
    within_torque_limits: bool
    within_joint_limits: bool
    min_clearance_m: float  # against the true obstacles; +inf without obstacles
    feasible: bool

    @property
    def saved_s(self) -> float:
        """How much shorter (s) the time-optimal timing is than the plan's."""
        return self.plan_duration_s - self.duration_s

    @property
    def saved_fraction(self) -> float:
        """:attr:`saved_s` as a share of the plan's duration."""
        return self.saved_s / self.plan_duration_s

    def as_dict(self) -> dict:
        """The numbers for ``result.json`` (no samples)."""
        finite = np.isfinite(self.min_clearance_m)
        return {
            "method": "toppra JointTorqueConstraint (Pinocchio RNEA), path by joint-space length",
            "duration_s": self.duration_s,
            "plan_duration_s": self.plan_duration_s,
            "saved_s": self.saved_s,
            "saved_fraction": self.saved_fraction,
            "torque_limit_factor": self.torque_limit_factor,
            "speed_bound_rad_s": self.speed_bound_rad_s,
            "speed_bound_reached": self.speed_bound_reached,
            "peak_torque": self.peak_torque_Nm.tolist(),
            "within_torque_limits": self.within_torque_limits,
            "within_joint_limits": self.within_joint_limits,
            "min_clearance": float(self.min_clearance_m) if finite else None,
            "feasible": self.feasible,
        }


def _path_by_length(q: np.ndarray, knots: int):
    """toppra's cubic spline of the path q (N, n) over its joint-space length s (rad), through
    ``knots`` points evenly spaced in s."""
    import toppra

    steps = np.linalg.norm(np.diff(q, axis=0), axis=1)
    keep = np.concatenate([[True], steps > _MIN_STEP_RAD])
    s = np.concatenate([[0.0], np.cumsum(steps)])[keep]
    if s.size < 3:
        raise RetimeError("the plan does not move: there is no path to time")
    even = np.linspace(0.0, s[-1], knots)
    points = np.column_stack([np.interp(even, s, q[keep][:, j]) for j in range(q.shape[1])])
    return toppra.SplineInterpolator(even, points)


def time_optimal(
    problem: PlanningProblem, solution: Solution, *, knots: int = 100, gridpoints: int = 1000
) -> TimeOptimal:
    """The fastest rest-to-rest timing of ``solution``'s path under ``problem``'s torque limits.

    Parameters
    ----------
    problem, solution
        The plan; its dense samples give the path, its torque limits the constraint.
    knots
        Points of the path's spline, evenly spaced in joint-space length.
    gridpoints
        toppra's grid along the path (much finer than the knots, so that the torques between
        grid points stay close to those at them).

    Raises
    ------
    RetimeError
        A joint has no torque limit, the plan does not move, or no timing keeps the limits on
        this path (e.g. gravity alone exceeds a limit somewhere on it).
    """
    import pinocchio as pin
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    logging.getLogger("toppra").setLevel(logging.ERROR)  # it logs every failed attempt as a warning
    arm = problem.arm
    limits = np.asarray(problem.torque_limits_Nm, float)
    if not np.all(np.isfinite(limits)):
        missing = [name for name, t in zip(arm.joint_names, limits, strict=True) if not np.isfinite(t)]
        raise RetimeError(f"joint(s) {', '.join(missing)} have no torque limit, so no timing is fastest")
    dense = solution.dense
    plan_duration = float(dense.samples.t[0, -1] - dense.samples.t[0, 0])
    q_path = solution.trajectory.evaluate(np.linspace(0.0, plan_duration, _PATH_SAMPLES))[0][0]
    path = _path_by_length(q_path, knots)
    model, data = arm.model, arm.model.createData()

    def rnea(q, qd, qdd):  # toppra's inverse dynamics, on joint angles (continuous joints too)
        return pin.rnea(model, data, arm.configuration(q), qd, qdd)

    grid = np.linspace(*path.path_interval, gridpoints + 1)
    samples = dense.samples.t.shape[1]
    result = None
    for speed_bound in SPEED_BOUNDS_RAD_S:
        speed = constraint.JointVelocityConstraint(np.tile([-speed_bound, speed_bound], (arm.n, 1)))
        for factor in TIGHTENING:
            torque = constraint.JointTorqueConstraint(
                rnea, np.column_stack([-limits, limits]) * factor, np.zeros(arm.n),
                discretization_scheme=constraint.DiscretizationType.Interpolation,
            )
            instance = algo.TOPPRA([torque, speed], path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
            trajectory = instance.compute_trajectory(0.0, 0.0)
            if trajectory is None:
                break  # badly conditioned at this speed bound: try a tighter one
            duration = float(trajectory.duration)
            t = np.linspace(0.0, duration, samples)
            q, qd, qdd = (np.asarray(trajectory(t, order)) for order in (0, 1, 2))
            tau = arm.inverse_dynamics(q[None], qd[None], qdd[None])[0]
            result = (duration, t, q, qd, qdd, tau, factor, speed_bound)
            if np.all(np.abs(tau).max(axis=0) <= limits):
                break
        if result is not None:
            break
    if result is None:
        raise RetimeError("toppra finds no timing of this path that keeps the torque limits")
    duration, t, q, qd, qdd, tau, factor, speed_bound = result
    peak = np.abs(tau).max(axis=0)
    chain = arm.chain_points(q)
    given = arm.position_limits_given
    joints_ok = bool(np.all((q[:, given] >= arm.position_lower_rad[given])
                            & (q[:, given] <= arm.position_upper_rad[given])))
    torques_ok = bool(np.all(peak <= limits))
    min_clearance = float(clearance(chain[None], problem.obstacles, problem.link_radii_m)[0])
    return TimeOptimal(
        duration_s=duration,
        plan_duration_s=plan_duration,
        t_s=t,
        q_rad=q,
        qd_rad_s=qd,
        qdd_rad_s2=qdd,
        tau_Nm=tau,
        chain_m=chain,
        peak_torque_Nm=peak,
        torque_limit_factor=float(factor),
        speed_bound_rad_s=float(speed_bound),
        speed_bound_reached=bool(np.abs(qd).max() >= 0.99 * speed_bound),
        within_torque_limits=torques_ok,
        within_joint_limits=joints_ok,
        min_clearance_m=min_clearance,
        feasible=torques_ok and joints_ok and min_clearance > 0,
    )
