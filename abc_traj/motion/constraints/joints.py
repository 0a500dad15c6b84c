"""Joint limits (docs/METHOD.md §4): at the samples, against the limits less the joint margin while
optimising, and between the samples, against the true limits (the angles' range over each interval)."""

from __future__ import annotations

import numpy as np

from ...model.robot import PlanarArm
from ..evaluation import Evaluation
from ..trajectory import between_samples_range
from .base import Constraint, worst_of

__all__ = ["JOINT_LIMIT_TOLERANCE_RAD", "JointLimits"]

# Rounding of the polynomials, not a motion: a start or goal on a limit leaves it by ~1e-13 rad.
JOINT_LIMIT_TOLERANCE_RAD = 1e-9


class JointLimits(Constraint):
    """Each limited joint's angles past its limits, relative to the joint's range.

    Parameters
    ----------
    arm
        The robot: its limits (:attr:`~abc_traj.model.robot.PlanarArm.position_lower_rad`, ...).
    kept_lower_rad, kept_upper_rad
        (n,) the limits kept at the samples while optimising (inside the true ones by the joint
        margin); the dense check and the motion between the samples are held to the true limits.
    """

    name = "joint_limit"
    description = "joint outside its limit"

    def __init__(self, arm: PlanarArm, kept_lower_rad: np.ndarray, kept_upper_rad: np.ndarray) -> None:
        self.arm = arm
        self.kept_lower_rad, self.kept_upper_rad = kept_lower_rad, kept_upper_rad
        self.span_rad = arm.position_upper_rad - arm.position_lower_rad

    def _excess_at_samples(self, q: np.ndarray, lower_rad: np.ndarray, upper_rad: np.ndarray) -> np.ndarray:
        over = np.maximum(q.max(axis=1) - upper_rad, lower_rad - q.min(axis=1))
        return np.maximum(np.where(self.arm.position_limits_given, over / self.span_rad, 0.0), 0.0).sum(axis=1)

    def excess(self, evaluation: Evaluation) -> np.ndarray:
        q = evaluation.samples.q
        return self._excess_at_samples(q, self.kept_lower_rad, self.kept_upper_rad) + self.excess_between(evaluation)

    def dense_excess(self, evaluation: Evaluation) -> np.ndarray:
        arm, tolerance = self.arm, JOINT_LIMIT_TOLERANCE_RAD
        return self._excess_at_samples(evaluation.samples.q, arm.position_lower_rad - tolerance,
                                       arm.position_upper_rad + tolerance)

    def excess_between(self, evaluation: Evaluation) -> np.ndarray:
        """(B,) excess between the samples: the true limits (within the rounding tolerance)
        against the angles' range over each interval."""
        arm, samples = self.arm, evaluation.samples
        steps = np.diff(samples.t, axis=1)
        # The cubic passes its ends' range by at most 4/27 · h (|q̇0| + |q̇1|): only candidates with
        # a joint that close to a limit need it (as in abc_traj.motion.fused.joint_excess_between).
        reach = 8 / 27 * np.abs(samples.qd).max(axis=1) * steps.max(axis=1)[:, None]
        near = ((samples.q.min(axis=1) - reach <= arm.position_lower_rad)
                | (samples.q.max(axis=1) + reach >= arm.position_upper_rad)).any(axis=1)
        excess = np.zeros(len(steps))
        if near.any():
            low, high = between_samples_range(samples.q[near], samples.qd[near], steps[near])
            over = np.maximum(high.max(axis=1) - arm.position_upper_rad, arm.position_lower_rad - low.min(axis=1))
            relative = np.maximum(over - JOINT_LIMIT_TOLERANCE_RAD, 0.0) / self.span_rad
            excess[near] = np.where(arm.position_limits_given, relative, 0.0).sum(axis=1)
        return excess

    def slacks(self, evaluation: Evaluation) -> np.ndarray:
        """Both ways at every sample, against the kept limits; the excess between the samples has
        no slack here (the violation still counts it)."""
        limited = self.arm.position_limits_given
        span = self.span_rad[limited]
        q = evaluation.samples.q[..., limited]
        joints = np.concatenate([(self.kept_upper_rad[limited] - q) / span, (q - self.kept_lower_rad[limited]) / span],
                                axis=1)
        return joints.reshape(len(joints), -1)

    def broken(self, dense: Evaluation) -> list[dict]:
        arm, t, q = self.arm, dense.samples.t[0], dense.samples.q[0]
        found = []
        for j in np.flatnonzero(arm.position_limits_given):
            lower, upper = arm.position_lower_rad[j], arm.position_upper_rad[j]
            for limit, over in ((upper, q[:, j] - upper), (lower, lower - q[:, j])):
                entry = worst_of(t, over, self.name, f"joint {arm.joint_names[j]}", limit, "rad",
                                 JOINT_LIMIT_TOLERANCE_RAD)
                if entry:
                    found.append(entry)
        return found
