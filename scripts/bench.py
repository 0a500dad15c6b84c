#!/usr/bin/env python
"""Benchmarks of abc-traj.

Usage::

    python scripts/bench.py                    # every section
    python scripts/bench.py --only abc         # one section (repeatable / comma list)
    python scripts/bench.py --only abc --seeds 5 --quick

Sections are registered in ``SECTIONS`` (name -> function taking the parsed
arguments); add a new one by writing a function and adding it there.

Section ``eval``: evaluations per second of the 2R default problem (batch of 5 candidates, as
one ABC phase with colony 10), compiled (``PlanningProblem.fitness``, the default) and numpy
(``PlanningProblem.evaluate_batch``), next to a plain baseline measured in the same run (one candidate
at a time, ``pinocchio.rnea`` and ``forwardKinematics`` called per sample), and the floor: the
time ``rneaInParallel`` alone takes for the same samples.

Sections ``run`` and ``planner``: on the problems ``scripts/plan.py`` builds (``PLANNER_CASES``:
2R free, 2R with a circle, 2R with a rectangle, a polygon and a capsule, 3R with a circle; links as
thick as the URDF's collision geometry, the robot's default threads), whole 20 000-evaluation
runs of the paper's ABC (``run``) and of the default planner (``planner``) against the RNEA floor of
their own samples (``rneaInParallel`` alone on the samples of every batch the run evaluated),
and the default planner against scipy's ``differential_evolution`` (vectorized, no polish) on the
objective plan() gives it (every constraint counted) and the same budget.

Section ``batch``: ``abc-traj batch`` (the Dask engine, embedded cluster) on 1 and 2 worker
processes, for eight 2R plans of the default method, against the same plans one after the other
in one process: the time per plan per worker against a single plan's.

Section ``abc``: our ABC (batch and sequential updates) against niapy's
``ArtificialBeeColonyAlgorithm`` and scipy's ``differential_evolution`` on the
standard functions at D = 10 with the same budget (colony / population 20,
50 000 evaluations), median and best final value over the seeds, then the
per-evaluation overhead of each optimiser measured with a trivial objective.
niapy is optional (the ``bench`` extra); without it its columns are skipped.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import multiprocessing as mp
import os
import platform
import sys
import time
from collections.abc import Callable
from functools import partial

import numpy as np
import pinocchio as pin
import scipy
from scipy.optimize import differential_evolution

from abc_traj.config import DEFAULTS
from abc_traj.model.robot import PlanarArm
from abc_traj.motion.cost import Motion, combine, evaluate_terms
from abc_traj.motion.obstacles import penetration_depth
from abc_traj.motion.trajectory import ViaPointTrajectory
from abc_traj.optimize import registry as optimisers
from abc_traj.optimize.abc import minimize as abc_minimize
from abc_traj.planning.planner import plan
from abc_traj.planning.problem import PlanningProblem
from abc_traj_studies.benchmark_functions import FUNCTIONS

REPO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
PLANAR_2R = os.path.join(REPO, "robots", "planar_2r.urdf")
HUMAN_ARM = os.path.join(REPO, "robots", "planar_3r_human_arm.urdf")
REACH_2R = 0.6096
OBSTACLE_2R = (0.30, -0.30, 0.05)


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _niapy():
    """Import niapy lazily; return the module or None."""
    try:
        import niapy  # noqa: F401
        from niapy.algorithms.basic import ArtificialBeeColonyAlgorithm  # noqa: F401
        from niapy.problems import Problem  # noqa: F401
        from niapy.task import Task  # noqa: F401
    except ImportError:
        return None
    return niapy


def _machine() -> str:
    proc = platform.processor() or platform.machine()
    return (
        f"{proc}, {os.cpu_count()} cores, {platform.system()}, "
        f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}"
    )


def _table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"  # noqa: E731
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), sep, *(line(r) for r in rows)])


# ---------------------------------------------------------------------------
# section "abc"
# ---------------------------------------------------------------------------
ABC_OPTIMISERS = ["ABC batch", "ABC sequential", "niapy ABC", "scipy DE"]


def _run_abc_case(case: tuple) -> tuple:
    """One run: (optimiser, function, seed, D, colony, budget) -> (value, nfev)."""
    opt, name, seed, dim, colony, budget = case
    f, (low, high) = FUNCTIONS[name]
    bounds = [(low, high)] * dim
    limit = colony // 2 * dim
    if opt in ("ABC batch", "ABC sequential"):
        res = abc_minimize(f, bounds, colony_size=colony, max_evals=budget, limit=limit,
                           vectorized=True, update=opt.split()[1], rng=seed)
        return case, float(res.fun), int(res.nfev)
    if opt == "niapy ABC":
        res = optimisers.niapy_abc(f, bounds, max_evals=budget, seed=seed, colony_size=colony, limit=limit,
                                   vectorized=False)
        return case, float(res.fun), int(res.nfev)
    if opt == "scipy DE":
        popsize = colony // dim if colony % dim == 0 else max(1, round(colony / dim))
        npop = popsize * dim
        res = differential_evolution(
            f, bounds, popsize=popsize, maxiter=budget // npop - 1, tol=0.0, atol=0.0,
            polish=False, rng=seed,
        )
        return case, float(res.fun), int(res.nfev)
    raise KeyError(opt)


def _overhead(opt: str, dim: int, colony: int, budget: int, repeats: int = 3) -> tuple[float, int]:
    """Best-of-``repeats`` wall time per evaluation with a trivial objective."""
    bounds = [(-1.0, 1.0)] * dim
    limit = colony // 2 * dim
    count = [0]  # evaluations counted inside the objective (scipy's vectorized
    #              nfev counts calls, not points)

    def vec(X):
        count[0] += X.shape[0]
        return X.sum(axis=1)

    def vec_de(X):  # scipy's convention: one point per column
        count[0] += X.shape[1]
        return X.sum(axis=0)

    def plain(x):
        count[0] += 1
        return float(x.sum())

    best, nfev = np.inf, 0
    for r in range(repeats):
        count[0] = 0
        t0 = time.perf_counter()
        if opt.startswith("ABC"):
            update = "batch" if "batch" in opt else "sequential"
            vectorized = "vectorized" in opt
            abc_minimize(vec if vectorized else plain, bounds, colony_size=colony,
                         max_evals=budget, limit=limit, vectorized=vectorized,
                         update=update, rng=r)
        elif opt.startswith("niapy"):
            optimisers.niapy_abc(plain, bounds, max_evals=budget, seed=r, colony_size=colony, limit=limit,
                                 vectorized=False)
        else:
            popsize = max(1, round(colony / dim))
            npop = popsize * dim
            # atol = -1 switches the convergence test off, so the trivial
            # objective cannot end the run early and the timing covers the budget
            kw = dict(popsize=popsize, maxiter=budget // npop - 1, tol=0.0, atol=-1.0,
                      polish=False, rng=r)
            if "vectorized" in opt:
                differential_evolution(vec_de, bounds, vectorized=True,
                                       updating="deferred", **kw)
            else:
                differential_evolution(plain, bounds, **kw)
        dt = time.perf_counter() - t0
        n = count[0]
        if dt / n < best:
            best, nfev = dt / n, n
    return best, nfev


def _fmt(v: float) -> str:
    return "0" if v == 0 else f"{v:.3g}"


def section_abc(args: argparse.Namespace) -> None:
    dim, colony = 10, 20
    budget = 10_000 if args.quick else 50_000
    seeds = list(range(args.seeds))
    nia = _niapy()
    opts = [o for o in ABC_OPTIMISERS if o != "niapy ABC" or nia is not None]
    print("## Section abc: ABC optimiser versus peers\n")
    print(f"Date: {_dt.date.today().isoformat()}")
    print(f"Machine: {_machine()}")
    if nia is None:
        print("Note: niapy is not installed (optional extra `bench`: pip install .[bench]); "
              "its columns are skipped.")
    else:
        print(f"niapy {nia.__version__} (ArtificialBeeColonyAlgorithm, population_size={colony}, "
              f"limit={colony // 2 * dim})")
    print(f"D = {dim}, colony / population = {colony}, budget = {budget} evaluations, "
          f"{len(seeds)} seeds (0..{len(seeds) - 1}), ABC limit = SN*D = {colony // 2 * dim}\n")

    cases = [(o, n, s, dim, colony, budget) for o in opts for n in FUNCTIONS for s in seeds]
    results: dict[tuple, list[tuple[float, int]]] = {}
    t0 = time.perf_counter()
    procs = min(args.processes, len(cases))
    if procs > 1:
        with mp.get_context("spawn").Pool(procs) as pool:
            out = pool.imap_unordered(_run_abc_case, cases, chunksize=4)
            for case, val, nfev in out:
                results.setdefault(case[:2], []).append((val, nfev))
    else:
        for case in cases:
            case, val, nfev = _run_abc_case(case)
            results.setdefault(case[:2], []).append((val, nfev))
    wall = time.perf_counter() - t0

    header = ["function"] + [f"{o} median / best" for o in opts] + ["DE nfev (median)"]
    rows = []
    for name in FUNCTIONS:
        row = [name]
        for o in opts:
            v = np.array([r[0] for r in results[(o, name)]])
            row.append(f"{_fmt(np.median(v))} / {_fmt(v.min())}")
        row.append(str(int(np.median([r[1] for r in results[("scipy DE", name)]]))))
        rows.append(row)
    print("Final best value (lower is better), median / best over the seeds:\n")
    print(_table(header, rows))
    used = {o: sorted({r[1] for n in FUNCTIONS for r in results[(o, n)]}) for o in opts}
    print("\nEvaluations used: " + "; ".join(
        f"{o}: {u[0]}" if len(u) == 1 else f"{o}: {u[0]}..{u[-1]}" for o, u in used.items()))
    print(f"\n(quality runs: {wall:.0f} s wall on {procs} process(es))\n")

    if nia is not None:
        print("Our ABC (median) at least as good as niapy's ABC (median), per function:")
        for name in FUNCTIONS:
            med = {o: np.median([r[0] for r in results[(o, name)]]) for o in opts}
            for o in ("ABC batch", "ABC sequential"):
                verdict = "yes" if med[o] <= med["niapy ABC"] else "NO"
                print(f"  {name:10s} {o:15s} {verdict:3s} ({_fmt(med[o])} vs {_fmt(med['niapy ABC'])})")
        print()

    # per-evaluation overhead, serially in this process
    settings = [(10, 20, 10_000 if args.quick else 50_000), (6, 10, 20_000)]
    ov_opts = ["ABC batch, vectorized", "ABC batch, plain", "ABC sequential, plain",
               "ABC sequential, vectorized (1, D) calls"]
    if nia is not None:
        ov_opts.append("niapy ABC, plain")
    ov_opts += ["scipy DE, plain (immediate)", "scipy DE, vectorized (deferred)"]
    rows = []
    for o in ov_opts:
        row = [o]
        for d, c, b in settings:
            per, n = _overhead(o, d, c, b)
            row.append(f"{per * 1e6:.1f} us ({n} evals)")
        rows.append(row)
    print("Overhead per evaluation, trivial objective (sum of x), best of 3, one process:\n")
    print(_table(["optimiser", *[f"D={d}, N={c}, {b} evals" for d, c, b in settings]], rows))
    print()


# ---------------------------------------------------------------------------
# sections "eval" and "run": the planning problem's evaluation
# ---------------------------------------------------------------------------
def _default_problem(arm: PlanarArm, obstacle: bool = False) -> PlanningProblem:
    # the paper's case, line links and no velocity limits included, so that the best f stays
    # comparable with earlier runs
    return PlanningProblem(arm, (0, -REACH_2R), (REACH_2R, 0), obstacles=[OBSTACLE_2R] if obstacle else (),
                           link_radius="none", velocity_limits_rad_s="none")


def _baseline_fitness(problem: PlanningProblem, x: np.ndarray) -> float:
    """The plain way: one candidate, Pinocchio called once per sample for torque and kinematics."""
    arm = problem.arm
    model, data = arm.model, arm.data
    via_q, via_qd, times, z = problem.split(np.asarray(x, float)[None])
    trajectory = ViaPointTrajectory.from_via_points(problem.q_start, via_q, via_qd, problem.q_goal(z), times)
    samples = trajectory.sample(problem.samples_per_segment)
    q, qd, qdd = samples.q[0], samples.qd[0], samples.qdd[0]
    tau = np.empty_like(q)
    chain = np.empty((len(q), arm.n + 1, 2))
    for k in range(len(q)):
        tau[k] = pin.rnea(model, data, q[k], qd[k], qdd[k])
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        world = [data.oMi[j].translation for j in range(1, arm.n + 1)] + [data.oMf[arm.tip_frame_id].translation]
        chain[k] = arm.plane.to_plane(np.array(world))
    depth = penetration_depth(chain[None], problem.obstacles, problem.margin_m)
    motion = Motion(tau[None], problem.torque_limits_Nm, q[None], qd[None], chain[None, :, -1], trajectory.duration_s)
    terms = combine(evaluate_terms(motion, problem.term_weights), depth, problem.term_weights)
    return float(terms.f[0])


def _baseline_fitnesses(problem: PlanningProblem, X: np.ndarray) -> list[float]:
    """:func:`_baseline_fitness` of each row of ``X``, one after the other."""
    return [_baseline_fitness(problem, x) for x in X]


def _best_time(func: Callable[[], object], repeats: int, rounds: int = 5) -> float:
    """Best over ``rounds`` of the mean wall time of ``repeats`` calls, in s."""
    best = np.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(repeats):
            func()
        best = min(best, (time.perf_counter() - t0) / repeats)
    return best


def _rnea_floor(arm: PlanarArm, rows: int, threads: int, repeats: int, rounds: int = 5) -> float:
    """Time in s of one ``rneaInParallel`` call on ``rows`` samples (arrays prepared outside)."""
    rng = np.random.default_rng(0)
    q, v, a = (np.ascontiguousarray(rng.normal(size=(rows, arm.n))).T for _ in range(3))
    return _best_time(lambda: pin.rneaInParallel(threads, arm.pool, q, v, a), repeats, rounds)


def _header(title: str) -> None:
    print(f"## {title}\n")
    print(f"Date: {_dt.date.today().isoformat()}")
    print(f"Machine: {_machine()}, Pinocchio {pin.__version__}\n")


def section_eval(args: argparse.Namespace) -> None:
    _header("Section eval: batched evaluation of the 2R default problem")
    repeats = 200 if args.quick else 1000
    rows = []
    for obstacle in (False, True):
        arm = PlanarArm(PLANAR_2R)  # the default threads, as plan.py loads it
        problem = _default_problem(arm, obstacle)
        X = np.random.default_rng(0).uniform(*problem.bounds.T, (5, problem.dim))
        batched = problem.fitness(X)
        plain = np.array(_baseline_fitnesses(problem, X))
        if not np.allclose(batched, plain, rtol=1e-10):
            raise SystemExit(f"batched and baseline fitness disagree: {batched} vs {plain}")
        samples = problem.evaluate_batch(X).samples.q.shape[1] * len(X)
        threads = arm.rnea_threads(samples)  # what the evaluation gives rneaInParallel for this batch
        # partial binds this iteration's problem and X now; a lambda would look them up when called
        t_batch = _best_time(partial(problem.fitness, X), repeats)
        t_numpy = _best_time(partial(problem.evaluate_batch, X), repeats)
        t_plain = _best_time(partial(_baseline_fitnesses, problem, X), repeats // 10)
        t_floor = _rnea_floor(arm, samples, threads, repeats)
        t_all_threads = _rnea_floor(arm, samples, arm.num_threads, repeats)
        rows.append([
            "obstacle" if obstacle else "free", f"{threads} of {arm.num_threads}",
            f"{len(X) / t_batch:,.0f}", f"{len(X) / t_numpy:,.0f}", f"{len(X) / t_plain:,.0f}",
            f"{t_plain / t_batch:.1f}x", f"{t_floor * 1e6:.0f} us", f"{t_batch / t_floor:.2f}x",
            f"{t_all_threads * 1e6:.0f} us",
        ])
    print("Batch of 5 candidates (one ABC phase at colony 10), K = 50 samples per segment, "
          "99 samples per candidate:\n")
    print(_table(["case", "RNEA threads used", "compiled evals/s", "numpy evals/s", "baseline evals/s",
                  "compiled / baseline", "rneaInParallel alone (495 samples)", "compiled / floor",
                  "rneaInParallel on every thread"], rows))
    print()


# ---------------------------------------------------------------------------
# section "planner": the default planner on the problems plan.py builds
# ---------------------------------------------------------------------------
PLANNER_CASES = {  # plan.py's arguments: its own problem, links as thick as the URDF's collision geometry
    "2R free": [PLANAR_2R],
    "2R circle": [PLANAR_2R, "--obstacle", *map(str, OBSTACLE_2R)],
    "2R rectangle + polygon + capsule": [PLANAR_2R, "--rectangle", "0.30", "-0.30", "0.10", "0.04", "45",
                                         "--polygon", "-0.3", "0.3", "-0.2", "0.3", "-0.25", "0.4",
                                         "--capsule", "0.35", "0.3", "0.45", "0.35", "0.03"],
    "3R circle": [HUMAN_ARM, "--start", "0", "-0.76", "--goal", "0.76", "0", "--obstacle", *map(str, OBSTACLE_2R)],
}


def _cli_problem(argv: list[str]) -> PlanningProblem:
    """The problem ``scripts/plan.py ARGV`` plans, with its robot as the command line loads it."""
    from abc_traj.cli.args import build_parser, build_problem

    return build_problem(build_parser().parse_args(argv))[1]


class _BatchLog:
    """Counts the samples of every batch a problem evaluates (wrapped around its methods; a call
    made inside another, such as the slacks' numpy evaluation, is the outer call's batch)."""

    def __init__(self, problem: PlanningProblem) -> None:
        self.rows: list[int] = []
        self.depth = 0
        for name in ("evaluate", "fitness", "evaluate_batch"):
            setattr(problem, name, partial(self._logged, getattr(problem, name), problem))

    def _logged(self, method, problem, X, *args, **kwargs):
        if self.depth == 0:
            samples = kwargs.get("samples_per_segment") or next((a for a in args if type(a) is int), None)
            per = (problem.via_points + 1) * ((samples or problem.samples_per_segment) - 1) + 1
            self.rows.append(len(np.atleast_2d(X)) * per)
        self.depth += 1
        try:
            return method(X, *args, **kwargs)
        finally:
            self.depth -= 1


def _floor_of(arm: PlanarArm, rows: list[int]) -> float:
    """Time in s that ``rneaInParallel`` alone takes for batches of these sample counts, as the
    evaluation calls it (its thread count for each size), arrays prepared outside."""
    sizes, counts = np.unique(rows, return_counts=True)
    return sum(count * _rnea_floor(arm, int(size), arm.rnea_threads(int(size)), max(1, 2000 // count), rounds=3)
               for size, count in zip(sizes, counts, strict=True))


def _de_run(problem: PlanningProblem, budget: int, seed: int) -> tuple[float, float]:
    """scipy's DE, vectorized and without its polish, on the objective ``plan()`` gives it
    (``PlanningProblem.constrained_fitness``: every constraint counts, so it evaluates what the
    default planner does) and the same budget: (wall s, best f)."""
    popsize = 15
    t0 = time.perf_counter()
    result = differential_evolution(lambda X: problem.constrained_fitness(X.T)[0], problem.bounds, popsize=popsize,
                                    maxiter=budget // (popsize * problem.dim) - 1, tol=0.0, atol=0.0, polish=False,
                                    vectorized=True, updating="deferred", rng=seed)
    return time.perf_counter() - t0, float(result.fun)


def _timed_runs(problem: PlanningProblem, budget: int, **options) -> tuple[list, float, float]:
    """Three runs of ``plan(problem, **options)`` (the same seeded run each time), then the floor:
    rneaInParallel alone on the samples of every batch that run evaluated. Returns the runs, the
    best wall time and the floor, in s."""
    runs = [plan(problem, max_evals=budget, seed=0, **options) for _ in range(3)]
    log = _BatchLog(problem)  # the same seeded run again, to count its batches
    plan(problem, max_evals=budget, seed=0, **options)
    return runs, min(r.wall_time_s for r in runs), _floor_of(problem.arm, log.rows)


def section_run(args: argparse.Namespace) -> None:
    _header("Section run: whole 20 000-evaluation runs of the paper's ABC on the default evaluation")
    budget = 4_000 if args.quick else DEFAULTS.max_evals
    rows = []
    for case, argv in PLANNER_CASES.items():
        problem = _cli_problem(argv)
        t0 = time.perf_counter()
        problem.fitness(problem.bounds.mean(axis=1))  # compiles the kernels, or loads them from numba's cache
        t_first = time.perf_counter() - t0
        runs, wall, floor = _timed_runs(problem, budget, method="paper")
        rows.append([case, "compiled" if problem.fused else "numpy", f"{wall:.2f} s", f"{floor:.2f} s",
                     f"{wall / floor:.2f}x", f"{t_first:.2f} s", f"{runs[0].solution.terms.f:.6g}"])
    print(f"plan.py's problem for each case (links as thick as the URDF's collision geometry, default robot "
          f"threads); the paper's ABC: colony {DEFAULTS.paper_colony_size}, {budget} evaluations, seed 0, batch "
          "update, best of 3 runs; the floor is rneaInParallel alone on the samples of every batch the run "
          "evaluated (best of 3 rounds); first call: the first evaluation, where numba compiles the kernels or "
          "loads them from its cache (not in the run):\n")
    print(_table(["case", "evaluation", "run", "RNEA floor (its samples)", "run / floor", "first call", "best f"],
                 rows))
    print()


def section_planner(args: argparse.Namespace) -> None:
    _header("Section planner: the default planner against the RNEA floor of its samples and against scipy DE")
    budget = 4_000 if args.quick else DEFAULTS.max_evals
    rows = []
    for case, argv in PLANNER_CASES.items():
        problem = _cli_problem(argv)
        problem.evaluate(problem.bounds.mean(axis=1))  # compiles the kernels, or loads them from numba's cache
        runs, wall, floor = _timed_runs(problem, budget)
        problem = _cli_problem(argv)  # unwrapped
        de = [_de_run(problem, budget, 0) for _ in range(3)]
        de_wall = min(w for w, _ in de)
        rows.append([case, "compiled" if problem.fused else "numpy", f"{wall:.2f} s", f"{floor:.2f} s",
                     f"{wall / floor:.2f}x", f"{de_wall:.2f} s", f"{wall / de_wall:.2f}x",
                     f"{runs[0].solution.terms.f:.6g} ({'feasible' if runs[0].feasible else 'infeasible'})",
                     f"{de[0][1]:.6g}"])
    print(f"plan.py's problem for each case (links as thick as the URDF's collision geometry, default robot "
          f"threads), the default method, {budget} evaluations, seed 0, best of 3 runs; the floor is "
          "rneaInParallel alone on the samples of every batch the run evaluated (best of 3 rounds); scipy DE: "
          f"differential_evolution(vectorized=True, polish=False, popsize 15) on f·(1 + 1000·violation), as plan() "
          "gives it, and the same budget, "
          "best of 3:\n")
    print(_table(["case", "evaluation", "default run", "RNEA floor (its samples)", "run / floor", "scipy DE run",
                  "default / DE", "default f", "DE f"], rows))
    print()


# ---------------------------------------------------------------------------
# section "batch": many plans on the Dask engine
# ---------------------------------------------------------------------------
def _warm_up() -> None:
    """Import the planner, load the robot and the compiled kernels in a worker, so that timing
    starts warm."""
    from abc_traj.batch.runner import _arm

    for obstacle in (False, True):
        arm = _arm(os.path.abspath(PLANAR_2R))
        problem = PlanningProblem(arm, (0, -REACH_2R), (REACH_2R, 0), obstacles=[OBSTACLE_2R] if obstacle else ())
        problem.evaluate(problem.bounds.mean(axis=1))


def section_batch(args: argparse.Namespace) -> None:
    import tempfile

    from abc_traj.batch.runner import expand, plan_task, run_batch

    _header("Section batch: abc-traj batch on 1 and 2 workers against single plans")
    budget = 4_000 if args.quick else DEFAULTS.max_evals
    scenes = [dict(robot=os.path.abspath(PLANAR_2R), start=(0.0, -REACH_2R), goal=(REACH_2R, 0.0), obstacles=o)
              for o in ((), (OBSTACLE_2R,))]
    tasks = expand(scenes, range(4), [DEFAULTS.method], evals=budget)
    _warm_up()
    t0 = time.perf_counter()
    for task in tasks:  # the same plans one after the other in this process, as a worker runs them
        plan_task(task)
    single = (time.perf_counter() - t0) / len(tasks)
    rows = []
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            summary = run_batch(tasks, out, workers=workers, on_start=lambda client: client.run(_warm_up))
        if summary.failed:
            raise SystemExit(f"{summary.failed} plans failed in the batch benchmark")
        per_plan_per_worker = summary.wall_time_s * workers / summary.planned
        rows.append([str(workers), str(summary.planned), f"{summary.wall_time_s:.2f} s",
                     f"{summary.planned / summary.wall_time_s:.2f}", f"{per_plan_per_worker:.2f} s",
                     f"{per_plan_per_worker / single:.2f}x"])
    print(f"{len(tasks)} plans (2R free and obstacle, seeds 0-3, {budget} evaluations each, the default method "
          f"{DEFAULTS.method}) on the embedded LocalCluster, one thread per worker, timed from submitting the "
          "plans to the last result, after the workers imported the planner; a single plan: the same plans "
          f"one after the other in this process (batch.plan_task), {single:.2f} s each on average:\n")
    print(_table(["workers", "plans", "wall time", "plans/s", "per plan per worker", "against a single plan"],
                 rows))
    print()


SECTIONS: dict[str, Callable[[argparse.Namespace], None]] = {
    "eval": section_eval,
    "run": section_run,
    "planner": section_planner,
    "batch": section_batch,
    "abc": section_abc,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", action="append", default=None,
                        help=f"section(s) to run, from {sorted(SECTIONS)} (repeatable or comma list)")
    parser.add_argument("--seeds", type=int, default=25, help="number of seeds (default 25)")
    parser.add_argument("--quick", action="store_true",
                        help="smaller budgets for a fast smoke run (abc: 10 000 evaluations)")
    parser.add_argument("--processes", type=int, default=min(2, os.cpu_count() or 1),
                        help="worker processes for independent runs (default: min(2, cores))")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    names = list(SECTIONS) if not args.only else [s for a in args.only for s in a.split(",") if s]
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {unknown}; choose from {sorted(SECTIONS)}")
    for n in names:
        SECTIONS[n](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
