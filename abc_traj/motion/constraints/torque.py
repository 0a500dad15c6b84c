"""Torque limits at the samples (docs/METHOD.md §4): |τ_j| ≤ τ_max,j for every limited joint."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..evaluation import Evaluation
from .base import Constraint, worst_of

__all__ = ["TorqueLimits"]


class TorqueLimits(Constraint):
    """Each limited joint's largest |τ| over its limit, relative to the limit.

    Parameters
    ----------
    limits_Nm
        (n,) torque limits in N·m, NaN where a joint has none.
    joint_names
        The joints' names, for the report.
    """

    name = "torque"
    description = "torque over its limit"

    def __init__(self, limits_Nm: np.ndarray, joint_names: Sequence[str]) -> None:
        self.limits_Nm = np.asarray(limits_Nm, float)
        self.given = ~np.isnan(self.limits_Nm)
        self.joint_names = list(joint_names)

    def excess(self, evaluation: Evaluation) -> np.ndarray:
        limits = self.limits_Nm[self.given]
        torque = (np.abs(evaluation.tau_Nm[..., self.given]).max(axis=1) - limits) / limits
        return np.maximum(torque, 0.0).sum(axis=1)

    def slacks(self, evaluation: Evaluation) -> np.ndarray:
        torque = 1.0 - np.abs(evaluation.tau_Nm[..., self.given]) / self.limits_Nm[self.given]
        return torque.reshape(len(torque), -1)

    def broken(self, dense: Evaluation) -> list[dict]:
        t, tau = dense.samples.t[0], np.abs(dense.tau_Nm[0])
        found = (worst_of(t, tau[:, j] - limit, self.name, f"joint {self.joint_names[j]}", limit, "N·m")
                 for j, limit in enumerate(self.limits_Nm) if np.isfinite(limit))
        return [entry for entry in found if entry]
