"""Planning: run the ABC optimiser on a :class:`PlanningProblem` and report the result.

This is the library entry point that the command line and the scripts share::

    arm = PlanarArm("robots/planar_2r.urdf")
    problem = PlanningProblem(arm, start=(0, -0.6096), goal=(0.6096, 0))
    result = plan(problem, max_evals=20_000, seed=0)
    result.solution.terms.f, result.feasible
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import OptimizeResult

from . import abc, abc_rules, collision, methods, optimisers, outputs, refine
from .config import DEFAULTS
from .problem import PlanningProblem, Solution, broken_constraint
from .timing_repair import stretch_timing

__all__ = ["PlanResult", "plan", "stretch_timing", "endpoints", "result_dict", "write_trajectory_csv", "MODES",
           "default_colony_size"]

MODES = ("penalty", "feasibility")

# The default method's settings (docs/METHOD.md, "The default planner"), measured by
# scripts/study_planner.py on random arms and scenes.
HYBRID_COLONY = 20  # bees in the global phase
HYBRID_GUIDANCE = 1.5  # C of the gbest-guided move
HYBRID_GLOBAL_SHARE = 0.3  # share of the budget for the bee colony
HYBRID_STARTS = 4  # distinct food sources refined one by one
HYBRID_START_DISTANCE = 0.25  # how far apart they lie at least, share of the bounds' widths
HYBRID_START_SHARE = 0.06  # share of the budget for each of them, and for each launch restart
HYBRID_LAUNCH_VELOCITIES = (True, False)  # launch restarts: the best point's via velocity kept, then zero
HYBRID_SIGMA = 0.05  # initial CMA-ES step, share of each bound's width
HYBRID_EPSILON_POWER = 3.0  # the colony's tolerance on violations shrinks as (1 − t/T)^3 ...
HYBRID_EPSILON_SHARE = 0.8  # ... to 0 at this share of its budget
REPAIR_SHARE = 0.02  # share of the budget kept for stretching the timing at the dense check
REPAIR_MIN_EVALS = 250  # but at least this (three rounds of 8 dense candidates), small budgets allowing


@dataclass(frozen=True)
class PlanResult:
    """The outcome of :func:`plan`."""

    problem: PlanningProblem
    solution: Solution
    optimizer: OptimizeResult
    mode: str
    update: str
    polish: bool | float
    seed: int | None
    colony_size: int
    max_evals: int
    limit: float
    wall_time_s: float
    method: str = "paper"
    time_scale: float = 1.0  # > 1 where the timing was stretched to keep the torque limits
    repair_nfev: int = 0  # evaluations spent on that, counted 10 per dense re-check

    @functools.cached_property
    def exact_clearance(self) -> collision.ExactClearance | None:
        """coal's clearance between the URDF's collision geometry and the obstacles over the dense
        check's samples (computed once); None without obstacles or collision geometry."""
        samples = self.solution.dense.samples
        return collision.exact_clearance(self.problem.arm, self.problem.obstacles, samples.q[0], samples.t[0])

    @functools.cached_property
    def infeasibility(self) -> tuple[dict, ...]:
        """Each constraint the plan breaks: the dense check's, and coal's where the URDF's collision
        geometry enters an obstacle (it can where the links were planned as lines)."""
        exact = self.exact_clearance
        if exact is None or exact.clearance_m > 0:
            return self.solution.infeasibility
        obstacle = self.problem.obstacles[exact.obstacle]
        where = f"obstacle {exact.obstacle + 1} ({obstacle.describe()}), {exact.link}'s collision geometry (coal)"
        return (*self.solution.infeasibility,
                broken_constraint("obstacle", where, exact.time_s, -exact.clearance_m, obstacle.size_m, "m"))

    @property
    def feasible(self) -> bool:
        """Torque and joint limits kept and every link clear of every obstacle at the dense check,
        and coal finds the URDF's collision geometry clear of them too."""
        return not self.infeasibility


def plan(
    problem: PlanningProblem,
    *,
    method: str | optimisers.Minimiser = DEFAULTS.method,
    colony_size: int | None = None,
    max_evals: int = DEFAULTS.max_evals,
    seed: int | None = DEFAULTS.seed,
    mode: str | None = None,
    update: str = "batch",
    limit: int | None = None,
    polish: bool | float = False,
    progress: Callable[[int, float], object] | None = None,
) -> PlanResult:
    """Optimise the via points and segment times of ``problem`` with the bee colony.

    Parameters
    ----------
    problem
        The planning problem.
    method
        ``"hybrid"`` (default): the bee colony with gbest-guided moves under Deb's feasibility
        rules on the problem's constraints (the swept obstacle check included) explores; CMA-ES
        refines its best distinct food sources one by one, then two launches of the best point
        (its first segment at its shortest, docs/METHOD.md §6), then the best point until the
        budget is spent; where the dense re-check then finds a torque over its limit, the same
        path is slowed down just enough. Every evaluation counts against ``max_evals``.
        ``"paper"``: the paper's plain ABC, as it is; ``"feasibility"``, ``"polish"`` and
        ``"sequential"`` are its variants of :data:`abc_traj.methods.PRESETS` (the result names
        ``"paper"`` and the variant's settings). Any name registered in :mod:`abc_traj.optimisers`
        (``"scipy DE"``, ``"CMA-ES"``, ...), or any scipy-style minimiser
        ``minimiser(func, bounds, *, max_evals, seed) -> OptimizeResult``, minimises the paper's
        penalised fitness f / f_ob. :func:`abc_traj.methods.names` lists every name.
    colony_size, max_evals, limit
        ABC settings (see :func:`abc_traj.abc.minimize`); default colony 20 for the hybrid and
        the paper's 10 for the paper's method.
    mode, update, polish
        Only for ``method="paper"``: ``mode="penalty"`` (default) minimises f as the paper does,
        ``"feasibility"`` applies Deb's rules; ``update`` and ``polish`` as in
        :func:`abc_traj.abc.minimize`.
    seed
        Seed of every random choice.
    progress
        Called after every ABC cycle and every refinement with (evaluations so far, best f).
    """
    if not callable(method):
        preset = methods.plan_arguments(method)  # a ValueError naming every method
        if len(preset) > 1 and (mode is not None or update != "batch" or polish):
            raise ValueError(f"method {method!r} is a variant of the paper's ABC already: give mode, update and "
                             "polish with method='paper'")
        method = preset.pop("method")
        mode, update, polish = preset.get("mode", mode), preset.get("update", update), preset.get("polish", polish)
    if method != "paper" and (mode not in (None, "feasibility") or update != "batch" or polish):
        raise ValueError("mode, update and polish choose variants of the paper's ABC: use them with method='paper'")
    if method not in methods.COLONY_METHODS:
        if colony_size is not None or limit is not None:
            raise ValueError("colony_size and limit are settings of the bee colony methods, 'hybrid' and 'paper'")
        return _with_minimiser(problem, method, max_evals, seed, progress)
    colony_size = colony_size or default_colony_size(method)
    started = time.perf_counter()
    if method == "hybrid":
        optimizer, x, scale, repair_nfev = _hybrid(problem, colony_size, max_evals, seed, limit, progress)
        mode = "feasibility"
    else:
        mode = mode or "penalty"
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        optimizer = abc.minimize(
            problem.evaluate if mode == "feasibility" else problem.fitness,
            problem.bounds,
            colony_size=colony_size,
            max_evals=max_evals,
            limit=limit,
            rng=seed,
            vectorized=True,
            update=update,
            callback=_reporter(progress),
            polish=polish,
        )
        x, scale, repair_nfev = optimizer.x, 1.0, 0
    wall_time = time.perf_counter() - started
    return PlanResult(
        problem=problem,
        solution=problem.decode(x),
        optimizer=optimizer,
        mode=mode,
        update=update,
        polish=polish,
        seed=seed,
        colony_size=colony_size,
        max_evals=max_evals,
        limit=optimizer.limit,
        wall_time_s=wall_time,
        method=method,
        time_scale=scale,
        repair_nfev=repair_nfev,
    )


def _with_minimiser(problem: PlanningProblem, method: str | optimisers.Minimiser, max_evals: int, seed: int | None,
                    progress: Callable[[int, float], object] | None) -> PlanResult:
    """Plan with a registered or given scipy-style minimiser on the penalised fitness."""
    minimiser = optimisers.get(method) if isinstance(method, str) else method
    record = _Recorder(lambda X: (problem.fitness(X), np.zeros(len(X))))

    def objective(X: np.ndarray) -> np.ndarray:
        f = record(np.atleast_2d(X))[0]
        if progress is not None:
            progress(record.nfev, record.best[1])
        return f

    started = time.perf_counter()
    result = minimiser(objective, problem.bounds, max_evals=max_evals, seed=seed)
    wall_time = time.perf_counter() - started
    history_f, _ = record.history()
    result.update(nfev=record.nfev, nit=result.get("nit", 0), nscout=result.get("nscout", 0),
                  polish_nfev=result.get("polish_nfev", 0), limit=result.get("limit", np.nan),
                  history_nfev=np.arange(1, record.nfev + 1), history_fun=history_f)
    name = method if isinstance(method, str) else getattr(method, "__name__", type(method).__name__)
    return PlanResult(problem=problem, solution=problem.decode(result.x), optimizer=result, mode="penalty",
                      update="", polish=False, seed=seed, colony_size=0, max_evals=max_evals, limit=result.limit,
                      wall_time_s=wall_time, method=name)


def default_colony_size(method: str) -> int:
    """Bees of the colony when none is given: the paper's 10, or the hybrid's 20."""
    return HYBRID_COLONY if method == "hybrid" else DEFAULTS.paper_colony_size


def _reporter(progress: Callable[[int, float], object] | None) -> Callable[[OptimizeResult], None] | None:
    if progress is None:
        return None
    return lambda intermediate: progress(int(intermediate.nfev), float(intermediate.fun))


class _Recorder:
    """Counts every evaluation of a vectorised (f, violation) function and keeps them in order,
    and the best point in Deb's order."""

    def __init__(self, func: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]):
        self.func = func
        self.values: list[np.ndarray] = []
        self.violations: list[np.ndarray] = []
        self.nfev = 0
        self.best: tuple[np.ndarray | None, float, float] = (None, np.inf, np.inf)

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, v = self.func(X)
        self.values.append(f)
        self.violations.append(v)
        self.nfev += len(f)
        b = int(refine.deb_order(f, v)[0])
        if self.best[0] is None or abc.deb_better(f[b], v[b], self.best[1], self.best[2]):
            self.best = (np.array(X[b], float), float(f[b]), float(v[b]))
        return f, v

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """Best value and its violation after each evaluation, in Deb's order."""
        f, v = np.concatenate(self.values), np.concatenate(self.violations)
        best_f, best_v = np.empty_like(f), np.empty_like(v)
        bf, bv = np.inf, np.inf
        for i, (fi, vi) in enumerate(zip(f.tolist(), v.tolist(), strict=True)):
            if abc_rules.better(fi, vi, bf, bv):
                bf, bv = fi, vi
            best_f[i], best_v[i] = bf, bv
        return best_f, best_v


def _hybrid(problem: PlanningProblem, colony_size: int, max_evals: int, seed: int | None, limit: int | None,
            progress: Callable[[int, float], object] | None) -> tuple[OptimizeResult, np.ndarray, float, int]:
    """The default method: explore with the bee colony, refine with CMA-ES, repair the timing."""
    seeds = np.random.SeedSequence(seed).spawn(2)
    record = _Recorder(problem.evaluate)
    repair_evals = max(int(REPAIR_SHARE * max_evals), min(REPAIR_MIN_EVALS, max_evals // 4))
    search_evals = max_evals - repair_evals
    colony_evals = max(int(HYBRID_GLOBAL_SHARE * search_evals), colony_size // 2)
    colony = abc.minimize(
        _EpsilonLevel(record, HYBRID_EPSILON_SHARE * colony_evals, HYBRID_EPSILON_POWER), problem.bounds,
        colony_size=colony_size, max_evals=colony_evals, limit=limit, rng=seeds[0], vectorized=True,
        guidance=HYBRID_GUIDANCE, callback=_reporter(progress),
    )
    rng = np.random.default_rng(seeds[1])
    # The colony kept violations less a tolerance that has run out since: rank by the true ones.
    values, violations = record(colony.population)
    best = record.best
    starts = refine.distinct_best(colony.population, values, violations, problem.bounds, HYBRID_STARTS,
                                  HYBRID_START_DISTANCE)
    per_start = int(HYBRID_START_SHARE * search_evals)

    def refine_from(x0: np.ndarray, budget: int, restarts: bool = False) -> bool:
        nonlocal best
        try:
            local = refine.cmaes(record, x0, problem.bounds, max_evals=budget, sigma0=HYBRID_SIGMA,
                                 restarts=restarts, rng=rng)
        except ValueError:  # too few evaluations left for one generation
            return False
        if abc.deb_better(local.fun, local.violation, best[1], best[2]):
            best = (local.x, local.fun, local.violation)
        if progress is not None:
            progress(record.nfev, best[1])
        return True

    refined = all(refine_from(x0, min(per_start, search_evals - record.nfev)) for x0 in starts)
    for keep_velocity in HYBRID_LAUNCH_VELOCITIES if refined else ():
        if not refine_from(_launched(problem, best[0], keep_velocity), min(per_start, search_evals - record.nfev)):
            break
    refine_from(best[0], search_evals - record.nfev, restarts=True)  # the best point, to the end
    x, scale, repair_nfev = stretch_timing(problem, best[0], max_evals - record.nfev)
    history_f, history_v = record.history()
    optimizer = OptimizeResult(
        x=x, fun=best[1], violation=best[2], feasible=best[2] <= 0, nfev=record.nfev + repair_nfev,
        nit=colony.nit, nscout=colony.nscout, limit=colony.limit, polish_nfev=record.nfev - colony.nfev,
        success=best[2] <= 0, message=f"bee colony {colony.nfev} evaluations, CMA-ES refinement "
        f"{record.nfev - colony.nfev}, timing repair {repair_nfev}",
        history_nfev=np.arange(1, record.nfev + 1), history_fun=history_f, history_violation=history_v,
    )
    return optimizer, x, scale, repair_nfev


def _launched(problem: PlanningProblem, x: np.ndarray, keep_velocity: bool) -> np.ndarray:
    """``x`` with its first via point moved onto the start and the first segment at its shortest,
    the second taking the time of both; the via velocity kept, or zero.

    The first segment starts at rest with no acceleration (docs/METHOD.md §2), so a shortest one
    that ends near the start hands the next segment a chosen acceleration: a family of motions
    on a face of the bounds that the colony seldom samples and refinements from inside do not reach.
    """
    n, mp = problem.arm.n, problem.via_points
    low, high = problem.bounds[:, 0], problem.bounds[:, 1]
    first = 2 * mp * n  # index of T1
    launched = np.array(x, float)
    launched[:n] = problem.q_start
    if not keep_velocity:
        launched[mp * n : mp * n + n] = 0.0
    launched[first + 1] += launched[first] - low[first]
    launched[first] = low[first]
    return np.clip(launched, low, high)


class _EpsilonLevel:
    """Deb's rules with a tolerance: violations up to ε count as none (Takahama and Sakai's
    ε-constrained method). ε starts at the violation of the best fifth of the first batch and
    shrinks as (1 − t/T)^power to 0 after T evaluations, so the colony can cross thin infeasible
    walls between basins early and ends under the plain rules."""

    def __init__(self, func: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], evals: float, power: float):
        self.func, self.evals, self.power = func, evals, power
        self.nfev, self.epsilon0 = 0, None

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, v = self.func(X)
        if self.epsilon0 is None:
            self.epsilon0 = float(np.quantile(v, 0.2, method="higher"))
        epsilon = self.epsilon0 * max(0.0, 1.0 - self.nfev / self.evals) ** self.power
        self.nfev += len(f)
        return f, np.maximum(v - epsilon, 0.0)


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _history_steps(nfev: np.ndarray, best: np.ndarray) -> tuple[list[int], list[float]]:
    """Keep the evaluations where the best value changed, and the last one."""
    changed = np.flatnonzero(np.diff(best, prepend=np.inf) != 0)
    keep = np.union1d(changed, [len(best) - 1])
    return nfev[keep].astype(int).tolist(), best[keep].astype(float).tolist()


def endpoints(result: PlanResult) -> tuple[list[float], list[float]]:
    """Start and goal tip points (plane, m), also when they were given as joint angles."""
    problem, arm = result.problem, result.problem.arm
    start = problem.start_point if problem.start_point is not None else arm.tip_position(problem.q_start)
    goal = problem.goal_point if problem.goal_point is not None else arm.tip_position(result.solution.q_goal)
    return [float(v) for v in start], [float(v) for v in goal]


def result_dict(result: PlanResult) -> dict:
    """The result.json document for a plan result (dense samples included)."""
    problem, solution, arm = result.problem, result.solution, result.problem.arm
    dense = solution.dense
    terms = solution.terms
    nfev, best = _history_steps(result.optimizer.history_nfev, result.optimizer.history_fun)
    start, goal = endpoints(result)
    return {
        "robot": {
            "urdf": str(arm.urdf_path),
            "joints": arm.joint_names,
            "tip": arm.tip_name,
            "tip_from_geometry": arm.tip_from_geometry,
            "plane": arm.plane.as_dict(),
        },
        "scenario": {
            "start": start,
            "goal": goal,
            "obstacles": [c.as_dict() for c in problem.obstacles],
            "margin_m": problem.margin_m,
            "link_radius": problem.link_radius,
            "link_radii_m": problem.link_radii_m.tolist(),
            "joint_margin_rad": problem.joint_margin_rad,
            "weights": list(problem.weights),
            "term_weights": dict(problem.term_weights),
            "torque_limits": [_finite_or_none(v) for v in problem.torque_limits_Nm],
            "gravity": arm.gravity.tolist(),
            "via_points": problem.via_points,
            "samples_per_segment": problem.samples_per_segment,
            "mode": result.mode,
        },
        "optimizer": {
            "name": "abc",
            "method": result.method,
            "time_scale": result.time_scale,
            "repair_nfev": result.repair_nfev,
            "update": result.update,
            "polish": result.polish,
            "polish_nfev": int(result.optimizer.polish_nfev),
            "colony_size": result.colony_size,
            "max_evals": result.max_evals,
            "limit": _finite_or_none(result.limit),
            "seed": result.seed,
            "nfev": int(result.optimizer.nfev),
            "nit": int(result.optimizer.nit),
            "wall_time_s": result.wall_time_s,
        },
        "solution": {
            "x": solution.x.tolist(),
            "names": problem.names,
            "q_start": solution.q_start.tolist(),
            "q_goal": solution.q_goal.tolist(),
            "via_q": solution.via_q.tolist(),
            "via_qd": solution.via_qd.tolist(),
            "segment_times": solution.segment_times_s.tolist(),
            "z": solution.z.tolist(),
        },
        "fitness": {
            "f": terms.f,
            "f_f": terms.f_f,
            **terms.values,  # f_ot, f_q, f_c, t_T and any other term with a weight
            "f_ob": terms.f_ob,
            "penetration": terms.penetration_m,
            "min_clearance": _finite_or_none(solution.min_clearance_m),
            "swept_clearance": _finite_or_none(solution.swept_clearance_m),
            "exact_clearance": None if result.exact_clearance is None else result.exact_clearance.as_dict(),
            "peak_torque": solution.peak_torque_Nm.tolist(),
            "feasible": result.feasible,
            "infeasibility": [dict(item) for item in result.infeasibility],
        },
        "samples": {
            "t": dense.samples.t[0].tolist(),
            "q": dense.samples.q[0].tolist(),
            "qd": dense.samples.qd[0].tolist(),
            "qdd": dense.samples.qdd[0].tolist(),
            "tau": dense.tau_Nm[0].tolist(),
            "tip": dense.chain_m[0, :, -1].tolist(),
        },
        "history": {"nfev": nfev, "best_f": best},
    }


def write_trajectory_csv(solution: Solution, joint_names: list[str], path: Path) -> Path:
    """Dense samples as CSV: t, q, q̇, q̈, τ per joint, tip x y (SI units in the header)."""
    dense = solution.dense
    return outputs.write_samples_csv(path, joint_names, dense.samples.t[0], dense.samples.q[0], dense.samples.qd[0],
                                     dense.samples.qdd[0], dense.tau_Nm[0], dense.chain_m[0, :, -1])
