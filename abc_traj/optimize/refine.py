"""Local refinement after a global search: a compact CMA-ES that ranks by Deb's rules or a penalty.

Generic like :mod:`abc_traj.optimize.abc` (numpy and scipy's ``OptimizeResult`` only; nothing of robots):
the default planner hands it the best food sources of the bee colony. It is the (μ/μ_w, λ)
CMA-ES of Hansen's tutorial ("The CMA Evolution Strategy: A Tutorial", 2016), run in the unit
box of the bounds, with two changes for this use:

* candidates are ranked by Deb's feasibility rules (feasible by value, then infeasible by
  violation), so no penalty weight is needed and a feasible start stays feasible; or, with
  ``penalty``, by f + penalty · violation, a steep exact penalty: under Deb's rules a candidate a
  hair outside a constraint that the optimum rides ranks below every feasible one, which pushes
  the distribution off that boundary and lets its step collapse short of the optimum, while under
  the penalty the candidates straddle it. Either way the point kept is the best in Deb's order;
* candidates outside the box are projected onto it, and the projected steps update the
  distribution (the search stays local, so the bias this brings is small).

A run stops when the step size has shrunk below ``tol_step`` or grown past the box; with
``restarts`` it begins again at the best point with the initial step size, until the budget is
spent. Every candidate batch is one vectorised call.

Two polishes follow a refinement: :func:`slsqp` on the constraints' slacks, for an optimum on a
vertex of them, and :func:`nelder_mead`, a bounded simplex ranked like the refinement.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult
from scipy.optimize import minimize as local_minimize

from .abc import deb_better

__all__ = ["cmaes", "nelder_mead", "slsqp", "distinct_best", "deb_order"]


class _Record:
    """Calls ``func`` on batches, counts rows and keeps the best point in Deb's order."""

    def __init__(self, func: Callable[[np.ndarray], Any]):
        self.func = func
        self.nfev = 0
        self.best_x: np.ndarray | None = None
        self.best_f, self.best_v = np.inf, np.inf

    def __call__(self, X: np.ndarray, **options: Any) -> tuple[np.ndarray, ...]:
        out = self.func(X, **options)
        (f, v), rest = (out[:2], out[2:]) if isinstance(out, tuple) else ((out, np.zeros(len(X))), ())
        f = np.where(np.isnan(f), np.inf, np.asarray(f, float))
        v = np.where(np.isnan(v), np.inf, np.maximum(np.asarray(v, float), 0.0))
        self.nfev += len(X)
        b = deb_order(f, v)[0]
        if self.best_x is None or deb_better(f[b], v[b], self.best_f, self.best_v):
            self.best_x, self.best_f, self.best_v = X[b].copy(), float(f[b]), float(v[b])
        return (f, v, *rest)


def deb_order(f: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Indices from best to worst by Deb's rules (violation first, then value among feasible)."""
    return np.lexsort((np.where(v > 0, 0.0, f), v))


def cmaes(
    func: Callable[[np.ndarray], Any],
    x0: Sequence[float],
    bounds: Any,
    *,
    max_evals: int,
    sigma0: float = 0.05,
    restarts: bool = True,
    tol_step: float = 1e-9,
    population_growth: float = 1.0,
    penalty: float | None = None,
    restart_generations: int = 1,
    rng: Any = None,
) -> OptimizeResult:
    """Refine ``x0`` with CMA-ES inside ``bounds``, ranking by Deb's rules or by a penalty.

    Parameters
    ----------
    func
        Vectorised: ``func(X)`` with ``X`` of shape (B, D) returns values (B,), or a tuple
        (values, violations) of two (B,) arrays (``<= 0`` feasible).
    x0
        Start point (D,), inside the bounds.
    bounds
        (D, 2) finite (low, high) pairs.
    max_evals
        Evaluations allowed (never exceeded; the last generation is dropped if it does not fit).
    sigma0
        Initial step size as a share of each bound's width.
    restarts
        Begin again at the best point when a run has converged, until the budget is spent.
    tol_step
        A run has converged when its largest step (share of the width) is below this.
    population_growth
        Each restart samples this many times the previous run's candidates per generation
        (2: Auger and Hansen's IPOP-CMA-ES, whose larger populations smooth a rugged landscape).
    penalty
        Rank candidates by ``f + penalty · violation`` instead of Deb's rules; the best point
        kept and returned is still the best in Deb's order.
    restart_generations
        Restart only while the budget left allows this many generations of the restart's
        population, and leave the rest unspent: a restart cut off after a few generations has not
        yet narrowed its step, so it seldom betters the point it began at (the caller can polish
        that point with the rest instead).
    rng
        Seed or generator of every random draw.

    Returns
    -------
    scipy.optimize.OptimizeResult
        ``x``, ``fun``, ``violation``, ``feasible``, ``nfev``, ``nit`` (generations), ``nrestart``.
    """
    bounds = np.asarray(bounds, float)
    low, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    dim = len(low)
    rng = np.random.default_rng(rng)
    record = _Record(func)
    lam = first_lam = 4 + int(3 * np.log(dim))
    chi_n = np.sqrt(dim) * (1 - 1 / (4 * dim) + 1 / (21 * dim * dim))

    start = (np.clip(np.asarray(x0, float), low, low + span) - low) / span
    generations = runs = 0
    while record.nfev + lam <= max_evals:
        if record.best_x is not None:
            start = (record.best_x - low) / span
            # IPOP: a larger population for each restart, as far as the budget allows
            lam = max(first_lam, min(int(first_lam * population_growth**runs), max_evals - record.nfev))
            if record.nfev + restart_generations * lam > max_evals:
                break
        runs += 1
        mu = lam // 2
        weights = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
        weights /= weights.sum()
        mueff = 1.0 / (weights**2).sum()
        cc = (4 + mueff / dim) / (dim + 4 + 2 * mueff / dim)
        cs = (mueff + 2) / (dim + mueff + 5)
        c1 = 2 / ((dim + 1.3) ** 2 + mueff)
        cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((dim + 2) ** 2 + mueff))
        damps = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (dim + 1)) - 1) + cs
        mean, sigma = start.copy(), float(sigma0)
        cov, axes, scales = np.eye(dim), np.eye(dim), np.ones(dim)
        path_c, path_s = np.zeros(dim), np.zeros(dim)
        age = 0
        while record.nfev + lam <= max_evals:
            age += 1
            generations += 1
            steps = rng.standard_normal((lam, dim)) @ (axes * scales).T
            Z = np.clip(mean + sigma * steps, 0.0, 1.0)
            f, v = record(low + span * Z)
            order = deb_order(f, v) if penalty is None else np.argsort(f + penalty * v, kind="stable")
            chosen = (Z[order[:mu]] - mean) / sigma  # projected steps
            step = weights @ chosen
            mean = mean + sigma * step
            whitened = axes @ ((axes.T @ step) / scales)
            path_s = (1 - cs) * path_s + np.sqrt(cs * (2 - cs) * mueff) * whitened
            norm_s = np.linalg.norm(path_s) / np.sqrt(1 - (1 - cs) ** (2 * age))
            h_sig = float(norm_s / chi_n < 1.4 + 2 / (dim + 1))
            path_c = (1 - cc) * path_c + h_sig * np.sqrt(cc * (2 - cc) * mueff) * step
            cov = ((1 - c1 - cmu) * cov + c1 * (np.outer(path_c, path_c) + (1 - h_sig) * cc * (2 - cc) * cov)
                   + cmu * (chosen.T * weights) @ chosen)
            sigma *= np.exp((cs / damps) * (np.linalg.norm(path_s) / chi_n - 1))
            eigenvalues, axes = np.linalg.eigh(0.5 * (cov + cov.T))
            scales = np.sqrt(np.maximum(eigenvalues, 1e-30))
            widest = sigma * scales.max()
            if widest < tol_step or widest > 2.0:
                break
        if not restarts:
            break
    if record.best_x is None:
        raise ValueError(f"max_evals = {max_evals} is below one generation of {lam} candidates")
    return OptimizeResult(
        x=record.best_x, fun=record.best_f, violation=record.best_v, feasible=record.best_v <= 0,
        nfev=record.nfev, nit=generations, nrestart=runs - 1,
    )


class _BudgetSpent(Exception):
    """Raised inside the Nelder–Mead objective when its evaluations are used."""


def nelder_mead(
    func: Callable[[np.ndarray], Any], x0: Sequence[float], bounds: Any, *, max_evals: int, step: float = 1e-3,
    penalty: float | None = None,
) -> OptimizeResult:
    """Polish ``x0`` with scipy's bounded, dimension-adapted Nelder–Mead, restarted from its own
    result until ``max_evals`` evaluations of ``func`` (as in :func:`cmaes`) are spent.

    The simplex minimises f + ``penalty`` · violation, or without ``penalty`` the value among
    feasible points (others count as +inf) from a feasible start and the violation otherwise.
    It converges in a narrow valley along an active constraint or bound, where a sampled search's
    steps shrink before its mean reaches the optimum. Each run's first simplex steps ``step`` of
    each bound's width from the best point, inwards (scipy's default steps 5 % of each coordinate's
    value, which says nothing of its range). The point returned is the best in Deb's order.
    """
    bounds = np.asarray(bounds, float)
    low, high = bounds[:, 0], bounds[:, 1]
    steps = np.diag(step * (high - low))
    record = _Record(func)
    x = np.clip(np.asarray(x0, float), low, high)
    _, start_violation = record(x[None])
    feasible_start = bool(start_violation[0] <= 0)

    def value(z: np.ndarray) -> float:
        if record.nfev >= max_evals:
            raise _BudgetSpent
        f, v = record(np.asarray(z, float)[None])
        if penalty is not None:
            return float(f[0] + penalty * v[0])
        return (float(f[0]) if v[0] <= 0 else np.inf) if feasible_start else float(v[0])

    runs = 0
    try:
        while record.nfev < max_evals:
            runs += 1
            x = record.best_x
            simplex = np.vstack([x, np.where(x + steps <= high, x + steps, x - steps)])
            local_minimize(value, x.copy(), method="Nelder-Mead", bounds=bounds,
                           options={"maxfev": max_evals - record.nfev, "xatol": 1e-12, "fatol": 0.0, "adaptive": True,
                                    "initial_simplex": simplex})
    except _BudgetSpent:
        pass
    return OptimizeResult(x=record.best_x, fun=record.best_f, violation=record.best_v, feasible=record.best_v <= 0,
                          nfev=record.nfev, nrestart=runs - 1)


def slsqp(
    func: Callable[..., Any], x0: Sequence[float], bounds: Any, *, max_evals: int, slack_margin: float = 1e-8,
    step: float = 1e-7,
) -> OptimizeResult:
    """Polish ``x0`` with scipy's SLSQP on the constraints' slacks, gradients by forward
    differences (one batch of D candidates), until it converges or ``max_evals`` are spent.

    ``func(X, slacks=True)`` returns (values (B,), violations (B,), slacks (B, C), objective
    (B,)): each slack ≥ 0 where its constraint is kept, and the objective equal to the values
    wherever they all are, but smooth across their zeros (the values without their penalties,
    whose kink there would spoil the differences). A sampled search, or a simplex, slows to a crawl where the
    optimum sits on a vertex of active constraints (f rises linearly away from it); the linearised
    constraints find that vertex in a step or two. SLSQP keeps each slack at least
    ``slack_margin``, so that its solution, kept to that tolerance only, stays feasible. The
    difference steps are ``step`` of each bound's width, inwards at the bounds. The point
    returned is the best in Deb's order of all evaluated (x0 first).
    """
    bounds = np.asarray(bounds, float)
    low, high = bounds[:, 0], bounds[:, 1]
    steps = step * (high - low)
    record = _Record(func)
    values: dict[bytes, tuple[float, np.ndarray]] = {}
    gradients: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def at(x: np.ndarray) -> tuple[float, np.ndarray]:
        key = x.tobytes()
        if key not in values:
            if record.nfev >= max_evals:
                raise _BudgetSpent
            _, _, slack, objective = record(x[None], slacks=True)
            values[key] = (float(objective[0]), slack[0] - slack_margin)
        return values[key]

    def gradient(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = x.tobytes()
        if key not in gradients:
            f0, slack0 = at(x)
            if record.nfev + len(x) > max_evals:
                raise _BudgetSpent
            h = np.where(x + steps <= high, steps, -steps)
            _, _, slack, f = record(x + np.diag(h), slacks=True)
            gradients.clear()
            gradients[key] = ((f - f0) / h, (slack - slack_margin - slack0).T / h)
        return gradients[key]

    x = np.clip(np.asarray(x0, float), low, high)
    try:
        local_minimize(lambda z: at(z)[0], x, jac=lambda z: gradient(z)[0], method="SLSQP", bounds=bounds,
                       constraints=[{"type": "ineq", "fun": lambda z: at(z)[1], "jac": lambda z: gradient(z)[1]}],
                       options={"maxiter": max_evals, "ftol": 1e-12})
    except _BudgetSpent:
        pass
    if record.best_x is None:
        raise ValueError(f"max_evals = {max_evals} is below one evaluation")
    return OptimizeResult(x=record.best_x, fun=record.best_f, violation=record.best_v, feasible=record.best_v <= 0,
                          nfev=record.nfev)


def distinct_best(
    points: np.ndarray, values: np.ndarray, violations: np.ndarray, bounds: Any, count: int,
    min_distance: float = 0.1, periods: Any = None,
) -> np.ndarray:
    """Up to ``count`` of ``points`` (B, D), best first by Deb's rules, each at least
    ``min_distance`` (a share of the bounds' widths, Euclidean) from those chosen before it.

    ``periods`` (D,), 0 where none: a coordinate with a period is measured the short way round
    its circle, so that two copies of one point a period apart count as the same."""
    bounds = np.asarray(bounds, float)
    span = bounds[:, 1] - bounds[:, 0]
    periods = np.zeros(len(span)) if periods is None else np.asarray(periods, float)
    cyclic = periods > 0

    def apart(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        step = a - b
        step[cyclic] -= periods[cyclic] * np.round(step[cyclic] / periods[cyclic])
        return step

    chosen: list[np.ndarray] = []
    for i in deb_order(np.asarray(values, float), np.asarray(violations, float)):
        if all(np.linalg.norm(apart(points[i], c) / span) >= min_distance for c in chosen):
            chosen.append(points[i])
        if len(chosen) == count:
            break
    return np.array(chosen)
