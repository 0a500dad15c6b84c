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


def write_study(records: Sequence[RunRecord], path: Path, *, command: str, budget: int, wall_time_s: float) -> Path:
    """``docs/PLANNER_STUDY.md``: every method on random arms and scenes, gaps to the best run.

    The reference of a scene is the lowest f of any run of any method on it that is feasible at
    the dense check (no better optimum is known for a random scene).
    """
    scenes = sorted({r.case for r in records}, key=lambda c: [r.case for r in records].index(c))
    methods = sorted({r.optimiser for r in records}, key=lambda o: [r.optimiser for r in records].index(o))
    paper = all(c in CASES for c in scenes)
    about = ("The paper's four cases (docs/METHOD.md §7)." if paper else
             "Each scene comes from `abc_traj_studies.random_scenes` (2 to 4 uniform rods in a vertical or "
             "horizontal plane, random lengths, masses and torque limits, start and goal in reach, 0 to 3 "
             "circles); docs/METHOD.md §6 says on which families the planner's settings were chosen.")
    lines = [
        f"# The planner on {'the paper' + chr(39) + 's cases' if paper else 'random arms and scenes'}\n",
        f"Regenerate this page with `{command}`. Last run: {datetime.date.today().isoformat()}, "
        f"{platform.machine()}, {cpu_count()} cores, {wall_time_s / 60:.1f} min, on a machine shared with "
        f"other work (wall times are only comparable within the page). {about} Every run has {budget} "
        "evaluations. *Gap* is the median f over the seeds against the best f that any run of any "
        "method found feasible on that scene; *feasible* counts the runs that pass the dense re-check "
        "(torque and joint limits, no link in a circle, between the samples too).\n",
        "| scene | " + " | ".join(f"{m}: gap, feasible" for m in methods) + " |",
        "|---|" + "---|" * len(methods),
    ]
    summary = {m: {"gaps": [], "feasible": 0, "runs": 0, "walls": []} for m in methods}
    for scene in scenes:
        runs = [r for r in records if r.case == scene]
        feasible = [r.f for r in runs if r.feasible]
        best = min(feasible) if feasible else None
        cells = []
        for m in methods:
            mine = [r for r in runs if r.optimiser == m]
            ok = sum(r.feasible for r in mine)
            summary[m]["feasible"] += ok
            summary[m]["runs"] += len(mine)
            summary[m]["walls"] += [r.wall_time_s for r in mine]
            if best is None:
                cells.append(f"– , {ok}/{len(mine)}")
                continue
            gap = (np.median([r.f for r in mine]) - best) / best
            summary[m]["gaps"].append(gap)
            cells.append(f"{100 * gap:+.2f} %, {ok}/{len(mine)}")
        lines.append(f"| {problem_of(scene).arm.n} links, {len(problem_of(scene).obstacles)} circles ({scene}) | "
                     + " | ".join(cells) + " |")
    lines += ["",
              "| method | median of the scenes' gaps | worst scene's gap | feasible runs | median wall time per run |",
              "|---|---|---|---|---|"]
    for m in methods:
        g = np.array(summary[m]["gaps"])
        lines.append(f"| {m} | {100 * np.median(g):+.2f} % | {100 * g.max():+.2f} % | "
                     f"{summary[m]['feasible']}/{summary[m]['runs']} | {np.median(summary[m]['walls']):.1f} s |")
    return write_text(path, "\n".join(lines) + "\n")
