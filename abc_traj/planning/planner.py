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
from threadpoolctl import threadpool_limits

from ..config import DEFAULTS
from ..io import outputs
from ..motion import collision
from ..optimize import abc
from ..optimize import registry as optimisers
from ..optimize.registry import TimeUp
from . import hybrid, methods
from .hybrid import REPAIR_MIN_EVALS, REPAIR_SHARE, HybridSettings, Recorder
from .problem import PlanningProblem, Solution
from .timing_repair import stretch_timing

__all__ = ["PlanResult", "plan", "HybridSettings", "REPAIR_SHARE", "REPAIR_MIN_EVALS", "stretch_timing", "endpoints",
           "result_dict", "write_trajectory_csv", "MODES", "default_colony_size", "finite_or_none"]

MODES = ("penalty", "feasibility")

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
    time_limit_s: float | None = None  # the search's time budget, if one was given
    stopped_by_time: bool = False  # the search stopped when that time was up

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
        return self.solution.infeasibility + (() if exact is None else exact.broken(self.problem.obstacles))

    @property
    def feasible(self) -> bool:
        """Torque and joint limits kept and every link clear of every obstacle at the dense check,
        and coal finds the URDF's collision geometry clear of them too."""
        return not self.infeasibility


def _one_blas_thread(function: Callable) -> Callable:
    """Run ``function`` with one BLAS thread. OpenBLAS splits larger products (the polish's least
    squares over every sample's slack) across its threads in a way that changes their rounding, so
    a plan's last bits depended on OMP_NUM_THREADS (which Dask's workers set to 1); with one
    thread a plan is the same bits under any thread setting. Its products are small: no loss."""

    @functools.wraps(function)
    def one_thread(*args, **kwargs):
        with threadpool_limits(limits=1, user_api="blas"):
            return function(*args, **kwargs)

    return one_thread


@_one_blas_thread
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
    settings: HybridSettings | None = None,
    time_limit_s: float | None = None,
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
        (its first segment at its shortest, docs/METHOD.md §6); 60 % of the budget
        does the same on that launch face; the rest of both goes to refining the better search's
        best point, restarted with a growing population (IPOP) while a restart has room to run, then
        polished by snaps onto a first segment that waits, SLSQP on the constraints' slacks and
        Nelder–Mead; where the dense re-check then
        finds a torque over its limit, the same path is slowed down just enough. Every
        evaluation counts against ``max_evals``.
        ``"paper"``: the paper's plain ABC, as it is; ``"feasibility"``, ``"polish"`` and
        ``"sequential"`` are its variants of :data:`abc_traj.planning.methods.PRESETS` (the result names
        ``"paper"`` and the variant's settings). Any name registered in :mod:`abc_traj.optimize.registry`
        (``"scipy DE"``, ``"CMA-ES"``, ...), or any scipy-style minimiser
        ``minimiser(func, bounds, *, max_evals, seed) -> OptimizeResult``, minimises
        :meth:`PlanningProblem.constrained_fitness`, the paper's penalised fitness times
        1 + 1000 · violation; the plan is the best point it evaluated in Deb's order, its timing
        repaired as the default's is (from the same 2 % of the budget).
        :func:`abc_traj.planning.methods.names` lists every name.
    colony_size, max_evals, limit
        ABC settings (see :func:`abc_traj.optimize.abc.minimize`); default colony 20 for the hybrid and
        the paper's 10 for the paper's method.
    mode, update, polish
        Only for ``method="paper"``: ``mode="penalty"`` (default) minimises f as the paper does,
        ``"feasibility"`` applies Deb's rules; ``update`` and ``polish`` as in
        :func:`abc_traj.optimize.abc.minimize`.
    seed
        Seed of every random choice.
    progress
        Called after every ABC cycle and every refinement with (evaluations so far, best feasible
        f so far, or NaN while no feasible point is known), so that what it shows never rises.
    settings
        Only for ``method="hybrid"``: its settings (default :data:`abc_traj.planning.hybrid.HYBRID`).
    time_limit_s
        A budget in seconds beside ``max_evals``: the search stops when either is spent, with the
        best plan found so far (the timing repair, the dense check and coal's check follow). The
        hybrid sizes its stages to the evaluations that fit in the time; the other methods stop
        where it is up.
    """
    if time_limit_s is not None and not (math.isfinite(time_limit_s) and time_limit_s > 0):
        raise ValueError(f"the time limit must be a positive number of seconds, got {time_limit_s!r}")
    if not callable(method):
        preset = methods.plan_arguments(method)  # a ValueError naming every method
        if len(preset) > 1 and (mode is not None or update != "batch" or polish):
            raise ValueError(f"method {method!r} is a variant of the paper's ABC already: give mode, update and "
                             "polish with method='paper'")
        method = preset.pop("method")
        mode, update, polish = preset.get("mode", mode), preset.get("update", update), preset.get("polish", polish)
    if method != "paper" and (mode not in (None, "feasibility") or update != "batch" or polish):
        raise ValueError("mode, update and polish choose variants of the paper's ABC: use them with method='paper'")
    if settings is not None and method != "hybrid":
        raise ValueError("settings are those of the default planner: use them with method='hybrid'")
    if method not in methods.COLONY_METHODS:
        if colony_size is not None or limit is not None:
            raise ValueError("colony_size and limit are settings of the bee colony methods, 'hybrid' and 'paper'")
        return _with_minimiser(problem, method, max_evals, seed, progress, time_limit_s)
    settings = settings or hybrid.HYBRID
    colony_size = colony_size or (settings.colony if method == "hybrid" else default_colony_size(method))
    started = time.perf_counter()
    if method == "hybrid":
        optimizer, x, scale, repair_nfev = hybrid.run(problem, settings, colony_size, max_evals, seed, limit, progress,
                                                      time_limit_s)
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
            callback=_until(started, time_limit_s, hybrid.reporter(progress)),
            polish=polish,
        )
        optimizer.stopped_by_time = optimizer.message == abc.STOP_CALLBACK and time_limit_s is not None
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
        time_limit_s=time_limit_s,
        stopped_by_time=bool(optimizer.get("stopped_by_time", False)),
    )


def _until(started: float, time_limit_s: float | None,
           callback: Callable[[OptimizeResult], object] | None) -> Callable[[OptimizeResult], bool] | None:
    """The colony's callback: ``callback``, then stop once ``time_limit_s`` has passed since ``started``."""
    if time_limit_s is None:
        return callback

    def until(intermediate: OptimizeResult) -> bool:
        if callback is not None:
            callback(intermediate)
        return time.perf_counter() - started > time_limit_s

    return until


def _with_minimiser(problem: PlanningProblem, method: str | optimisers.Minimiser, max_evals: int, seed: int | None,
                    progress: Callable[[int, float], object] | None, time_limit_s: float | None = None) -> PlanResult:
    """Plan with a registered or given scipy-style minimiser on
    :meth:`PlanningProblem.constrained_fitness` (stopped where ``time_limit_s`` is up); the plan is
    the best point it evaluated in Deb's order, its timing repaired as the default planner's is,
    with the same share of the budget."""
    minimiser = optimisers.get(method) if isinstance(method, str) else method
    started = time.perf_counter()
    repair_evals = hybrid.repair_evaluations(max_evals)
    record = Recorder(problem.constrained_fitness, deadline_s=None if time_limit_s is None else started + time_limit_s)

    def objective(X: np.ndarray) -> np.ndarray:
        values = record(np.atleast_2d(X))[0]
        if progress is not None:
            progress(record.nfev, hybrid.feasible_value(*record.best[1:]))
        return values

    try:
        result = minimiser(objective, problem.bounds, max_evals=max_evals - repair_evals, seed=seed)
    except TimeUp:
        result = OptimizeResult(success=False, stopped_by_time=True,
                                message=f"stopped when the time limit of {time_limit_s:g} s was up")
    history_f, history_v = record.history()
    best_x, best_value, best_violation = record.best
    # The repair's share of the budget; stopped by the time limit, of the evaluations made (the default
    # sizes its budget to the time likewise): a share of a budget that the time cut short would outlast it.
    stopped = result.get("stopped_by_time", False)
    repair_budget = hybrid.repair_evaluations(record.nfev) if stopped else min(repair_evals, max_evals - record.nfev)
    x, scale, repair_nfev = stretch_timing(problem, best_x, max(repair_budget, 0))
    wall_time = time.perf_counter() - started
    result.update(x=x, fun=best_value, violation=best_violation, nfev=record.nfev + repair_nfev,
                  nit=result.get("nit", 0), nscout=result.get("nscout", 0), polish_nfev=result.get("polish_nfev", 0),
                  limit=result.get("limit", np.nan), history_nfev=np.arange(1, record.nfev + 1),
                  history_fun=history_f, history_violation=history_v)
    name = method if isinstance(method, str) else getattr(method, "__name__", type(method).__name__)
    return PlanResult(problem=problem, solution=problem.decode(x), optimizer=result, mode="penalty",
                      update="", polish=False, seed=seed, colony_size=0, max_evals=max_evals, limit=result.limit,
                      wall_time_s=wall_time, method=name, time_scale=scale, repair_nfev=repair_nfev,
                      time_limit_s=time_limit_s, stopped_by_time=bool(stopped))


def default_colony_size(method: str) -> int:
    """Bees of the colony when none is given: the paper's 10, or the hybrid's 20."""
    return hybrid.HYBRID.colony if method == "hybrid" else DEFAULTS.paper_colony_size


def finite_or_none(value: float) -> float | None:
    """``value`` as a float, or None where it is not finite (strict JSON has no inf or NaN)."""
    return float(value) if math.isfinite(value) else None


def _history_steps(nfev: np.ndarray, best: np.ndarray, violation: np.ndarray) -> tuple[list, list, list]:
    """Keep the evaluations where the best point's value or violation changed, and the last one."""
    changed = np.flatnonzero((np.diff(best, prepend=np.inf) != 0) | (np.diff(violation, prepend=np.inf) != 0))
    keep = np.union1d(changed, [len(best) - 1])
    return nfev[keep].astype(int).tolist(), best[keep].astype(float).tolist(), violation[keep].astype(float).tolist()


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
    optimizer = result.optimizer
    violation = optimizer.get("history_violation")
    nfev, best, best_violation = _history_steps(optimizer.history_nfev, optimizer.history_fun,
                                                np.zeros(len(optimizer.history_fun)) if violation is None
                                                else np.asarray(violation, float))
    start, goal = endpoints(result)
    return {
        "robot": {
            "urdf": str(Path(arm.urdf_path).resolve()),  # absolute: planned again from any folder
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
            "torque_limits": [finite_or_none(v) for v in problem.torque_limits_Nm],
            "velocity_limits": [finite_or_none(v) for v in problem.velocity_limits_rad_s],  # rad/s, None: none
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
            "limit": finite_or_none(result.limit),
            "seed": result.seed,
            "nfev": int(result.optimizer.nfev),
            "nit": int(result.optimizer.nit),
            "wall_time_s": result.wall_time_s,
            "time_limit_s": result.time_limit_s,  # None: the budget was evaluations alone
            "stopped_by_time": result.stopped_by_time,
            # the compiled kernels, or numpy where a shape or cost term has no compiled form (and why)
            "evaluation": "compiled" if result.problem.fused else "numpy",
            "evaluation_note": result.problem.numpy_reason,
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
            "min_clearance": finite_or_none(solution.min_clearance_m),
            "swept_clearance": finite_or_none(solution.swept_clearance_m),
            "exact_clearance": None if result.exact_clearance is None else result.exact_clearance.as_dict(),
            "peak_torque": solution.peak_torque_Nm.tolist(),
            "peak_velocity": solution.peak_velocity_rad_s.tolist(),
            "feasible": result.feasible,
            "infeasibility": [dict(item) for item in result.infeasibility],
            # why no motion at all can be feasible (a pose that cannot be held), empty where one can
            "no_feasible_motion": list(result.problem.no_feasible_motion),
        },
        "samples": {
            "t": dense.samples.t[0].tolist(),
            "q": dense.samples.q[0].tolist(),
            "qd": dense.samples.qd[0].tolist(),
            "qdd": dense.samples.qdd[0].tolist(),
            "tau": dense.tau_Nm[0].tolist(),
            "tip": dense.chain_m[0, :, -1].tolist(),
        },
        # the best point so far in Deb's order: its f, and its violation (0 once one is feasible)
        "history": {"nfev": nfev, "best_f": best, "best_violation": best_violation},
    }


def write_trajectory_csv(solution: Solution, joint_names: list[str], path: Path) -> Path:
    """Dense samples as CSV: t, q, q̇, q̈, τ per joint, tip x y (SI units in the header)."""
    dense = solution.dense
    return outputs.write_samples_csv(path, joint_names, dense.samples.t[0], dense.samples.q[0], dense.samples.qd[0],
                                     dense.samples.qdd[0], dense.tau_Nm[0], dense.chain_m[0, :, -1])
