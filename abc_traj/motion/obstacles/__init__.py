"""Obstacles in the motion plane and their distances to the arm's links.

:mod:`abc_traj.motion.obstacles.shapes` holds the :class:`Obstacle` interface, its shapes (circle,
rectangle, convex polygon, capsule) and :data:`SHAPES`, where every subclass registers; this
module works on a scene's obstacles together: reading them (:func:`obstacles_from`,
:func:`obstacle_from_dict`), the gaps of every link to every obstacle, the swept lower bound
between samples, penetration depth and clearance.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .geometry import segment_distances
from .shapes import (
    LARGEST_M,
    SHAPES,
    TOLERANCE_M,
    Capsule,
    Circle,
    ConvexPolygon,
    Obstacle,
    Rectangle,
    ShapeField,
    ShapeOption,
)

__all__ = [
    "Obstacle",
    "ShapeField",
    "ShapeOption",
    "Circle",
    "Rectangle",
    "ConvexPolygon",
    "Capsule",
    "SHAPES",
    "TOLERANCE_M",
    "LARGEST_M",
    "obstacles_from",
    "obstacle_from_dict",
    "segment_distances",
    "link_gaps",
    "swept_gaps",
    "penetration_depth",
    "clearance",
]


def obstacle_from_dict(data: dict) -> Obstacle:
    """An obstacle from its JSON form (:meth:`Obstacle.as_dict`); a dict without a "shape" key is
    a circle ``{"center": [x, y], "radius": r}``, as result.json files of earlier versions have it.

    Raises ValueError with one sentence on a dict that is not an obstacle.
    """
    if not isinstance(data, dict):
        raise ValueError(f"an obstacle is a JSON object with a shape, got {type(data).__name__}")
    shape = data.get("shape", "circle")
    if shape not in SHAPES:
        raise ValueError(f"unknown obstacle shape '{shape}' (known: {', '.join(SHAPES)})")
    try:
        return SHAPES[shape].from_dict(data)
    except KeyError as exc:
        raise ValueError(f"a {shape} obstacle needs the key {exc}") from None
    except (TypeError, IndexError):
        raise ValueError(f"a {shape} obstacle has a value of the wrong kind: {data}") from None


def obstacles_from(obstacles: Iterable[Obstacle | dict | Sequence[float]]) -> tuple[Obstacle, ...]:
    """Obstacles from :class:`Obstacle` objects, their JSON dicts, or (cx, cy, r) circle triples."""
    found = []
    for item in obstacles:
        if isinstance(item, Obstacle):
            found.append(item)
        elif isinstance(item, dict):
            found.append(obstacle_from_dict(item))
        else:
            values = np.asarray(item, float).ravel()
            if values.size != 3:
                raise ValueError(f"an obstacle is three numbers cx cy r, got {len(values)}")
            found.append(Circle((float(values[0]), float(values[1])), float(values[2])))
    return tuple(found)


def link_gaps(chain_points: np.ndarray, obstacles: Sequence[Obstacle], margin_m: float = 0.0,
              link_radii_m: float | np.ndarray = 0.0) -> np.ndarray:
    """Signed gap (m) from every link to every obstacle inflated by ``margin_m``.

    ``chain_points`` is (..., L + 1, 2); ``link_radii_m`` (scalar or (L,)) makes the links
    capsules. Returns (..., L, M), negative where a link enters an (inflated) obstacle.
    """
    chain_points = np.asarray(chain_points, float)
    if not obstacles:
        return np.zeros(chain_points.shape[:-2] + (chain_points.shape[-2] - 1, 0))
    return np.stack([o.inflated_gaps(chain_points, margin_m, link_radii_m) for o in obstacles], axis=-1)


def _signed_gaps(chain_points: np.ndarray, obstacles: Sequence[Obstacle], margin_m: float,
                 link_radii_m: float | np.ndarray = 0.0) -> np.ndarray:
    """(B, M) smallest signed gap over samples and links to each inflated obstacle.

    ``chain_points`` is (B, N, L + 1, 2): N samples of the chain for each of B candidates.
    """
    return link_gaps(chain_points, obstacles, margin_m, link_radii_m).min(axis=(1, 2))


def swept_gaps(
    gaps_m: np.ndarray,
    curvature_radii_m: np.ndarray,
    movement_m: np.ndarray,
    speed_m_s: np.ndarray,
    acceleration_m_s2: np.ndarray,
    step_s: np.ndarray,
) -> np.ndarray:
    """Lower bounds on the gaps over each interval between two samples, per obstacle.

    ``gaps_m`` (B, N, L, M) are :func:`link_gaps` at N samples to obstacles whose inflated shapes
    are convex cores grown by ``curvature_radii_m`` (M,): r + margin for circles and capsules,
    the margin for rectangles and polygons. Over each of the N − 1 intervals (length h,
    ``step_s`` (B, N − 1)) any point of link l moves at most ``movement_m``, at most
    ``speed_m_s`` fast, and accelerates at most ``acceleration_m_s2`` (each (B, N − 1, L)). Two
    lower bounds hold; the larger is used:

    * a distance function is 1-Lipschitz, so the gap changes no faster than the link's points
      move and stays above (g₀ + g₁ − V) / 2;
    * the distance ρ from a convex core to a moving point p has ρ̈ ≤ |p̈| + |ṗ|²/ρ (its Hessian
      is at most 1/ρ), so with ρ = gap + curvature radius at least ρ_min over the interval (from
      the first bound), a link's gap stays above the line through g₀ and g₁ minus G·s(h − s)/2,
      G = A + v²/ρ_min; its minimum over s ∈ [0, h] is taken exactly. Where ρ_min ≤ 0 only the
      first bound is used.

    So a link cannot cross an obstacle between two samples unseen. Returns (B, M): the smallest
    bound over intervals and links, never above the sampled gaps.
    """
    g0, g1 = gaps_m[:, :-1], gaps_m[:, 1:]
    first_order = 0.5 * (g0 + g1 - movement_m[..., None])
    nearest = curvature_radii_m + first_order  # lower bound on the distance from each core, m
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
    chain_points: np.ndarray, obstacles: Sequence[Obstacle], margin_m: float = 0.0, *, per_obstacle: bool = False,
    link_radii_m: float | np.ndarray = 0.0,
) -> np.ndarray:
    """Largest depth P (m) by which any link enters any obstacle inflated by ``margin_m``.

    ``chain_points`` is (B, N, L + 1, 2); ``link_radii_m`` (scalar or (L,)) makes the links
    capsules. Returns (B,) (0 where clear), or (B, M) with ``per_obstacle=True``.
    """
    batch = chain_points.shape[0]
    if not obstacles:
        return np.zeros((batch, 0) if per_obstacle else batch)
    depth = np.maximum(0.0, -_signed_gaps(chain_points, obstacles, margin_m, link_radii_m))
    return depth if per_obstacle else depth.max(axis=1)


def clearance(chain_points: np.ndarray, obstacles: Sequence[Obstacle],
              link_radii_m: float | np.ndarray = 0.0) -> np.ndarray:
    """(B,) smallest distance in m between any link (a segment, or a capsule of ``link_radii_m``)
    and any obstacle's true boundary.

    Negative when a link is inside an obstacle; +inf without obstacles.
    """
    if not obstacles:
        return np.full(chain_points.shape[0], np.inf)
    return _signed_gaps(chain_points, obstacles, 0.0, link_radii_m).min(axis=1)
