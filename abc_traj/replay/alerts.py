"""What goes wrong when: each link's state at each sample of a motion, for the replay to colour.

A link is *in collision* where its capsule enters an obstacle, *over a limit* where the joint
that drives it is over its torque, velocity or joint limit, and *near* where it is inside the
safety margin of an obstacle without touching it. The replay colours a link by its worst state
at the current time and marks the worst instant of the whole motion on its time bar.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.robot import PlanarArm
from ..motion.obstacles import Obstacle, link_gaps

__all__ = ["OK", "NEAR", "OVER_LIMIT", "COLLISION", "STATE_NAMES", "LinkStates", "link_states"]

OK, NEAR, OVER_LIMIT, COLLISION = 0, 1, 2, 3
STATE_NAMES = {NEAR: "inside the safety margin", OVER_LIMIT: "over a limit", COLLISION: "in collision"}


@dataclass(frozen=True)
class LinkStates:
    """``states`` (N, n): each link's state at each sample (:data:`OK` … :data:`COLLISION`);
    ``worst_index`` the sample of the worst state (the largest excess among those), or None
    where every link is OK throughout, and ``worst`` what happens there, in words."""

    states: np.ndarray
    worst_index: int | None
    worst: str
    torque_share: np.ndarray | None = None  # (N, n) |τ| over its limit, NaN where a joint has none
    speed_share: np.ndarray | None = None  # (N, n) |q̇| over its limit, NaN where none (or no q̇ given)


def link_states(
    arm: PlanarArm,
    q_rad: np.ndarray,
    tau_Nm: np.ndarray,
    torque_limits_Nm: np.ndarray,
    *,
    qd_rad_s: np.ndarray | None = None,
    velocity_limits_rad_s: np.ndarray | None = None,
    obstacles: Sequence[Obstacle] = (),
    margin_m: float = 0.0,
    link_radii_m: np.ndarray | None = None,
) -> LinkStates:
    """Each link's state at the samples q (N, n) rad with torques τ (N, n) N·m; limits NaN or inf
    where a joint has none. The joint limits are the arm's (a joint without limits has none)."""
    q, tau = np.asarray(q_rad, float), np.asarray(tau_Nm, float)
    torque_limits = np.asarray(torque_limits_Nm, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        # each joint's |τ| and |q̇| as a share of its limit, NaN where it has none: (N, n)
        torque_share = np.where(np.isfinite(torque_limits), np.abs(tau) / torque_limits, np.nan)
        speed_share = None
        if qd_rad_s is not None and velocity_limits_rad_s is not None:
            speeds = np.asarray(velocity_limits_rad_s, float)
            speed_share = np.where(np.isfinite(speeds), np.abs(qd_rad_s) / speeds, np.nan)
        # relative excess over each limit of the joint that drives link j, 0 where kept: (N, n)
        over = np.full_like(q, -np.inf)
        for share in (torque_share, speed_share):
            if share is not None:
                over = np.maximum(over, np.where(np.isnan(share), -np.inf, share - 1.0))
        limited = np.asarray(arm.position_limits_given, bool)
        span = np.where(limited, arm.position_upper_rad - arm.position_lower_rad, 1.0)
        outside = np.maximum(arm.position_lower_rad - q, q - arm.position_upper_rad) / span
        over = np.maximum(over, np.where(limited, outside, -np.inf))
    states = np.where(over > 1e-9, OVER_LIMIT, OK)
    depth = np.zeros_like(q)  # how far into an obstacle (m), or into its margin
    if obstacles:
        radii = 0.0 if link_radii_m is None else np.asarray(link_radii_m, float)
        gaps = link_gaps(arm.chain_points(q), obstacles, 0.0, radii).min(axis=-1)  # (N, n), to the true obstacles
        states = np.where(gaps < margin_m, np.maximum(states, NEAR), states)
        states = np.where(gaps < 0, COLLISION, states)
        depth = -gaps
    states = states.astype(np.int8)
    worst_state = int(states.max(initial=OK))
    if worst_state == OK:
        return LinkStates(states, None, "", torque_share, speed_share)
    score = np.where(states == worst_state, np.where(worst_state == OVER_LIMIT, over, depth), -np.inf)
    index, link = np.unravel_index(int(np.argmax(score)), score.shape)
    what = f"link {link + 1} ({arm.joint_names[link]}) {STATE_NAMES[worst_state]}"
    if worst_state == OVER_LIMIT:
        what += f", {100 * over[index, link]:.3g} % past it"
    else:
        what += f", {1000 * abs(gaps[index, link]):.3g} mm {'deep' if worst_state == COLLISION else 'from it'}"
    return LinkStates(states, int(index), what, torque_share, speed_share)
