"""One registry of the optimisers that can plan, each a scipy-style minimiser.

A minimiser is called as ``minimiser(func, bounds, *, max_evals, seed) -> OptimizeResult`` with
``func`` vectorised, (B, D) → (B,) values to minimise, ``bounds`` (D, 2), and returns at least
``x``, ``fun`` and ``nfev``. :func:`abc_traj.planning.planner.plan` takes a registered name or any such
callable (``method=``); :mod:`abc_traj_studies.experiments` and ``scripts/bench.py`` use the same entries,
so every adapter is written once. Like :mod:`abc_traj.optimize.abc`, nothing here knows about robots.

Optional dependencies (``cma``, ``niapy``, ``nevergrad``, ``pygmo``: the ``bench`` extra) are
imported when an entry is called; :func:`available` lists the names whose dependencies are installed.

An objective may raise :class:`TimeUp` when its time budget is spent; the entries that call it from
foreign code (pygmo's C++) stop there too, so that the exception reaches the caller.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.optimize import OptimizeResult, differential_evolution

from .abc import DEFAULT_COLONY_SIZE
from .abc import minimize as abc_minimize

__all__ = ["Minimiser", "TimeUp", "register", "get", "names", "available", "requirement"]

Minimiser = Callable[..., OptimizeResult]


class TimeUp(Exception):
    """An objective's time budget is spent: the optimisation stops with the best point so far."""

_REGISTRY: dict[str, tuple[Minimiser, str | None]] = {}


def register(name: str, requires: str | None = None) -> Callable[[Minimiser], Minimiser]:
    """Decorator: register a minimiser under ``name``; ``requires`` names an optional module."""

    def add(minimiser: Minimiser) -> Minimiser:
        if name in _REGISTRY:
            raise ValueError(f"an optimiser named {name!r} is already registered")
        _REGISTRY[name] = (minimiser, requires)
        return minimiser

    return add


def get(name: str) -> Minimiser:
    """The minimiser registered as ``name``."""
    if name not in _REGISTRY:
        raise KeyError(f"no optimiser named {name!r}; registered: {', '.join(names())}")
    return _REGISTRY[name][0]


def names() -> list[str]:
    """Every registered name."""
    return list(_REGISTRY)


def available() -> list[str]:
    """The registered names whose optional dependencies are installed."""
    return [n for n, (_, module) in _REGISTRY.items() if module is None or importlib.util.find_spec(module)]


def requirement(name: str) -> str | None:
    """The optional module the minimiser registered as ``name`` needs, or None."""
    get(name)  # a KeyError naming the registered ones
    return _REGISTRY[name][1]


@register("ABC")
def bee_colony(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
               **options: Any) -> OptimizeResult:
    """Our bee colony (:func:`abc_traj.optimize.abc.minimize`, vectorised); ``options`` go to it."""
    return abc_minimize(func, bounds, max_evals=max_evals, rng=seed, vectorized=True, **options)


@register("scipy DE")
def scipy_de(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
             popsize: int = 5) -> OptimizeResult:
    """scipy's differential evolution: ``popsize``·D members (Latin hypercube), as many generations
    as the budget allows, no final polish, vectorised with deferred updating."""
    bounds = np.asarray(bounds, float)
    members = popsize * len(bounds)
    return differential_evolution(
        lambda X: func(X.T), bounds, popsize=popsize, maxiter=max_evals // members - 1, tol=0.0, polish=False,
        rng=seed, vectorized=True, updating="deferred", init="latinhypercube",
    )


@register("CMA-ES", requires="cma")
def cma_es(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
           sigma0: float = 0.3) -> OptimizeResult:
    """pycma on the unit box of the bounds, step ``sigma0``, restarted with a doubled population
    (IPOP) until the budget is spent; the best point of all restarts."""
    import cma

    bounds = np.asarray(bounds, float)
    low, span = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    rng = np.random.default_rng(seed)
    best_x, best_f, used, popsize = None, np.inf, 0, None
    while used < max_evals:
        options = {"bounds": [0.0, 1.0], "seed": int(rng.integers(1, 2**31)), "verbose": -9,
                   "tolfun": 1e-12, "tolx": 1e-12}
        if popsize:
            options["popsize"] = popsize
        es = cma.CMAEvolutionStrategy(rng.uniform(0.0, 1.0, len(low)), sigma0, options)
        while not es.stop() and used < max_evals:
            Z = np.clip(np.array(es.ask()), 0.0, 1.0)[: max_evals - used]
            f = func(low + span * Z)
            used += len(Z)
            if f.min() < best_f:
                best_f, best_x = float(f.min()), low + span * Z[int(f.argmin())]
            if len(Z) < es.popsize:
                break
            es.tell(list(Z), f.tolist())
        popsize = 2 * es.popsize
    return OptimizeResult(x=best_x, fun=best_f, nfev=used, success=best_x is not None)


@register("random search")
def random_search(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
                  batch: int = 1000) -> OptimizeResult:
    """Uniform samples in the bounds, ``batch`` per call; the best of them."""
    bounds = np.asarray(bounds, float)
    rng = np.random.default_rng(seed)
    best_x, best_f = None, np.inf
    for start in range(0, max_evals, batch):
        X = rng.uniform(*bounds.T, (min(batch, max_evals - start), len(bounds)))
        f = func(X)
        if f.min() < best_f:
            best_f, best_x = float(f.min()), X[int(f.argmin())]
    return OptimizeResult(x=best_x, fun=best_f, nfev=max_evals, success=best_x is not None)


@register("niapy ABC", requires="niapy")
def niapy_abc(func: Callable[[np.ndarray], Any], bounds: Any, *, max_evals: int, seed: int | None,
              colony_size: int = DEFAULT_COLONY_SIZE, limit: int | None = None,
              vectorized: bool = True) -> OptimizeResult:
    """niapy's ArtificialBeeColonyAlgorithm: one point per call (niapy's convention); ``func``
    is called on a (1, D) batch, or on the point itself with ``vectorized=False``. Default
    ``limit`` SN·D, SN = colony_size / 2, as for our colony."""
    from niapy.algorithms.basic import ArtificialBeeColonyAlgorithm
    from niapy.problems import Problem
    from niapy.task import Task

    bounds = np.asarray(bounds, float)

    class _Objective(Problem):
        def __init__(self) -> None:
            super().__init__(dimension=len(bounds), lower=bounds[:, 0], upper=bounds[:, 1])

        def _evaluate(self, x: np.ndarray) -> float:
            return float(func(x[None, :])[0]) if vectorized else float(func(x))

    task = Task(problem=_Objective(), max_evals=max_evals)
    limit = colony_size // 2 * len(bounds) if limit is None else limit
    best_x, best_f = ArtificialBeeColonyAlgorithm(population_size=colony_size, limit=limit, seed=seed).run(task)
    return OptimizeResult(x=np.asarray(best_x, float), fun=float(best_f), nfev=int(task.evals), success=True)


@register("NGOptBase", requires="nevergrad")
def nevergrad_ngopt(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
                    workers: int = 20) -> OptimizeResult:
    """nevergrad's NGOptBase, its own choice of algorithm for the budget and dimension, asked for
    ``workers`` points at a time (one vectorised call each). Not NGOpt itself: in nevergrad 1.0.12
    NGOpt picks its MetaModel here, which fails under NumPy 2 (``float()`` of a one-element array)."""
    import warnings

    import nevergrad as ng

    bounds = np.asarray(bounds, float)
    parametrization = ng.p.Array(shape=(len(bounds),), lower=bounds[:, 0], upper=bounds[:, 1])
    parametrization.random_state = np.random.RandomState(np.random.SeedSequence(seed).generate_state(1)[0])
    optimizer = ng.optimizers.NGOptBase(parametrization=parametrization, budget=max_evals, num_workers=workers)
    best_x, best_f, used = None, np.inf, 0
    with warnings.catch_warnings():  # its CMA warns on every tell of points asked in a batch
        warnings.simplefilter("ignore")
        while used < max_evals:
            candidates = [optimizer.ask() for _ in range(min(workers, max_evals - used))]
            X = np.array([c.value for c in candidates])
            f = func(X)
            used += len(X)
            for candidate, value in zip(candidates, f.tolist(), strict=True):
                optimizer.tell(candidate, value)
            if f.min() < best_f:
                best_f, best_x = float(f.min()), X[int(f.argmin())]
    return OptimizeResult(x=best_x, fun=best_f, nfev=used, success=best_x is not None)


def _pygmo(algorithm: Callable[[int, int], Any], func: Callable[[np.ndarray], np.ndarray], bounds: Any,
           max_evals: int, seed: int | None, population: int, evals_per_generation: int,
           generations_per_call: int) -> OptimizeResult:
    """Evolve a pygmo population of ``population`` with ``algorithm(generations, seed)``, a few
    generations per call, within ``max_evals``. pygmo calls the objective one point at a time from
    C++: a :class:`TimeUp` there ends the call quickly (the rest of its points cost nothing) and is
    raised again here."""
    import pygmo as pg

    bounds = np.asarray(bounds, float)
    stopped: list[TimeUp] = []

    class _Problem:
        def fitness(self, x: np.ndarray) -> list[float]:
            if stopped:
                return [np.inf]
            try:
                return [float(func(np.asarray(x, float)[None, :])[0])]
            except TimeUp as exc:
                stopped.append(exc)
                return [np.inf]

        def get_bounds(self) -> tuple[np.ndarray, np.ndarray]:
            return bounds[:, 0], bounds[:, 1]

    seeds = np.random.SeedSequence(seed).generate_state(2)
    problem = pg.problem(_Problem())
    pop = pg.population(problem, size=population, seed=int(seeds[0]))
    generations = max((max_evals - population) // evals_per_generation, 1)
    evolve = pg.algorithm(algorithm(generations_per_call, int(seeds[1])))
    done = 0
    while done < generations and not stopped:
        step = min(generations_per_call, generations - done)
        if step != generations_per_call:
            evolve = pg.algorithm(algorithm(step, int(seeds[1]) + done))
        pop = evolve.evolve(pop)
        done += step
    if stopped:
        raise stopped[0]
    return OptimizeResult(x=np.asarray(pop.champion_x, float), fun=float(pop.champion_f[0]),
                          nfev=int(pop.problem.get_fevals()), success=True)


@register("pygmo sade", requires="pygmo")
def pygmo_sade(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
               population: int = 20) -> OptimizeResult:
    """pygmo's self-adaptive differential evolution (jDE variant 2, its default), with its F and
    CR kept between calls and no early stop (it spends the budget as the others do)."""
    import pygmo as pg

    def sade(generations: int, seed: int) -> Any:
        return pg.sade(gen=generations, seed=seed, memory=True, ftol=0.0, xtol=0.0)

    return _pygmo(sade, func, bounds, max_evals, seed, population, population, 10)


@register("pygmo ABC", requires="pygmo")
def pygmo_bee_colony(func: Callable[[np.ndarray], np.ndarray], bounds: Any, *, max_evals: int, seed: int | None,
                     population: int = 20, limit: int = 20) -> OptimizeResult:
    """pygmo's artificial bee colony (employed and onlooker bees: two evaluations per food source
    and generation)."""
    import pygmo as pg

    return _pygmo(lambda gen, s: pg.bee_colony(gen=gen, limit=limit, seed=s), func, bounds, max_evals, seed,
                  population, 2 * population, 50)
