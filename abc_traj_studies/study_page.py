"""``docs/PLANNER_STUDY.md`` and pages like it: every method on random arms and scenes (or the
paper's cases), each scene's median gap to the best feasible run, and a summary per method."""

from __future__ import annotations

import datetime
import platform
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from abc_traj.io.outputs import write_text

from .experiments import CASES, RunRecord, cpu_count, problem_of

__all__ = ["write_study"]


def _run_gaps(records: Sequence[RunRecord], best: dict[str, float]) -> np.ndarray:
    """Each run's gap to its scene's best feasible f, +inf for a run that is not feasible (on
    scenes where some run is)."""
    return np.array([(r.f - best[r.case]) / best[r.case] if r.feasible else np.inf
                     for r in records if r.case in best])


def _percent(value: float) -> str:
    return "∞" if not np.isfinite(value) else f"{100 * value:+.2f} %"


def _percentiles(gaps: np.ndarray, *quantiles: float) -> list[str]:
    """Percentiles of some gaps as percentages, "–" for each where there are none (no scene
    with a feasible run)."""
    return [_percent(np.percentile(gaps, q, method="higher")) if len(gaps) else "–" for q in quantiles]


def write_study(records: Sequence[RunRecord], path: Path, *, command: str, budget: int, wall_time_s: float,
                families: dict[str, str] | None = None, equal_time: bool = False) -> Path:
    """``docs/PLANNER_STUDY.md``: every method on random arms and scenes, gaps to the best run.

    The reference of a scene is the lowest f of any run of any method on it that is feasible at
    the dense check (no better optimum is known for a random scene). Beside each method's median
    of the scenes' median gaps, the 90th percentile and the worst of its single runs' gaps (a run
    that is not feasible counts as an infinite gap), overall and per family (``families``: case →
    family name). With ``equal_time`` every method but the default had the default's wall time on
    the same scene and seed.
    """
    scenes = sorted({r.case for r in records}, key=lambda c: [r.case for r in records].index(c))
    methods = sorted({r.optimiser for r in records}, key=lambda o: [r.optimiser for r in records].index(o))
    families = families or {scene: "all scenes" for scene in scenes}
    paper = all(c in CASES for c in scenes)
    about = ("The paper's four cases (docs/METHOD.md §7)." if paper else
             "Each scene comes from `abc_traj_studies.random_scenes` (2 to 4 uniform rods in a vertical or "
             "horizontal plane, random lengths, masses and torque limits, joint velocity limits of 10 rad/s, "
             "start and goal in reach, 0 to 3 circles); a family is the scenes of one scene seed, drawn "
             "afresh for each measurement; docs/METHOD.md §6 says on which families the planner's settings "
             "were chosen.")
    budget_text = (f"The default planner has {budget} evaluations a run; every other method has the default's "
                   "wall time on the same scene and seed, on the same machine in the same run (its evaluations "
                   f"capped at {50 * budget})." if equal_time else f"Every run has {budget} evaluations.")
    lines = [
        f"# The planner on {'the paper' + chr(39) + 's cases' if paper else 'random arms and scenes'}"
        f"{', at equal wall time' if equal_time else ''}\n",
        f"Regenerate this page with `{command}`. Last run: {datetime.date.today().isoformat()}, "
        f"{platform.machine()}, {cpu_count()} cores, {wall_time_s / 60:.1f} min, on a machine shared with "
        f"other work (wall times are only comparable within the page). {about} {budget_text} *Gap* is the "
        "median f over the seeds against the best f that any run of any method found feasible on that "
        "scene; *feasible* counts the runs that pass the dense re-check (torque, joint and velocity limits, "
        "no link in an obstacle, between the samples too). A run's gap is ∞ where it is not feasible on a "
        "scene where some run is. The default minimises the cost under Deb's rules on every constraint; "
        "the paper's ABC the paper's penalised fitness f / f_ob, as the paper does, which has a term for "
        "the torque excess and the obstacles but none for the joint and velocity limits, so its plans can "
        "break those; every other optimiser what `plan()` gives it, f times 1 + 1000 · violation, which "
        "counts every constraint, and its plan is the best point it evaluated under Deb's rules.\n",
        "| scene | " + " | ".join(f"{m}: gap, feasible" for m in methods) + " |",
        "|---|" + "---|" * len(methods),
    ]
    summary = {m: {"gaps": [], "feasible": 0, "runs": 0, "walls": [], "evals": []} for m in methods}
    best: dict[str, float] = {}
    for scene in scenes:
        runs = [r for r in records if r.case == scene]
        feasible = [r.f for r in runs if r.feasible]
        if feasible:
            best[scene] = min(feasible)
        cells = []
        for m in methods:
            mine = [r for r in runs if r.optimiser == m]
            ok = sum(r.feasible for r in mine)
            summary[m]["feasible"] += ok
            summary[m]["runs"] += len(mine)
            summary[m]["walls"] += [r.wall_time_s for r in mine]
            summary[m]["evals"] += [r.nfev for r in mine]
            if scene not in best:
                cells.append(f"– , {ok}/{len(mine)}")
                continue
            gap = (np.median([r.f for r in mine]) - best[scene]) / best[scene]
            summary[m]["gaps"].append(gap)
            cells.append(f"{100 * gap:+.2f} %, {ok}/{len(mine)}")
        problem = problem_of(scene)
        lines.append(f"| {problem.arm.n} links, {len(problem.obstacles)} obstacles ({scene}) | "
                     + " | ".join(cells) + " |")
    lines += ["",
              "| method | median of the scenes' gaps | worst scene's gap | runs: 90th percentile gap | "
              "worst run's gap | feasible runs | median wall time per run | median evaluations |",
              "|---|---|---|---|---|---|---|---|"]
    for m in methods:
        g = np.array(summary[m]["gaps"])
        runs = _run_gaps([r for r in records if r.optimiser == m], best)
        median = _percent(np.median(g)) if len(g) else "–"
        lines.append(f"| {m} | {median} | {_percentiles(g, 100)[0]} | " + " | ".join(_percentiles(runs, 90, 100))
                     + f" | {summary[m]['feasible']}/{summary[m]['runs']} | {np.median(summary[m]['walls']):.1f} s | "
                     f"{int(np.median(summary[m]['evals']))} |")
    names = list(dict.fromkeys(families[s] for s in scenes))
    if len(names) > 1:
        lines += ["", "Per family, each method's runs: median, 90th percentile and worst gap.", "",
                  "| method | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for m in methods:
            cells = []
            for name in names:
                runs = _run_gaps([r for r in records if r.optimiser == m and families[r.case] == name], best)
                cells.append("–" if not len(runs) else
                             f"{_percent(np.median(runs))}, " + ", ".join(_percentiles(runs, 90, 100)))
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return write_text(path, "\n".join(lines) + "\n")
