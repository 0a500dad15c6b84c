"""The paper's fitness (eqs. 18–20) evaluated on sampled motions, for a batch of candidates.

All functions take arrays with a leading batch axis B and a sample axis N and return (B,) arrays.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np

__all__ = [
    "Motion",
    "CostTerm",
    "TERMS",
    "PAPER_TERMS",
    "register_term",
    "term_weights",
    "evaluate_terms",
    "CostTerms",
    "excess_torque",
    "joint_travel",
    "path_length",
    "obstacle_factor",
    "combine",
    "PAPER_WEIGHTS",
    "PENETRATION_GAIN_PER_M",
]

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
class Motion:
    """What a cost term sees of a batch of B sampled motions (N samples, n joints)."""

    tau_Nm: np.ndarray  # (B, N, n) joint torques
    torque_limits_Nm: np.ndarray  # (n,), NaN where none
    q_rad: np.ndarray  # (B, N, n) joint angles
    qd_rad_s: np.ndarray  # (B, N, n) joint velocities
    tip_m: np.ndarray  # (B, N, 2) tip in plane coordinates
    duration_s: np.ndarray  # (B,) total motion time


@dataclass(frozen=True)
class CostTerm:
    """One term of the weighted sum f_f: its name, unit, meaning, the weight a problem gives it
    unless told otherwise (0: used only when a weight is given), and its value on a batch."""

    name: str
    unit: str
    description: str
    default_weight: float
    value: Callable[[Motion], np.ndarray]  # (B,)


TERMS: dict[str, CostTerm] = {}  # the registry, in the order f_f sums them
_RESERVED = {"f", "f_f", "f_ob", "penetration", "penetration_m"}


def register_term(term: CostTerm) -> CostTerm:
    """Add a cost term to :data:`TERMS`; problems use it where it has a weight."""
    if term.name in TERMS or term.name in _RESERVED or not term.name.isidentifier():
        raise ValueError(f"a cost term needs a new name that is an identifier, got {term.name!r}")
    TERMS[term.name] = term
    return term


# The paper's four (eq. 18), at the paper's weights.
register_term(CostTerm("f_ot", "N·m", "peak excess torque", 1.0,
                       lambda m: excess_torque(m.tau_Nm, m.torque_limits_Nm)))
register_term(CostTerm("f_q", "rad", "joint travel", 2.0, lambda m: joint_travel(m.q_rad)))
register_term(CostTerm("f_c", "m", "tip path length", 2.0, lambda m: path_length(m.tip_m)))
register_term(CostTerm("t_T", "s", "motion time", 1.0, lambda m: np.asarray(m.duration_s, float)))
PAPER_TERMS = ("f_ot", "f_q", "f_c", "t_T")
PAPER_WEIGHTS = tuple(TERMS[name].default_weight for name in PAPER_TERMS)  # β1..β4


def term_weights(weights: Sequence[float] | Mapping[str, float] | None = None) -> dict[str, float]:
    """Weights by term name, in the registry's order: the terms with a default weight, then the
    given ones. ``weights`` is a mapping from names to weights (it updates the defaults), or
    four numbers β1..β4 for the paper's f_ot, f_q, f_c, t_T."""
    chosen = {name: term.default_weight for name, term in TERMS.items() if term.default_weight}
    if weights is not None and not isinstance(weights, Mapping):
        values = np.asarray(weights, float).ravel()
        if values.size != len(PAPER_TERMS):
            raise ValueError(f"weights need {len(PAPER_TERMS)} numbers (β1..β4 for {', '.join(PAPER_TERMS)}) "
                             f"or name=value pairs, got {values.size}")
        weights = dict(zip(PAPER_TERMS, values.tolist(), strict=True))
    for name, weight in (weights or {}).items():
        if name not in TERMS:
            raise ValueError(f"no cost term named {name!r}; the terms are {', '.join(TERMS)}")
        if not np.isfinite(weight) or weight < 0:
            raise ValueError(f"the weight of {name} must be a finite number ≥ 0, got {weight}")
        chosen[name] = float(weight)
    return {name: chosen[name] for name in TERMS if name in chosen}


@dataclass(frozen=True)
class CostTerms:
    """Every term of the fitness, each a (B,) array (or a float for one decoded solution):
    ``values`` by term name (also readable as attributes, ``terms.f_q``), and the sums."""

    values: dict
    f_f: np.ndarray  # weighted sum of the terms
    penetration_m: np.ndarray  # P, with the safety margin
    f_ob: np.ndarray  # 1 / (1 + κ·P)
    f: np.ndarray  # f_f / f_ob

    def __getattr__(self, name: str):
        values = self.__dict__.get("values", {})
        if name in values:
            return values[name]
        raise AttributeError(name)

    def row(self, index: int) -> CostTerms:
        """The terms of candidate ``index`` as floats."""
        return CostTerms({k: float(v[index]) for k, v in self.values.items()},
                         *(float(getattr(self, f.name)[index]) for f in fields(self)[1:]))


def combine(
    values: Mapping[str, np.ndarray],
    penetration_m: np.ndarray,
    weights: Mapping[str, float],
    gain_per_m: float = PENETRATION_GAIN_PER_M,
) -> CostTerms:
    """f_f = Σ weight·term in the registry's order and f = f_f / f_ob (eqs. 18 and 20)."""
    f_f = 0.0
    for name in TERMS:
        if name in weights:
            f_f = f_f + weights[name] * values[name]
    f_ob = obstacle_factor(penetration_m, gain_per_m)
    return CostTerms(dict(values), f_f, penetration_m, f_ob, f_f / f_ob)


def evaluate_terms(motion: Motion, names: Iterable[str]) -> dict[str, np.ndarray]:
    """The values (B,) of the named terms on a batch of motions."""
    return {name: TERMS[name].value(motion) for name in names}
