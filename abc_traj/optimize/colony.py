"""The bee colony of :mod:`abc_traj.optimize.abc`: its food sources and the bees that work them.

Generic like the ABC (numpy only). :class:`Colony` holds the ``SN`` food sources with their
values, violations and trial counters, and runs the employed and the onlooker phase and the scout
(see the algorithm in :mod:`abc_traj.optimize.abc`); the solver decides how many bees the budget allows.
"""

from __future__ import annotations

import numpy as np

from .objective import CountedObjective
from .rules import better, moved, onlooker_sources
from .variants import MoveVariant

__all__ = ["Colony"]


class Colony:
    """``SN`` food sources and the phases that move them.

    Parameters
    ----------
    objective : CountedObjective
        Evaluates (and counts) every candidate; its best point guides the gbest variant.
    population : (SN, D) array
        The initial food sources; they are evaluated here, in one call.
    bounds : (low, high) arrays, shape (D,) each
        The search box; moves are clamped to it.
    rng : numpy.random.Generator
        Every random draw of the phases and the scout.
    update : {"batch", "sequential"}
        As for :class:`abc_traj.optimize.abc.ABCSolver`.
    variant : MoveVariant
        The move (Karaboga's, or a published variant).
    """

    def __init__(
        self, objective: CountedObjective, population: np.ndarray, bounds: tuple[np.ndarray, np.ndarray],
        rng: np.random.Generator, update: str, variant: MoveVariant,
    ) -> None:
        self.objective = objective
        self.population = population
        self._low, self._high = bounds
        self._span = self._high - self._low
        self.rng = rng
        self.update = update
        self.variant = variant
        self.trials = np.zeros(len(population), dtype=np.int64)
        self._rows = np.arange(len(population))
        f, v = objective.evaluate(population)
        self.values = f.copy()
        self.violations = v.copy()

    def phase(self, onlookers: bool, bees: int) -> None:
        """The employed (``onlookers`` False) or the onlooker phase, with ``bees`` bees (1 to SN)."""
        SN, D = self.population.shape
        B = bees
        # All random numbers of the phase in one draw. floor(u * n) < n for
        # u < 1 in floating point, so j in [0, D) and k in [0, SN - 1).
        if onlookers:
            u = self.rng.random((4, B))
            src = onlooker_sources(self.values, self.violations if self.objective.constrained else None, u[3])
        else:
            u = self.rng.random((3, B))
            src = self._rows[:B]
        j = (u[0] * D).astype(np.intp)
        k = (u[1] * (SN - 1)).astype(np.intp)
        k += k >= src  # uniform over the SN - 1 sources other than src
        phi = 2.0 * u[2] - 1.0  # U[-1, 1)
        if self.update == "batch":
            self._batch(src, j, k, phi, unique=not onlookers)
        else:
            self._sequential(src, j, k, phi)

    def _batch(self, src, j, k, phi, unique: bool) -> None:
        P = self.population
        B = src.size
        rows = self._rows[:B]
        X = P[src]
        if self.variant.active:
            X = self.variant.moves(X, P[k], self.objective.best_x, j, phi, (self._low, self._high), self.rng)
        else:
            X[rows, j] = moved(X[rows, j], P[k, j], phi, self._low[j], self._high[j])
        f, v = self.objective.evaluate(X)
        if unique or len(set(src.tolist())) == B:  # one bee per source: every greedy selection at once
            wins = self._beats(f, v, src)
            self.trials[src] += 1
            s = src[wins]
            P[s] = X[wins]
            self.values[s] = f[wins]
            self.violations[s] = v[wins]
            self.trials[s] = 0
            return
        for b, i in enumerate(src.tolist()):  # several onlookers on one source: greedy in bee order
            self._greedy(i, X[b], f[b], v[b])

    def _beats(self, f, v, sources):
        """Whether candidates (values ``f``, violations ``v``) beat ``sources`` (indices): Deb's
        rules, or the values alone when there are no constraints."""
        if self.objective.constrained:
            return better(f, v, self.values[sources], self.violations[sources])
        return better(f, None, self.values[sources], None)

    def _greedy(self, i: int, x: np.ndarray, f: float, v: float) -> None:
        """Greedy selection: candidate ``x`` (value ``f``, violation ``v``) replaces source ``i`` if better."""
        if self._beats(f, v, i):
            self.population[i] = x
            self.values[i] = f
            self.violations[i] = v
            self.trials[i] = 0
        else:
            self.trials[i] += 1

    def _sequential(self, src, j, k, phi) -> None:
        P = self.population
        for i, jj, kk, ph in zip(src.tolist(), j.tolist(), k.tolist(), phi.tolist(), strict=True):
            x = P[i].copy()
            x[jj] = moved(x[jj], P[kk, jj], ph, self._low[jj], self._high[jj])
            f, v = self.objective.evaluate(x[None, :])
            self._greedy(i, x, f[0], v[0])

    def scout(self, limit: int | float) -> bool:
        """The scout: abandon the source with the most trials (the first on ties) if they exceed
        ``limit``, for a uniform random point (one evaluation). Returns whether it did."""
        i = int(self.trials.argmax())
        if not self.trials[i] > limit:
            return False
        x = self._low + self._span * self.rng.random(self.population.shape[1])
        f, v = self.objective.evaluate(x[None, :])
        self.population[i] = x
        self.values[i] = f[0]
        self.violations[i] = v[0]
        self.trials[i] = 0
        return True
