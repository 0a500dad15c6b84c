#!/usr/bin/env python3
"""The time-optimal reference (toppra) for the paper's cases, and the median-run figures.

    python scripts/time_optimal.py    # 30 seeds of the paper's ABC per case (≈ 5 min on 2 idle cores)

Runs the paper's ABC on the four cases of ``docs/RESULTS.md`` (the same seeded runs as its Table 1),
computes for each run's path the fastest timing under the same torque limits, writes that section of
``docs/RESULTS.md`` and redraws the figures of the median runs in ``docs/figures``. The rest of the
page comes from ``scripts/reproduce_paper.py``. The logic lives in ``abc_traj.planning.retime`` and
``abc_traj_studies.results``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from abc_traj.config import DEFAULTS
from abc_traj.io.outputs import write_text
from abc_traj_studies.experiments import CASES, PAPER_OPTIMISER, cpu_count, run_tasks
from abc_traj_studies.results import FIGURE_TITLES, figures_of, replace_section, time_optimal_rows, time_optimal_section

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=30, help="seeds per case (default 30, as docs/RESULTS.md)")
    parser.add_argument("--evals", type=int, default=DEFAULTS.max_evals,
                        help=f"evaluations per run (default {DEFAULTS.max_evals})")
    parser.add_argument("--processes", type=int, default=cpu_count(), help="worker processes (default: cores)")
    parser.add_argument("--docs", type=Path, default=REPO / "docs", help="folder of RESULTS.md and figures/")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.evals < 100:
        parser.error("--seeds must be ≥ 1 and --evals ≥ 100")
    results = args.docs / "RESULTS.md"
    if not results.is_file():
        parser.error(f"{results} does not exist (write it with scripts/reproduce_paper.py first)")

    runs = [(case, PAPER_OPTIMISER, seed, args.evals) for case in CASES for seed in range(args.seeds)]
    with tqdm(total=len(runs), unit="run", desc="runs") as bar:
        records = run_tasks(runs, args.processes, progress=lambda r: bar.update())
    for case in CASES:
        median = np.median([r.f for r in records if r.case == case])
        print(f"{case:12s} median f {median:.4f} over {args.seeds} seeds", file=sys.stderr)

    command = "python scripts/time_optimal.py" + ("" if argv is None else " " + shlex.join(argv))
    section = time_optimal_section(time_optimal_rows(records), command)
    write_text(results, replace_section(results.read_text(), section))
    figures = args.docs / "figures"
    for robot_key, title in FIGURE_TITLES.items():
        figures_of(records, robot_key, title, figures, args.evals)
    print(section)
    print(f"wrote the time-optimal section of {results} and the median-run figures in {figures}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
