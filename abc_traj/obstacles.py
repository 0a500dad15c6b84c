"""Circular obstacles in the motion plane and their distance to the arm's link segments."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Circle", "circles_from", "segment_distances", "link_gaps", "swept_gaps", "penetration_depth", "clearance"]


@dataclass(frozen=True)
class Circle:
    """A circular obstacle: centre (x, y) in plane coordinates (m) and radius (m, > 0)."""

    center: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        values = np.array([*self.center, self.radius], float)
        if values.shape != (3,) or not np.all(np.isfinite(values)):
            raise ValueError(f"an obstacle needs a finite centre (x, y) and radius, got {self}")
        if self.radius <= 0:
            raise ValueError(f"an obstacle radius must be positive, got {self.radius:g} m")

    def as_dict(self) -> dict:
        return {"center": [float(c) for c in self.center], "radius": float(self.radius)}


def circles_from(obstacles: Iterable[Circle | Sequence[float]]) -> tuple[Circle, ...]:
    """Circles from ``Circle`` objects or (cx, cy, r) triples."""
    circles = []
    for item in obstacles:
        if isinstance(item, Circle):
            circles.append(item)
            continue
        values = np.asarray(item, float).ravel()
        if values.size != 3:
            raise ValueError(f"an obstacle is three numbers cx cy r, got {len(values)}")
        circles.append(Circle((float(values[0]), float(values[1])), float(values[2])))
    return tuple(circles)


def _arrays(circles: Sequence[Circle]) -> tuple[np.ndarray, np.ndarray]:
    centers = np.array([c.center for c in circles], float).reshape(-1, 2)
    radii = np.array([c.radius for c in circles], float)
    return centers, radii


def segment_distances(chain_points: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Distance from each centre to each link segment.

    Parameters
    ----------
    chain_points : (..., L + 1, 2) points in m; segment l runs from point l to point l + 1.
    centers : (M, 2) circle centres in m.

    Returns
    -------
    (..., L, M) distances in m.
    """
    start = chain_points[..., :-1, None, :]  # (..., L, 1, 2)
    along = chain_points[..., 1:, None, :] - start
    to_center = centers - start  # (..., L, M, 2)
    length_sq = np.sum(along**2, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        fraction = np.where(length_sq > 0, np.sum(to_center * along, axis=-1) / length_sq, 0.0)
    fraction = np.clip(fraction, 0.0, 1.0)
    nearest = start + fraction[..., None] * along
    return np.linalg.norm(centers - nearest, axis=-1)


def link_gaps(chain_points: np.ndarray, circles: Sequence[Circle], margin_m: float = 0.0) -> np.ndarray:
    """Signed gap (m) from every link segment to every circle inflated by ``margin_m``.

    ``chain_points`` is (..., L + 1, 2); returns (..., L, M): distance minus (radius + margin),
    negative where the link enters the circle.
    """
    centers, radii = _arrays(circles)
    return segment_distances(chain_points, centers) - (radii + margin_m)


def _signed_gaps(chain_points: np.ndarray, circles: Sequence[Circle], margin_m: float) -> np.ndarray:
    """(B, M) smallest distance minus (radius + margin) over samples and segments, per circle.

    ``chain_points`` is (B, N, L + 1, 2): N samples of the chain for each of B candidates.
    """
    return link_gaps(chain_points, circles, margin_m).min(axis=(1, 2))


def swept_gaps(
    gaps_m: np.ndarray,
    radii_m: np.ndarray,
    movement_m: np.ndarray,
    speed_m_s: np.ndarray,
    acceleration_m_s2: np.ndarray,
    step_s: np.ndarray,
) -> np.ndarray:
    """Lower bounds on the gaps over each interval between two samples, per circle.

    ``gaps_m`` (B, N, L, M) are :func:`link_gaps` at N samples, to circles of (inflated) radii
    ``radii_m`` (M,). Over each of the N − 1 intervals (length h, ``step_s`` (B, N − 1)) any point
    of link l moves at most ``movement_m``, at most ``speed_m_s`` fast, and accelerates at most
    ``acceleration_m_s2`` (each (B, N − 1, L)). Two lower bounds hold; the larger is used:

    * the gap changes no faster than the link's points move, so it stays above
      (g₀ + g₁ − V) / 2;
    * the distance ρ from the centre to a moving point p has ρ̈ ≤ |p̈| + |ṗ|²/ρ, so with ρ at
      least ρ_min over the interval (from the first bound) a link's gap, the smallest such
      distance over its points minus the radius, stays above the line through g₀ and g₁ minus
      G·s(h − s)/2, G = A + v²/ρ_min; its minimum over s ∈ [0, h] is taken exactly.

    So a link cannot cross a circle between two samples unseen. Returns (B, M): the smallest
    bound over intervals and links, never above the sampled gaps.
    """
    g0, g1 = gaps_m[:, :-1], gaps_m[:, 1:]
    first_order = 0.5 * (g0 + g1 - movement_m[..., None])
    nearest = radii_m + first_order  # lower bound on the distance from each centre, m
    h = step_s[:, :, None, None]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        curvature = np.where(nearest > 0, acceleration_m_s2[..., None] + speed_m_s[..., None] ** 2 / nearest, np.inf)
        lowest_at = np.clip(0.5 * h - (g1 - g0) / (curvature * h), 0.0, h)
        second_order = g0 + (g1 - g0) * lowest_at / h - 0.5 * curvature * lowest_at * (h - lowest_at)
    chord_low = np.minimum(g0, g1)
    second_order = np.where(curvature > 0, second_order, chord_low)  # no bend: the chord itself
    second_order = np.where(np.isfinite(curvature), second_order, -np.inf)
    between = np.maximum(first_order, np.minimum(second_order, chord_low))
    return np.minimum(between.min(axis=(1, 2)), gaps_m.min(axis=(1, 2)))


def penetration_depth(
    chain_points: np.ndarray, circles: Sequence[Circle], margin_m: float = 0.0, *, per_circle: bool = False
) -> np.ndarray:
    """Largest depth P (m) by which any link segment enters any circle inflated by ``margin_m``.

    ``chain_points`` is (B, N, L + 1, 2). Returns (B,) (0 where clear), or (B, M) with
    ``per_circle=True``.
    """
    batch = chain_points.shape[0]
    if not circles:
        return np.zeros((batch, 0) if per_circle else batch)
    depth = np.maximum(0.0, -_signed_gaps(chain_points, circles, margin_m))
    return depth if per_circle else depth.max(axis=1)


def clearance(chain_points: np.ndarray, circles: Sequence[Circle]) -> np.ndarray:
    """(B,) smallest distance in m between any link segment and any circle's true boundary.

    Negative when a link is inside a circle; +inf without obstacles.
    """
    if not circles:
        return np.full(chain_points.shape[0], np.inf)
    return _signed_gaps(chain_points, circles, 0.0).min(axis=1)
