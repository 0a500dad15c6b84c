#!/usr/bin/env python3
"""Reproduce the paper's Table 1 and figures 3–5 over many seeds, compare optimisers, and write
``docs/RESULTS.md`` with its figures.

    python scripts/reproduce_paper.py                 # 30 seeds, 20 000 evaluations (≈ 15 min on 2 cores)
    python scripts/reproduce_paper.py --quick --out quick-results   # a small smoke run

The logic lives in ``abc_traj_studies.experiments`` and ``abc_traj_studies.results``.
"""

from __future__ import annotations

import argparse
import re
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from abc_traj.config import DEFAULTS
from abc_traj_studies.experiments import (
    CASES,
    OPTIMISERS,
    PAPER_OPTIMISER,
    best_known,
    cpu_count,
    run_tasks,
)
from abc_traj_studies.results import HEAD_TO_HEAD, write_results

REPO = Path(__file__).resolve().parents[1]
SLOW = re.compile("sequential|niapy")  # one candidate per call: run with --all


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=30, help="seeds per case and optimiser (default 30)")
    parser.add_argument("--evals", type=int, default=DEFAULTS.max_evals,
                        help=f"evaluations per run (default {DEFAULTS.max_evals})")
    parser.add_argument("--processes", type=int, default=cpu_count(),
                        help="worker processes of the embedded Dask cluster (default: cores)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on the Dask cluster of this scheduler instead (workers need abc_traj installed)")
    parser.add_argument("--out", type=Path, default=REPO / "docs", help="folder for RESULTS.md and figures/")
    parser.add_argument("--all", action="store_true",
                        help="also the sequential ABC variants and niapy's ABC on the 2R obstacle case (slow: one "
                             "candidate per call)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 3 seeds, 600 evaluations, a small best-known search")
    args = parser.parse_args(argv)
    if args.quick:
        args.seeds, args.evals = 3, 600
    if args.seeds < 1 or args.evals < 100:
        parser.error("--seeds must be ≥ 1 and --evals ≥ 100")
    optimisers = OPTIMISERS
    for module, name in (("niapy", "niapy ABC"), ("cma", "CMA-ES")):
        try:
            __import__(module)
        except ImportError:
            print(f"{module} is not installed (pip install -e '.[bench]'); {name} is left out", file=sys.stderr)
            optimisers = tuple(o for o in optimisers if o != name)

    tasks = []
    for case in CASES:
        # Every case: the default, the paper's ABC (with and without polish), DE and CMA-ES; the
        # 2R obstacle case also every other optimiser (the one-bee-at-a-time ones with --all).
        chosen = [o for o in HEAD_TO_HEAD if o in optimisers]
        if case == "2R obstacle":
            chosen += [o for o in optimisers if o not in chosen and (args.all or not SLOW.search(o))]
        tasks += [(case, o, seed, args.evals) for o in chosen for seed in range(args.seeds)]
    started = time.perf_counter()
    with tqdm(total=len(tasks), unit="run", desc="runs") as bar:
        records = run_tasks(tasks, args.processes, progress=lambda r: bar.update(), scheduler=args.scheduler)

    starts = {}
    for case in CASES:  # the two best feasible ends of every optimiser: their basins differ
        starts[case] = []
        for optimiser in dict.fromkeys(r.optimiser for r in records if r.case == case):
            ordered = sorted((r for r in records if r.case == case and r.optimiser == optimiser and r.feasible),
                             key=lambda r: r.f)
            starts[case] += [(f"{r.optimiser}, seed {r.seed}", r.x) for r in ordered[:2]]
    generations, restarts, local_evals = (50, 1, 1_000) if args.quick else (1500, 3, 4_000)
    print("best-known optima: large-effort search ...", file=sys.stderr)
    best = best_known(CASES, starts, generations, restarts, args.processes, local_evals, scheduler=args.scheduler)

    command = shlex.join(["python", "scripts/reproduce_paper.py", *(sys.argv[1:] if argv is None else argv)])
    path = write_results(records, best, args.out, seeds=args.seeds, budget=args.evals, command=command,
                         wall_time_s=time.perf_counter() - started)
    for case, b in best.items():
        medians = np.median([r.f for r in records if r.case == case and r.optimiser == PAPER_OPTIMISER])
        print(f"{case:12s} best-known f {b.f:.5f}; ABC median {medians:.5f}", file=sys.stderr)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
