"""``docs/RESULTS.md`` from the experiments: tables, figures and the explanation around them."""

from __future__ import annotations

import datetime
import json
import platform
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from abc_traj.config import DEFAULTS
from abc_traj.io import plots
from abc_traj.io.outputs import write_text
from abc_traj.motion.cost import PAPER_WEIGHTS
from abc_traj.planning.problem import DENSE_FACTOR
from abc_traj.planning.retime import RetimeError, time_optimal

from .experiments import (
    CASES,
    CHECKPOINTS,
    DEFAULT_OPTIMISER,
    OPTIMISERS,
    PAPER_OPTIMISER,
    PAPER_TABLE_1,
    POLISHED_OPTIMISER,
    BestKnown,
    RunRecord,
    brute_force_collision_free,
    cpu_count,
    problem_of,
    solution_of,
)

__all__ = ["write_results", "figures_of", "FIGURE_TITLES", "time_optimal_rows", "time_optimal_section",
           "replace_section"]

HEAD_TO_HEAD = (DEFAULT_OPTIMISER, PAPER_OPTIMISER, POLISHED_OPTIMISER, "scipy DE", "CMA-ES")
CONVERGENCE_PLOTTED = (DEFAULT_OPTIMISER, PAPER_OPTIMISER, "ABC batch, feasibility", POLISHED_OPTIMISER, "scipy DE",
                       "random search", "niapy ABC")
BEST_KNOWN_FILE = "best_known.json"  # beside RESULTS.md
FIGURE_TITLES = {"2R": "2-link arm", "3R": "3-link human arm"}
KNOWN_2R_FREE_OPTIMUM = np.array([-np.pi / 2, 0.0, 0.0, 0.0, 0.1, 0.1])
TERMS = (("t_T", "Total travelling time (s)"), ("f_q", "Total joint travel (rad)"),
         ("f_c", "Total Cartesian length (m)"), ("f", "Fitness f"))


def _select(records: Sequence[RunRecord], case: str, optimiser: str) -> list[RunRecord]:
    return [r for r in records if r.case == case and r.optimiser == optimiser]


def median_run(runs: Sequence[RunRecord]) -> RunRecord:
    """The run whose f is the (lower) median of the runs."""
    ordered = sorted(runs, key=lambda r: (r.f, r.seed))
    return ordered[(len(ordered) - 1) // 2]


def _stats(values: Sequence[float]) -> str:
    v = np.asarray(values, float)
    return f"{np.median(v):.4f} ({v.min():.4f} – {v.max():.4f})"


def _share(runs: Sequence[RunRecord]) -> str:
    return f"{sum(r.feasible for r in runs)}/{len(runs)}"


def _gap(value: float, best: float) -> str:
    return f"{100 * (value - best) / best:+.2f} %"


def _run_of(record: RunRecord, label: str) -> plots.Run:
    s = solution_of(record).dense
    return plots.Run(label, s.samples.t[0], s.samples.q[0], s.tau_Nm[0], s.chain_m[0])


def figures_of(records, robot_key: str, title: str, figures: Path, budget: int) -> dict[str, str]:
    """Paper-style figures 3–5 for the median runs of one robot, and motion pictures."""
    free = median_run(_select(records, f"{robot_key} free", PAPER_OPTIMISER))
    obstacle = median_run(_select(records, f"{robot_key} obstacle", PAPER_OPTIMISER))
    runs = [_run_of(obstacle, "obstacle"), _run_of(free, "free")]  # obstacle solid, free dashed
    arm = problem_of(free.case).arm
    boundaries = [np.cumsum(solution_of(r).segment_times_s)[:-1] for r in (obstacle, free)]
    stem = robot_key.lower()
    paths = {
        "angles": plots.plot_joint_angles(
            runs, arm.joint_names, figures / f"{stem}_joint_angles.png", robot=title,
            limits_rad=(arm.position_lower_rad, arm.position_upper_rad), segment_boundaries_s=boundaries,
        ),
        "torques": plots.plot_torques(runs, arm.joint_names, problem_of(free.case).torque_limits_Nm,
                                      figures / f"{stem}_torques.png", robot=title),
    }
    evals = np.linspace(budget / CHECKPOINTS, budget, CHECKPOINTS)
    paths["convergence"] = plots.plot_convergence(
        [("obstacle", evals, obstacle.history_f), ("free", evals, free.history_f)],
        figures / f"{stem}_convergence.png", title=f"Convergence: {title}",
    )
    for record, run in ((free, runs[1]), (obstacle, runs[0])):
        case = CASES[record.case]
        problem = problem_of(record.case)
        paths[f"motion {run.label}"] = plots.plot_motion(
            run, figures / f"{stem}_motion_{run.label}.png", obstacles=problem.obstacles,
            margin_m=problem.margin_m, start=case.start, goal=case.goal, robot=title,
        )
    return {k: p.name for k, p in paths.items()}


def write_results(
    records: Sequence[RunRecord],
    best: dict[str, BestKnown],
    out_dir: Path,
    *,
    seeds: int,
    budget: int,
    command: str,
    wall_time_s: float,
) -> Path:
    """Write ``RESULTS.md`` and its figures into ``out_dir`` (figures under ``figures/``)."""
    out_dir = Path(out_dir)
    figures = out_dir / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    lines: list[str] = []
    add = lines.append
    add("# Results: reproducing the paper, and ABC against other optimisers\n")
    add(f"Regenerate everything on this page (tables, figures, text) with `{command}`.")
    add(f"Last run: {datetime.date.today().isoformat()}, {platform.machine()}, "
        f"{cpu_count()} cores, {wall_time_s / 60:.1f} min wall time. Every run is seeded "
        f"(seeds 0..{seeds - 1}) and deterministic; only the wall time varies between machines.\n")
    add(f"Settings as in the paper: colony {DEFAULTS.paper_colony_size}, "
        f"{budget} evaluations per run, weights ({', '.join(f'{w:g}' for w in PAPER_WEIGHTS)}), one via point, "
        f"K = {DEFAULTS.samples_per_segment} samples per "
        "segment, penalty formulation f = f_f / f_ob. Obstacle cases: the circle at (0.30, −0.30) m, "
        f"radius 0.05 m (docs/METHOD.md §7; the paper gives no position), inflated by the {DEFAULTS.margin_m:g} m "
        f"safety margin while optimising. Feasibility is that of the dense re-check at {DENSE_FACTOR}× the samples "
        "(torques within limits, joints within limits, no link touching a true circle).\n")

    # ---- Table 1
    add("## Table 1, reproduced\n")
    add(f"Median (best – worst) over {seeds} seeds of the paper's ABC (batch update, penalty), "
        "beside the paper's numbers. The 2R cases use `robots/planar_2r.urdf` at the paper's "
        "directions at full reach, (0, −0.6096) → (0.6096, 0) m; the 3R human arm reaches the "
        "paper's own points (0, −0.76) → (0.76, 0) m.\n")
    header = "| | paper free | paper obstacle | " + " | ".join(CASES) + " |"
    add(header)
    add("|" + "---|" * (3 + len(CASES)))
    for key, label in TERMS:
        cells = [f"{PAPER_TABLE_1['free'][key]:.4f}", f"{PAPER_TABLE_1['obstacle'][key]:.4f}"]
        cells += [_stats([r.terms[key] for r in _select(records, c, PAPER_OPTIMISER)]) for c in CASES]
        add(f"| {label} | " + " | ".join(cells) + " |")
    add("| Feasible runs (dense check) | – | – | "
        + " | ".join(_share(_select(records, c, PAPER_OPTIMISER)) for c in CASES) + " |")
    add("| Largest torque excess at the dense check (N·m) | – | – | " + " | ".join(
        _stats([r.torque_excess_Nm for r in _select(records, c, PAPER_OPTIMISER)]) for c in CASES) + " |")
    add("")

    # ---- best known
    add("## Best-known optima, and ABC's gap to them\n")
    add("| case | best-known f | feasible | polished from | ABC (paper) median | gap | ABC + polish median | gap "
        "| evaluations spent on the search |")
    add("|---|---|---|---|---|---|---|---|---|")
    for c in CASES:
        b = best[c]
        paper_median = float(np.median([r.f for r in _select(records, c, PAPER_OPTIMISER)]))
        polished_median = float(np.median([r.f for r in _select(records, c, POLISHED_OPTIMISER)]))
        add(f"| {c} | {b.f:.5f} | {'yes' if b.feasible else 'no'} | {b.origin} | {paper_median:.5f} | "
            f"{_gap(paper_median, b.f)} | {polished_median:.5f} | {_gap(polished_median, b.f)} | {b.nfev:,} |")
    add("")
    add(f"How they were found: {best['2R free'].how}. The runs' ends used as starts are the two best "
        "feasible final points of every optimiser's runs of that case on this page; *polished from* names the start "
        f"that led to the best point. The best-known decision vectors are in `{BEST_KNOWN_FILE}`.\n")
    _write_best_known(best, out_dir / BEST_KNOWN_FILE)
    known = best["2R free"]
    problem = problem_of("2R free")
    known_f = float(problem.fitness(KNOWN_2R_FREE_OPTIMUM)[0])
    agreement = ("agrees with" if abs(known.f - known_f) <= 1e-6 * known_f else "differs from")
    add(f"For the 2R free case the best-known f is {known.f:.5f} at x = "
        f"[{', '.join(f'{v:.4f}' for v in known.x)}]; it {agreement} the known optimum of the "
        f"trajectory tests, which waits 0.1 s at the start and then turns stretched in 0.1 s "
        f"(x = [−π/2, 0, 0, 0, 0.1, 0.1], f = {known_f:.5f} at K = {DEFAULTS.samples_per_segment}; difference "
        f"{known.f - known_f:+.1e}).\n")

    # ---- the default planner against its peers, every case
    add("## The default planner against the paper's ABC, scipy DE and CMA-ES: all four cases\n")
    add(f"Median f over {seeds} seeds at {budget} evaluations, its gap to the best-known feasible "
        "optimum (the lower of the search above, where it is feasible at the dense check, and the "
        "best feasible run on this page), the runs feasible at the dense check, and the median "
        "wall time per run (two runs sharing two cores). *hybrid (default)* is `plan.py`'s default "
        "(docs/METHOD.md §6); scipy DE and CMA-ES minimise the paper's penalty objective f "
        "(CMA-ES: pycma on the unit box, σ0 = 0.3, restarted with a doubled population until the "
        "budget is spent).\n")
    head = [o for o in HEAD_TO_HEAD if any(_select(records, c, o) for c in CASES)]
    add("| case | best-known feasible f | " + " | ".join(head) + " |")
    add("|---|---|" + "---|" * len(head))
    for c in CASES:
        reference_f = feasible_reference(records, best, c)
        cells = []
        for o in head:
            runs = _select(records, c, o)
            if not runs:
                cells.append("–")
                continue
            m = float(np.median([r.f for r in runs]))
            wall = np.median([r.wall_time_s for r in runs])
            cells.append(f"{m:.4f} ({_gap(m, reference_f)}), {_share(runs)} feasible, {wall:.1f} s")
        add(f"| {c} | {reference_f:.5f} | " + " | ".join(cells) + " |")
    add("")
    peers = [o for o in ("scipy DE", "CMA-ES") if o in head]
    if DEFAULT_OPTIMISER in head and peers:
        closer = []
        for c in CASES:
            rivals = {o: _median(records, c, o) for o in peers if _select(records, c, o)}
            ours = _select(records, c, DEFAULT_OPTIMISER)
            if rivals and ours:
                rival = min(rivals, key=rivals.get)
                closer.append(f"{c} {_median(records, c, DEFAULT_OPTIMISER):.8f} ({_share(ours)} feasible) against"
                              f" {rival}'s {rivals[rival]:.8f} ({_share(_select(records, c, rival))})")
        rivals_named = " and ".join(f"{o}'s" for o in peers)
        add(f"The default's median against the lower of {rivals_named} medians, to eight decimals, with the runs"
            " feasible at the dense check: " + "; ".join(closer) + ".\n")

    # ---- comparison
    comparison_case = "2R obstacle"
    add(f"## Optimisers side by side: {comparison_case}\n")
    add(f"Each optimiser gets the same {budget} evaluations of the same penalty objective on "
        f"{seeds} seeds. scipy DE: `differential_evolution(popsize=5, tol=0, polish=False, "
        "vectorized=True, updating='deferred')`, 5·D = 30 members for as many generations as the "
        "budget allows; random search: uniform samples; niapy ABC: "
        "`ArtificialBeeColonyAlgorithm(population_size=10, limit=SN·D)`. "
        "*Polish* spends the last 10 % of the budget on a bounded Nelder–Mead from the best point "
        "(`polish=True`); *limit 4·SN·D* abandons sources four times later than the default. "
        "Gaps are to the best-known optimum above.\n")
    add("| optimiser | median f | best f | worst f | median gap | feasible runs | collision-free (brute force) "
        "| median wall time per run |")
    add("|---|---|---|---|---|---|---|---|")
    reference = best[comparison_case].f
    present = [o for o in OPTIMISERS if _select(records, comparison_case, o)]
    for o in present:
        runs = _select(records, comparison_case, o)
        f = np.array([r.f for r in runs])
        clear = sum(brute_force_collision_free(r) for r in runs if r.feasible)
        wall = np.median([r.wall_time_s for r in runs])
        add(f"| {o} | {np.median(f):.4f} | {f.min():.4f} | {f.max():.4f} | {_gap(np.median(f), reference)} | "
            f"{_share(runs)} | {clear}/{sum(r.feasible for r in runs)} of the feasible | {wall:.1f} s |")
    add("")
    add("*Collision-free (brute force)* re-checks every run reported feasible with code independent of "
        "the planner's segment–circle distance: 50 points along every link at every dense sample, "
        "against the true circle. Wall times are measured with two runs sharing the two cores; the "
        "sequential updates and niapy evaluate one candidate per call, the others a batch.\n")
    evals = np.linspace(budget / CHECKPOINTS, budget, CHECKPOINTS)
    histories, bands = [], []
    drawn = [o for o in CONVERGENCE_PLOTTED if o in present]
    for o in drawn:
        h = np.array([r.history_f for r in _select(records, comparison_case, o)])
        histories.append((o, evals, np.median(h, axis=0)))
        bands.append((np.quantile(h, 0.25, axis=0), np.quantile(h, 0.75, axis=0)))
    # Zoom on the end game: from just below the best-known optimum to the median at 10 % budget.
    top = max(float(h[2][CHECKPOINTS // 10]) for h in histories)
    plots.plot_convergence(histories, figures / "comparison_convergence.png", band=bands,
                           ylim=(0.98 * reference, 1.1 * top), log=False,
                           title=f"{comparison_case}: median best f over {seeds} seeds (band: 25–75 %)")
    add(f"![Median best f against evaluations for {', '.join(drawn)}; band from the 25th to the 75th "
        "percentile](figures/comparison_convergence.png)\n")

    # ---- figures
    for robot_key, title in FIGURE_TITLES.items():
        names = figures_of(records, robot_key, title, figures, budget)
        add(f"## Figures for the median runs: {title}\n")
        add("In the manner of the paper's figures 3 (joint angles), 4 (torques, limits dashed) and 5 "
            "(best fitness against evaluations); solid lines are the obstacle case, dashed the free "
            "case.\n")
        for key in ("angles", "torques", "convergence", "motion free", "motion obstacle"):
            add(f"![{title}: {key}](figures/{names[key]})")
        add("")

    add(_explanation(records, best))
    lines += ["", time_optimal_section(time_optimal_rows(records), command)]
    return write_text(out_dir / "RESULTS.md", "\n".join(lines) + "\n")


def feasible_reference(records: Sequence[RunRecord], best: dict[str, BestKnown], case: str) -> float:
    """The best-known feasible f of a case: the search's point where it is feasible at the dense
    check, or any run's feasible end if lower."""
    feasible = [r.f for r in records if r.case == case and r.feasible]
    if best[case].feasible:
        feasible.append(best[case].f)
    return min(feasible) if feasible else float("nan")


def _write_best_known(best: dict[str, BestKnown], path: Path) -> None:
    """The best-known points in full precision, so that anyone can decode and check them."""
    cases = {c: {"f": b.f, "feasible": b.feasible, "origin": b.origin, "names": problem_of(c).names,
                 "x": b.x.tolist()} for c, b in best.items()}
    write_text(path, json.dumps(cases, indent=1) + "\n")


def _median(records, case: str, optimiser: str, key: str = "f") -> float:
    runs = _select(records, case, optimiser)
    return float(np.median([r.terms[key] if key in r.terms else getattr(r, key) for r in runs]))


def _active_bounds(best: BestKnown) -> list[str]:
    """Names of the decision variables that sit on a bound at the best-known point."""
    problem = problem_of(best.case)
    low, high = problem.bounds.T
    on = (np.abs(best.x - low) < 1e-6) | (np.abs(best.x - high) < 1e-6)
    return [name for name, hit in zip(problem.names, on, strict=True) if hit]


def _explanation(records: Sequence[RunRecord], best: dict[str, BestKnown]) -> str:
    med = {c: {k: _median(records, c, PAPER_OPTIMISER, k) for k, _ in TERMS} for c in CASES}
    free, obstacle = med["2R free"], med["2R obstacle"]
    paper_free, paper_obstacle = PAPER_TABLE_1["free"], PAPER_TABLE_1["obstacle"]
    weighted = 2 * paper_free["f_q"] + 2 * paper_free["f_c"] + paper_free["t_T"]
    dearer = [k for k, _ in TERMS if obstacle[k] > free[k]]
    costs = ("costs more than the free one in every term, as in the paper" if len(dearer) == len(TERMS)
             else f"costs more than the free one in {', '.join(dearer)}")
    arm3 = problem_of("3R free").arm
    run3 = median_run(_select(records, "3R free", PAPER_OPTIMISER))
    peak3 = solution_of(run3).peak_torque_Nm
    shoulder3 = f"{peak3[0]:.1f} N·m against its {arm3.torque_limits_Nm[0]:g} N·m limit"
    runs3 = _select(records, "3R free", PAPER_OPTIMISER)
    over3 = [r.torque_excess_Nm for r in runs3 if not r.feasible]
    if over3:
        infeasible3 = (f"{len(over3)} of the {len(runs3)} runs exceed it, by a median "
                       f"{np.median(over3):.3g} N·m: that, not a collision, is what makes them "
                       "infeasible (see the torque-excess row)")
    else:
        infeasible3 = "yet every run stays within it at the dense check"
    comparison = "2R obstacle"
    reference = best[comparison].f
    gaps = {o: (_median(records, comparison, o) - reference) / reference for o in OPTIMISERS
            if _select(records, comparison, o)}
    winner = min(gaps, key=gaps.get)
    ours = [o for o in gaps if o.startswith("ABC")]
    best_ours = min(ours, key=gaps.get)
    niapy = (f" niapy's ABC ends {100 * gaps['niapy ABC']:+.2f} % off, against {100 * gaps[PAPER_OPTIMISER]:+.2f} % "
             "for ours without polish." if "niapy ABC" in gaps else "")
    active = ", ".join(_active_bounds(best[comparison])) or "none"
    return f"""## What matches the paper, what cannot, and why

**What matches.** The shape of the solutions. In free space the 2R arm turns fully stretched:
joint 1 sweeps π/2 while joint 2 stays at 0, so the joint travel is f_q = {free['f_q']:.4f} rad
(median) against the paper's {paper_free['f_q']:.4f} rad, and its joint plot (joint 1 over
~1.6 rad, joint 2 ~0) is ours. With the obstacle the elbow folds to let the arm pass it and
unfolds again, and the joint travel jumps to {obstacle['f_q']:.4f} rad against the paper's
{paper_obstacle['f_q']:.4f}; the obstacle case {costs}.

**What cannot match, and why** (docs/METHOD.md §7):

- *Reach.* Two links of 0.3048 m reach 0.6096 m, so the paper's points at 0.76 m are out of reach
  for its own arm. We run the 2R at the paper's directions at full reach and the paper's own
  points on a 3-link human arm (0.3048 + 0.3048 + 0.1504 = 0.76 m), which its variable list
  [q1, q2, q3, q̇1, q̇2, q̇3, t1, t2] and "one degree of redundancy" also suggest.
- *Time and torque.* With 175 g links the torques of the 2R stay below 45 and 20 N·m even for a
  quarter turn in 0.1 s, so nothing but the 0.1 s lower bound of each segment limits the time
  term: our median t_T is {free['t_T']:.4f} s (free) against the paper's {paper_free['t_T']:.4f} s.
  The paper's torque plots (~33 N·m over 2 s) cannot come from these masses. On the longer 3R arm
  the torque limit does bind: its median free run takes {med['3R free']['t_T']:.4f} s, with a peak
  shoulder torque of {shoulder3}. The penalty formulation prices excess torque at 1 per N·m, so
  the optimum rides the limit; at the 10× dense check {infeasible3}. `--mode feasibility` is the
  remedy when the limit must hold strictly.
- *Path length.* The tip of a 0.6096 m arm turning a quarter circle travels 0.9576 m; our median
  f_c is {free['f_c']:.4f} m. The paper's {paper_free['f_c']:.4f} m is more than three times that
  and cannot come from a quarter turn of this arm.
- *Fitness.* The paper's fitness does not equal its own weighted sum: 2·{paper_free['f_q']} +
  2·{paper_free['f_c']} + {paper_free['t_T']} = {weighted:.3f}, not {paper_free['f']}. Ours is
  computed from the formula, so it is smaller mostly because t_T and f_c are.

**Is ABC the right tool?** Not on its own, on this problem. At equal budget on the 2R obstacle
case the best median comes from {winner} ({100 * gaps[winner]:+.2f} % from the best-known
optimum); the paper's ABC ends {100 * gaps[PAPER_OPTIMISER]:+.2f} % off, and the best of our ABC
variants, {best_ours}, {100 * gaps[best_ours]:+.2f} %.{niapy} At the best-known point these
decision variables sit on a bound: {active}; the rest of the optimum lies in a narrow, curved
valley. ABC moves one coordinate at a time, which finds the right basin but creeps along such a
valley (as on Rosenbrock in `docs/PERFORMANCE.md`); differential evolution's difference vectors
follow it, and so does a local simplex, which is why spending the last 10 % of the budget on a
Nelder–Mead polish closes most of the gap. The runs that stay far off sit in other basins (the
elbow folded the other way, or a long last segment), which a local polish cannot leave.
"""


# ------------------------------------------------------------ time-optimal reference (toppra)
TIME_OPTIMAL_BEGIN = "<!-- time-optimal reference: begin -->"
TIME_OPTIMAL_END = "<!-- time-optimal reference: end -->"


def time_optimal_rows(records: Sequence[RunRecord]) -> dict[str, list[dict]]:
    """Per case, for every run of the paper's ABC: its duration and the time-optimal one of its path."""
    rows: dict[str, list[dict]] = {}
    for record in records:
        if record.optimiser != PAPER_OPTIMISER:
            continue
        problem, solution = problem_of(record.case), solution_of(record)
        row = {"seed": record.seed, "plan_s": float(solution.terms.t_T), "feasible": record.feasible}
        try:
            reference = time_optimal(problem, solution)
            row.update(optimal_s=reference.duration_s, saved=reference.saved_fraction,
                       optimal_feasible=reference.feasible_without_coal, speed_bound=reference.speed_bound_reached)
        except RetimeError as exc:
            row.update(error=str(exc))
        rows.setdefault(record.case, []).append(row)
    return rows


def time_optimal_section(rows: dict[str, list[dict]], command: str) -> str:
    """The page's section on how much of each plan's duration the time-optimal timing leaves."""
    lines = [
        TIME_OPTIMAL_BEGIN,
        "## A time-optimal reference (toppra)\n",
        f"`{command}`. For the path of every run of the paper's ABC above, toppra (time-optimal path "
        "parameterisation) finds the fastest rest-to-rest timing under the same torque limits: its "
        "`JointTorqueConstraint` gets Pinocchio's RNEA as the inverse dynamics, on the path parameterised by "
        "its joint-space length; the retimed motion is checked on its own samples (torques, joint limits, "
        "obstacles), on both sides of every grid point and between them, the limits tightened until it holds "
        "(`abc_traj/planning/retime.py`; feasible as the plans are counted, with the links as lines). "
        "`abc-traj plan --retime` applies it. Median (best – worst) over the seeds:\n",
        "| case | runs | plan's t_T (s) | plan feasible | time-optimal (s) | left on the table "
        "| time-optimal feasible (its check) | joint-speed bound reached |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for case, case_rows in rows.items():
        done = [r for r in case_rows if "error" not in r]
        if not done:
            lines.append(f"| {case} | {len(case_rows)} | {_stats([r['plan_s'] for r in case_rows])} "
                         f"| {_share(case_rows)} | – | – | – | – |")
            continue
        saved = np.array([100 * r["saved"] for r in done])
        lines.append(
            f"| {case} | {len(done)} of {len(case_rows)} | {_stats([r['plan_s'] for r in done])} "
            f"| {sum(r['feasible'] for r in done)}/{len(done)} | {_stats([r['optimal_s'] for r in done])} "
            f"| {np.median(saved):.0f} % ({saved.max():.0f} – {saved.min():.0f} %) "
            f"| {sum(r['optimal_feasible'] for r in done)}/{len(done)} "
            f"| {sum(r['speed_bound'] for r in done)}/{len(done)} |"
        )
    errors = sorted({r["error"] for case_rows in rows.values() for r in case_rows if "error" in r})
    if errors:
        lines.append("\nRuns without a reference: " + "; ".join(errors) + ".")
    lines += [
        "",
        "*Left on the table* is the share of the plan's duration that the time-optimal timing of the same "
        "path saves. In the free cases the plans sit at the 0.1 s minimum of each segment, and still the "
        "torque limits allow a timing about twice as fast: with 175 g links the bound on the segment times, "
        "not the torques, sets the plans' pace (the paper's 2 s are slower still). Around the obstacle the "
        "plans take longer again, as ABC leaves their timing far from the optimum. Only the time term t_T "
        "of f changes with the timing; the path, and so f_q and f_c, stay the same. A run whose plan is "
        "infeasible (a torque over its limit, a collision) can have a feasible reference when only its "
        "timing was at fault, and not when its path collides.",
        TIME_OPTIMAL_END,
    ]
    return "\n".join(lines)


def replace_section(page: str, section: str) -> str:
    """``page`` with its time-optimal section replaced by ``section`` (appended if it has none)."""
    if TIME_OPTIMAL_BEGIN in page and TIME_OPTIMAL_END in page:
        head, rest = page.split(TIME_OPTIMAL_BEGIN, 1)
        return head + section + rest.split(TIME_OPTIMAL_END, 1)[1]
    return page.rstrip("\n") + "\n\n" + section + "\n"
