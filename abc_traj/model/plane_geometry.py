"""Geometry in the motion plane: its frame in the world, and a planar chain given by its link lengths.

:class:`PlaneFrame` maps world points to plane coordinates and back (docs/METHOD.md §1). For a
chain of links (lengths in m, absolute plane angles in rad, counter-clockwise from the plane's x
axis): the annulus it reaches round its first joint, the two-link inverse kinematics and, for
three or more links, the posture map that picks one of the poses putting the tip on a point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["AXIS_TOL", "PlaneFrame", "wrap_angle", "annulus", "two_link_angles", "spread_angle", "posture_angles"]

AXIS_TOL = 1e-6  # |sin| of the angle between two joint axes still called parallel; |length - 1| of a unit axis


@dataclass(frozen=True)
class PlaneFrame:
    """The motion plane: origin and orthonormal axes, all in world coordinates (m)."""

    origin: np.ndarray  # (3,) m, the first joint's origin
    x_axis: np.ndarray  # (3,) unit
    y_axis: np.ndarray  # (3,) unit
    normal: np.ndarray  # (3,) unit, the first joint's axis

    @classmethod
    def from_axis(cls, origin: np.ndarray, normal: np.ndarray) -> PlaneFrame:
        """Build the plane frame of docs/METHOD.md §1 from the first joint's origin and axis (world)."""
        normal = np.asarray(normal, float) / np.linalg.norm(normal)
        up = np.array([0.0, 0.0, 1.0])
        if abs(normal @ up) < AXIS_TOL:
            y_axis = up
        else:
            world_y = np.array([0.0, 1.0, 0.0])
            y_axis = world_y - (world_y @ normal) * normal
            y_axis /= np.linalg.norm(y_axis)
        x_axis = np.cross(y_axis, normal)
        return cls(np.asarray(origin, float).copy(), x_axis, y_axis, normal)

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) matrix whose columns are x̂, ŷ, n̂: plane → world rotation."""
        return np.column_stack([self.x_axis, self.y_axis, self.normal])

    def to_plane(self, points_world: np.ndarray) -> np.ndarray:
        """Project world points (..., 3) in m onto the plane: (..., 2) in m."""
        rel = np.asarray(points_world, float) - self.origin
        return np.stack([rel @ self.x_axis, rel @ self.y_axis], axis=-1)

    def to_world(self, points_plane: np.ndarray) -> np.ndarray:
        """Lift plane points (..., 2) in m to world points (..., 3) in m (on the plane)."""
        p = np.asarray(points_plane, float)
        return self.origin + p[..., :1] * self.x_axis + p[..., 1:2] * self.y_axis

    def as_dict(self) -> dict:
        """JSON-ready description of the frame."""
        return {
            "origin": self.origin.tolist(),
            "x_axis": self.x_axis.tolist(),
            "y_axis": self.y_axis.tolist(),
            "normal": self.normal.tolist(),
        }


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) into [−π, π)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def annulus(lengths: np.ndarray) -> tuple[float, float]:
    """(inner, outer) reach in m of a planar chain with the given link lengths."""
    total = float(np.sum(lengths))
    return max(0.0, 2.0 * float(np.max(lengths)) - total), total


def two_link_angles(target: np.ndarray, l1: float, l2: float, elbow: np.ndarray) -> np.ndarray:
    """Absolute plane angles (B, 2) of two links reaching targets (B, 2); elbow sign (B,)."""
    dist_sq = np.sum(target**2, axis=-1)
    if l1 > 0 and l2 > 0:
        cos_bend = np.clip((dist_sq - l1**2 - l2**2) / (2.0 * l1 * l2), -1.0, 1.0)
        bend = elbow * np.arccos(cos_bend)
    else:  # a zero-length link: the bend does not move the tip
        bend = np.zeros_like(dist_sq)
    first = np.arctan2(target[:, 1], target[:, 0]) - np.arctan2(
        l2 * np.sin(bend), l1 + l2 * np.cos(bend)
    )
    return np.stack([first, first + bend], axis=-1)


def spread_angle(
    target: np.ndarray, length: float, inner: float, outer: float, s: np.ndarray
) -> np.ndarray:
    """Angle ψ (B,) of the outermost link relative to the direction of its target.

    The inner links must reach ``target − length·e(α + ψ)``, whose distance d satisfies
    d² = ρ² + L² − 2ρL cos ψ; d ∈ [inner, outer] makes |ψ| ∈ [ψ_a, ψ_b]. s ∈ [−1, 1] maps
    onto that set: ψ = sign(s)·(ψ_a + |s|(ψ_b − ψ_a)), with sign(0) = +1.
    """
    rho = np.hypot(target[:, 0], target[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 2.0 * rho * length
        cos_hi = np.where(denom > 0, (rho**2 + length**2 - inner**2) / denom, 1.0)
        cos_lo = np.where(denom > 0, (rho**2 + length**2 - outer**2) / denom, -1.0)
    psi_a = np.arccos(np.clip(cos_hi, -1.0, 1.0))
    psi_b = np.arccos(np.clip(cos_lo, -1.0, 1.0))
    sign = np.where(s >= 0, 1.0, -1.0)
    return sign * (psi_a + np.abs(s) * (psi_b - psi_a))


def posture_angles(point: np.ndarray, z: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Absolute plane angles (B, n) of n ≥ 3 links whose tip is at ``point``, posture chosen by z.

    The map z ∈ [−π, π]^(n−2) → goal poses is deterministic and covers every pose that puts
    the tip on the point. Working from the last link inwards, each link beyond the third
    takes the absolute angle α + ψ (α the direction to its target, ψ spread over the
    angles that leave its target reachable for the inner links); for the third link one
    parameter also picks the elbow bend of the inner two: |z| ≤ π/2 the non-negative bend,
    otherwise the other. At z = 0 every link points as nearly along the line from the first
    joint to the point as it can, with a non-negative elbow bend (for the human arm: the
    hand in line with that line).

    ``point`` (2,) is in m and reachable, ``z`` (B, n − 2) in rad, ``lengths`` (n,) in m.
    """
    n = len(lengths)
    u = np.clip(np.asarray(z, float) / np.pi, -1.0, 1.0)
    rows = u.shape[0]
    lengths = np.asarray(lengths, float)
    absolute = np.empty((rows, n))
    target = np.broadcast_to(point, (rows, 2)).copy()
    elbow = np.ones(rows)
    for m in range(n, 2, -1):  # link index m (1-based) from the outermost inwards
        s = u[:, m - 3]
        if m == 3:  # this parameter also chooses the elbow branch of links 1 and 2
            elbow = np.where(np.abs(s) <= 0.5, 1.0, -1.0)
            s = np.where(np.abs(s) <= 0.5, 2.0 * s, np.sign(s) * (2.0 - 2.0 * np.abs(s)))
        inner, outer = annulus(lengths[: m - 1])
        psi = spread_angle(target, lengths[m - 1], inner, outer, s)
        alpha = np.arctan2(target[:, 1], target[:, 0])
        absolute[:, m - 1] = alpha + psi
        target = target - lengths[m - 1] * np.stack(
            [np.cos(absolute[:, m - 1]), np.sin(absolute[:, m - 1])], axis=-1
        )
    absolute[:, :2] = two_link_angles(target, lengths[0], lengths[1], elbow)
    return absolute
