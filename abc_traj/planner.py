"""Planning: run the ABC optimiser on a :class:`PlanningProblem` and report the result.

This is the library entry point that the command line and the scripts share::

    arm = PlanarArm("robots/planar_2r.urdf")
    problem = PlanningProblem(arm, start=(0, -0.6096), goal=(0.6096, 0))
    result = plan(problem, max_evals=20_000, seed=0)
    result.solution.terms.f, result.solution.feasible
"""

from __future__ import annotations

import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.optimize import OptimizeResult

from . import abc
from .problem import PlanningProblem, Solution

__all__ = ["PlanResult", "plan", "endpoints", "result_dict", "write_trajectory_csv", "MODES"]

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


def plan(
    problem: PlanningProblem,
    *,
    colony_size: int = 10,
    max_evals: int = 20_000,
    seed: int | None = 0,
    mode: str = "penalty",
    update: str = "batch",
    limit: int | None = None,
    polish: bool | float = False,
    progress: Callable[[int, float], object] | None = None,
) -> PlanResult:
    """Optimise the via points and segment times of ``problem`` with the ABC.

    Parameters
    ----------
    problem
        The planning problem.
    colony_size, max_evals, limit, update, polish
        ABC settings (see :func:`abc_traj.abc.minimize`); the paper uses colony 10 and 20 000
        evaluations and no polish.
    seed
        Seed of every random choice.
    mode
        ``"penalty"`` minimises f as the paper does; ``"feasibility"`` applies Deb's rules with
        the problem's constraint violation (torque, joint limits, obstacles).
    progress
        Called after every ABC cycle with (evaluations so far, best f so far).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    func = problem.evaluate if mode == "feasibility" else problem.fitness

    def callback(intermediate: OptimizeResult) -> None:
        if progress is not None:
            progress(int(intermediate.nfev), float(intermediate.fun))

    started = time.perf_counter()
    result = abc.minimize(
        func,
        problem.bounds,
        colony_size=colony_size,
        max_evals=max_evals,
        limit=limit,
        rng=seed,
        vectorized=True,
        update=update,
        callback=callback,
        polish=polish,
    )
    wall_time = time.perf_counter() - started
    solver_limit = limit if limit is not None else (colony_size // 2) * problem.dim
    return PlanResult(
        problem=problem,
        solution=problem.decode(result.x),
        optimizer=result,
        mode=mode,
        update=update,
        polish=polish,
        seed=seed,
        colony_size=colony_size,
        max_evals=max_evals,
        limit=solver_limit,
        wall_time_s=wall_time,
    )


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
    """The JSON document of SPEC §5 for a plan result (dense samples included)."""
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
            "plane": arm.plane.as_dict(),
        },
        "scenario": {
            "start": start,
            "goal": goal,
            "obstacles": [c.as_dict() for c in problem.obstacles],
            "margin_m": problem.margin_m,
            "weights": list(problem.weights),
            "torque_limits": [_finite_or_none(v) for v in problem.torque_limits_Nm],
            "gravity": arm.gravity.tolist(),
            "via_points": problem.via_points,
            "samples_per_segment": problem.samples_per_segment,
            "mode": result.mode,
        },
        "optimizer": {
            "name": "abc",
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
            "f_ot": terms.f_ot,
            "f_q": terms.f_q,
            "f_c": terms.f_c,
            "t_T": terms.t_T,
            "f_ob": terms.f_ob,
            "penetration": terms.penetration_m,
            "min_clearance": _finite_or_none(solution.min_clearance_m),
            "peak_torque": solution.peak_torque_Nm.tolist(),
            "feasible": solution.feasible,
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
    columns = [dense.samples.t[0][:, None]]
    header = ["t_s"]
    for label, unit, values in (
        ("q", "rad", dense.samples.q[0]),
        ("qd", "rad_s", dense.samples.qd[0]),
        ("qdd", "rad_s2", dense.samples.qdd[0]),
        ("tau", "Nm", dense.tau_Nm[0]),
    ):
        columns.append(values)
        header += [f"{label}_{name}_{unit}" for name in joint_names]
    columns.append(dense.chain_m[0, :, -1])
    header += ["tip_x_m", "tip_y_m"]
    table = np.hstack(columns)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(np.char.mod("%.10g", table).tolist())
    return Path(path)
