#!/usr/bin/env python3
"""Plan random arms and scenes with every method over several seeds; write docs/PLANNER_STUDY.md.

    python scripts/study_planner.py                    # 12 random scenes x 5 seeds x 4 methods, 20 000 evaluations
    python scripts/study_planner.py --paper-cases --out paper_cases.md   # the paper's four cases instead
    python scripts/study_planner.py --scenes 3 --seeds 2 --evals 2000 --out /tmp/study.md   # a smoke run
    python scripts/study_planner.py --methods "hybrid (default)" --variant "starts=6" --out variants.md
        # the default planner against itself with other settings (abc_traj.planning.hybrid.HybridSettings)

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
    parser.add_argument("--scene-seed", type=int, default=2026, help="seed of the scene family (default 2026)")
    parser.add_argument("--paper-cases", action="store_true", help="the paper's four cases instead of random scenes")
    parser.add_argument("--processes", type=int, default=cpu_count(), help="worker processes (default: cores)")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), metavar="NAME",
                        help=f"methods compared (default {list(METHODS)}; any of {list(OPTIMISERS)})")
    parser.add_argument("--variant", action="append", default=[], metavar="SETTINGS",
                        help="also the default planner with these settings, e.g. 'starts=6, sigma=0.1' "
                             "(abc_traj.planning.hybrid.HybridSettings); repeat for several")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "PLANNER_STUDY.md", help="page to write")
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.seeds < 1 or args.evals < 200:
        parser.error("--scenes and --seeds must be >= 1 and --evals >= 200")
    methods = list(args.methods)
    unknown = [m for m in methods if m not in OPTIMISERS]
    if unknown:
        parser.error(f"--methods takes names of {list(OPTIMISERS)}, not {unknown}")
    try:
        methods += [hybrid_variant(v) for v in args.variant]
    except ValueError as exc:
        parser.error(str(exc))
    cases = list(CASES) if args.paper_cases else random_cases(args.scenes, args.scene_seed)
    tasks = [(case, method, seed, args.evals)
             for case in cases for method in dict.fromkeys(methods) for seed in range(args.seeds)]
    started = time.perf_counter()
    with tqdm(total=len(tasks), unit="run", desc="runs") as bar:
        records = run_tasks(tasks, args.processes, progress=lambda r: bar.update())
    command = shlex.join(["python", "scripts/study_planner.py", *(sys.argv[1:] if argv is None else argv)])
    path = write_study(records, args.out, command=command, budget=args.evals,
                       wall_time_s=time.perf_counter() - started)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
