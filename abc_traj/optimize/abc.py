"""A generic Artificial Bee Colony (ABC) minimiser.

The optimiser core: this module and its parts depend on numpy and scipy.optimize only and know
nothing about robots. It is shaped like :func:`scipy.optimize.differential_evolution`: a small
public function, :func:`minimize`, in front of a solver class, :class:`ABCSolver`, that can also be
driven one cycle at a time. Its parts: the rules (Deb's comparison, the onlooker probabilities, the
move) in :mod:`abc_traj.optimize.rules`, the call convention of ``func`` and the counting of evaluations
in :mod:`abc_traj.optimize.objective`, the published variants of the move in :mod:`abc_traj.optimize.variants`
and the optional polish in :mod:`abc_traj.optimize.polish`.

The algorithm
-------------
Karaboga's basic ABC, as in his reference C code (Karaboga & Basturk 2007, Karaboga & Akay 2009).
A colony of ``N`` bees works ``SN = N / 2`` food sources (candidate points). Each cycle has three
phases:

1. **Employed bees.** For every source ``i``: draw one dimension ``j`` and one neighbour ``k != i``
   uniformly, ``phi ~ U[-1, 1)``, and build the candidate ``v = x_i`` with only
   ``v_j = x_ij + phi * (x_ij - x_kj)``, clamped to the bounds of dimension ``j``. Greedy
   selection: ``v`` replaces ``x_i`` if it is strictly better, and the source's trial counter is
   reset to 0; otherwise the counter goes up by one.
2. **Onlooker bees.** Selection weights ``F = 1 / (1 + f)`` for ``f >= 0`` and ``F = 1 + |f|``
   otherwise, probabilities ``p_i = F_i / sum(F)`` (eq. 2 of the paper), computed once, after the
   employed phase. ``SN`` onlookers each pick a source by roulette wheel (one independent uniform
   draw per onlooker) and make the same move and greedy update on it.
3. **Scout bee.** At most one per cycle: the source with the highest trial counter (the first one
   on ties) is abandoned, if and only if that counter is strictly greater than ``limit``, and
   replaced by a uniform random point (one evaluation); its counter is reset to 0.

The best point seen is memorised over the whole run, after every single evaluation, so it
survives even if its source is later abandoned. Where this differs from Karaboga's C code (the
probabilities, the comparison of ``f`` rather than of ``F``, abandonment when ``trial > limit``),
and how niapy's ABC and other Python ports deviate from it: ``docs/ABC_VARIANTS.md``.

``func(x, *args)`` gets one point ``(D,)`` and returns a scalar; with ``vectorized=True``
``func(X, *args)`` gets one candidate per **row** ``(B, D)`` and returns ``(B,)``. Either may
return a ``(values, violations)`` tuple instead, or a separate ``violation`` callable follows the
same convention (:mod:`abc_traj.optimize.objective` has the details). ``NaN`` counts as ``+inf``.
When a violation is available, every comparison (greedy selection and the best-so-far) uses Deb's
feasibility rules, see :func:`deb_better`; onlooker probabilities then follow Karaboga & Akay
(2011), see :func:`selection_probabilities`.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult

from ..config import DEFAULT_COLONY_SIZE, DEFAULT_MAX_EVALS  # the paper's colony and budget
from .colony import Colony
from .objective import CountedObjective, check_int, parse_bounds
from .polish import DEFAULT_POLISH_SHARE, polish_evaluations
from .polish import polish as nelder_mead_polish
from .rules import deb_better, selection_probabilities
from .variants import MoveVariant

__all__ = [
    "ABCSolver",
    "DEFAULT_COLONY_SIZE",
    "DEFAULT_MAX_EVALS",
    "DEFAULT_POLISH_SHARE",
    "STOP_CALLBACK",
    "deb_better",
    "minimize",
    "selection_probabilities",
]

_UPDATE_MODES = ("batch", "sequential")
STOP_CALLBACK = "callback function requested stop early"  # the result's message when a callback stopped it


class ABCSolver:
    """Artificial Bee Colony solver (Karaboga's basic ABC), step by step.

    Constructing the solver validates every argument, draws the ``SN`` initial
    food sources uniformly in the bounds and evaluates them (``nfev == SN``
    afterwards). :meth:`step` then runs exactly one cycle (employed, onlooker,
    scout phase) and :meth:`solve` runs cycles until a stopping rule holds.

    Parameters
    ----------
    func : callable
        Objective to minimise; see the module docstring for the call convention
        (``(D,)`` → scalar, or ``(B, D)`` → ``(B,)`` when ``vectorized``; either
        may return a ``(values, violations)`` tuple instead).
    bounds : sequence of (low, high) pairs or scipy.optimize.Bounds
        Finite box, shape ``(D, 2)``, ``low < high`` in every dimension.
    args : tuple, optional
        Extra positional arguments passed to ``func`` (and ``violation``).
    colony_size : int, optional
        Number of bees ``N``, even and ``>= 4``; ``SN = N / 2`` food sources.
        Default 10 (the paper's colony).
    max_iter : int, optional
        Maximum number of cycles.
    max_evals : int, optional
        Maximum number of objective evaluations, ``>= SN``. The budget is never
        exceeded: the last phase is cut so that ``nfev == max_evals`` exactly.
        If neither ``max_iter`` nor ``max_evals`` is given, ``max_evals`` is
        :data:`DEFAULT_MAX_EVALS` (20000).
    limit : int or float('inf'), optional
        Abandonment limit: a source is abandoned by the scout when its trial
        counter is greater than ``limit``. Default ``SN * D`` (Karaboga's
        recommendation). ``float('inf')`` disables scouts.
    rng : None, int, numpy.random.SeedSequence or numpy.random.Generator, optional
        Seed for :func:`numpy.random.default_rng`; every random draw comes from
        this one generator, so the same seed gives the same run.
    vectorized : bool, optional
        Whether ``func`` (and ``violation``) take a batch ``(B, D)``.
    update : {"batch", "sequential"}, optional
        ``"batch"`` (default): all candidates of a phase are built from the
        population as it stood at the start of the phase and evaluated in one
        call (row by row if not ``vectorized``); the greedy selections are then
        applied in bee order, so if two onlookers hit the same source the second
        one is compared with the source as updated by the first.
        ``"sequential"``: literally one bee at a time; each candidate is built
        from the current population and evaluated on its own (a ``(1, D)``
        array if ``vectorized``). The random numbers drawn are the same in both
        modes (each phase draws its selections, dimensions, neighbours and
        ``phi`` up front); only the population they act on differs.
        The initial population is evaluated in one call in both modes.
    violation : callable, optional
        Constraint violation, same call convention as ``func``; ``<= 0`` means
        feasible. Its calls are not counted in ``nfev``. Enables Deb's rules.
    callback : callable, optional
        ``callback(intermediate_result)`` after every cycle, with an
        :class:`~scipy.optimize.OptimizeResult` holding ``x``, ``fun``,
        ``violation``, ``nfev``, ``nit``. Returning ``True`` (or raising
        ``StopIteration``) stops :meth:`solve`.
    polish : bool or float, optional
        Off by default (Karaboga's algorithm as it is). ``True`` reserves
        :data:`DEFAULT_POLISH_SHARE` (10 %) of ``max_evals``, a float in (0, 1)
        that share, for a local Nelder–Mead search from the best point after
        the ABC cycles, inside the same budget (``nfev <= max_evals`` still);
        like ``polish`` in :func:`scipy.optimize.differential_evolution`, but
        derivative-free and bounded (scipy's Nelder–Mead with ``adaptive=True``).
        With constraints it minimises the value among feasible points (infeasible
        ones count as ``+inf``) when the best point is feasible, and the violation
        otherwise. Needs ``max_evals``.
    polish_restarts : bool, optional
        Run the polish again from its own result until its share is spent.
    guidance, modification_rate : float, optional
        The published variants of the move (``update="batch"`` only), see
        :mod:`abc_traj.optimize.variants`: gbest guidance C >= 0 (default 0, none) and the
        modification rate MR in (0, 1] (default None: one dimension per move).
    initial_sources : array_like, shape (M, D), optional
        At most ``SN`` points that replace the first random food sources (clipped to the
        bounds), e.g. from an earlier run.

    Attributes
    ----------
    population : numpy.ndarray, shape (SN, D)
        Current food sources.
    values : numpy.ndarray, shape (SN,)
        Their objective values (``NaN`` stored as ``+inf``).
    violations : numpy.ndarray, shape (SN,)
        Their violations (clamped at 0; all zero when unconstrained).
    trials : numpy.ndarray of int, shape (SN,)
        Trial (no-improvement) counters.
    best_x, best_fun, best_violation
        Best point seen so far (Deb's order when constrained).
    nfev, nit, nscout : int
        Objective evaluations, cycles started, scout events.
    constrained : bool
        Whether Deb's rules are in use.
    """

    def __init__(
        self,
        func: Callable[..., Any],
        bounds: Any,
        *,
        args: Sequence[Any] = (),
        colony_size: int = DEFAULT_COLONY_SIZE,
        max_iter: int | None = None,
        max_evals: int | None = None,
        limit: int | float | None = None,
        rng: Any = None,
        vectorized: bool = False,
        update: str = "batch",
        violation: Callable[..., Any] | None = None,
        callback: Callable[[OptimizeResult], Any] | None = None,
        polish: bool | float = False,
        guidance: float = 0.0,
        modification_rate: float | None = None,
        initial_sources: Any = None,
        polish_restarts: bool = False,
    ) -> None:
        if not callable(func):
            raise ValueError("func must be callable")
        if violation is not None and not callable(violation):
            raise ValueError("violation must be callable or None")
        if callback is not None and not callable(callback):
            raise ValueError("callback must be callable or None")
        if update not in _UPDATE_MODES:
            raise ValueError(f"update must be one of {_UPDATE_MODES}, got {update!r}")
        self._low, self._high = parse_bounds(bounds)
        D = self._low.size
        N = check_int("colony_size", colony_size, 4)
        if N % 2:
            raise ValueError(f"colony_size must be even (SN = colony_size / 2 food sources), got {N}")
        SN = N // 2
        if max_iter is not None:
            max_iter = check_int("max_iter", max_iter, 1)
        if max_evals is not None:
            max_evals = check_int("max_evals", max_evals, 1)
            if max_evals < SN:
                raise ValueError(
                    f"max_evals = {max_evals} is below SN = colony_size / 2 = {SN}, "
                    f"the evaluations of the initial food sources"
                )
        if max_iter is None and max_evals is None:
            max_evals = max(DEFAULT_MAX_EVALS, SN)
        polish_evals = polish_evaluations(polish, max_evals, SN)
        variant = MoveVariant.checked(guidance, modification_rate, update)
        if initial_sources is not None:
            initial_sources = np.atleast_2d(np.asarray(initial_sources, dtype=float))
            if initial_sources.ndim != 2 or initial_sources.shape[1] != D or len(initial_sources) > SN:
                raise ValueError(
                    f"initial_sources must be at most SN = {SN} points of dimension {D}, "
                    f"got shape {initial_sources.shape}"
                )
            if not np.all(np.isfinite(initial_sources)):
                raise ValueError("initial_sources must be finite")
        if limit is None:
            limit = SN * D
        elif isinstance(limit, float) and limit == float("inf"):
            pass
        else:
            limit = check_int("limit", limit, 1)

        self.callback = callback
        self.colony_size = N
        self.food_number = SN
        self.dimension = D
        self.max_iter = max_iter
        self.max_evals = max_evals
        self.limit = limit
        self.update = update
        self.polish_evals = polish_evals
        self.polish_restarts = bool(polish_restarts)
        self.polish_nfev = 0  # evaluations the polish actually made
        self._polish_message: str | None = None
        self.rng = np.random.default_rng(rng)
        self.bounds = np.stack([self._low, self._high], axis=1)
        self._span = self._high - self._low
        capacity = max_evals if max_evals is not None else SN + max_iter * (2 * SN + 1)
        self._objective = CountedObjective(func, args, violation, vectorized, D, capacity)
        self.nit = 0
        self.nscout = 0
        self._stop_message: str | None = None

        population = self._low + self._span * self.rng.random((SN, D))
        if initial_sources is not None:  # given sources replace the first random ones, clipped
            population[: len(initial_sources)] = np.clip(initial_sources, self._low, self._high)
        self.colony = Colony(self._objective, population, (self._low, self._high), self.rng, update, variant)

    # the objective counts the evaluations and keeps the best point seen (Deb's order)
    nfev = property(lambda self: self._objective.nfev, doc="Objective evaluations so far.")
    best_x = property(lambda self: self._objective.best_x, doc="Best point seen so far.")
    best_fun = property(lambda self: self._objective.best_fun, doc="Its objective value.")
    best_violation = property(lambda self: self._objective.best_violation, doc="Its violation.")
    constrained = property(lambda self: self._objective.constrained, doc="Whether Deb's rules are in use.")
    # the colony holds the food sources
    population = property(lambda self: self.colony.population, doc="The food sources, (SN, D).")
    values = property(lambda self: self.colony.values, doc="Their objective values, (SN,).")
    violations = property(lambda self: self.colony.violations, doc="Their violations, (SN,).")
    trials = property(lambda self: self.colony.trials, doc="Their trial counters, (SN,).")

    @property
    def remaining_evals(self) -> int | float:
        """Evaluations left for the ABC cycles (``inf`` without ``max_evals``);
        the share reserved for ``polish`` is not counted."""
        if self.max_evals is None:
            return float("inf")
        return self.max_evals - self.polish_evals - self.nfev

    @property
    def done(self) -> bool:
        """Whether the ABC cycles are over (budget or ``max_iter`` reached)."""
        return self.remaining_evals <= 0 or (self.max_iter is not None and self.nit >= self.max_iter)

    @property
    def feasible(self) -> bool:
        """Whether the best point so far is feasible (always, unconstrained)."""
        return bool(self.best_violation <= 0.0)

    def _phase(self, onlookers: bool) -> None:
        bees = int(min(self.food_number, self.remaining_evals))
        if bees > 0:
            self.colony.phase(onlookers, bees)

    def _scout(self) -> None:
        if self.remaining_evals >= 1 and self.colony.scout(self.limit):
            self.nscout += 1

    def step(self) -> OptimizeResult:
        """Run exactly one cycle: employed, onlooker and scout phase.

        Does nothing if the solver is already :attr:`done`. If the evaluation
        budget runs out inside the cycle, the current phase is cut short (the
        first bees of the phase act, the rest do not) and the scout phase is
        skipped if no evaluation is left.

        Returns
        -------
        scipy.optimize.OptimizeResult
            The intermediate result: ``x``, ``fun``, ``violation``, ``nfev``,
            ``nit``.
        """
        if not self.done:
            self.nit += 1
            self._phase(onlookers=False)
            self._phase(onlookers=True)
            self._scout()
        return self._intermediate()

    def _intermediate(self) -> OptimizeResult:
        return OptimizeResult(
            x=self.best_x.copy(),
            fun=self.best_fun,
            violation=self.best_violation,
            nfev=self.nfev,
            nit=self.nit,
        )

    def solve(self) -> OptimizeResult:
        """Run cycles until ``max_evals`` or ``max_iter`` is reached or the
        callback asks to stop, and return the result (see :meth:`result`)."""
        while not self.done:
            self.step()
            if self.callback is not None:
                try:
                    stop = bool(self.callback(self._intermediate()))
                except StopIteration:
                    stop = True
                if stop:
                    self._stop_message = STOP_CALLBACK
                    break
        if self.polish_evals and self._stop_message is None and self.polish_nfev == 0:
            self._polish()
        return self.result()

    def _polish(self) -> None:
        """Nelder–Mead from the best point with the evaluations left (see :mod:`abc_traj.optimize.polish`)."""
        budget = self.max_evals - self.nfev
        if budget > 0:
            self.polish_nfev, self._polish_message = nelder_mead_polish(
                self._objective, self.bounds, budget, self.polish_restarts
            )

    def result(self) -> OptimizeResult:
        """The result so far.

        Returns
        -------
        scipy.optimize.OptimizeResult
            ``x``, ``fun`` (best point, Deb's order if constrained), ``violation``
            (its violation, 0 if unconstrained), ``feasible``, ``nfev``, ``nit``
            (cycles started, a cut-short last cycle included), ``nscout``,
            ``success``, ``message``, ``population``, ``population_values``,
            ``population_violations``, ``trials``, and the convergence history
            **after every evaluation**: ``history_nfev = 1, 2, ..., nfev`` and
            ``history_fun[n-1]`` = best-so-far value after ``n`` evaluations
            (``history_violation`` likewise, all zero when unconstrained; before
            the first feasible point ``history_fun`` holds the value of the
            least-violating point).

            ``success`` is ``False`` if the callback stopped the run (message
            ``"callback function requested stop early"``, as in scipy) or if no
            feasible point or no finite value was found; otherwise ``True``.
        """
        feasible = self.feasible
        if self._stop_message is not None:
            message, success = self._stop_message, False
        else:
            if self._polish_message is not None:
                message = "ABC cycles used their budget." + self._polish_message
            elif self.max_evals is not None and self.nfev >= self.max_evals:
                message = "Maximum number of function evaluations reached."
            elif self.max_iter is not None and self.nit >= self.max_iter:
                message = "Maximum number of cycles (iterations) reached."
            else:
                message = "Stopped before the budget was used (solver driven by step())."
            success = feasible and bool(np.isfinite(self.best_fun))
            if not np.isfinite(self.best_fun):  # e.g. a function that is NaN or inf everywhere
                message += f" No finite function value was found (best {self.best_fun})."
        if self.constrained:
            if feasible:
                message += " The best point is feasible."
            else:
                message += (
                    f" No feasible point found; the best point has violation "
                    f"{self.best_violation:.6g}."
                )
        history_fun, history_violation = self._objective.history()
        return OptimizeResult(
            x=self.best_x.copy(),
            fun=self.best_fun,
            violation=self.best_violation,
            feasible=feasible,
            nfev=self.nfev,
            nit=self.nit,
            nscout=self.nscout,
            limit=self.limit,
            polish_nfev=self.polish_nfev,
            success=success,
            message=message,
            population=self.population.copy(),
            population_values=self.values.copy(),
            population_violations=self.violations.copy(),
            trials=self.trials.copy(),
            history_nfev=np.arange(1, self.nfev + 1),
            history_fun=history_fun,
            history_violation=history_violation,
        )


def minimize(func: Callable[..., Any], bounds: Any, **options: Any) -> OptimizeResult:
    """Minimise ``func`` over a box with Karaboga's Artificial Bee Colony.

    ``ABCSolver(func, bounds, **options).solve()``: the parameters (``args``, ``colony_size``,
    ``max_iter``, ``max_evals``, ``limit``, ``rng``, ``vectorized``, ``update``, ``violation``,
    ``callback``, ``polish``, ``guidance``, ``modification_rate``, ``initial_sources``,
    ``polish_restarts``), their defaults and their checks are those of :class:`ABCSolver`.

    Returns
    -------
    scipy.optimize.OptimizeResult
        ``x``, ``fun``, ``violation``, ``feasible``, ``nfev``, ``nit``,
        ``nscout``, ``polish_nfev``, ``success``, ``message``, final ``population`` /
        ``population_values`` / ``population_violations`` / ``trials``, and the
        history after every evaluation: ``history_nfev`` (1..nfev),
        ``history_fun``, ``history_violation`` (1-D arrays). See
        :meth:`ABCSolver.result`.

    Notes
    -----
    The evaluation count is exact: ``nfev = SN + (employed + onlooker
    candidates) + scouts``, i.e. ``SN + nit * 2 * SN + nscout`` when every cycle
    ran to completion. See the module docstring for the algorithm and how it
    relates to Karaboga's C code and to other Python packages.

    Examples
    --------
    >>> import numpy as np
    >>> from abc_traj.optimize.abc import minimize
    >>> res = minimize(lambda X: (X**2).sum(axis=1), [(-5, 5)] * 3,
    ...                vectorized=True, max_evals=4000, rng=1)
    >>> bool(res.fun < 1e-6), res.nfev
    (True, 4000)
    """
    return ABCSolver(func, bounds, **options).solve()


# help() and inspect list ABCSolver's keywords with their defaults
minimize.__signature__ = inspect.signature(ABCSolver).replace(return_annotation="OptimizeResult")
