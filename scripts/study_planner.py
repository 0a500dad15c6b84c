#!/usr/bin/env python3
"""Plan random arms and scenes with every method over several seeds; write docs/PLANNER_STUDY.md.

    python scripts/study_planner.py                    # 12 random scenes x 5 seeds x 4 methods, 20 000 evaluations
    python scripts/study_planner.py --paper-cases --out paper_cases.md   # the paper's four cases instead
    python scripts/study_planner.py --scenes 3 --seeds 2 --evals 2000 --out /tmp/study.md   # a smoke run
    python scripts/study_planner.py --methods "hybrid (default)" --variant "starts=6" --out variants.md
        # the default planner against itself with other settings (abc_traj.planning.hybrid.HybridSettings)
    python scripts/study_planner.py --equal-time --families 3 --scenes 5 --seeds 3 \
        --methods "hybrid (default)" "scipy DE" CMA-ES NGOptBase "pygmo sade" "pygmo ABC" --out docs/EQUAL_TIME.md
        # each peer gets the default's wall time on the same scene and seed (bench extra: cma, nevergrad, pygmo)

The scenes come from abc_traj_studies.random_scenes; the runs from abc_traj_studies.experiments.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from tqdm import tqdm

from abc_traj.config import DEFAULTS
from abc_traj_studies.experiments import (
    CASES,
    DEFAULT_OPTIMISER,
    OPTIMISERS,
    PAPER_OPTIMISER,
    cpu_count,
    hybrid_variant,
    random_cases,
    run_tasks,
)
from abc_traj_studies.study_page import write_study

REPO = Path(__file__).resolve().parents[1]
METHODS = (DEFAULT_OPTIMISER, PAPER_OPTIMISER, "scipy DE", "CMA-ES")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=12, help="random scenes (default 12)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per scene and method (default 5)")
    parser.add_argument("--evals", type=int, default=DEFAULTS.max_evals,
                        help=f"evaluations per run (default {DEFAULTS.max_evals})")
    parser.add_argument("--scene-seed", type=int, default=None,
                        help="seed of the first scene family (default: a fresh one, from the clock; the page "
                             "gives the command with it)")
    parser.add_argument("--families", type=int, default=1,
                        help="scene families, from --scene-seed, --scene-seed + 1, ... (default 1)")
    parser.add_argument("--equal-time", action="store_true",
                        help="every other method gets the wall time of the default's run on the same scene and "
                             "seed (its evaluations capped at 50x --evals) instead of --evals")
    parser.add_argument("--paper-cases", action="store_true", help="the paper's four cases instead of random scenes")
    parser.add_argument("--processes", type=int, default=cpu_count(), help="worker processes (default: cores)")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), metavar="NAME",
                        help=f"methods compared (default {list(METHODS)}; any of {list(OPTIMISERS)})")
    parser.add_argument("--variant", action="append", default=[], metavar="SETTINGS",
                        help="also the default planner with these settings, e.g. 'starts=6, sigma=0.1' "
                             "(abc_traj.planning.hybrid.HybridSettings); repeat for several")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "PLANNER_STUDY.md", help="page to write")
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.seeds < 1 or args.evals < 200 or args.families < 1:
        parser.error("--scenes, --seeds and --families must be >= 1 and --evals >= 200")
    if args.scene_seed is None:  # a fresh family each time the planner is measured, named on the page
        args.scene_seed = int(time.time()) % 1_000_000
    if args.equal_time and DEFAULT_OPTIMISER not in args.methods:
        parser.error(f"--equal-time gives every method the wall time of {DEFAULT_OPTIMISER!r}: add it to --methods")
    methods = list(args.methods)
    unknown = [m for m in methods if m not in OPTIMISERS]
    if unknown:
        parser.error(f"--methods takes names of {list(OPTIMISERS)}, not {unknown}")
    try:
        methods += [hybrid_variant(v) for v in args.variant]
    except ValueError as exc:
        parser.error(str(exc))
    families = ({case: "the paper's cases" for case in CASES} if args.paper_cases else
                {case: f"family {args.scene_seed + k}" for k in range(args.families)
                 for case in random_cases(args.scenes, args.scene_seed + k)})
    cases = list(families)
    methods = list(dict.fromkeys(methods))
    first = [DEFAULT_OPTIMISER] if args.equal_time else methods
    # every optimiser sees every constraint: the others minimise what plan() gives them
    tasks = [(case, method, seed, args.evals, None, "constrained") for case in cases for method in first
             for seed in range(args.seeds)]
    started = time.perf_counter()
    with tqdm(total=len(tasks) * (len(methods) if args.equal_time else 1), unit="run", desc="runs") as bar:
        records = run_tasks(tasks, args.processes, progress=lambda r: bar.update())
        if args.equal_time:  # the peers, each in the default's time on the same scene and seed
            wall = {(r.case, r.seed): r.wall_time_s for r in records}
            timed = [(case, method, seed, 50 * args.evals, wall[case, seed], "constrained") for case in cases
                     for method in methods if method != DEFAULT_OPTIMISER for seed in range(args.seeds)]
            records += run_tasks(timed, args.processes, progress=lambda r: bar.update())
    given = sys.argv[1:] if argv is None else list(argv)
    if "--scene-seed" not in given:
        given += ["--scene-seed", str(args.scene_seed)]
    command = shlex.join(["python", "scripts/study_planner.py", *given])
    path = write_study(records, args.out, command=command, budget=args.evals,
                       wall_time_s=time.perf_counter() - started, families=families, equal_time=args.equal_time)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
