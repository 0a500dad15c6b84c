"""Joint velocity limits at the samples (docs/METHOD.md §4): |q̇_j| ≤ q̇_max,j for every limited
joint, the URDF's ``velocity`` attributes by default."""

from __future__ import annotations

import math

import numba
import numpy as np

from ..evaluation import Evaluation
from .base import JointPeakLimit

__all__ = ["VelocityLimits", "velocity_excess_terms"]


@numba.njit(cache=True, nogil=True)
def velocity_excess_terms(qd, per, limits, terms, column):
    """Write each motion's velocity-limit excess of joint j into ``terms[b, column + j]``: the
    largest |q̇| of its ``per`` samples (rows of qd (B·per, n), rad/s) over the limit (n,),
    relative to it, 0 where the joint has none (NaN). The one definition of this constraint: the
    numpy evaluation and the compiled one both call it."""
    n = qd.shape[1]
    for b in range(terms.shape[0]):
        for j in range(n):
            limit = limits[j]
            terms[b, column + j] = 0.0
            if math.isnan(limit):
                continue
            peak = 0.0
            for r in range(b * per, (b + 1) * per):
                peak = max(peak, abs(qd[r, j]))
            terms[b, column + j] = max((peak - limit) / limit, 0.0)


class VelocityLimits(JointPeakLimit):
    """Each limited joint's largest |q̇| over its limit (rad/s, NaN: none), relative to the limit;
    its excess sums :func:`velocity_excess_terms`, which the compiled evaluation calls too."""

    name = "velocity"
    description = "joint speed over its limit"
    unit = "rad/s"

    def values(self, evaluation: Evaluation) -> np.ndarray:
        return evaluation.samples.qd

    def excess(self, evaluation: Evaluation) -> np.ndarray:
        qd = evaluation.samples.qd
        terms = np.empty((len(qd), qd.shape[2]))
        velocity_excess_terms(np.ascontiguousarray(qd.reshape(-1, qd.shape[2])), qd.shape[1], self.limits, terms, 0)
        return terms.sum(axis=1)
