"""A time-optimal reference for a plan: the fastest timing of its path under the same limits.

The plan's geometric path — the joint-space curve its motion traces, whatever its timing — is
handed to toppra (time-optimal path parameterisation by reachability analysis) with a
``JointTorqueConstraint`` whose inverse dynamics is Pinocchio's RNEA and a ``JointVelocityConstraint``
with the joints' velocity limits. toppra returns the fastest rest-to-rest timing along that path
whose torques and speeds stay within the limits at its grid points.
The retimed motion itself is then checked, on its own samples, for every constraint the plan is
checked for (torques, joint and velocity limits, the obstacles with the capsule links and with
coal on the URDF's collision geometry): on both sides of every grid point, where the torques jump (toppra's
timing holds the path acceleration constant between grid points; the path's spline knots, where
they have kinks, are grid points too), evenly between them, and finely around every peak of a
torque or a speed near the highest and where the links come closest. Where a torque or a speed is
over its limit, toppra runs again with that limit tightened a little, until the check holds. The
retimed motion's cost terms are taken on the same samples, so that a retimed result can show its
own numbers.

The path is parameterised by its length in joint space (rad), so that the parts where the plan
rests (e.g. a wait at the start) take no time and the parameterisation has no singular points.
Torque limits alone leave toppra's problem badly conditioned where the path's inertia term
vanishes (its reachable sets become unbounded), so a joint-speed bound far above what the
torques allow is added; the result says whether that bound was reached.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..motion.collision import ExactClearance, exact_clearance
from ..motion.cost import CostTerms, Motion, combine, evaluate_terms
from ..motion.evaluation import Evaluation
from ..motion.obstacles import link_gaps
from ..motion.trajectory import Samples
from .problem import PlanningProblem, Solution

__all__ = ["RetimeError", "TimeOptimal", "time_optimal", "TIGHTENING", "CHECK_BETWEEN"]

TIGHTENING = 12
"""Times toppra runs at most with its torque (and velocity) limits tightened, each time by the
share the check found the torques (speeds) over them (and 0.1 % more), until the check holds."""
SPEED_BOUNDS_RAD_S = (200.0, 100.0, 50.0)
"""Joint-speed bounds tried in turn (the first with which toppra succeeds is kept)."""
CHECK_BETWEEN = 8
"""Samples the check takes evenly inside each of toppra's grid intervals, besides one just after
its start and one just before its end."""
_PEAK_SHARE = 0.999  # the check searches every torque peak at least this share of the joint's highest
_MIN_STEP_RAD = 1e-9  # path samples closer than this (joint-space length) are one point
_PATH_SAMPLES = 4000  # samples of the plan's trajectory that measure its path's length


class RetimeError(RuntimeError):
    """No time-optimal timing can be given (the message says why in one sentence)."""


@dataclass(frozen=True)
class TimeOptimal:
    """The time-optimal timing of a plan's path and the check of the retimed motion.

    ``t_s`` (N,), ``q_rad``, ``qd_rad_s``, ``qdd_rad_s2``, ``tau_Nm`` (N, n) and ``chain_m``
    (N, n + 1, 2) are the retimed motion at N instants evenly spaced in time, as many as the plan's
    dense check has (the samples written out). The check itself takes ``check_samples`` instants
    (these among them); peaks, clearances, terms and ``infeasibility`` are of those, with times on
    the retimed motion's clock.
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
    peak_velocity_rad_s: np.ndarray  # (n,)
    torque_limit_factor: float  # toppra ran with the torque limits times this
    speed_bound_rad_s: float  # and with this bound on every joint speed
    speed_bound_reached: bool  # True if that bound, not the torques, limits the timing somewhere
    within_torque_limits: bool
    within_joint_limits: bool
    min_clearance_m: float  # capsule links against the true obstacles; +inf without obstacles
    min_clearance_time_s: float  # when (retimed clock); NaN without obstacles
    exact_clearance: ExactClearance | None  # coal's, as the plan's (None: no obstacles or geometry)
    terms: CostTerms  # the retimed motion's cost terms, floats
    infeasibility: tuple[dict, ...]  # each constraint the retimed motion breaks, as the plan's
    check_samples: int
    feasible: bool
    # feasible by what a plan's dense check judges (Solution.feasible): every constraint of the
    # problem, the links as the problem has them (capsules or lines); ``feasible`` asks coal too
    feasible_without_coal: bool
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
        """The numbers for ``result.json``'s ``time_optimal`` (no samples)."""
        finite = np.isfinite(self.min_clearance_m)
        return {
            "method": "toppra JointTorqueConstraint (Pinocchio RNEA) and JointVelocityConstraint, path by "
                      "joint-space length",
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
            "check_samples": self.check_samples,
        }

    def fitness_dict(self) -> dict:
        """The retimed motion's numbers in the form of ``result.json``'s ``fitness`` (the plan's):
        its cost terms, clearances, peaks, feasibility and what it breaks."""
        finite = np.isfinite(self.min_clearance_m)
        terms = self.terms
        return {
            "f": terms.f,
            "f_f": terms.f_f,
            **terms.values,
            "f_ob": terms.f_ob,
            "penetration": terms.penetration_m,
            "min_clearance": float(self.min_clearance_m) if finite else None,
            "min_clearance_time_s": float(self.min_clearance_time_s) if finite else None,
            "exact_clearance": None if self.exact_clearance is None else self.exact_clearance.as_dict(),
            "peak_torque": self.peak_torque_Nm.tolist(),
            "peak_velocity": self.peak_velocity_rad_s.tolist(),
            "feasible": self.feasible,
            "infeasibility": [dict(item) for item in self.infeasibility],
            "check_samples": self.check_samples,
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


def _toppra_constraints(arm, rnea, torque_limits_Nm: np.ndarray, velocity_limits_rad_s: np.ndarray,
                        speed_bound_rad_s: float) -> list:
    """Every constraint toppra is given, in one place: the torque limits (on RNEA, enforced at
    the grid points and interpolated between them) and each joint's velocity limit (NaN: none),
    at most the bound on every joint speed."""
    import toppra.constraint as constraint

    torque = constraint.JointTorqueConstraint(
        rnea, np.column_stack([-torque_limits_Nm, torque_limits_Nm]), np.zeros(arm.n),
        discretization_scheme=constraint.DiscretizationType.Interpolation,
    )
    speeds = np.fmin(velocity_limits_rad_s, speed_bound_rad_s)  # fmin: a NaN limit leaves the bound
    return [torque, constraint.JointVelocityConstraint(np.column_stack([-speeds, speeds]))]


@dataclass(frozen=True)
class _Checked:
    """The retimed motion at the check's instants t_s (M,), in time order."""

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    tau_Nm: np.ndarray

    @classmethod
    def at(cls, arm, trajectory, t_s: np.ndarray) -> _Checked:
        q, qd, qdd = _states(trajectory, t_s)
        return cls(t_s, q, qd, qdd, arm.inverse_dynamics(q, qd, qdd))


def _states(trajectory, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q̇ and q̈ (len(t_s), n) of a toppra ``ParametrizeConstAccel`` timing at the instants
    ``t_s``, by its own formulas but in one vectorised pass (calling it loops over the instants in
    Python, once per order): the path acceleration is constant on each grid interval."""
    grid, accelerations = trajectory._ts, trajectory._us
    k = np.minimum(np.searchsorted(grid, t_s, side="right") - 1, len(accelerations) - 1)
    dt, start_speed, u = t_s - grid[k], trajectory._velocities[k], accelerations[k]
    s, speed = trajectory._ss[k] + dt * start_speed + 0.5 * dt**2 * u, start_speed + dt * u
    path = trajectory._path
    tangent = path(s, 1)
    return path(s), tangent * speed[:, None], path(s, 2) * speed[:, None] ** 2 + tangent * u[:, None]


def _narrowed(best_of: Callable[[np.ndarray], np.ndarray], low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Every instant tried in searching the windows [low, high] (K,) s for their best instant:
    ``best_of`` takes (K, 5) instants, evenly spaced across each window, and gives the best of
    each row (K,); the next window spans the best one's two neighbouring steps. Three rounds
    find it to 1/8 of the first step."""
    tried = []
    for _ in range(3):
        at = low[:, None] + (high - low)[:, None] * np.linspace(0.0, 1.0, 5)
        best = best_of(at)
        tried.append(at.ravel())
        low, high = best - (high - low) / 4, best + (high - low) / 4
    return np.concatenate(tried)


def _around(t_s: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The windows from the instant before each t_s[k] to the one after."""
    return t_s[np.maximum(k - 1, 0)], t_s[np.minimum(k + 1, len(t_s) - 1)]


def _check(arm, trajectory, also_s: np.ndarray) -> _Checked:
    """The retimed motion where it can break a limit: just after and just before each of toppra's
    grid points (the torques jump there), :data:`CHECK_BETWEEN` instants evenly inside each grid
    interval, the instants ``also_s`` (the samples written out), and around every peak of a
    joint's torque or speed that comes within 0.1 % of its highest, found to 1/8 of the spacing.

    The grid intervals are even in path length, so this density also follows the path evenly
    for the clearances, which depend on the path alone.
    """
    grid = np.asarray(trajectory._ts, float)  # the grid points' times, ParametrizeConstAccel's own
    steps = np.diff(grid)
    inside = grid[:-1, None] + steps[:, None] * np.linspace(0.0, 1.0, CHECK_BETWEEN + 2)[1:-1]
    t = np.unique(np.concatenate([grid[[0, -1]], grid[:-1] + 1e-9 * steps, grid[1:] - 1e-9 * steps,
                                  inside.ravel(), also_s]))
    sampled = _Checked.at(arm, trajectory, t)
    refined = []
    for field_name in ("tau_Nm", "qd_rad_s"):  # the torques' peaks and the speeds'
        values = np.abs(getattr(sampled, field_name))
        for j in range(arm.n):
            x = values[:, j]
            # Inside a grid interval a torque can rise above both neighbouring samples (by 0.012 %
            # of its highest at most where measured): every peak within 0.1 % of the highest is searched.
            k = 1 + np.flatnonzero((x[1:-1] >= x[:-2]) & (x[1:-1] >= x[2:]) & (x[1:-1] >= _PEAK_SHARE * x.max()))

            def highest(at: np.ndarray, j: int = j, field_name: str = field_name) -> np.ndarray:
                found = np.abs(getattr(_Checked.at(arm, trajectory, at.ravel()), field_name)[:, j]).reshape(at.shape)
                return at[np.arange(len(at)), found.argmax(axis=1)]

            refined.append(_narrowed(highest, *_around(t, k)))
    return _Checked.at(arm, trajectory, np.unique(np.clip(np.concatenate([t, *refined]), grid[0], grid[-1])))


def _closest(problem: PlanningProblem, trajectory, checked: _Checked) -> tuple[_Checked, ExactClearance | None]:
    """The check with the instants where the links come closest to the obstacles searched more
    finely (the capsules', and coal's on the URDF's collision geometry), and coal's clearance."""
    arm, t = problem.arm, checked.t_s

    def capsules(at: np.ndarray) -> np.ndarray:  # (len(at),) m
        chain = arm.chain_points(_states(trajectory, at)[0])
        return link_gaps(chain, problem.obstacles, 0.0, problem.link_radii_m).min(axis=(1, 2))

    def coal(at: np.ndarray) -> ExactClearance | None:
        return exact_clearance(arm, problem.obstacles, _states(trajectory, at)[0], at)

    def nearest(at: np.ndarray) -> np.ndarray:
        return at[np.arange(len(at)), capsules(at.ravel()).reshape(at.shape).argmin(axis=1)]

    tried = [_narrowed(nearest, *_around(t, np.array([int(capsules(t).argmin())])))]
    exact = coal(t)
    if exact is not None:
        k = np.array([int(np.searchsorted(t, exact.time_s))])
        tried.append(_narrowed(lambda at: np.array([coal(at[0]).time_s]), *_around(t, k)))
        exact = min(exact, coal(tried[-1]), key=lambda found: found.clearance_m)
    return _Checked.at(arm, trajectory, np.unique(np.clip(np.concatenate([t, *tried]), t[0], t[-1]))), exact


def _broken(problem: PlanningProblem, checked: _Checked, chain_m: np.ndarray, terms: CostTerms,
            exact: ExactClearance | None) -> tuple[tuple[dict, ...], tuple[dict, ...]]:
    """Each constraint the retimed motion breaks at its check, as the plan's dense check finds
    them: every constraint of the problem on the check's samples (for the obstacles the check's
    density stands in for the swept bound, which toppra's timing has none of); and coal's."""
    t = checked.t_s[None]
    gaps = link_gaps(chain_m, problem.obstacles, problem.margin_m, problem.link_radii_m)[None]
    unsummed = np.full(1, np.nan)  # the violation is not summed for the retimed motion: only what it breaks
    evaluation = Evaluation(None, Samples(t, checked.q_rad[None], checked.qd_rad_s[None], checked.qdd_rad_s2[None]),
                            checked.tau_Nm[None], chain_m[None], checked.q_rad[-1:], terms, unsummed, gaps,
                            gaps.min(axis=(1, 2), initial=np.inf), unsummed)
    found = tuple(entry for constraint in problem.constraints for entry in constraint.broken(evaluation))
    return found, () if exact is None else exact.broken(problem.obstacles)


def time_optimal(
    problem: PlanningProblem, solution: Solution, *, knots: int = 100, gridpoints: int = 1000
) -> TimeOptimal:
    """The fastest rest-to-rest timing of ``solution``'s path under ``problem``'s torque and velocity limits.

    Parameters
    ----------
    problem, solution
        The plan; its dense samples give the path, its torque limits the constraint.
    knots
        Points of the path's spline, evenly spaced in joint-space length.
    gridpoints
        toppra's grid along the path: at least this many intervals, the same number between any
        two knots (much finer than the knots, so that the torques between grid points stay close
        to those at them).

    Raises
    ------
    RetimeError
        A joint has no torque limit, the plan does not move, or no timing keeps the limits on
        this path (e.g. gravity alone exceeds a limit somewhere on it).
    """
    import pinocchio as pin
    import toppra.algorithm as algo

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

    # toppra's grid splits every interval between the spline's knots evenly: at a knot the path's
    # third derivative jumps and the torques have a kink, so each knot is a grid point, which the
    # check samples on both sides
    knots_s = np.asarray(path.ss_waypoints, float)
    per_knot = -(-gridpoints // (knots - 1))
    grid = np.append(knots_s[:-1, None] + np.diff(knots_s)[:, None] * np.arange(per_knot) / per_knot, knots_s[-1])
    samples = dense.samples.t.shape[1]
    result = None
    speed_limits = np.asarray(problem.velocity_limits_rad_s, float)
    for speed_bound in SPEED_BOUNDS_RAD_S:
        factor = speed_factor = 1.0
        for _ in range(TIGHTENING):
            instance = algo.TOPPRA(_toppra_constraints(arm, rnea, limits * factor, speed_limits * speed_factor,
                                                       speed_bound),
                                   path, gridpoints=grid, parametrizer="ParametrizeConstAccel")
            trajectory = instance.compute_trajectory(0.0, 0.0)
            if trajectory is None:
                break  # badly conditioned at this speed bound: try a tighter one
            t = np.linspace(0.0, float(trajectory.duration), samples)
            checked = _check(arm, trajectory, t)
            peak = np.abs(checked.tau_Nm).max(axis=0)
            # between grid points the speeds too can pass the limits toppra keeps at them
            speeds = np.abs(checked.qd_rad_s).max(axis=0)
            speed_share = np.nanmin(np.divide(speed_limits, speeds, out=np.full(arm.n, np.inf), where=speeds > 0),
                                    initial=np.inf)
            result = (t, checked, peak, factor, speed_bound, trajectory)
            if np.all(peak <= limits) and speed_share >= 1.0:
                break
            if np.any(peak > limits):  # back off by the worst overshoot found
                factor *= 0.999 * float(np.min(limits / peak))
            if speed_share < 1.0:
                speed_factor *= 0.999 * speed_share
        if result is not None:
            break
    if result is None:
        raise RetimeError("toppra finds no timing of this path that keeps the torque limits")
    t, checked, peak, factor, speed_bound, timing = result
    duration = float(timing.duration)
    q, qd, qdd = _states(timing, t)
    exact = None
    if problem.obstacles:
        checked, exact = _closest(problem, timing, checked)
    chain = arm.chain_points(checked.q_rad)
    gaps = link_gaps(chain, problem.obstacles, 0.0, problem.link_radii_m)  # (M, L, K), true obstacles
    closest = np.unravel_index(int(gaps.argmin()), gaps.shape) if gaps.size else None
    # the cost terms as the plan's, on the check's samples (the margin's penetration too)
    depth = np.maximum(0.0, -(gaps.min(axis=(0, 1), initial=np.inf) - problem.margin_m))
    motion = Motion(checked.tau_Nm[None], limits, checked.q_rad[None], checked.qd_rad_s[None], chain[None, :, -1],
                    np.array([duration]))
    terms = combine(evaluate_terms(motion, problem.term_weights), depth.max(initial=0.0)[None], problem.term_weights,
                    problem.penetration_gain_per_m)
    broken, coal = _broken(problem, checked, chain, terms, exact)
    return TimeOptimal(
        duration_s=duration,
        plan_duration_s=plan_duration,
        t_s=t,
        q_rad=q,
        qd_rad_s=qd,
        qdd_rad_s2=qdd,
        tau_Nm=arm.inverse_dynamics(q, qd, qdd),
        chain_m=arm.chain_points(q),
        peak_torque_Nm=peak,
        peak_velocity_rad_s=np.abs(checked.qd_rad_s).max(axis=0),
        torque_limit_factor=float(factor),
        speed_bound_rad_s=float(speed_bound),
        speed_bound_reached=bool(np.abs(checked.qd_rad_s).max() >= 0.99 * speed_bound),
        within_torque_limits=all(entry["constraint"] != "torque" for entry in broken),
        within_joint_limits=all(entry["constraint"] != "joint_limit" for entry in broken),
        min_clearance_m=np.inf if closest is None else float(gaps[closest]),
        min_clearance_time_s=np.nan if closest is None else float(checked.t_s[closest[0]]),
        exact_clearance=exact,
        terms=terms.row(0),
        infeasibility=broken + coal,
        check_samples=len(checked.t_s),
        feasible=not (broken or coal),
        feasible_without_coal=not broken,
        timing=timing,
    )
