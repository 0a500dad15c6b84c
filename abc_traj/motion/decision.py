"""The decision vector of a via-point motion and its bounds (docs/METHOD.md §2).

``x = [via angles (mp·n), via velocities (mp·n), segment times (mp + 1), goal posture z (r)]``:
the angles and velocities row by row, via point 1 first; r = n − 2 where the goal is a tip point
and the arm has three or more joints (the posture that picks one of its inverse kinematics), else 0.
The compiled kernels of :mod:`abc_traj.motion.fused` read the same layout from ``mp`` and ``n``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DecisionLayout", "VIA_VELOCITY_BOUND_RAD_S", "SEGMENT_TIME_BOUNDS_S"]

VIA_VELOCITY_BOUND_RAD_S = np.pi / 4  # eq. 22
SEGMENT_TIME_BOUNDS_S = (0.1, 8.0)  # eq. 23


@dataclass(frozen=True)
class DecisionLayout:
    """Where each part of the decision vector of an n-joint motion through mp via points lies."""

    joints: int  # n
    via_points: int  # mp
    posture_params: int = 0  # r

    @property
    def dim(self) -> int:
        """Length D of the decision vector."""
        return self.posture.stop

    @property
    def via_angles(self) -> slice:
        return slice(0, self.via_points * self.joints)

    @property
    def via_velocities(self) -> slice:
        return slice(self.via_angles.stop, 2 * self.via_points * self.joints)

    @property
    def segment_times(self) -> slice:
        return slice(self.via_velocities.stop, self.via_velocities.stop + self.via_points + 1)

    @property
    def posture(self) -> slice:
        return slice(self.segment_times.stop, self.segment_times.stop + self.posture_params)

    @property
    def periods(self) -> np.ndarray:
        """(D,) period of each entry in rad, 0 where it has none: the first posture parameter is an
        angle on a circle (z₁ = −π and π are the same pose, docs/METHOD.md §1)."""
        periods = np.zeros(self.dim)
        periods[self.posture][:1] = 2 * np.pi
        return periods

    def wrapped(self, X: np.ndarray) -> np.ndarray:
        """Decision vectors (B, D) or (D,) with their periodic entries taken into [−π, π] (the same poses);
        entries already there are returned as they are, to the bit."""
        periods = self.periods
        if not periods.any():
            return X
        X = np.array(X, float)
        X -= periods * np.round(np.divide(X, periods, out=np.zeros_like(X), where=periods > 0))
        return X

    def split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(B, D) decision vectors → via angles (B, mp, n) rad, via velocities (B, mp, n) rad/s,
        segment times (B, mp + 1) s and posture z (B, r) rad, as views of X."""
        shape = (X.shape[0], self.via_points, self.joints)
        return (X[:, self.via_angles].reshape(shape), X[:, self.via_velocities].reshape(shape),
                X[:, self.segment_times], X[:, self.posture])

    def time_scaled(self, x: np.ndarray, scales: np.ndarray) -> np.ndarray:
        """The same path at other speeds: (S, D) decision vectors for one x (D,) and (S,) time scales s.

        Segment times are multiplied by s and via velocities divided by s; the polynomial through
        the same boundary conditions is then q(t / s), so angles and the tip path are unchanged
        while velocities scale by 1/s and accelerations by 1/s².
        """
        scales = np.asarray(scales, float)[:, None]
        X = np.repeat(np.asarray(x, float)[None], len(scales), axis=0)
        X[:, self.via_velocities] /= scales
        X[:, self.segment_times] *= scales
        return X

    def bounds(self, angle_low_rad: np.ndarray, angle_high_rad: np.ndarray) -> np.ndarray:
        """(D, 2) lower and upper bounds: each via angle within its joint's (n,) range, via
        velocities within ±π/4 rad/s (eq. 22), segment times within 0.1–8 s (eq. 23), posture
        angles within ±π."""
        angles = np.column_stack([angle_low_rad, angle_high_rad])
        velocity = (-VIA_VELOCITY_BOUND_RAD_S, VIA_VELOCITY_BOUND_RAD_S)
        return np.vstack([np.tile(angles, (self.via_points, 1)),
                          np.tile(velocity, (self.via_points * self.joints, 1)),
                          np.tile(SEGMENT_TIME_BOUNDS_S, (self.via_points + 1, 1)),
                          np.tile((-np.pi, np.pi), (self.posture_params, 1))]).astype(float)

    def names(self, joint_names: Sequence[str]) -> list[str]:
        """A name with its unit for each entry, as result.json lists them."""
        vias = range(1, self.via_points + 1)
        return ([f"via{v}_q[{joint}] (rad)" for v in vias for joint in joint_names]
                + [f"via{v}_qd[{joint}] (rad/s)" for v in vias for joint in joint_names]
                + [f"T{s} (s)" for s in range(1, self.via_points + 2)]
                + [f"z{k} (rad)" for k in range(1, self.posture_params + 1)])
