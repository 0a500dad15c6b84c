"""A motion-planning problem: robot, start, goal, obstacles and weights behind a decision vector.

The decision vector (docs/METHOD.md §2, laid out by :class:`~abc_traj.motion.decision.DecisionLayout`)
holds via angles and velocities, segment times and the goal posture. :meth:`PlanningProblem.evaluate`
turns a (B, D) batch of such vectors into fitness values and constraint violations in one
vectorised pass: trajectory coefficients, samples, Pinocchio RNEA torques, plane kinematics, the
cost terms.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import DEFAULTS
from ..model.robot import PlanarArm
from ..motion.collision import urdf_link_radii_m
from ..motion.constraints import Clearance, Constraint, JointLimits, TorqueLimits, VelocityLimits, broken_constraint
from ..motion.cost import PAPER_TERMS, PENETRATION_GAIN_PER_M, CostTerms, Motion, combine, evaluate_terms, term_weights
from ..motion.decision import DecisionLayout
from ..motion.evaluation import Evaluation
from ..motion.fused import FusedEvaluator, missing_compiled_form
from ..motion.obstacles import Obstacle, link_gaps, obstacles_from, penetration_depth, swept_gaps
from ..motion.trajectory import ViaPointTrajectory
from .end_poses import checked_vector, end_poses

__all__ = ["PlanningProblem", "Evaluation", "Solution", "DENSE_FACTOR", "LINK_RADII", "broken_constraint"]

DENSE_FACTOR = 10  # the reported solution is re-checked at 10× the sampling density
# ρ of the objective other optimisers minimise, f·(1 + ρ·violation): the steep exact penalty the
# default planner's refinements rank by (docs/METHOD.md §6)
CONSTRAINT_PENALTY = 1000.0
# How thick the links are to the obstacles: capsules of the URDF's collision geometry, or lines
# (the paper's, where the safety margin stands for their thickness).
LINK_RADII = ("urdf", "none")


@dataclass(frozen=True)
class Solution:
    """One decoded decision vector with its cost terms and its dense re-check."""

    x: np.ndarray
    q_start: np.ndarray  # (n,) rad
    q_goal: np.ndarray  # (n,) rad
    via_q: np.ndarray  # (mp, n) rad
    via_qd: np.ndarray  # (mp, n) rad/s
    segment_times_s: np.ndarray  # (mp + 1,)
    z: np.ndarray  # (r,) goal posture parameters, rad
    terms: CostTerms  # floats, at the optimisation's sampling
    dense: Evaluation  # batch of one, at DENSE_FACTOR × the sampling density
    min_clearance_m: float  # dense, against the true obstacles; +inf without obstacles
    peak_torque_Nm: np.ndarray  # (n,) dense
    peak_velocity_rad_s: np.ndarray  # (n,) dense
    feasible: bool  # dense: torque, joint and velocity limits kept, no link touches an obstacle
    infeasibility: tuple[dict, ...] = ()  # dense: each broken constraint, where, when, by how much
    swept_clearance_m: float = np.inf  # dense lower bound over the whole motion, between samples too

    @property
    def trajectory(self) -> ViaPointTrajectory:
        return self.dense.trajectory


class PlanningProblem:
    """The paper's planning problem for one robot.

    Parameters
    ----------
    arm
        The robot model.
    start, goal
        Tip points (x, y) in plane coordinates, m. Give either these or ``start_q`` / ``goal_q``.
    start_q, goal_q
        Joint angles in rad, instead of points.
    obstacles
        :class:`~abc_traj.motion.obstacles.Obstacle` shapes, their JSON dicts, or (cx, cy, r) circles in m.
    weights
        β1..β4 for f_ot, f_q, f_c, t_T, or weights by cost-term name (:data:`abc_traj.motion.cost.TERMS`),
        which update the default ones (the paper's 1, 2, 2, 1).
    torque_limits_Nm
        Per-joint torque limits in N·m (NaN = none); default the URDF's.
    velocity_limits_rad_s
        Per-joint velocity limits in rad/s (NaN = none), or "none" for no limits (the paper's
        model); default the URDF's ``velocity`` attributes.
    via_points
        Number mp ≥ 1 of via points.
    samples_per_segment
        K ≥ 2 samples per segment for the cost.
    margin_m
        Safety margin by which every obstacle is inflated while optimising (the reported
        clearance is against the true obstacle).
    joint_margin_rad
        Joint limits are kept this far inside while optimising, at the samples (the start and a
        goal given as angles excepted), so that the motion between samples stays within the true
        limits, which the dense re-check judges.
    elbow
        For a 2-link arm: +1 ("down", non-negative elbow bend) or −1 ("up") for start and goal;
        None: the start takes +1 and the goal the branch nearer the start in joint distance.
    penetration_gain_per_m
        κ in f_ob = 1 / (1 + κ·P).
    link_radius
        "urdf": each link is a capsule around its segment, as thick as its collision geometry in
        the URDF (:func:`abc_traj.motion.collision.urdf_link_radii_m`; a link without one stays a
        segment); "none": every link is a segment, as in the paper.
    fused
        Evaluate :meth:`evaluate` and :meth:`fitness` with the compiled kernels of
        :mod:`abc_traj.motion.fused` (several times faster; equal to the numpy evaluation to 1e-12 on
        most candidates, to rounding on the rest). None (default): wherever they can, that is for
        every shipped obstacle shape and the paper's cost terms; a shape or term of the user's
        without a compiled form is evaluated with numpy, and :attr:`numpy_reason` says why.
        True: always (ValueError where they cannot); False: never.
    """

    def __init__(
        self,
        arm: PlanarArm,
        start: Sequence[float] | None = None,
        goal: Sequence[float] | None = None,
        *,
        start_q: Sequence[float] | None = None,
        goal_q: Sequence[float] | None = None,
        obstacles: Iterable[Obstacle | dict | Sequence[float]] = (),
        weights: Sequence[float] | Mapping[str, float] | None = None,
        torque_limits_Nm: Sequence[float] | None = None,
        velocity_limits_rad_s: Sequence[float] | str | None = None,
        via_points: int = DEFAULTS.via_points,
        samples_per_segment: int = DEFAULTS.samples_per_segment,
        margin_m: float = DEFAULTS.margin_m,
        joint_margin_rad: float = DEFAULTS.joint_margin_rad,
        elbow: int | None = None,
        penetration_gain_per_m: float = PENETRATION_GAIN_PER_M,
        fused: bool | None = None,
        link_radius: str = DEFAULTS.link_radius,
    ) -> None:
        self.arm = arm
        n = arm.n
        if (start is None) == (start_q is None):
            raise ValueError("give the start either as a point or as joint angles, not both or neither")
        if (goal is None) == (goal_q is None):
            raise ValueError("give the goal either as a point or as joint angles, not both or neither")
        if elbow not in (None, 1, -1):
            raise ValueError("elbow must be +1 (down), -1 (up) or None")
        if elbow is not None and n != 2:
            raise ValueError("the elbow branch can only be chosen for a 2-link arm")
        if int(via_points) != via_points or via_points < 1:
            raise ValueError(f"via_points must be a whole number ≥ 1, got {via_points}")
        if int(samples_per_segment) != samples_per_segment or samples_per_segment < 2:
            raise ValueError(f"samples_per_segment must be a whole number ≥ 2, got {samples_per_segment}")
        self.via_points = int(via_points)
        self.samples_per_segment = int(samples_per_segment)
        self.term_weights = term_weights(weights)
        # β1..β4 of the paper's terms (0 where one is left out), as result.json has always had them
        self.weights = tuple(self.term_weights.get(name, 0.0) for name in PAPER_TERMS)
        self.margin_m = float(checked_vector([margin_m], 1, "margin")[0])
        if self.margin_m < 0:
            raise ValueError(f"the safety margin must not be negative, got {self.margin_m:g} m")
        self.penetration_gain_per_m = float(penetration_gain_per_m)
        self.obstacles = obstacles_from(obstacles)
        if link_radius not in LINK_RADII:
            raise ValueError(f"link_radius must be one of {', '.join(LINK_RADII)}, got {link_radius!r}")
        self.link_radius = link_radius
        self.link_radii_m = urdf_link_radii_m(arm) if link_radius == "urdf" else np.zeros(n)
        # depths are relative to each obstacle's size; the swept bound needs its curvature radius
        self._sizes_m = np.array([o.size_m for o in self.obstacles])
        self._inflated_sizes_m = self._sizes_m + self.margin_m
        curvature_radii_m = np.array([o.curvature_radius_m for o in self.obstacles]) + self.margin_m
        self._inflated_curvature_radii_m = curvature_radii_m + self.link_radii_m[:, None]  # (L, M), capsule links
        self.joint_margin_rad = float(checked_vector([joint_margin_rad], 1, "joint margin")[0])
        if self.joint_margin_rad < 0:
            raise ValueError(f"the joint margin must not be negative, got {self.joint_margin_rad:g} rad")
        limits = arm.torque_limits_Nm if torque_limits_Nm is None else np.asarray(torque_limits_Nm, float).ravel()
        if limits.size != n or np.any(limits <= 0) or np.any(np.isinf(limits)):
            raise ValueError(f"torque limits need {n} positive numbers (N·m)")
        self.torque_limits_Nm = limits
        if isinstance(velocity_limits_rad_s, str) and velocity_limits_rad_s != "none":
            raise ValueError(f'velocity limits are numbers or "none", got {velocity_limits_rad_s!r}')
        speeds = (arm.velocity_limits_rad_s if velocity_limits_rad_s is None else np.full(n, np.nan)
                  if isinstance(velocity_limits_rad_s, str) else np.asarray(velocity_limits_rad_s, float).ravel())
        if speeds.size != n or np.any(speeds <= 0) or np.any(np.isinf(speeds)):
            raise ValueError(f"velocity limits need {n} positive numbers (rad/s)")
        self.velocity_limits_rad_s = speeds

        self.start_point = None if start is None else arm.check_reachable(checked_vector(start, 2, "start"), "start")
        self.goal_point = None if goal is None else arm.check_reachable(checked_vector(goal, 2, "goal"), "goal")
        self.q_start, self._q_goal_fixed = end_poses(arm, self.start_point, self.goal_point, start_q, goal_q, elbow,
                                                     self.obstacles, self.margin_m, self.link_radii_m)
        self.num_posture_params = 0 if self._q_goal_fixed is not None else n - 2
        # why the compiled kernels cannot evaluate this problem (None: they can)
        self.numpy_reason = missing_compiled_form(self)
        if fused and self.numpy_reason:
            raise ValueError(f"the compiled evaluation cannot be used: {self.numpy_reason}; plan with fused=False")
        self.fused = self.numpy_reason is None if fused is None else bool(fused)
        self._fused = None  # the compiled evaluation, built on first use
        self._check_obstacles_clear_of_endpoints()
        self.layout = DecisionLayout(n, self.via_points, self.num_posture_params)
        self.bounds = self.layout.bounds(np.maximum(-np.pi, arm.position_lower_rad),
                                         np.minimum(np.pi, arm.position_upper_rad))
        self.names = self.layout.names(arm.joint_names)  # with units, as result.json lists them
        self._kept_limits_rad = self._limits_kept_inside()
        self.constraints = self._constraints()
        self.no_feasible_motion = self._poses_that_cannot_be_held()

    # ------------------------------------------------------------------------ set-up
    def _limits_kept_inside(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits less the joint margin, but never past the fixed start and goal angles."""
        fixed = [self.q_start] + ([self._q_goal_fixed] if self._q_goal_fixed is not None else [])
        arm = self.arm
        lower = np.minimum(arm.position_lower_rad + self.joint_margin_rad, np.min(fixed, axis=0))
        upper = np.maximum(arm.position_upper_rad - self.joint_margin_rad, np.max(fixed, axis=0))
        narrow = lower > upper  # a range narrower than twice the margin: keep its middle
        middle = 0.5 * (arm.position_lower_rad + arm.position_upper_rad)
        return np.where(narrow, middle, lower), np.where(narrow, middle, upper)

    def _constraints(self) -> tuple[Constraint, ...]:
        """The constraints the violation sums, in this order (docs/METHOD.md §4)."""
        arm = self.arm
        found: list[Constraint] = [TorqueLimits(self.torque_limits_Nm, arm.joint_names),
                                   JointLimits(arm, *self._kept_limits_rad)]
        if not np.isnan(self.velocity_limits_rad_s).all():
            found.append(VelocityLimits(self.velocity_limits_rad_s, arm.joint_names))
        if self.obstacles:
            found.append(Clearance(self.obstacles, self.margin_m))
        return tuple(found)

    def _poses_that_cannot_be_held(self) -> tuple[str, ...]:
        """Why no motion can be feasible, one sentence each: the motion starts and ends at rest, so
        the start pose (and a goal pose given or solved in full) must be held against gravity alone
        within the torque limits; empty where they can be."""
        poses = [("start", self.q_start)] + ([("goal", self._q_goal_fixed)] if self._q_goal_fixed is not None else [])
        held = self.arm.inverse_dynamics(np.array([q for _, q in poses]), np.zeros((len(poses), self.arm.n)),
                                         np.zeros((len(poses), self.arm.n)))
        reasons = []
        for (what, _), torques in zip(poses, np.abs(held), strict=True):
            for j in np.flatnonzero(torques > self.torque_limits_Nm):  # NaN, no limit, compares False
                reasons.append(f"holding the {what} pose against gravity alone needs {torques[j]:.4g} N·m at joint "
                               f"{self.arm.joint_names[j]}, above its limit {self.torque_limits_Nm[j]:.4g} N·m")
        return tuple(reasons)

    def _check_obstacles_clear_of_endpoints(self) -> None:
        if not self.obstacles:
            return
        poses = [("start", self.q_start)]
        if self._q_goal_fixed is not None:
            poses.append(("goal", self._q_goal_fixed))
        for what, q in poses:
            chain = self.arm.chain_points(q)[None, None]
            depth = penetration_depth(chain, self.obstacles, self.margin_m, per_obstacle=True,
                                      link_radii_m=self.link_radii_m)[0]
            self._refuse_overlap(depth, f"the arm in its {what} pose")
        if self._q_goal_fixed is None:  # the goal pose is free: only its tip point is fixed
            tip = np.broadcast_to(self.goal_point, (1, 1, 2, 2))
            depth = penetration_depth(tip, self.obstacles, self.margin_m, per_obstacle=True,
                                      link_radii_m=self.link_radii_m[-1:])[0]
            self._refuse_overlap(depth, "the goal point")

    def _refuse_overlap(self, depth: np.ndarray, what: str) -> None:
        # With the margin: a pose inside it can never be feasible, so the run would be hopeless.
        if np.any(depth > 0):
            obstacle = self.obstacles[int(np.argmax(depth))]
            raise ValueError(f"the obstacle ({obstacle.describe()}) and the safety margin "
                             f"{self.margin_m:g} m overlaps {what}")

    # -------------------------------------------------------------------------- layout
    @property
    def dim(self) -> int:
        """Length D of the decision vector."""
        return self.layout.dim

    def split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(B, D) decision vectors → via_q (B, mp, n), via_qd (B, mp, n), times (B, mp+1), z (B, r)."""
        return self.layout.split(X)

    def q_goal(self, z: np.ndarray) -> np.ndarray:
        """(B, n) goal angles in rad for posture parameters z (B, r)."""
        if self._q_goal_fixed is not None:
            return np.broadcast_to(self._q_goal_fixed, (z.shape[0], self.arm.n))
        return self.arm.ik_posture(self.goal_point, z)

    def _as_batch(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, float)
        if X.ndim == 1:
            X = X[None, :]
        if X.ndim != 2 or X.shape[1] != self.dim:
            raise ValueError(f"decision vectors must have shape (B, {self.dim}), got {np.shape(X)}")
        if not np.all(np.isfinite(X)):
            raise ValueError("decision vectors must be finite (no NaN or infinity)")
        return X

    # ---------------------------------------------------------------------- evaluation
    def evaluate_batch(self, X: np.ndarray, samples_per_segment: int | None = None) -> Evaluation:
        """Build, sample and cost a (B, D) batch of decision vectors (see :class:`Evaluation`)."""
        X = self._as_batch(X)
        via_q, via_qd, times, z = self.split(X)
        q_goal = self.q_goal(z)
        trajectory = ViaPointTrajectory.from_via_points(self.q_start, via_q, via_qd, q_goal, times)
        samples = trajectory.sample(samples_per_segment or self.samples_per_segment)
        tau = self.arm.inverse_dynamics(samples.q, samples.qd, samples.qdd)
        chain = self.arm.chain_points(samples.q)
        gaps = link_gaps(chain, self.obstacles, self.margin_m, self.link_radii_m)  # (B, N, L, M)
        depth = np.maximum(0.0, -gaps.min(axis=(1, 2), initial=np.inf))  # (B, M), at the samples
        motion = Motion(tau, self.torque_limits_Nm, samples.q, samples.qd, chain[:, :, -1], trajectory.duration_s)
        terms = combine(evaluate_terms(motion, self.term_weights), depth.max(axis=1, initial=0.0), self.term_weights,
                        self.penetration_gain_per_m)
        if self.obstacles:
            k = samples_per_segment or self.samples_per_segment
            bounds = trajectory.interval_bounds(k, self.arm.angle_mixing)
            swept = swept_gaps(gaps, self._inflated_curvature_radii_m, *self.arm.link_motion_bounds(bounds),
                               bounds.step_s)
        else:
            swept = np.zeros((X.shape[0], 0))
        partial = Evaluation(trajectory, samples, tau, chain, q_goal, terms, np.zeros(0), gaps, swept, np.zeros(0))
        limit_excess, violation = np.zeros(len(X)), np.zeros(len(X))
        for constraint in self.constraints:
            excess = constraint.excess(partial)
            violation += excess
            if constraint.robot_limit:
                limit_excess += excess
        return Evaluation(trajectory, samples, tau, chain, q_goal, terms, limit_excess, gaps, swept, violation)

    def evaluate(self, X: np.ndarray, slacks: bool = False) -> tuple[np.ndarray, ...]:
        """Fitness f (B,) and constraint violation (B,) for a (B, D) batch of decision vectors;
        with ``slacks`` also their :meth:`constraint_slacks` (B, C) and f without its penalties
        (B,): f_f less the excess torque, which equals f wherever the slacks hold and, unlike f,
        has no kink where one of them reaches 0.

        With ``fused=True`` the same numbers (to rounding, see :mod:`abc_traj.motion.fused`) come from
        compiled kernels; by default, and always with ``slacks``, from :meth:`evaluate_batch`, exactly.
        """
        if self.fused and not slacks:
            return self._fused_evaluator()(X, violation=True)
        evaluation = self.evaluate_batch(X)
        if slacks:
            terms = evaluation.terms
            unpenalised = terms.f_f - self.term_weights.get("f_ot", 0.0) * terms.values.get("f_ot", 0.0)
            return terms.f, evaluation.violation, self.constraint_slacks(evaluation), unpenalised
        return evaluation.terms.f, evaluation.violation

    def constraint_slacks(self, evaluation: Evaluation) -> np.ndarray:
        """(B, C) slack of each constraint that the violation sums, ≥ 0 where it is kept, each
        relative to its limit's size as there (:meth:`Constraint.slacks
        <abc_traj.motion.constraints.Constraint.slacks>`). They are smooth in x where the
        violation's maxima are not."""
        return np.concatenate([c.slacks(evaluation) for c in self.constraints], axis=1)

    def fitness(self, X: np.ndarray) -> np.ndarray:
        """Fitness f (B,) alone: the paper's penalty formulation."""
        if self.fused:
            return self._fused_evaluator()(X)[0]
        return self.evaluate_batch(X).terms.f

    def constrained_fitness(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What an optimiser other than the bee colonies minimises (docs/METHOD.md §6): the
        paper's penalised fitness f times 1 + :data:`CONSTRAINT_PENALTY` · violation, so that
        every constraint counts (the joint and velocity limits and the swept obstacle check,
        which f has no term for), with f unchanged where none is broken; and the violation (B,).
        f > 0, so the factor needs no scale of f's units."""
        f, violation = self.evaluate(X)
        return f * (1.0 + CONSTRAINT_PENALTY * violation), violation

    def _fused_evaluator(self):
        if self._fused is None:  # its kernels compile (or load from numba's cache) on first use
            self._fused = FusedEvaluator(self)
        return self._fused

    def decode(self, x: np.ndarray) -> Solution:
        """One decision vector (D,) → its trajectory, cost terms and dense re-check.

        The dense re-check samples DENSE_FACTOR× as often. A plan is feasible there when no
        torque exceeds its limit, no joint leaves its limits and the swept bound keeps every link
        outside every true obstacle between the samples too.
        """
        x = self._as_batch(x)
        coarse = self.evaluate_batch(x)
        dense = self.evaluate_batch(x, self.dense_samples_per_segment)
        via_q, via_qd, times, z = self.split(x)
        problems = tuple(entry for constraint in self.constraints for entry in constraint.broken(dense))
        return Solution(
            x=x[0].copy(),
            q_start=self.q_start.copy(),
            q_goal=np.array(coarse.q_goal[0]),
            via_q=via_q[0].copy(),
            via_qd=via_qd[0].copy(),
            segment_times_s=times[0].copy(),
            z=z[0].copy(),
            terms=coarse.terms.row(0),
            dense=dense,
            min_clearance_m=float(dense.gaps_m[0].min(initial=np.inf)) + self.margin_m,
            peak_torque_Nm=np.abs(dense.tau_Nm[0]).max(axis=0),
            peak_velocity_rad_s=np.abs(dense.samples.qd[0]).max(axis=0),
            feasible=not problems,
            infeasibility=problems,
            swept_clearance_m=float(dense.swept_gaps_m[0].min(initial=np.inf)) + self.margin_m,
        )

    def time_scaled(self, x: np.ndarray, scales: np.ndarray) -> np.ndarray:
        """The same path at other speeds: (S, D) decision vectors for (S,) time scales s
        (:meth:`DecisionLayout.time_scaled <abc_traj.motion.decision.DecisionLayout.time_scaled>`)."""
        return self.layout.time_scaled(self._as_batch(x)[0], scales)

    def dense_excess(self, X: np.ndarray) -> np.ndarray:
        """(B,) torque, joint and velocity-limit excess at the dense re-check, against the true
        limits (0 where all hold, joint limits to within the rounding tolerance)."""
        dense = self.evaluate_batch(X, self.dense_samples_per_segment)
        return sum(c.dense_excess(dense) for c in self.constraints if c.robot_limit)

    @property
    def dense_samples_per_segment(self) -> int:
        """Samples per segment of the dense re-check; its grid contains the optimisation's."""
        return DENSE_FACTOR * (self.samples_per_segment - 1) + 1
