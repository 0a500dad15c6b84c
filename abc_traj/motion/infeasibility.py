"""What a plan breaks at the dense check: each broken constraint named, placed and measured.

These entries are a plan's ``infeasibility`` (:attr:`abc_traj.planning.problem.Solution.infeasibility`,
``fitness.infeasibility`` in result.json).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..model.robot import PlanarArm
    from ..planning.problem import Evaluation, PlanningProblem

__all__ = ["JOINT_LIMIT_TOLERANCE_RAD", "broken_constraint", "broken_constraints", "joint_excess_between"]

# Rounding of the polynomials, not a motion: a start or goal on a limit leaves it by ~1e-13 rad.
JOINT_LIMIT_TOLERANCE_RAD = 1e-9


def broken_constraints(problem: PlanningProblem, dense: Evaluation) -> list[dict]:
    """Every constraint a decoded plan breaks at the dense check: what, where, when, how much."""
    arm, t = problem.arm, dense.samples.t[0]
    found = []
    tau = np.abs(dense.tau_Nm[0])
    for j, limit in enumerate(problem.torque_limits_Nm):
        k = int(tau[:, j].argmax())
        if np.isfinite(limit) and tau[k, j] > limit:
            found.append(broken_constraint("torque", f"joint {arm.joint_names[j]}", t[k], tau[k, j] - limit,
                                           limit, "N·m"))
    q = dense.samples.q[0]
    for j in np.flatnonzero(arm.position_limits_given):
        lower, upper = arm.position_lower_rad[j], arm.position_upper_rad[j]
        over = np.maximum(q[:, j] - upper, lower - q[:, j])
        k = int(over.argmax())
        if over[k] > JOINT_LIMIT_TOLERANCE_RAD:
            limit = upper if q[k, j] > upper else lower
            found.append(broken_constraint("joint_limit", f"joint {arm.joint_names[j]}", t[k], over[k],
                                           limit, "rad"))
    if problem.obstacles:
        clear = dense.gaps_m[0] + problem.margin_m  # (N, L, M) against the true obstacles
        swept = dense.swept_gaps_m[0] + problem.margin_m  # never above the sampled gaps
        for m, obstacle in enumerate(problem.obstacles):
            if swept[m] > 0:
                continue
            k, link = np.unravel_index(int(clear[:, :, m].argmin()), clear.shape[:2])
            where = f"obstacle {m + 1} ({obstacle.describe()}), link {link + 1}"
            found.append(broken_constraint("obstacle", where, t[k], -float(swept[m]), obstacle.size_m, "m"))
    return found


def broken_constraint(constraint: str, where: str, time_s: float, amount: float, limit: float, unit: str) -> dict:
    """One entry of a plan's ``infeasibility``: which constraint, where, when, by how much."""
    return {"constraint": constraint, "where": where, "time_s": float(time_s), "amount": float(amount),
            "limit": float(limit), "unit": unit}


def joint_excess_between(arm: PlanarArm, lowest_rad: np.ndarray, highest_rad: np.ndarray) -> np.ndarray:
    """(B,) sum over the joints of how far their lowest and highest angles (B, n) pass the true
    limits, less the rounding tolerance, each relative to the joint's range."""
    over = np.maximum(highest_rad - arm.position_upper_rad, arm.position_lower_rad - lowest_rad)
    span = arm.position_upper_rad - arm.position_lower_rad
    excess = np.maximum(over - JOINT_LIMIT_TOLERANCE_RAD, 0.0) / span
    return np.where(arm.position_limits_given, excess, 0.0).sum(axis=1)
