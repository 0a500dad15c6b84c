"""The paper's experiments over many seeds, optimisers side by side, and best-known optima.

Everything here is deterministic given the seeds: each run is an independent task
(case, optimiser, seed, budget) whose result does not depend on which worker runs it or when,
so the runs go through the Dask engine of :mod:`abc_traj.batch.dask_engine`, on this machine or a cluster.
``scripts/reproduce_paper.py`` drives it and writes ``docs/RESULTS.md``.
"""

from __future__ import annotations

import functools
import importlib
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution
from scipy.optimize import minimize as local_minimize

from abc_traj.batch.dask_engine import map_tasks
from abc_traj.model.robot import PlanarArm
from abc_traj.optimize import registry as optimisers
from abc_traj.planning import methods
from abc_traj.planning.hybrid import HybridSettings
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem, Solution

from .random_scenes import random_scene

__all__ = [
    "Case",
    "CASES",
    "DEFAULT_OPTIMISER",
    "OPTIMISERS",
    "PAPER_TABLE_1",
    "RunRecord",
    "problem_of",
    "random_cases",
    "run_task",
    "run_tasks",
    "best_known",
    "hybrid_variant",
    "CHECKPOINTS",
]

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
OBSTACLE = (0.30, -0.30, 0.05)  # docs/METHOD.md §7: the paper gives no position; ours for both arms


@dataclass(frozen=True)
class Case:
    """One planning case of docs/METHOD.md §7."""

    name: str
    urdf: str  # file name in robots/
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...] = ()

    @property
    def label(self) -> str:
        return f"{self.name} ({'obstacle' if self.obstacles else 'free'})"

    def problem(self, arm: PlanarArm | None = None) -> PlanningProblem:
        """The paper's problem: weights 1 2 2 1, K = 50, margin 0.01 m, one via point, links as
        lines (the margin stands for their thickness), no velocity limits."""
        arm = arm or _arm(self.urdf)
        return PlanningProblem(arm, self.start, self.goal, obstacles=self.obstacles, link_radius="none",
                               velocity_limits_rad_s="none")


CASES = {
    "2R free": Case("2R", "planar_2r.urdf", (0.0, -0.6096), (0.6096, 0.0)),
    "2R obstacle": Case("2R", "planar_2r.urdf", (0.0, -0.6096), (0.6096, 0.0), (OBSTACLE,)),
    "3R free": Case("3R human arm", "planar_3r_human_arm.urdf", (0.0, -0.76), (0.76, 0.0)),
    "3R obstacle": Case("3R human arm", "planar_3r_human_arm.urdf", (0.0, -0.76), (0.76, 0.0), (OBSTACLE,)),
}

# The paper's Table 1 (its 2-link arm; see docs/METHOD.md §7 for why it cannot be matched exactly).
PAPER_TABLE_1 = {
    "free": {"t_T": 2.0106, "f_q": 1.5776, "f_c": 3.1403, "f": 11.2367},
    "obstacle": {"t_T": 2.1078, "f_q": 6.6167, "f_c": 3.2623, "f": 16.4495},
}

# Optimisers compared at equal budget. The paper's ABC and its variants: keyword arguments of
# plan(), from the methods' presets; a "limit_factor" sets the scout limit to that many times SN·D.
_PRESETS = methods.PRESETS
ABC_VARIANTS = {
    "ABC batch, penalty (paper)": _PRESETS["paper"],
    "ABC sequential, penalty": _PRESETS["sequential"],
    "ABC batch, feasibility": _PRESETS["feasibility"],
    "ABC sequential, feasibility": {**_PRESETS["sequential"], **_PRESETS["feasibility"]},
    "ABC batch, penalty, limit 4·SN·D": {**_PRESETS["paper"], "limit_factor": 4},
    "ABC batch, penalty + polish": _PRESETS["polish"],
    "ABC batch, feasibility + polish": {**_PRESETS["feasibility"], **_PRESETS["polish"]},
}
DEFAULT_OPTIMISER = "hybrid (default)"
_COLONY_RUNS = {DEFAULT_OPTIMISER: _PRESETS["hybrid"], **ABC_VARIANTS}
PEERS = tuple(name for name in optimisers.names() if name != "ABC")  # our ABC is in ABC_VARIANTS
OPTIMISERS = (DEFAULT_OPTIMISER,) + tuple(ABC_VARIANTS) + PEERS
PAPER_OPTIMISER = "ABC batch, penalty (paper)"
POLISHED_OPTIMISER = "ABC batch, penalty + polish"

CHECKPOINTS = 200  # points of each convergence history kept
_VARIANT = "hybrid ["  # label of the default planner with other settings: "hybrid [starts=6]"


def hybrid_variant(settings: str) -> str:
    """The optimiser label of the default planner with ``settings`` (in the form of
    :meth:`HybridSettings.parse`; a ValueError if they are not settings)."""
    label = HybridSettings.parse(settings).label()
    return f"{_VARIANT}{label}]" if label else DEFAULT_OPTIMISER


def _colony_arguments(optimiser: str) -> dict | None:
    """plan()'s arguments of a bee-colony optimiser label, or None for another optimiser."""
    if optimiser.startswith(_VARIANT) and optimiser.endswith("]"):
        return {"method": "hybrid", "settings": HybridSettings.parse(optimiser[len(_VARIANT):-1])}
    return dict(_COLONY_RUNS[optimiser]) if optimiser in _COLONY_RUNS else None


@dataclass
class RunRecord:
    """What one run leaves behind (small enough to send between processes)."""

    case: str
    optimiser: str
    seed: int
    x: np.ndarray
    f: float
    terms: dict
    feasible: bool
    min_clearance_m: float
    torque_excess_Nm: float  # largest excess of a peak torque over its limit, dense check (0 if none)
    nfev: int
    history_f: np.ndarray  # best f after each of CHECKPOINTS equal steps of the budget
    wall_time_s: float
    extra: dict = field(default_factory=dict)


@functools.cache
def _arm(urdf: str) -> PlanarArm:
    # One RNEA thread: runs share the cores, one per worker process.
    return PlanarArm(ROBOTS / urdf, num_threads=1)


RANDOM_PREFIX = "random "


def random_cases(count: int, seed: int = 0) -> list[str]:
    """Names of ``count`` random scenes (see :mod:`abc_traj_studies.random_scenes`), from one seed."""
    return [f"{RANDOM_PREFIX}{int(s)}" for s in np.random.SeedSequence(seed).generate_state(count)]


@functools.cache
def _scene_folder() -> Path:
    return Path(tempfile.mkdtemp(prefix="abc-traj-scenes-"))


@functools.cache
def problem_of(case: str) -> PlanningProblem:
    """The planning problem of a case in :data:`CASES` or of a :func:`random_cases` name,
    built once per process."""
    if case.startswith(RANDOM_PREFIX):
        return random_scene(int(case.removeprefix(RANDOM_PREFIX)), _scene_folder()).problem()
    return CASES[case].problem()


class _Recorder:
    """A vectorised penalty objective that counts rows and keeps the best f after each one, and
    the best point; past ``deadline_s`` (a ``time.perf_counter()`` value) it raises TimeUp."""

    def __init__(self, problem: PlanningProblem, budget: int, deadline_s: float | None = None):
        self.problem = problem
        self.best = np.full(budget, np.nan)
        self.count = 0
        self.best_value, self.best_x = np.inf, None
        self.deadline_s = deadline_s

    def __call__(self, X: np.ndarray) -> np.ndarray:
        if self.deadline_s is not None and self.best_x is not None and time.perf_counter() > self.deadline_s:
            raise optimisers.TimeUp
        X = np.atleast_2d(X)
        take = min(len(X), len(self.best) - self.count)
        f = self.problem.fitness(X)
        run = np.minimum.accumulate(np.concatenate([[self.best_value], f]))[1:]
        self.best[self.count : self.count + take] = run[:take]
        if f.min() < self.best_value:
            self.best_value, self.best_x = float(f.min()), np.array(X[int(f.argmin())], float)
        self.count += len(X)
        return f


def _checkpoints(best_per_eval: np.ndarray, budget: int) -> np.ndarray:
    at = np.linspace(budget / CHECKPOINTS, budget, CHECKPOINTS).astype(int) - 1
    filled = np.asarray(best_per_eval, float)
    if len(filled) < budget:  # an optimiser that stopped early keeps its last value
        filled = np.concatenate([filled, np.full(budget - len(filled), filled[-1])])
    return filled[at]


def _run_peer(name: str, problem: PlanningProblem, seed: int, budget: int,
              time_limit_s: float | None = None) -> tuple[np.ndarray, _Recorder]:
    """A registered optimiser (:mod:`abc_traj.optimize.registry`) on the penalty objective, stopped
    with its best point so far where ``time_limit_s`` is up."""
    deadline = None if time_limit_s is None else time.perf_counter() + time_limit_s
    recorder = _Recorder(problem, budget, deadline)
    try:
        x = optimisers.get(name)(recorder, problem.bounds, max_evals=budget, seed=seed).x
    except optimisers.TimeUp:
        x = recorder.best_x
    return np.asarray(x, float), recorder


PEER_OBJECTIVES = ("paper", "constrained")  # what the other optimisers minimise in a run (see run_task)


def run_task(task: tuple) -> RunRecord:
    """One run: (case, optimiser, seed, budget[, time limit in s or None[, peer objective]])
    → :class:`RunRecord`. With a time limit the budget is a cap that the time is meant to reach first.
    An optimiser other than the bee colonies minimises the paper's penalised fitness f (peer objective
    ``"paper"``, the default: the paper's comparison) or, with ``"constrained"``, what ``plan()``
    gives it, ``PlanningProblem.constrained_fitness``, which counts every constraint."""
    case, optimiser, seed, budget = task[:4]
    time_limit_s = task[4] if len(task) > 4 else None
    objective = task[5] if len(task) > 5 else "paper"
    if objective not in PEER_OBJECTIVES:
        raise ValueError(f"the peer objective is one of {PEER_OBJECTIVES}, not {objective!r}")
    problem = problem_of(case)
    if optimiser in optimisers.names() and optimisers.requirement(optimiser):
        importlib.import_module(optimisers.requirement(optimiser))  # once per process, not in the run's time
    started = time.perf_counter()
    extra = {}
    arguments = _colony_arguments(optimiser)
    if arguments is None and objective == "constrained":
        arguments = {"method": optimiser}
    if arguments is not None:
        limit_factor = arguments.pop("limit_factor", None)
        limit = None if limit_factor is None else limit_factor * 5 * problem.dim
        result = plan(problem, max_evals=budget, seed=seed, limit=limit, time_limit_s=time_limit_s, **arguments)
        x, nfev = result.solution.x, int(result.optimizer.nfev)
        history = result.optimizer.history_fun
        extra = {"nscout": int(result.optimizer.nscout), "polish_nfev": int(result.optimizer.polish_nfev)}
        solution = result.solution
    else:
        x, recorder = _run_peer(optimiser, problem, seed, budget, time_limit_s)
        nfev, history = recorder.count, recorder.best[: min(recorder.count, budget)]
        solution = problem.decode(x)
    wall = time.perf_counter() - started
    terms = solution.terms
    excess = np.nan_to_num(solution.peak_torque_Nm - problem.torque_limits_Nm, nan=0.0)
    return RunRecord(
        case=case, optimiser=optimiser, seed=seed, x=np.asarray(x, float), f=terms.f,
        terms={"f": terms.f, "f_f": terms.f_f, **terms.values, "f_ob": terms.f_ob},
        feasible=solution.feasible, min_clearance_m=solution.min_clearance_m,
        torque_excess_Nm=float(max(0.0, excess.max())), nfev=nfev,
        history_f=_checkpoints(history, budget), wall_time_s=wall, extra=extra,
    )


def run_tasks(
    tasks: Sequence[tuple],
    processes: int,
    progress: Callable[[RunRecord], object] | None = None,
    scheduler: str | None = None,
) -> list[RunRecord]:
    """Run tasks on Dask (an embedded cluster of ``processes`` workers, or the cluster at
    ``scheduler``); results come back in task order."""
    records: list[RunRecord | None] = [None] * len(tasks)
    for i, record, error in map_tasks(run_task, tasks, scheduler=scheduler, workers=processes):
        if error is not None:
            raise error
        records[i] = record
        if progress:
            progress(record)
    return records


# --------------------------------------------------------------------------- best known
@dataclass(frozen=True)
class BestKnown:
    case: str
    x: np.ndarray
    f: float
    feasible: bool
    how: str
    origin: str  # "DE" or the run whose end, polished, led to the best point
    nfev: int


def _nelder_mead(problem: PlanningProblem, x0: np.ndarray, maxfev: int) -> tuple[np.ndarray, float, int]:
    """Bounded Nelder–Mead restarted from its own result until it stops improving."""
    f = lambda x: float(problem.fitness(x)[0])  # noqa: E731
    x, value, used = np.asarray(x0, float), f(x0), 1
    for _ in range(5):
        result = local_minimize(f, x, method="Nelder-Mead", bounds=problem.bounds,
                                options={"maxfev": maxfev, "xatol": 1e-12, "fatol": 1e-14})
        used += result.nfev
        if result.fun >= value - 1e-12:
            break
        x, value = result.x, float(result.fun)
    return x, value, used


def best_known_task(task: tuple[str, int, int, int, tuple[tuple[str, np.ndarray], ...]]) -> BestKnown:
    """Large-effort search for one case: DE restarts, then Nelder–Mead from the best points.

    task = (case, DE generations, DE restarts, evaluations per Nelder–Mead restart, starting
    points from the runs as (label, x) pairs; the label names the run in ``origin``).
    """
    case, generations, restarts, local_evals, starts = task
    problem = problem_of(case)
    candidates, nfev = [], 0
    for seed in range(restarts):
        result = differential_evolution(
            lambda X: problem.fitness(X.T), problem.bounds, popsize=20, maxiter=generations, tol=1e-12,
            polish=False, rng=1000 + seed, vectorized=True, updating="deferred",
        )
        nfev += result.nfev * 20 * problem.dim  # scipy counts vectorised calls; rows are what cost
        candidates.append(("DE", result.x))
    candidates += list(starts)
    best = None
    for origin, x0 in candidates:
        x, value, used = _nelder_mead(problem, x0, local_evals)
        nfev += used
        if best is None or value < best[2]:
            best = (origin, x, value)
    origin, x, value = best
    solution = problem.decode(x)
    how = (
        f"scipy differential_evolution ({restarts} restarts, 20·D members, up to {generations} "
        "generations) and the best runs, each then polished by restarted bounded Nelder–Mead"
    )
    return BestKnown(case, x, float(solution.terms.f), solution.feasible, how, origin, nfev)


def best_known(
    cases: Iterable[str],
    starts: dict[str, list[tuple[str, np.ndarray]]],
    generations: int,
    restarts: int,
    processes: int,
    local_evals: int = 4_000,
    scheduler: str | None = None,
) -> dict[str, BestKnown]:
    """:func:`best_known_task` for several cases, in parallel on Dask (as :func:`run_tasks`)."""
    tasks = [(c, generations, restarts, local_evals, tuple(starts.get(c, ()))) for c in cases]
    found: list[BestKnown | None] = [None] * len(tasks)
    for i, best, error in map_tasks(best_known_task, tasks, scheduler=scheduler, workers=processes):
        if error is not None:
            raise error
        found[i] = best
    return {b.case: b for b in found}


def solution_of(record: RunRecord) -> Solution:
    """Decode a run's final point again (in this process) for figures and checks."""
    return problem_of(record.case).decode(record.x)


def brute_force_collision_free(record: RunRecord, points_per_link: int = 50) -> bool:
    """Independent check of a run: every link, densely sampled in space and time, misses every
    true obstacle (a point-inside test, not the segment distance code)."""
    solution = solution_of(record)
    problem = problem_of(record.case)
    chain = solution.dense.chain_m[0]  # (N, n + 1, 2)
    s = np.linspace(0.0, 1.0, points_per_link)[:, None, None, None]
    points = chain[None, :, :-1] + s * (chain[None, :, 1:] - chain[None, :, :-1])
    for c in problem.obstacles:
        if np.any(c.contains(points)):
            return False
    return True


def cpu_count() -> int:
    return os.cpu_count() or 1
