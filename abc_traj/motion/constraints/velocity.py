"""Joint velocity limits at the samples (docs/METHOD.md §4): |q̇_j| ≤ q̇_max,j for every limited
joint, the URDF's ``velocity`` attributes by default."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from ..evaluation import Evaluation
from .base import Constraint, worst_of

__all__ = ["VelocityLimits", "add_velocity_excess"]


@numba.njit(cache=True, nogil=True)
def add_velocity_excess(qd, per, limits, excess):
    """Add to ``excess`` (B,) each motion's velocity-limit excess: over the limited joints, the
    largest |q̇| of its ``per`` samples (rows of qd (B·per, n), rad/s) over the limit (n,), NaN
    where none, relative to it. The one definition of this constraint: the numpy evaluation and
    the compiled one both call it."""
    n = qd.shape[1]
    for b in range(excess.shape[0]):
        for j in range(n):
            limit = limits[j]
            if math.isnan(limit):
                continue
            peak = 0.0
            for r in range(b * per, (b + 1) * per):
                peak = max(peak, abs(qd[r, j]))
            excess[b] += max((peak - limit) / limit, 0.0)


class VelocityLimits(Constraint):
    """Each limited joint's largest |q̇| over its limit, relative to the limit.

    Parameters
    ----------
    limits_rad_s
        (n,) velocity limits in rad/s, NaN where a joint has none.
    joint_names
        The joints' names, for the report.
    """

    name = "velocity"
    description = "joint speed over its limit"

    def __init__(self, limits_rad_s: np.ndarray, joint_names: Sequence[str]) -> None:
        self.limits_rad_s = np.ascontiguousarray(limits_rad_s, float)
        self.given = ~np.isnan(self.limits_rad_s)
        self.joint_names = list(joint_names)

    def excess(self, evaluation: Evaluation) -> np.ndarray:
        qd = evaluation.samples.qd
        excess = np.zeros(len(qd))
        add_velocity_excess(np.ascontiguousarray(qd.reshape(-1, qd.shape[2])), qd.shape[1], self.limits_rad_s, excess)
        return excess

    def slacks(self, evaluation: Evaluation) -> np.ndarray:
        speed = 1.0 - np.abs(evaluation.samples.qd[..., self.given]) / self.limits_rad_s[self.given]
        return speed.reshape(len(speed), -1)

    def broken(self, dense: Evaluation) -> list[dict]:
        t, qd = dense.samples.t[0], np.abs(dense.samples.qd[0])
        found = (worst_of(t, qd[:, j] - limit, self.name, f"joint {self.joint_names[j]}", limit, "rad/s")
                 for j, limit in enumerate(self.limits_rad_s) if np.isfinite(limit))
        return [entry for entry in found if entry]
