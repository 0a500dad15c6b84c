"""Clearance to the obstacles (docs/METHOD.md §4): at the samples, every link outside every obstacle
inflated by the safety margin; between them, the swept lower bound keeps every link outside the
true obstacles."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..evaluation import Evaluation
from ..obstacles import Obstacle
from .base import Constraint, broken_constraint, broken_intervals

__all__ = ["Clearance"]


class Clearance(Constraint):
    """Each obstacle's deepest sampled depth in its inflated form, relative to the inflated size,
    plus its swept depth in the true obstacle, relative to its size.

    Parameters
    ----------
    obstacles
        The obstacles, with their sizes (:attr:`~abc_traj.motion.obstacles.Obstacle.size_m`).
    margin_m
        The safety margin by which they are inflated at the samples, m.
    """

    name = "obstacle"
    description = "link inside an obstacle"
    robot_limit = False

    def __init__(self, obstacles: Sequence[Obstacle], margin_m: float) -> None:
        self.obstacles = list(obstacles)
        self.margin_m = margin_m
        self.sizes_m = np.array([o.size_m for o in self.obstacles])
        self.inflated_sizes_m = self.sizes_m + margin_m

    def excess(self, evaluation: Evaluation) -> np.ndarray:
        depth = np.maximum(0.0, -evaluation.gaps_m.min(axis=(1, 2), initial=np.inf))  # (B, M), at the samples
        # The margin is kept at the samples; between them the swept bound keeps the true obstacle.
        between = np.maximum(0.0, -(evaluation.swept_gaps_m + self.margin_m)) / self.sizes_m
        return (depth / self.inflated_sizes_m + between).sum(axis=1)

    def slacks(self, evaluation: Evaluation) -> np.ndarray:
        batch = len(evaluation.gaps_m)
        gaps = evaluation.gaps_m / self.inflated_sizes_m
        swept = (evaluation.swept_gaps_m + self.margin_m) / self.sizes_m
        return np.concatenate([gaps.reshape(batch, -1), swept.reshape(batch, -1)], axis=1)

    def broken(self, dense: Evaluation) -> list[dict]:
        """An obstacle is broken where its swept bound (never above the sampled gaps) does not keep
        every link out of it; its intervals are where a sampled link is inside, or, where only the
        bound between the samples fails, the instant of the smallest sampled clearance."""
        t = dense.samples.t[0]
        clear = dense.gaps_m[0] + self.margin_m  # (N, L, M) against the true obstacles
        swept = dense.swept_gaps_m[0] + self.margin_m
        found = []
        for m, obstacle in enumerate(self.obstacles):
            if swept[m] > 0:
                continue
            k, link = np.unravel_index(int(clear[:, :, m].argmin()), clear.shape[:2])
            where = f"obstacle {m + 1} ({obstacle.describe()}), link {link + 1}"
            intervals = broken_intervals(t, -clear[:, :, m].min(axis=1)) or None
            found.append(broken_constraint(self.name, where, t[k], -float(swept[m]), obstacle.size_m, "m", intervals))
        return found
