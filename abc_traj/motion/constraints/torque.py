"""Torque limits at the samples (docs/METHOD.md §4): |τ_j| ≤ τ_max,j for every limited joint."""

from __future__ import annotations

import numpy as np

from ..evaluation import Evaluation
from .base import JointPeakLimit

__all__ = ["TorqueLimits"]


class TorqueLimits(JointPeakLimit):
    """Each limited joint's largest |τ| over its limit (N·m, NaN: none), relative to the limit."""

    name = "torque"
    description = "torque over its limit"
    unit = "N·m"

    def values(self, evaluation: Evaluation) -> np.ndarray:
        return evaluation.tau_Nm
