"""A time-optimal reference for a plan: the fastest timing of its path under the same torque limits.

The plan's geometric path — the joint-space curve its motion traces, whatever its timing — is
handed to toppra (time-optimal path parameterisation by reachability analysis) with a
``JointTorqueConstraint`` whose inverse dynamics is Pinocchio's RNEA. toppra returns the fastest
rest-to-rest timing along that path whose torques stay within the limits at its grid points;
between them they are re-checked, as the plan is, at a dense sampling (torques, joint limits,
obstacles), and on both sides of every grid point, where the torques jump (toppra's timing holds
the path acceleration constant between grid points). Where a torque is over its limit, toppra
runs again with the limits tightened a little, until the check holds.

The path is parameterised by its length in joint space (rad), so that the parts where the plan
rests (e.g. a wait at the start) take no time and the parameterisation has no singular points.
Torque limits alone leave toppra's problem badly conditioned where the path's inertia term
vanishes (its reachable sets become unbounded), so a joint-speed bound far above what the
torques allow is added; the result says whether that bound was reached.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..motion.obstacles import clearance
from .problem import PlanningProblem, Solution

__all__ = ["RetimeError", "TimeOptimal", "time_optimal", "TIGHTENING"]

TIGHTENING = 12
"""Times toppra runs at most with its torque limits tightened, each time by the share the check
found the torques over them (and 0.1 % more), until the check holds."""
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
    timing: Any = field(default=None, repr=False, compare=False)  # toppra's timing: timing(t, order) for any t

    def state_at(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q (rad), q̇ (rad/s) and q̈ (rad/s²), each (len(t_s), n), of the retimed motion at any times."""
        return tuple(np.asarray(self.timing(np.asarray(t_s, float), order)) for order in (0, 1, 2))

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


def _grid_check(arm, trajectory, duration: float, samples: int = 20_000, refined: int = 8
                ) -> tuple[np.ndarray, np.ndarray]:
    """Peak torques (n,) and joint angles (M, n) of a toppra timing, checked where they can peak.

    toppra's timing holds the path acceleration constant between its grid points: the torques
    jump at every grid point and can rise well above their values there inside a long interval.
    The check samples both sides of every grid point and ``samples`` instants evenly spaced in
    time, then, around each joint's ``refined`` highest samples, 64 times more densely.
    """
    grid = getattr(trajectory, "_ts", None)  # the grid points' times, ParametrizeConstAccel's own
    times = np.asarray([0.0, duration] if grid is None else grid, float)
    gap = 1e-9 * np.diff(times)
    t = np.sort(np.concatenate([np.linspace(0.0, duration, samples), times[:-1] + gap, times[1:] - gap]))

    def torques(at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, qd, qdd = (np.asarray(trajectory(at, order)) for order in (0, 1, 2))
        return np.abs(arm.inverse_dynamics(q[None], qd[None], qdd[None])[0]), q

    tau, q = torques(t)
    highest = np.unique(np.argsort(-tau, axis=0)[:refined].ravel())
    step = np.linspace(-1.0, 1.0, 129)
    around = [np.clip(t[k] + step * (t[min(k + 1, len(t) - 1)] - t[max(k - 1, 0)]) / 2, 0.0, duration)
              for k in highest]
    tau_near, q_near = torques(np.concatenate(around))
    return np.maximum(tau.max(axis=0), tau_near.max(axis=0)), np.vstack([q, q_near])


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
        factor = 1.0
        for _ in range(TIGHTENING):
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
            check = _grid_check(arm, trajectory, duration)
            peak = np.maximum(np.abs(tau).max(axis=0), check[0])
            result = (duration, t, q, qd, qdd, tau, factor, speed_bound, peak, check[1], trajectory)
            if np.all(peak <= limits):
                break
            factor *= 0.999 * float(np.min(limits / peak))  # back off by the worst overshoot found
        if result is not None:
            break
    if result is None:
        raise RetimeError("toppra finds no timing of this path that keeps the torque limits")
    duration, t, q, qd, qdd, tau, factor, speed_bound, peak, q_checked, timing = result
    chain = arm.chain_points(q)
    given = arm.position_limits_given
    every_q = np.vstack([q, q_checked])
    joints_ok = bool(np.all((every_q[:, given] >= arm.position_lower_rad[given])
                            & (every_q[:, given] <= arm.position_upper_rad[given])))
    torques_ok = bool(np.all(peak <= limits))
    min_clearance = float(clearance(arm.chain_points(every_q)[None], problem.obstacles, problem.link_radii_m)[0])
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
        timing=timing,
    )
