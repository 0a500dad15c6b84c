"""The bee colony's rules: Deb's comparison, the onlooker probabilities and the move.

Generic like :mod:`abc_traj.optimize.abc`, which applies them (numpy only, nothing about robots). Every
comparison of two candidates goes through :func:`better` and every one-dimension move through
:func:`moved`, in both update modes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "better",
    "clean_values",
    "clean_violations",
    "deb_better",
    "moved",
    "onlooker_sources",
    "selection_probabilities",
]


def better(f_a: Any, v_a: Any, f_b: Any, v_b: Any) -> Any:
    """Deb's feasibility rules on values as the colony keeps them: is ``a`` strictly better than ``b``?

    The one comparison of the bee colony: greedy selection, the best point so far and
    :func:`deb_better` all use it. ``f`` are objective values with ``NaN`` already ``+inf``
    (:func:`clean_values`), ``v`` violations already clamped at 0 with ``NaN`` as ``+inf``
    (:func:`clean_violations`), or both None when there are no constraints: then it is
    ``f_a < f_b``, as the rules give for two violations of 0. Python or numpy scalars give a
    bool, arrays broadcast against each other and give an array.
    """
    if v_a is None:  # unconstrained: the rules' last case, without comparing zeros
        return f_a < f_b
    return (v_a < v_b) | ((v_a == 0.0) & (v_b == 0.0) & (f_a < f_b))


def clean_values(values: Any) -> np.ndarray:
    """Objective values as floats, ``NaN`` counted as ``+inf`` (the worst)."""
    values = np.asarray(values, dtype=float)
    return np.where(np.isnan(values), np.inf, values)


def clean_violations(violations: Any) -> np.ndarray:
    """Violations as floats, negative ones as 0 (feasible), ``NaN`` as ``+inf``."""
    violations = np.asarray(violations, dtype=float)
    return np.where(np.isnan(violations), np.inf, np.maximum(violations, 0.0))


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
        ``True`` where ``a`` beats ``b`` (:func:`better`):

        * a feasible point (violation ``<= 0``) beats an infeasible one;
        * of two infeasible points the one with the lower violation wins;
        * of two feasible points the one with the lower objective value wins.

        Ties are not wins. ``NaN`` objective values and violations count as
        ``+inf``; negative violations count as 0.
    """
    if all(isinstance(x, float) for x in (f_a, v_a, f_b, v_b)):  # scalars (numpy's too): no arrays
        return bool(better(_clean_value(f_a), _clean_violation(v_a), _clean_value(f_b), _clean_violation(v_b)))
    out = better(clean_values(f_a), clean_violations(v_a), clean_values(f_b), clean_violations(v_b))
    return bool(out) if out.ndim == 0 else out


def _clean_value(value: float) -> float:
    return math.inf if math.isnan(value) else value


def _clean_violation(violation: float) -> float:
    return math.inf if math.isnan(violation) else max(violation, 0.0)


def moved(x: Any, partner: Any, phi: Any, low: Any, high: Any) -> Any:
    """Karaboga's move (eq. 1) ``x + phi * (x - partner)``, clamped to ``[low, high]``.

    Scalars or arrays (broadcast); the one move of the employed and onlooker bees in both update
    modes.
    """
    step = x + phi * (x - partner)
    if np.ndim(step) == 0:  # one bee at a time: Python's min and max cost less than numpy calls
        return min(max(step, low), high)
    return np.minimum(np.maximum(step, low), high)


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
    values = clean_values(values)
    F = _fitness(values)
    if violations is None:
        return _normalise(F)
    viol = clean_violations(violations)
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


def onlooker_sources(values: np.ndarray, violations: np.ndarray | None, u: np.ndarray) -> np.ndarray:
    """Roulette wheel: one source index per uniform draw in ``u``, by :func:`selection_probabilities`.

    ``values`` and ``violations`` (None: unconstrained) as the colony keeps them (cleaned).
    """
    if violations is not None:
        cum = np.cumsum(selection_probabilities(values, violations))
    else:
        cum = None
        if values.min() >= 0.0:  # the common case: F = 1 / (1 + f), eq. 2
            cum = np.cumsum(1.0 / (1.0 + values))
            if not 0.0 < cum[-1] < np.inf:
                cum = None
        if cum is None:
            cum = np.cumsum(selection_probabilities(values))
    src = np.searchsorted(cum, u * cum[-1], side="right")
    np.minimum(src, values.size - 1, out=src)
    return src
