"""Circular obstacles in the motion plane and their distance to the arm's link segments."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

__all__ = ["Circle", "circles_from", "segment_distances", "penetration_depth", "clearance"]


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


def _signed_gaps(chain_points: np.ndarray, circles: Sequence[Circle], margin_m: float) -> np.ndarray:
    """(B, M) smallest distance minus (radius + margin) over samples and segments, per circle.

    ``chain_points`` is (B, N, L + 1, 2): N samples of the chain for each of B candidates.
    """
    centers, radii = _arrays(circles)
    distances = segment_distances(chain_points, centers)  # (B, N, L, M)
    return distances.min(axis=(1, 2)) - (radii + margin_m)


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
