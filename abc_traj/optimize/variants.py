"""The published variants of the bee colony's move, for :mod:`abc_traj.optimize.abc` (numpy only).

* Modification rate MR (Akay & Karaboga 2012): each dimension of a candidate moves with
  probability MR (the drawn dimension ``j`` always), each with its own φ ~ U[-1, 1).
* gbest guidance C (Zhu & Kwong 2010, gbest-guided ABC): a move adds ψ·(best_j − x_j),
  ψ ~ U(0, C), pulling the candidate towards the best point seen.

Both change several dimensions at once, so they work on a whole phase (``update="batch"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MoveVariant"]


@dataclass(frozen=True)
class MoveVariant:
    """The variant options: ``guidance`` C >= 0 (0: none), ``modification_rate`` MR in (0, 1] or None."""

    guidance: float = 0.0
    modification_rate: float | None = None

    @classmethod
    def checked(cls, guidance: float, modification_rate: float | None, update: str) -> MoveVariant:
        """The options, checked (``ValueError`` in one sentence when one is out of range)."""
        guidance = float(guidance)
        if not (np.isfinite(guidance) and guidance >= 0.0):
            raise ValueError(f"guidance must be a finite number >= 0, got {guidance!r}")
        if modification_rate is not None:
            modification_rate = float(modification_rate)
            if not 0.0 < modification_rate <= 1.0:
                raise ValueError(f"modification_rate must lie in (0, 1], got {modification_rate!r}")
        if (guidance or modification_rate is not None) and update != "batch":
            raise ValueError("guidance and modification_rate need update='batch'")
        return cls(guidance, modification_rate)

    @property
    def active(self) -> bool:
        """Whether the move differs from Karaboga's one-dimension move."""
        return bool(self.guidance) or self.modification_rate is not None

    def moves(
        self, X: np.ndarray, partners: np.ndarray, best_x: np.ndarray, j: np.ndarray, phi: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray], rng: np.random.Generator,
    ) -> np.ndarray:
        """Candidates (B, D) from the sources ``X`` (B, D) and their neighbours ``partners`` (B, D).

        ``j`` (B,) and ``phi`` (B,) are the phase's drawn dimensions and φ; ``best_x`` (D,) the best
        point so far; the candidates are clamped to ``bounds`` (low, high). Further random numbers
        come from ``rng``.
        """
        B, D = X.shape
        rows = np.arange(B)
        if self.modification_rate is None:
            moved = np.zeros((B, D), bool)
            phis = np.zeros((B, D))
            phis[rows, j] = phi
        else:
            moved = rng.random((B, D)) < self.modification_rate
            phis = 2.0 * rng.random((B, D)) - 1.0
        moved[rows, j] = True
        step = phis * (X - partners)
        if self.guidance:
            step += self.guidance * rng.random((B, D)) * (best_x - X)
        return np.clip(np.where(moved, X + step, X), *bounds)
