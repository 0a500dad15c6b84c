"""The end poses of a planning problem (docs/METHOD.md §2): the start and goal joint angles, from
tip points or given as angles, checked against the joint limits.

A 2-link arm reaching a point has two elbow branches: the one asked for, else for the start the
first within the joint limits and for the goal the nearest to the start that the obstacles do not
wall off from it. An arm of three or more joints starts in the posture z = 0 and, for a goal point,
leaves the goal posture to the optimiser (the decision vector's z). Angles solved from points are
then moved by whole turns within the limits so that each joint takes the short way round.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from ..model.robot import PlanarArm, wrap_angle
from ..motion.obstacles import Obstacle, link_gaps

__all__ = ["ENDPOINT_LIMIT_TOLERANCE_RAD", "checked_vector", "end_poses", "walled_off"]

# An angle solved from a point may lie this far past a joint limit, and is then taken at the limit
# (the tip moves by this times the reach at most): a limit written to a few decimals, 3.14159 for π,
# must not refuse a point that the arm reaches at the limit.
ENDPOINT_LIMIT_TOLERANCE_RAD = 1e-4


def checked_vector(values: Sequence[float] | np.ndarray, size: int, what: str) -> np.ndarray:
    """``values`` as ``size`` finite floats; a ValueError naming ``what`` otherwise."""
    array = np.asarray(values, float).ravel()
    if array.size != size:
        raise ValueError(f"{what} needs {size} numbers, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite numbers, got {array.tolist()}")
    return array


def end_poses(arm: PlanarArm, start_point: np.ndarray | None, goal_point: np.ndarray | None,
              start_q: Sequence[float] | None, goal_q: Sequence[float] | None, elbow: int | None,
              obstacles: Sequence[Obstacle], margin_m: float, link_radii_m: np.ndarray,
              ) -> tuple[np.ndarray, np.ndarray | None]:
    """(start angles (n,), goal angles (n,) or None where the goal posture is free), rad.

    Give each end as a reachable tip point (m) or as joint angles; ``elbow`` (+1, −1 or None) the
    2-link arm's branch. ValueError for angles outside the joint limits, also a whole turn away.
    """
    n = arm.n
    if start_q is not None:
        q_start = _checked_angles(arm, start_q, "start")
    elif n == 2:  # the elbow branch asked for, else the first within the joint limits
        branches = [arm.ik_two_link(start_point, b) for b in ([elbow] if elbow else [1, -1])]
        q_start = next((q for q in branches if all(_turns_within_limits(arm, q, True))), branches[0])
    else:
        q_start = arm.ik_posture(start_point, np.zeros(n - 2))
    if goal_q is not None:
        q_goal = _checked_angles(arm, goal_q, "goal")
    elif n == 2:
        candidates = [arm.ik_two_link(goal_point, b) for b in ([elbow] if elbow else [1, -1])]
        distances = [np.linalg.norm(wrap_angle(c - q_start)) for c in candidates]
        nearest_first = sorted(range(len(candidates)), key=distances.__getitem__)
        walled = (walled_off(arm, q_start, candidates, obstacles, margin_m, link_radii_m) if len(candidates) > 1
                  else [False])
        fits = [i for i in nearest_first if all(_turns_within_limits(arm, candidates[i], True))]
        open_ = [i for i in fits if not walled[i]]
        q_goal = candidates[(open_ or fits or nearest_first)[0]]  # none fits: refused below
    else:
        q_goal = None
    if q_goal is not None and (start_q is None or goal_q is None):
        q_start, q_goal = _shortest_way_round(arm, q_start, q_goal, start_q is None, goal_q is None)
    return q_start, q_goal


def walled_off(arm: PlanarArm, q_start: np.ndarray, q_goals: Sequence[np.ndarray], obstacles: Sequence[Obstacle],
               margin_m: float, link_radii_m: np.ndarray, cells: int = 241) -> list[bool]:
    """For each of a 2-link arm's ``q_goals``, whether the obstacles (inflated by ``margin_m``,
    links as capsules of ``link_radii_m``) wall it off from ``q_start``: the two poses lie in
    different connected parts of the collision-free joint box, seen on one grid of ``cells`` per
    joint (False where a limit is infinite or a pose's own cell is not free)."""
    lower, upper = arm.position_lower_rad, arm.position_upper_rad
    if not obstacles or not np.all(np.isfinite(lower) & np.isfinite(upper)):
        return [False] * len(q_goals)
    grid = np.stack(np.meshgrid(*np.linspace(lower, upper, cells).T, indexing="ij"), axis=-1)
    gaps = link_gaps(arm.chain_points(grid.reshape(-1, 2)), obstacles, margin_m, link_radii_m)
    parts, _ = ndimage.label(gaps.min(axis=(1, 2)).reshape(cells, cells) > 0, structure=np.ones((3, 3)))
    start, *goals = (parts[tuple(np.rint((q - lower) / (upper - lower) * (cells - 1)).astype(int))]
                     for q in (q_start, *q_goals))
    return [bool(start and goal and start != goal) for goal in goals]


def _checked_angles(arm: PlanarArm, values: Sequence[float], what: str) -> np.ndarray:
    q = checked_vector(values, arm.n, f"the {what} joint angles")
    lower, upper = arm.position_lower_rad, arm.position_upper_rad
    outside = (q < lower - 1e-12) | (q > upper + 1e-12)
    if outside.any():
        j = int(np.argmax(outside))
        raise ValueError(
            f"the {what} angle {q[j]:.4g} rad of joint '{arm.joint_names[j]}' is outside "
            f"its limits [{lower[j]:.4g}, {upper[j]:.4g}] rad"
        )
    return q


def _turns_within_limits(arm: PlanarArm, q: np.ndarray, free: bool) -> list[list[float]]:
    """For each joint, the angles q[j] + 2πk (k = 0, or with ``free`` also ±1) within its limits
    widened by :data:`ENDPOINT_LIMIT_TOLERANCE_RAD`; an empty list where none is."""
    lower = arm.position_lower_rad - ENDPOINT_LIMIT_TOLERANCE_RAD
    upper = arm.position_upper_rad + ENDPOINT_LIMIT_TOLERANCE_RAD
    turns = (-1, 0, 1) if free else (0,)
    return [[angle + 2 * np.pi * k for k in turns if lower[j] <= angle + 2 * np.pi * k <= upper[j]]
            for j, angle in enumerate(q)]


def _shortest_way_round(arm: PlanarArm, q_start: np.ndarray, q_goal: np.ndarray, start_free: bool,
                        goal_free: bool) -> tuple[np.ndarray, np.ndarray]:
    """Start and goal angles, those solved from points (``start_free``, ``goal_free``) moved by
    whole turns within the joint limits, so that each joint's straight path from start to goal is
    the short one (on a tie, the fewest turns). An angle just past a limit
    (:data:`ENDPOINT_LIMIT_TOLERANCE_RAD`) is taken at the limit; one that no turn brings within its
    limits is refused (ValueError)."""
    q_start, q_goal = q_start.copy(), q_goal.copy()
    starts, goals = _turns_within_limits(arm, q_start, start_free), _turns_within_limits(arm, q_goal, goal_free)
    for j in range(arm.n):
        for what, angle, found in (("start", q_start[j], starts[j]), ("goal", q_goal[j], goals[j])):
            if not found:
                raise ValueError(
                    f"the {what} point needs joint '{arm.joint_names[j]}' at {angle:.7g} rad, outside its limits "
                    f"[{arm.position_lower_rad[j]:.7g}, {arm.position_upper_rad[j]:.7g}] rad (also a whole turn "
                    "away)")
        _, _, q_start[j], q_goal[j] = min((round(abs(g - s), 12), round(abs(s - q_start[j]) + abs(g - q_goal[j])),
                                           s, g) for s in starts[j] for g in goals[j])
    return (np.clip(q_start, arm.position_lower_rad, arm.position_upper_rad),
            np.clip(q_goal, arm.position_lower_rad, arm.position_upper_rad))
