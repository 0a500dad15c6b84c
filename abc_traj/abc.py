"""A generic Artificial Bee Colony (ABC) minimiser.

This module is self-contained: it depends on numpy and scipy.optimize only
(``OptimizeResult``, and Nelder–Mead for the optional polish), and knows
nothing about robots.
It is shaped like :func:`scipy.optimize.differential_evolution`: a small public
function, :func:`minimize`, in front of a solver class, :class:`ABCSolver`, that
can also be driven one cycle at a time.

The algorithm
-------------
Karaboga's basic ABC, as in his reference C code (Karaboga & Basturk 2007,
Karaboga & Akay 2009). A colony of ``N`` bees works ``SN = N / 2`` food sources
(candidate points). Each cycle has three phases:

1. **Employed bees.** For every source ``i``: draw one dimension ``j`` and one
   neighbour ``k != i`` uniformly, ``phi ~ U[-1, 1)``, and build the candidate
   ``v = x_i`` with only ``v_j = x_ij + phi * (x_ij - x_kj)``, clamped to the
   bounds of dimension ``j``. Greedy selection: ``v`` replaces ``x_i`` if it is
   strictly better, and the source's trial counter is reset to 0; otherwise the
   counter goes up by one.
2. **Onlooker bees.** Selection weights ``F = 1 / (1 + f)`` for ``f >= 0`` and
   ``F = 1 + |f|`` otherwise, probabilities ``p_i = F_i / sum(F)`` (eq. 2 of the
   paper), computed once, after the employed phase. ``SN`` onlookers each pick a
   source by roulette wheel (one independent uniform draw per onlooker) and make
   the same move and greedy update on it.
3. **Scout bee.** At most one per cycle: the source with the highest trial
   counter (the first one on ties) is abandoned, if and only if that counter is
   strictly greater than ``limit``, and replaced by a uniform random point (one
   evaluation); its counter is reset to 0.

The best point seen is memorised over the whole run, after every single
evaluation, so it survives even if its source is later abandoned.

Where this differs from the reference C code, deliberately
~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
* Probabilities: the C code uses ``p_i = 0.9 * F_i / max(F) + 0.1`` and its
  onlooker loop walks the sources cyclically, sending an onlooker to source ``i``
  with probability ``p_i`` until ``SN`` onlookers have been placed. Here the
  probabilities are eq. 2 (``F_i / sum F``) and each onlooker is placed by an
  independent roulette draw.
* Greedy comparison: the C code compares the fitness ``F`` (so for tiny
  ``f >= 0`` the comparison saturates at the resolution of ``1 / (1 + f)``,
  about 1e-16); here the objective values ``f`` themselves are compared, which is
  the same order without the saturation.
* Scout test: the C code abandons when ``trial >= limit``; here, following our
  specification ("above limit"), when ``trial > limit``.

How common Python ABC packages deviate
~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
``niapy.algorithms.basic.ArtificialBeeColonyAlgorithm`` (niapy 2.7):

* employed phase: the neighbour is drawn from all ``SN`` sources, ``k == i``
  is not excluded (then the candidate equals ``x_i``, a wasted evaluation);
  the onlooker phase does exclude it;
* probabilities: ``p_i ∝ 1 / (f_i + 0.01)``, not Karaboga's fitness (undefined
  or negative for ``f <= -0.01``); onlookers are placed by the C code's cyclic
  acceptance walk with these (small, summing to one) probabilities;
* scouts: there is no separate scout phase. Right after a failed employed trial
  the source is abandoned as soon as its counter reaches ``limit`` (``>=``) and
  replaced by a random point, so *every* stale source can be abandoned in the
  same cycle (and the new point is at once a neighbour for the next bees); in
  the onlooker phase the abandonment test looks at the counter of the *last
  employed index* (source ``SN - 1``), not of the source the onlooker worked on;
* candidates are repaired by clipping to the bounds (only dimension ``j`` changes,
  so this matches the C code); the default ``limit`` is 100 whatever ``SN`` and
  ``D`` are.

Other variants one meets in Python ports (not checked here package by
package) change *all* dimensions per move (a DE-like move), draw ``phi`` per
dimension, allow ``k == i``, or abandon every stale source at once; none of
that is done here.

Vectorised call convention
--------------------------
``vectorized=False``: ``func(x, *args)`` gets one point, shape ``(D,)``, and
returns a real scalar, or a tuple ``(value, violation)`` of two scalars.

``vectorized=True``: ``func(X, *args)`` gets a 2-D array of shape ``(B, D)``,
one candidate per **row** (note: scipy's ``differential_evolution`` passes
``(D, S)``, one candidate per column), and returns an array of shape ``(B,)``,
or a tuple ``(values, violations)`` of two arrays of shape ``(B,)``.
``B`` is ``SN`` for the initial sources (one call in both update modes) and
for a full batch phase, less for a phase cut short by ``max_evals``, and 1 for
a scout and for every bee in ``update="sequential"``.

A separate ``violation`` callable follows the same convention as ``func``.
``NaN`` objective values are treated as ``+inf`` (the worst), ``NaN``
violations as ``+inf``; negative violations count as 0 (feasible).

Constraints (Deb's rules)
-------------------------
When a violation is available, every comparison (greedy selection and the
best-so-far) uses Deb's feasibility rules, see :func:`deb_better`. Onlooker
probabilities then follow Karaboga & Akay (2011), see :func:`selection_probabilities`.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = [
    "ABCSolver",
    "DEFAULT_MAX_EVALS",
    "DEFAULT_POLISH_SHARE",
    "deb_better",
    "minimize",
    "selection_probabilities",
]

#: Evaluation budget used when neither ``max_iter`` nor ``max_evals`` is given
#: (the paper's budget: about 2000 cycles of a colony of 10).
DEFAULT_MAX_EVALS = 20000

#: Share of ``max_evals`` that ``polish=True`` reserves for the local search.
DEFAULT_POLISH_SHARE = 0.1


class _BudgetSpent(Exception):
    """Raised inside the polish objective when its share of the budget is used."""

_UPDATE_MODES = ("batch", "sequential")
_STOP_CALLBACK = "callback function requested stop early"


# ---------------------------------------------------------------------------
# Comparison and selection rules (public: they are part of the specification)
# ---------------------------------------------------------------------------
def deb_better(f_a: Any, v_a: Any, f_b: Any, v_b: Any) -> np.ndarray | bool:
    """Deb's feasibility rules: is ``a`` strictly better than ``b``?

    Parameters
    ----------
    f_a, v_a : float or array_like
        Objective value and constraint violation of ``a``.
    f_b, v_b : float or array_like
        The same for ``b``. Arrays broadcast against each other.

    Returns
    -------
    bool or numpy.ndarray of bool
        ``True`` where ``a`` beats ``b``:

        * a feasible point (violation ``<= 0``) beats an infeasible one;
        * of two infeasible points the one with the lower violation wins;
        * of two feasible points the one with the lower objective value wins.

        Ties are not wins. ``NaN`` objective values and violations count as
        ``+inf``; negative violations count as 0.
    """
    f_a = np.asarray(f_a, dtype=float)
    f_b = np.asarray(f_b, dtype=float)
    v_a = np.asarray(v_a, dtype=float)
    v_b = np.asarray(v_b, dtype=float)
    f_a = np.where(np.isnan(f_a), np.inf, f_a)
    f_b = np.where(np.isnan(f_b), np.inf, f_b)
    v_a = np.where(np.isnan(v_a), np.inf, np.maximum(v_a, 0.0))
    v_b = np.where(np.isnan(v_b), np.inf, np.maximum(v_b, 0.0))
    out = (v_a < v_b) | ((v_a == 0.0) & (v_b == 0.0) & (f_a < f_b))
    return bool(out) if out.ndim == 0 else out


def _fitness(values: np.ndarray) -> np.ndarray:
    """Karaboga's fitness ``1/(1+f)`` for ``f >= 0``, ``1+|f|`` otherwise."""
    F = np.empty_like(values)
    pos = values >= 0.0
    F[pos] = 1.0 / (1.0 + values[pos])
    neg = ~pos
    F[neg] = 1.0 - values[neg]
    return F


def _normalise(w: np.ndarray) -> np.ndarray:
    """Turn non-negative weights into probabilities, robust to inf/0 sums."""
    w = np.where(np.isnan(w), 0.0, w)
    if np.isinf(w).any():
        w = np.isinf(w).astype(float)
    total = w.sum()
    if not total > 0.0:
        return np.full(w.shape, 1.0 / w.size)
    return w / total


def selection_probabilities(values: Any, violations: Any = None) -> np.ndarray:
    """Onlooker selection probabilities.

    Parameters
    ----------
    values : array_like, shape (SN,)
        Objective values of the food sources (``NaN`` counts as ``+inf``).
    violations : array_like, shape (SN,), optional
        Constraint violations (``<= 0`` means feasible). ``None``: unconstrained.

    Returns
    -------
    numpy.ndarray, shape (SN,)
        Probabilities summing to one.

        *Unconstrained*, or when every source is feasible: eq. 2,
        ``p_i = F_i / sum(F)`` with ``F = 1/(1+f)`` for ``f >= 0`` and
        ``1 + |f|`` otherwise. (Karaboga's C code instead uses
        ``0.9 * F_i / max(F) + 0.1`` as an acceptance probability.)

        *Some source infeasible*: the weights of Karaboga & Akay (2011),
        ``w_i = 0.5 + 0.5 * F_i / sum_feasible(F)`` for feasible sources and
        ``w_i = 0.5 * (1 - viol_i / sum_infeasible(viol))`` for infeasible ones,
        normalised to sum to one. Every feasible source thus weighs at least
        0.5 and more than any infeasible one, and among infeasible sources a
        lower violation weighs more. If all weights vanish (e.g. every value is
        ``+inf``) the choice is uniform; sources with an infinite weight (value
        ``-inf``) share all the probability.
    """
    values = np.asarray(values, dtype=float)
    values = np.where(np.isnan(values), np.inf, values)
    F = _fitness(values)
    if violations is None:
        return _normalise(F)
    viol = np.asarray(violations, dtype=float)
    viol = np.where(np.isnan(viol), np.inf, np.maximum(viol, 0.0))
    feas = viol <= 0.0
    if feas.all():
        return _normalise(F)
    w = np.zeros_like(values)
    if feas.any():
        w[feas] = 0.5 + 0.5 * _normalise(F[feas])
    vi = viol[~feas]
    total = vi.sum()
    if np.isfinite(total):
        w[~feas] = 0.5 * (1.0 - vi / total)
    else:  # infinite violations weigh 0, finite ones are ranked among themselves
        fin = np.isfinite(vi)
        part = np.zeros_like(vi)
        if fin.any():
            part[fin] = 0.5 * (1.0 - vi[fin] / vi[fin].sum()) if fin.sum() > 1 else 0.5
        w[~feas] = part
    return _normalise(w)


# ---------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------
def _check_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    value = int(value)
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value}")
    return value


def _parse_bounds(bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):  # scipy.optimize.Bounds
        lb = np.asarray(bounds.lb, dtype=float)
        ub = np.asarray(bounds.ub, dtype=float)
        if lb.ndim == 0 and ub.ndim == 0:
            raise ValueError(
                "bounds: a scipy.optimize.Bounds with scalar lb and ub does not "
                "give the dimension; pass arrays of length D"
            )
        try:
            lb, ub = np.broadcast_arrays(lb, ub)
        except ValueError as exc:
            raise ValueError(f"bounds: lb and ub have incompatible shapes {lb.shape}, {ub.shape}") from exc
        arr = np.stack([np.atleast_1d(lb), np.atleast_1d(ub)], axis=-1)
    else:
        try:
            arr = np.asarray(bounds, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                "bounds must be a sequence of (low, high) pairs of numbers, "
                "shape (D, 2), or a scipy.optimize.Bounds"
            ) from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ValueError(
            f"bounds must have shape (D, 2) with D >= 1, one (low, high) pair per "
            f"dimension; got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise ValueError(
            f"bounds must be finite; dimension(s) {np.flatnonzero(bad).tolist()} are not"
        )
    low, high = arr[:, 0].copy(), arr[:, 1].copy()
    bad = ~(low < high)
    if bad.any():
        raise ValueError(
            f"bounds need low < high in every dimension; dimension(s) "
            f"{np.flatnonzero(bad).tolist()} violate it"
        )
    return low, high


# ---------------------------------------------------------------------------
# Solver
# ---------------------------------------------------------------------------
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
        derivative-free and bounded (scipy's Nelder–Mead with ``adaptive=True``). With constraints it minimises the value
        among feasible points (infeasible ones count as ``+inf``) when the best
        point is feasible, and the violation otherwise. Needs ``max_evals``.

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
        colony_size: int = 10,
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
        self._low, self._high = _parse_bounds(bounds)
        D = self._low.size
        N = _check_int("colony_size", colony_size, 4)
        if N % 2:
            raise ValueError(f"colony_size must be even (SN = colony_size / 2 food sources), got {N}")
        SN = N // 2
        if max_iter is not None:
            max_iter = _check_int("max_iter", max_iter, 1)
        if max_evals is not None:
            max_evals = _check_int("max_evals", max_evals, 1)
            if max_evals < SN:
                raise ValueError(
                    f"max_evals = {max_evals} is below SN = colony_size / 2 = {SN}, "
                    f"the evaluations of the initial food sources"
                )
        if max_iter is None and max_evals is None:
            max_evals = max(DEFAULT_MAX_EVALS, SN)
        if polish is True:
            polish = DEFAULT_POLISH_SHARE
        if polish is False or polish == 0:
            polish_evals = 0
        elif isinstance(polish, numbers.Real) and 0.0 < float(polish) < 1.0:
            if max_evals is None:
                raise ValueError("polish needs max_evals: its share is taken from that budget")
            polish_evals = int(round(float(polish) * max_evals))
            if max_evals - polish_evals < SN:
                raise ValueError(f"polish leaves fewer than SN = {SN} evaluations for the ABC")
        else:
            raise ValueError(f"polish must be True, False or a share in (0, 1), got {polish!r}")
        guidance = float(guidance)
        if not (np.isfinite(guidance) and guidance >= 0.0):
            raise ValueError(f"guidance must be a finite number >= 0, got {guidance!r}")
        if modification_rate is not None:
            modification_rate = float(modification_rate)
            if not 0.0 < modification_rate <= 1.0:
                raise ValueError(f"modification_rate must lie in (0, 1], got {modification_rate!r}")
        if (guidance or modification_rate is not None) and update != "batch":
            raise ValueError("guidance and modification_rate need update='batch'")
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
            limit = _check_int("limit", limit, 1)

        self.func = func
        self.args = tuple(args)
        self.violation_func = violation
        self.callback = callback
        self.colony_size = N
        self.food_number = SN
        self.dimension = D
        self.max_iter = max_iter
        self.max_evals = max_evals
        self.limit = limit
        self.vectorized = bool(vectorized)
        self.update = update
        self.polish_evals = polish_evals
        self.polish_restarts = bool(polish_restarts)
        self.polish_nfev = 0  # evaluations the polish actually made
        self._polish_message: str | None = None
        self.rng = np.random.default_rng(rng)
        self.bounds = np.stack([self._low, self._high], axis=1)
        self._span = self._high - self._low
        # None until the first evaluation says whether func returns tuples.
        self._tuple_output: bool | None = None
        self.constrained = violation is not None

        self.nfev = 0
        self.nit = 0
        self.nscout = 0
        self.best_x = np.full(D, np.nan)
        self.best_fun = np.inf
        self.best_violation = np.inf
        self._cap = max_evals if max_evals is not None else SN + max_iter * (2 * SN + 1)
        self._hist_f = np.empty(self._cap)
        self._hist_v = np.empty(self._cap)
        self._stop_message: str | None = None

        self.guidance = guidance
        self.modification_rate = modification_rate
        self.population = self._low + self._span * self.rng.random((SN, D))
        if initial_sources is not None:  # given sources replace the first random ones, clipped
            self.population[: len(initial_sources)] = np.clip(initial_sources, self._low, self._high)
        self.trials = np.zeros(SN, dtype=np.int64)
        self._rows = np.arange(SN)
        self._zeros = np.zeros(SN)
        f, v = self._evaluate(self.population)
        self.values = f.copy()
        self.violations = v.copy()
        if np.isnan(self.best_x).any():  # every initial value was +inf / NaN
            self.best_x = self.population[0].copy()
            self.best_fun = float(f[0])
            self.best_violation = float(v[0])

    # ------------------------------------------------------------------ eval
    def _as_values(self, out: Any, B: int, what: str) -> np.ndarray:
        try:
            a = np.asarray(out)
        except (TypeError, ValueError) as exc:  # e.g. ragged sequences
            raise RuntimeError(f"{what} must return real numbers; got {type(out).__name__}") from exc
        if a.dtype.kind not in "biuf":
            raise RuntimeError(
                f"{what} must return real numbers; got {type(out).__name__} "
                f"of dtype {a.dtype}"
            )
        if a.dtype != np.float64:
            a = a.astype(np.float64)
        if self.vectorized:
            if a.shape != (B,):
                raise RuntimeError(
                    f"{what} was called with an array of shape ({B}, {self.dimension}) "
                    f"(vectorized=True) and must return shape ({B},); got shape {a.shape}"
                )
        elif a.ndim != 0:
            raise RuntimeError(
                f"{what} was called with one point of shape ({self.dimension},) "
                f"(vectorized=False) and must return a scalar; got shape {a.shape}"
            )
        return a

    def _split(self, out: Any) -> tuple[Any, Any]:
        is_tuple = isinstance(out, tuple)
        if self._tuple_output is None:
            if is_tuple and self.violation_func is not None:
                raise RuntimeError(
                    "func returned a (value, violation) tuple although a separate "
                    "violation callable was given; use one or the other"
                )
            self._tuple_output = is_tuple
            if is_tuple:
                self.constrained = True
        elif is_tuple != self._tuple_output:
            raise RuntimeError(
                "func returned a (value, violation) tuple on some calls and not on others"
            )
        if is_tuple:
            if len(out) != 2:
                raise RuntimeError(
                    f"func returned a tuple of length {len(out)}; expected (values, violations)"
                )
            return out
        return out, None

    def _call(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Evaluate the rows of X; validates, does not count or record."""
        B = X.shape[0]
        if self.vectorized:
            fo, vo = self._split(self.func(X, *self.args))
            f = self._as_values(fo, B, "func")
            if vo is None and self.violation_func is not None:
                vo = self.violation_func(X, *self.args)
            v = None if vo is None else self._as_values(vo, B, "the violation")
        else:
            f = np.empty(B)
            v = None
            fast = self._tuple_output is False and self.violation_func is None
            for b in range(B):
                out = self.func(X[b], *self.args)
                if fast and isinstance(out, float):
                    f[b] = out  # fast path for Python / numpy floats
                    continue
                fo, vo = self._split(out)
                f[b] = self._as_values(fo, 1, "func")
                if vo is None and self.violation_func is not None:
                    vo = self.violation_func(X[b], *self.args)
                if vo is not None:
                    if v is None:
                        v = np.empty(B)
                    v[b] = self._as_values(vo, 1, "the violation")
        total = f.sum()
        if total != total:  # some NaN (or +inf and -inf): map NaN to +inf
            f = np.where(np.isnan(f), np.inf, f)
        if v is not None:
            v = np.where(np.isnan(v), np.inf, np.maximum(v, 0.0))
        return f, v

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Evaluate, count, and update best-so-far and history, in row order."""
        f, v = self._call(X)
        B = f.size
        n0 = self.nfev
        if n0 + B > self._cap:  # only possible without max_evals; grow
            new = max(2 * self._cap, n0 + B)
            self._hist_f = np.resize(self._hist_f, new)
            self._hist_v = np.resize(self._hist_v, new)
            self._cap = new
        if v is None:
            v = self._zeros[:B]  # read-only use by the callers
            if B == 1:
                fb = f[0]
                if fb < self.best_fun:
                    self.best_fun = float(fb)
                    self.best_x = X[0].copy()
                    self.best_violation = 0.0
                self._hist_f[n0] = self.best_fun
            else:
                prev = self.best_fun
                run = np.minimum.accumulate(f)
                if run[-1] < prev:
                    b = int(np.argmin(f))
                    self.best_fun = float(f[b])
                    self.best_x = X[b].copy()
                    self.best_violation = 0.0
                np.minimum(run, prev, out=self._hist_f[n0:n0 + B])
        else:
            bf, bv = self.best_fun, self.best_violation
            bx = None
            hf, hv = self._hist_f, self._hist_v
            for b, (fb, vb) in enumerate(zip(f.tolist(), v.tolist())):
                if vb < bv or (vb == 0.0 and bv == 0.0 and fb < bf):
                    bf, bv, bx = fb, vb, b
                hf[n0 + b] = bf
                hv[n0 + b] = bv
            if bx is not None:
                self.best_fun, self.best_violation = float(bf), float(bv)
                self.best_x = X[bx].copy()
        self.nfev = n0 + B
        return f, v

    # ------------------------------------------------------------ properties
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

    # ---------------------------------------------------------------- phases
    def _onlooker_sources(self, u: np.ndarray) -> np.ndarray:
        """Roulette wheel: one source index per uniform draw in ``u``."""
        vals = self.values
        if self.constrained:
            cum = np.cumsum(selection_probabilities(vals, self.violations))
        else:
            cum = None
            if vals.min() >= 0.0:  # the common case: F = 1 / (1 + f), eq. 2
                cum = np.cumsum(1.0 / (1.0 + vals))
                if not 0.0 < cum[-1] < np.inf:
                    cum = None
            if cum is None:
                cum = np.cumsum(selection_probabilities(vals))
        src = np.searchsorted(cum, u * cum[-1], side="right")
        np.minimum(src, self.food_number - 1, out=src)
        return src

    def _phase(self, onlookers: bool) -> None:
        SN, D = self.food_number, self.dimension
        B = int(min(SN, self.remaining_evals))
        if B <= 0:
            return
        # All random numbers of the phase in one draw. floor(u * n) < n for
        # u < 1 in floating point, so j in [0, D) and k in [0, SN - 1).
        if onlookers:
            u = self.rng.random((4, B))
            src = self._onlooker_sources(u[3])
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
        if self.guidance or self.modification_rate is not None:
            X = self._guided_moves(X, rows, j, k, phi)
        else:
            xij = X[rows, j]
            vj = xij + phi * (xij - P[k, j])
            np.maximum(vj, self._low[j], out=vj)
            np.minimum(vj, self._high[j], out=vj)
            X[rows, j] = vj
        f, v = self._evaluate(X)
        if unique or len(set(src.tolist())) == B:
            vals = self.values
            if self.constrained:
                viols = self.violations
                better = (v < viols[src]) | ((v == 0.0) & (viols[src] == 0.0) & (f < vals[src]))
            else:
                better = f < vals[src]
            self.trials[src] += 1
            if better.any():
                s = src[better]
                P[s] = X[better]
                vals[s] = f[better]
                if self.constrained:
                    self.violations[s] = v[better]
                self.trials[s] = 0
            return
        # several onlookers on one source: greedy in bee order
        vals, viols, trials = self.values, self.violations, self.trials
        cons = self.constrained
        for b, i in enumerate(src.tolist()):
            fb, vb = f[b], v[b]
            if (vb < viols[i] or (vb == 0.0 and viols[i] == 0.0 and fb < vals[i])) if cons else fb < vals[i]:
                P[i] = X[b]
                vals[i] = fb
                viols[i] = vb
                trials[i] = 0
            else:
                trials[i] += 1

    def _guided_moves(self, X: np.ndarray, rows: np.ndarray, j: np.ndarray, k: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """Candidates of the published variants: several dimensions, pulled towards the best.

        With ``modification_rate`` MR (Akay & Karaboga 2012) each dimension moves with
        probability MR (dimension ``j`` always), with its own φ; with ``guidance`` C (Zhu & Kwong
        2010, gbest-guided ABC) a move adds ψ·(best_j − x_j), ψ ~ U(0, C).
        """
        B, D = X.shape
        if self.modification_rate is None:
            moved = np.zeros((B, D), bool)
            phis = np.zeros((B, D))
            phis[rows, j] = phi
        else:
            moved = self.rng.random((B, D)) < self.modification_rate
            phis = 2.0 * self.rng.random((B, D)) - 1.0
        moved[rows, j] = True
        step = phis * (X - self.population[k])
        if self.guidance:
            step += self.guidance * self.rng.random((B, D)) * (self.best_x - X)
        return np.clip(np.where(moved, X + step, X), self._low, self._high)

    def _sequential(self, src, j, k, phi) -> None:
        P = self.population
        vals, viols, trials = self.values, self.violations, self.trials
        low, high = self._low, self._high
        cons = self.constrained
        for i, jj, kk, ph in zip(src.tolist(), j.tolist(), k.tolist(), phi.tolist()):
            x = P[i].copy()
            xij = x[jj]
            vj = xij + ph * (xij - P[kk, jj])
            if vj < low[jj]:
                vj = low[jj]
            elif vj > high[jj]:
                vj = high[jj]
            x[jj] = vj
            f, v = self._evaluate(x[None, :])
            fb, vb = f[0], v[0]
            if (vb < viols[i] or (vb == 0.0 and viols[i] == 0.0 and fb < vals[i])) if cons else fb < vals[i]:
                P[i] = x
                vals[i] = fb
                viols[i] = vb
                trials[i] = 0
            else:
                trials[i] += 1

    def _scout(self) -> None:
        if self.remaining_evals < 1:
            return
        i = int(self.trials.argmax())
        if not self.trials[i] > self.limit:
            return
        x = self._low + self._span * self.rng.random(self.dimension)
        f, v = self._evaluate(x[None, :])
        self.population[i] = x
        self.values[i] = f[0]
        self.violations[i] = v[0]
        self.trials[i] = 0
        self.nscout += 1

    # ------------------------------------------------------------ public API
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
                    self._stop_message = _STOP_CALLBACK
                    break
        if self.polish_evals and self._stop_message is None and self.polish_nfev == 0:
            self._polish()
        return self.result()

    def _polish(self) -> None:
        """Nelder–Mead from the best point with the reserved evaluations.

        With ``polish_restarts`` the simplex is rebuilt around its own result and the search
        run again until the share is spent: a converged simplex has shrunk across a narrow
        valley, and a fresh one can follow the valley further.
        """
        from scipy.optimize import minimize as local_minimize

        budget = self.max_evals - self.nfev
        if budget <= 0:
            return
        start_nfev = self.nfev
        by_value = self.feasible

        def objective(x: np.ndarray) -> float:
            if self.nfev - start_nfev >= budget:
                raise _BudgetSpent
            f, v = self._evaluate(np.asarray(x, float)[None, :])
            if by_value:
                return float(f[0]) if v[0] <= 0.0 else np.inf
            return float(v[0])

        runs = 0
        try:
            while True:
                runs += 1
                local = local_minimize(
                    objective, self.best_x.copy(), method="Nelder-Mead", bounds=self.bounds,
                    # Gao & Han's dimension-adapted coefficients: the plain simplex stalls in
                    # narrow valleys, where the ABC's one-coordinate moves leave the best point.
                    options={"maxfev": budget - (self.nfev - start_nfev), "xatol": 1e-12, "fatol": 0.0,
                             "adaptive": True},
                )
                ending = "converged" if local.success else local.message.rstrip(".").lower()
                if not self.polish_restarts or self.nfev - start_nfev >= budget:
                    break
        except _BudgetSpent:
            ending = "used its whole share"
        self.polish_nfev = self.nfev - start_nfev
        restarts = f" in {runs} runs" if self.polish_restarts else ""
        self._polish_message = f" Nelder-Mead polish: {self.polish_nfev} evaluations{restarts}, {ending}."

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
        n = self.nfev
        res = OptimizeResult(
            x=self.best_x.copy(),
            fun=self.best_fun,
            violation=self.best_violation,
            feasible=feasible,
            nfev=n,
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
            history_nfev=np.arange(1, n + 1),
            history_fun=self._hist_f[:n].copy(),
            history_violation=self._hist_v[:n].copy() if self.constrained else np.zeros(n),
        )
        return res


def minimize(
    func: Callable[..., Any],
    bounds: Any,
    *,
    args: Sequence[Any] = (),
    colony_size: int = 10,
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
) -> OptimizeResult:
    """Minimise ``func`` over a box with Karaboga's Artificial Bee Colony.

    Parameters
    ----------
    func : callable
        ``func(x, *args) -> float`` with ``x`` of shape ``(D,)``; with
        ``vectorized=True``, ``func(X, *args) -> ndarray (B,)`` with ``X`` of
        shape ``(B, D)`` (rows are points). Either form may return a tuple
        ``(value(s), violation(s))`` to enable Deb's rules. ``NaN`` counts as
        ``+inf``.
    bounds : sequence of (low, high) pairs or scipy.optimize.Bounds
        Finite search box, ``low < high``.
    args : tuple, optional
        Extra arguments for ``func`` and ``violation``.
    colony_size : int, optional
        Bees ``N`` (even, ``>= 4``); ``SN = N / 2`` food sources. Default 10.
    max_iter : int, optional
        Maximum number of cycles.
    max_evals : int, optional
        Exact evaluation budget (never exceeded). If neither ``max_iter`` nor
        ``max_evals`` is given: ``max_evals = 20000``.
    limit : int or float('inf'), optional
        Abandon a source when its trial counter exceeds ``limit``; default
        ``SN * D``.
    rng : None, int, SeedSequence or Generator, optional
        Seed of :func:`numpy.random.default_rng`.
    vectorized : bool, optional
        ``func`` takes a batch of rows; default False.
    update : {"batch", "sequential"}, optional
        Batch: one evaluation call per phase, candidates from the phase-start
        population. Sequential: one bee at a time. Default "batch".
    violation : callable, optional
        Constraint violation (``<= 0`` feasible), same convention as ``func``.
    callback : callable, optional
        ``callback(intermediate_result)`` after each cycle; return ``True`` to
        stop.
    polish : bool or float, optional
        Reserve 10 % (``True``) or the given share of ``max_evals`` for a
        bounded Nelder–Mead search from the best point after the cycles, inside
        the budget. Off by default. See :class:`ABCSolver`.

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
    >>> from abc_traj.abc import minimize
    >>> res = minimize(lambda X: (X**2).sum(axis=1), [(-5, 5)] * 3,
    ...                vectorized=True, max_evals=4000, rng=1)
    >>> bool(res.fun < 1e-6), res.nfev
    (True, 4000)
    """
    solver = ABCSolver(
        func,
        bounds,
        args=args,
        colony_size=colony_size,
        max_iter=max_iter,
        max_evals=max_evals,
        limit=limit,
        rng=rng,
        vectorized=vectorized,
        update=update,
        violation=violation,
        callback=callback,
        polish=polish,
        guidance=guidance,
        modification_rate=modification_rate,
        initial_sources=initial_sources,
        polish_restarts=polish_restarts,
    )
    return solver.solve()
