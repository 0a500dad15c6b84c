"""The paper's fitness (eqs. 18–20) evaluated on sampled motions, for a batch of candidates.

All functions take arrays with a leading batch axis B and a sample axis N and return (B,) arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = [
    "CostTerms",
    "excess_torque",
    "joint_travel",
    "path_length",
    "obstacle_factor",
    "combine",
    "PAPER_WEIGHTS",
    "PENETRATION_GAIN_PER_M",
]

PAPER_WEIGHTS = (1.0, 2.0, 2.0, 1.0)  # β1..β4 for f_ot, f_q, f_c, t_T
PENETRATION_GAIN_PER_M = 100.0  # κ in f_ob = 1 / (1 + κ·P)


def excess_torque(tau_Nm: np.ndarray, torque_limits_Nm: np.ndarray) -> np.ndarray:
    """f_ot = Σ_j max_k max(0, |τ_j(t_k)| − τ_max,j) in N·m; joints with a NaN limit count 0.

    tau_Nm : (B, N, n); torque_limits_Nm : (n,).
    """
    limits = np.asarray(torque_limits_Nm, float)
    peak = np.abs(tau_Nm).max(axis=1)  # (B, n)
    excess = np.where(np.isnan(limits), 0.0, np.maximum(0.0, peak - np.nan_to_num(limits)))
    return excess.sum(axis=1)


def joint_travel(q_rad: np.ndarray) -> np.ndarray:
    """f_q = Σ_j Σ_k |q_j(t_{k+1}) − q_j(t_k)| in rad; q_rad : (B, N, n)."""
    return np.abs(np.diff(q_rad, axis=1)).sum(axis=(1, 2))


def path_length(tip_m: np.ndarray) -> np.ndarray:
    """f_c = Σ_k ‖p(t_{k+1}) − p(t_k)‖ in m; tip_m : (B, N, 2)."""
    return np.linalg.norm(np.diff(tip_m, axis=1), axis=-1).sum(axis=1)


def obstacle_factor(penetration_m: np.ndarray, gain_per_m: float = PENETRATION_GAIN_PER_M) -> np.ndarray:
    """f_ob = 1 / (1 + κ·P): 1 when clear, falling as the penetration P (m) grows."""
    return 1.0 / (1.0 + gain_per_m * np.asarray(penetration_m, float))


@dataclass(frozen=True)
class CostTerms:
    """Every term of the fitness, each a (B,) array (or a float for one decoded solution)."""

    f_ot: np.ndarray  # N·m, peak excess torque summed over joints
    f_q: np.ndarray  # rad, total joint travel
    f_c: np.ndarray  # m, tip path length
    t_T: np.ndarray  # s, total motion time
    f_f: np.ndarray  # weighted sum β·(f_ot, f_q, f_c, t_T)
    penetration_m: np.ndarray  # P, with the safety margin
    f_ob: np.ndarray  # 1 / (1 + κ·P)
    f: np.ndarray  # f_f / f_ob

    def row(self, index: int) -> "CostTerms":
        """The terms of candidate ``index`` as floats."""
        return CostTerms(**{f.name: float(getattr(self, f.name)[index]) for f in fields(self)})


def combine(
    f_ot: np.ndarray,
    f_q: np.ndarray,
    f_c: np.ndarray,
    t_T: np.ndarray,
    penetration_m: np.ndarray,
    weights: tuple[float, float, float, float] = PAPER_WEIGHTS,
    gain_per_m: float = PENETRATION_GAIN_PER_M,
) -> CostTerms:
    """f_f = β1·f_ot + β2·f_q + β3·f_c + β4·t_T and f = f_f / f_ob (eqs. 18 and 20)."""
    b1, b2, b3, b4 = weights
    f_f = b1 * f_ot + b2 * f_q + b3 * f_c + b4 * t_T
    f_ob = obstacle_factor(penetration_m, gain_per_m)
    return CostTerms(f_ot, f_q, f_c, t_T, f_f, penetration_m, f_ob, f_f / f_ob)
