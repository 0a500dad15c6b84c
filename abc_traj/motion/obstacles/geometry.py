"""Distances in the plane between the arm's link segments and points, segments and convex polygons.

Vectorised over any leading axes of the chain points (..., L + 1, 2): segment l runs from point l
to point l + 1. Lengths are in m. docs/METHOD.md §3 has the distances.
"""

from __future__ import annotations

import numpy as np

__all__ = ["segment_distances", "points_to_segments", "ends_to_links", "cross", "links_cross", "polygon_gaps"]


def segment_distances(chain_points: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance from each point to each link segment.

    Parameters
    ----------
    chain_points : (..., L + 1, 2) points in m; segment l runs from point l to point l + 1.
    points : (M, 2) points in m.

    Returns
    -------
    (..., L, M) distances in m.
    """
    start = chain_points[..., :-1, None, :]  # (..., L, 1, 2)
    along = chain_points[..., 1:, None, :] - start
    to_point = points - start  # (..., L, M, 2)
    length_sq = np.sum(along**2, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        fraction = np.where(length_sq > 0, np.sum(to_point * along, axis=-1) / length_sq, 0.0)
    fraction = np.clip(fraction, 0.0, 1.0)
    nearest = start + fraction[..., None] * along
    return np.linalg.norm(points - nearest, axis=-1)


def points_to_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(..., P, 2) points against E fixed segments ``starts`` → ``ends`` (E, 2): (..., P, E) m."""
    along = ends - starts  # (E, 2)
    to_point = points[..., None, :] - starts  # (..., P, E, 2)
    length_sq = np.sum(along**2, axis=-1)
    fraction = np.clip(np.sum(to_point * along, axis=-1) / length_sq, 0.0, 1.0)
    return np.linalg.norm(to_point - fraction[..., None] * along, axis=-1)


def ends_to_links(point_distances: np.ndarray) -> np.ndarray:
    """(..., L + 1, E) distances of the chain points → (..., L, E), the nearer end of each link."""
    return np.minimum(point_distances[..., :-1, :], point_distances[..., 1:, :])


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def links_cross(chain_points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """(..., L) True where link l and the segment start → end cross at one interior point."""
    a, b = chain_points[..., :-1, :], chain_points[..., 1:, :]
    core = end - start
    sides_ab = cross(core, a - start) * cross(core, b - start)
    sides_core = cross(b - a, start - a) * cross(b - a, end - a)
    return (sides_ab < 0) & (sides_core < 0)  # touching (a product of 0) has distance 0 anyway


def polygon_gaps(chain_points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Signed gap (m) of every link segment to a convex polygon (counter-clockwise ``vertices``).

    Outside, the distance between two disjoint convex sets in the plane is reached at a vertex
    of one of them: a polygon vertex against the link, or a link end against an edge. Inside,
    the polygon's signed distance is max over edges of the signed distance to the edge's line;
    along a link that is a convex piecewise-linear function of the fraction s, whose minimum lies
    at s = 0, s = 1 or where two edges' lines cross.
    """
    ends = np.roll(vertices, -1, axis=0)
    edges = ends - vertices
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
    offsets = np.sum(normals * vertices, axis=1)
    outside = np.minimum(
        segment_distances(chain_points, vertices).min(axis=-1),
        ends_to_links(points_to_segments(chain_points, vertices, ends)).min(axis=-1),
    )
    heights = chain_points @ normals.T - offsets  # (..., L + 1, E) signed distances to the edge lines
    at_start, slope = heights[..., :-1, :], heights[..., 1:, :] - heights[..., :-1, :]
    first, second = np.triu_indices(len(vertices), 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = (at_start[..., second] - at_start[..., first]) / (slope[..., first] - slope[..., second])
    crossing = np.where(np.isfinite(crossing), np.clip(crossing, 0.0, 1.0), 0.0)
    fractions = np.concatenate([np.zeros_like(crossing[..., :1]), np.ones_like(crossing[..., :1]), crossing], axis=-1)
    deepest = (at_start[..., None, :] + fractions[..., :, None] * slope[..., None, :]).max(axis=-1).min(axis=-1)
    return np.where(deepest < 0, deepest, outside)
