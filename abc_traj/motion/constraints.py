"""How far a batch of sampled motions keeps or breaks a problem's limits (docs/METHOD.md §4, §6):
the relative excesses that the violation sums, and the slack of each constraint, which a local
solver can linearise."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .infeasibility import joint_excess_between
from .trajectory import Samples, between_samples_range

if TYPE_CHECKING:
    from ..model.robot import PlanarArm
    from ..planning.problem import Evaluation, PlanningProblem

__all__ = ["limit_excess", "excess_between", "slacks"]


def limit_excess(problem: PlanningProblem, q: np.ndarray, tau: np.ndarray, lower_rad: np.ndarray,
                 upper_rad: np.ndarray) -> np.ndarray:
    """Sum of torque and joint-limit excesses over the samples, each relative to its limit's
    size (B,); the joints are held within ``lower_rad``, ``upper_rad`` (n,)."""
    limits = problem.torque_limits_Nm
    given = ~np.isnan(limits)
    torque = (np.abs(tau[..., given]).max(axis=1) - limits[given]) / limits[given]
    arm = problem.arm
    span = arm.position_upper_rad - arm.position_lower_rad
    over = np.maximum(q.max(axis=1) - upper_rad, lower_rad - q.min(axis=1))
    joints = np.where(arm.position_limits_given, over / span, 0.0)
    return np.maximum(torque, 0.0).sum(axis=1) + np.maximum(joints, 0.0).sum(axis=1)


def excess_between(arm: PlanarArm, samples: Samples) -> np.ndarray:
    """Joint-limit excess between the samples (B,), each relative to the joint's range: the
    true limits (within the rounding tolerance) against the angles' range over each interval."""
    steps = np.diff(samples.t, axis=1)
    # The cubic passes its ends' range by at most 4/27 · h (|q̇0| + |q̇1|): only candidates with
    # a joint that close to a limit need it (as in abc_traj.motion.fused.joint_excess_between).
    reach = 8 / 27 * np.abs(samples.qd).max(axis=1) * steps.max(axis=1)[:, None]
    near = ((samples.q.min(axis=1) - reach <= arm.position_lower_rad)
            | (samples.q.max(axis=1) + reach >= arm.position_upper_rad)).any(axis=1)
    excess = np.zeros(len(steps))
    if near.any():
        low, high = between_samples_range(samples.q[near], samples.qd[near], steps[near])
        excess[near] = joint_excess_between(arm, low.min(axis=1), high.max(axis=1))
    return excess


def slacks(problem: PlanningProblem, evaluation: Evaluation) -> np.ndarray:
    """(B, C) slack of each constraint that the violation sums, ≥ 0 where it is kept, each
    relative to its limit's size as there: every limited torque and limited joint (both ways)
    at every sample, every link's gap to every inflated obstacle at every sample, and every
    obstacle's swept gap. They are smooth in x where the violation's maxima are not. The
    joint-limit excess between the samples has no slack here; the violation still counts it."""
    batch = len(evaluation.tau_Nm)
    limits = problem.torque_limits_Nm
    given = ~np.isnan(limits)
    torque = 1.0 - np.abs(evaluation.tau_Nm[..., given]) / limits[given]
    arm, (lower_rad, upper_rad) = problem.arm, problem._kept_limits_rad
    limited = arm.position_limits_given
    span = (arm.position_upper_rad - arm.position_lower_rad)[limited]
    q = evaluation.samples.q[..., limited]
    joints = np.concatenate([(upper_rad[limited] - q) / span, (q - lower_rad[limited]) / span], axis=1)
    gaps = evaluation.gaps_m / problem._inflated_sizes_m
    swept = (evaluation.swept_gaps_m + problem.margin_m) / problem._sizes_m
    return np.concatenate([part.reshape(batch, -1) for part in (torque, joints, gaps, swept)], axis=1)
