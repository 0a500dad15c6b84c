"""``abc-traj batch``: the command line of :mod:`abc_traj.batch` (a task list, times seeds, times
methods, planned on Dask)."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from ..batch.dask_engine import BadBatchInput, scheduler_address
from ..batch.runner import MAX_TASKS, BatchWriteError, run_batch, tasks_from_csv
from ..config import DEFAULTS
from ..io.inputs import BadInput
from ..io.outputs import Interrupted, SignalGuard
from ..planning import methods
from .command import EXIT_FAILED, Done, run_command

__all__ = ["build_parser", "main"]

PROG = "abc-traj batch"


def _seeds(text: str) -> list[int]:
    """``"0-2"`` → 0, 1, 2; ``"5,7-8"`` → 5, 7, 8; at most :data:`MAX_TASKS` of them."""
    try:
        ranges = []
        for part in text.split(","):
            low, _, high = part.strip().partition("-")
            ranges.append(range(int(low), int(high or low) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds are whole numbers and ranges like 0-29,40, got {text!r}") from None
    if sum(map(len, ranges)) > MAX_TASKS:  # counted before they are listed
        raise argparse.ArgumentTypeError(f"the seeds {text!r} name {sum(map(len, ranges))} seeds, more than the "
                                         f"{MAX_TASKS} plans a batch may hold")
    seeds = [seed for seeds in ranges for seed in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"the seeds {text!r} must name at least one seed, each once")
    return seeds


def _scheduler(text: str) -> str:
    try:
        scheduler_address(text)
    except BadBatchInput as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _methods(text: str) -> list[str]:
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in methods.names()]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown method(s) {', '.join(unknown) or text!r}; choose from {', '.join(methods.names())}"
        )
    return names


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # noqa: D401 - argparse API
        raise BadBatchInput(f"{message} (see --help)")


def build_parser() -> argparse.ArgumentParser:
    from ..planning.planner import default_colony_size

    p = _Parser(prog=PROG, description="Plan many motions on Dask: every row of a task list, times seeds, "
                                       "times methods; one table row and one result.json per plan.")
    p.add_argument("tasks", type=Path, help="CSV task list: columns robot, start or start_q, goal or goal_q, "
                                            "and optionally obstacles ('cx cy r; rectangle cx cy w h deg; ...'), "
                                            "link_radius (urdf or none) and name")
    p.add_argument("--seeds", type=_seeds, default=[0], metavar="S",
                   help="seeds, as numbers and ranges: 0-29 or 0,5,7-9 (default 0)")
    p.add_argument("--methods", type=_methods, default=[DEFAULTS.method], metavar="M",
                   help=f"comma list of methods from {', '.join(methods.names())} (default {DEFAULTS.method}, "
                        "the planner's default)")
    p.add_argument("--evals", type=int, default=DEFAULTS.max_evals, metavar="N",
                   help=f"evaluations per plan (default {DEFAULTS.max_evals})")
    p.add_argument("--colony", type=int, metavar="N",
                   help=f"colony size of the bee colony methods, even (default: the method's, "
                        f"{default_colony_size('hybrid')} for hybrid and {default_colony_size('paper')} for the "
                        "paper's ABC; the other optimisers have none)")
    p.add_argument("--out", type=Path, default=Path("batch"), metavar="DIR", help="output folder (default batch/)")
    p.add_argument("--table", default="plans.csv", metavar="FILE",
                   help="table file name in --out, .csv or .parquet (default plans.csv)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", type=_scheduler, metavar="tcp://HOST:PORT",
                       help="run on this dask scheduler's cluster")
    where.add_argument("--workers", type=int, metavar="N",
                       help="worker processes of the embedded cluster (default: the cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj batch``; returns the exit code (2 for bad input, 1 if a plan failed or the
    results could not be written; the rest as :func:`~abc_traj.cli.command.run_command` says)."""
    return run_command(PROG, lambda guard: _batch_command(argv, guard))


def _batch_command(argv: Sequence[str] | None, guard: SignalGuard) -> Done:
    try:
        args = build_parser().parse_args(argv)
        if args.workers is not None and args.workers < 1:
            raise BadBatchInput(f"--workers must be at least 1, got {args.workers}")
        tasks = tasks_from_csv(args.tasks, args.seeds, args.methods, evals=args.evals, colony=args.colony)
    except BadBatchInput as exc:
        raise BadInput(str(exc)) from None
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), unit="plan", desc="plans", file=sys.stderr, dynamic_ncols=True)

    def progress(row: dict) -> None:
        bar.update()
        if row["status"] != "ok":
            bar.write(f"failed: {row['name'] or row['key']} seed {row['seed']} {row['method']}: {row['error']}",
                      file=sys.stderr)

    try:
        # each plan's files are whole once written, and a re-run skips them: the wait may be cut short
        with guard.raising():
            summary = run_batch(tasks, args.out, table=args.table, scheduler=args.scheduler, workers=args.workers,
                                progress=progress if bar else None)
    except BadBatchInput as exc:
        raise BadInput(str(exc)) from None
    except BatchWriteError as exc:  # the plans finished so far are kept
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return Done(EXIT_FAILED)
    except (KeyboardInterrupt, Interrupted) as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else guard.received or signal.SIGINT
        raise Interrupted(signum, f"finished plans are kept in {args.out}/plans and a re-run goes on "
                                  "from there") from None
    finally:
        if bar is not None:
            bar.close()
    lost = ""
    if summary.lost_workers or summary.retries:
        lost = (f"; {summary.lost_workers} worker{'s' * (summary.lost_workers != 1)} lost, "
                f"{summary.retries} plan{'s' * (summary.retries != 1)} run again")
    print(f"{summary.planned} planned ({summary.failed} failed), {summary.skipped} already finished, "
          f"{summary.feasible} of {summary.planned + summary.skipped} feasible{lost}; wrote {summary.table}")
    return Done(1 if summary.failed else 0, f"the table is {summary.table}")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
