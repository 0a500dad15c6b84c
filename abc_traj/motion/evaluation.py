"""What evaluating a batch of candidate motions yields at one sampling density: the motions, their
torques and chain points, cost terms, gaps to the obstacles and the constraint violation that the
constraints of :mod:`abc_traj.motion.constraints` read and sum."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cost import CostTerms
from .trajectory import Samples, ViaPointTrajectory

__all__ = ["Evaluation"]


@dataclass(frozen=True)
class Evaluation:
    """Everything computed for a batch of B decision vectors at one sampling density."""

    trajectory: ViaPointTrajectory
    samples: Samples  # t (B, N) s; q, qd, qdd (B, N, n)
    tau_Nm: np.ndarray  # (B, N, n)
    chain_m: np.ndarray  # (B, N, n + 1, 2) joint origins and tip, plane coordinates
    q_goal: np.ndarray  # (B, n) rad
    terms: CostTerms  # each (B,)
    limit_excess: np.ndarray  # (B,) ≥ 0: torque, joint and velocity-limit excesses, each relative to its limit
    gaps_m: np.ndarray  # (B, N, L, M) signed gap of each link (capsule) to each obstacle inflated by the margin
    swept_gaps_m: np.ndarray  # (B, M) lower bound on each obstacle's gap over the whole motion
    # (B,) ≥ 0: limit_excess, sampled depths in the inflated obstacles, swept depths in the true ones
    violation: np.ndarray
