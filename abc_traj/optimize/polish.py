"""The optional local polish of :mod:`abc_traj.optimize.abc`: Nelder–Mead from the best point, in budget.

Generic like the ABC (scipy only). With constraints it minimises the value among feasible points
(infeasible ones count as ``+inf``) when the best point is feasible, and the violation otherwise.
"""

from __future__ import annotations

import numbers

import numpy as np
from scipy.optimize import minimize as local_minimize

from .objective import CountedObjective

__all__ = ["DEFAULT_POLISH_SHARE", "polish", "polish_evaluations"]

#: Share of ``max_evals`` that ``polish=True`` reserves for the local search.
DEFAULT_POLISH_SHARE = 0.1


class _BudgetSpent(Exception):
    """Raised inside the polish objective when its share of the budget is used."""


def polish_evaluations(polish: bool | float, max_evals: int | None, food_number: int) -> int:
    """The evaluations that ``polish`` (True, False or a share in (0, 1)) reserves of ``max_evals``.

    ``ValueError`` in one sentence when the option is out of range, when there is no ``max_evals``
    to take the share from, or when the share leaves fewer than ``food_number`` evaluations.
    """
    if polish is True:
        polish = DEFAULT_POLISH_SHARE
    if polish is False or polish == 0:
        return 0
    if not (isinstance(polish, numbers.Real) and 0.0 < float(polish) < 1.0):
        raise ValueError(f"polish must be True, False or a share in (0, 1), got {polish!r}")
    if max_evals is None:
        raise ValueError("polish needs max_evals: its share is taken from that budget")
    polish_evals = int(round(float(polish) * max_evals))
    if max_evals - polish_evals < food_number:
        raise ValueError(f"polish leaves fewer than SN = {food_number} evaluations for the ABC")
    return polish_evals


def polish(objective: CountedObjective, bounds: np.ndarray, budget: int, restarts: bool) -> tuple[int, str]:
    """Nelder–Mead from ``objective.best_x`` with at most ``budget`` evaluations of ``objective``.

    With ``restarts`` the simplex is rebuilt around its own result and the search run again until
    the share is spent: a converged simplex has shrunk across a narrow valley, and a fresh one can
    follow the valley further.

    Parameters
    ----------
    objective : CountedObjective
        The ABC's objective; every evaluation is counted there and may improve its best point.
    bounds : (D, 2) array
        The search box (scipy's Nelder–Mead keeps to it).
    budget : int
        Evaluations the polish may make, ``> 0``.
    restarts : bool
        Run again from the best point after each convergence, until the budget is spent.

    Returns
    -------
    (int, str)
        The evaluations made, and a sentence for the result's message.
    """
    start_nfev = objective.nfev
    by_value = bool(objective.best_violation <= 0.0)

    def value(x: np.ndarray) -> float:
        if objective.nfev - start_nfev >= budget:
            raise _BudgetSpent
        f, v = objective.evaluate(np.asarray(x, float)[None, :])
        if by_value:
            return float(f[0]) if v[0] <= 0.0 else np.inf
        return float(v[0])

    runs = 0
    try:
        while True:
            runs += 1
            local = local_minimize(
                value, objective.best_x.copy(), method="Nelder-Mead", bounds=bounds,
                # Gao & Han's dimension-adapted coefficients: the plain simplex stalls in
                # narrow valleys, where the ABC's one-coordinate moves leave the best point.
                options={"maxfev": budget - (objective.nfev - start_nfev), "xatol": 1e-12, "fatol": 0.0,
                         "adaptive": True},
            )
            ending = "converged" if local.success else local.message.rstrip(".").lower()
            if not restarts or objective.nfev - start_nfev >= budget:
                break
    except _BudgetSpent:
        ending = "used its whole share"
    used = objective.nfev - start_nfev
    in_runs = f" in {runs} runs" if restarts else ""
    return used, f" Nelder-Mead polish: {used} evaluations{in_runs}, {ending}."
