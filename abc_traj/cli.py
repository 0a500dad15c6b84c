"""The command line: ``abc-traj-plan URDF [options]`` (also ``python scripts/plan.py``).

Bad input ends with exit code 2 and one line on stderr, before anything is written.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from .cost import PAPER_WEIGHTS
from .planner import METHODS, MODES, PlanResult, default_colony_size, endpoints, plan, result_dict, write_trajectory_csv
from .problem import PlanningProblem
from .robot import PlanarArm, RobotModelError, UnreachableError

PROG = "abc-traj-plan"
EXIT_BAD_INPUT = 2

DESCRIPTION = """\
Plan an optimal point-to-point motion for a planar arm with the Artificial Bee Colony.

All points are in the arm's plane (metres): origin at the first joint, y world up when the
plane is vertical (else world +Y projected onto the plane), x = y x normal. With no start or
goal it runs the paper's free-workspace case for the robot: from straight down at full reach,
(0, -R), to straight out along +x at full reach, (R, 0), R the arm's reach.
"""

EPILOG = """\
outputs in --out: result.json, trajectory.csv, joint_angles.png, torques.png,
convergence.png, motion.png and replay.html (open it in a browser from disk).
example: %(prog)s robots/planar_2r.urdf --obstacle 0.30 -0.30 0.05 --no-replay
"""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise _BadInput(f"{message} (see --help)")


class _BadInput(Exception):
    """An input problem, reported as one line on stderr with exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog=PROG,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("urdf", type=Path, help="URDF of a planar serial arm (revolute/continuous joints, parallel axes)")
    where = p.add_argument_group("start and goal (plane coordinates, m; or joint angles, rad)")
    start = where.add_mutually_exclusive_group()
    start.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"),
                       help="start tip point in m (default: (0, -reach)). On a 2-link arm the start "
                            "takes the non-negative elbow bend unless --elbow; on 3 or more links "
                            "the posture of z = 0: the last link in line with the shoulder-to-point "
                            "line, elbow bend non-negative")
    start.add_argument("--start-q", nargs="+", type=float, metavar="Q", help="start joint angles in rad, one per joint")
    goal = where.add_mutually_exclusive_group()
    goal.add_argument("--goal", nargs=2, type=float, metavar=("X", "Y"),
                      help="goal tip point in m (default: (reach, 0)). On 3 or more links the goal "
                           "posture is optimised (n - 2 parameters z)")
    goal.add_argument("--goal-q", nargs="+", type=float, metavar="Q", help="goal joint angles in rad, one per joint")
    where.add_argument("--elbow", choices=("up", "down"),
                       help="2-link arms: elbow branch for start and goal; up = elbow counter-clockwise "
                            "of the shoulder-to-tip line (above it when reaching right). Default: start "
                            "down (non-negative elbow angle), goal the branch nearer the start")
    where.add_argument("--tip", metavar="NAME", help="frame used as the tip (default: the last frame of the URDF)")
    scene = p.add_argument_group("scene and cost")
    scene.add_argument("--obstacle", nargs=3, type=float, action="append", default=[],
                       metavar=("CX", "CY", "R"), help="circular obstacle: centre (m) and radius (m, > 0); repeatable")
    scene.add_argument("--margin", type=float, default=0.01, metavar="M",
                       help="safety margin in m added to every radius while optimising (default 0.01); "
                            "the reported clearance is against the true radius")
    scene.add_argument("--weights", nargs=4, type=float, default=list(PAPER_WEIGHTS),
                       metavar=("B1", "B2", "B3", "B4"),
                       help="weights of f_ot (N·m), f_q (rad), f_c (m), t_T (s); default 1 2 2 1")
    scene.add_argument("--torque-limits", nargs="+", type=float, metavar="T",
                       help="torque limits in N·m, one per joint (default: the URDF's effort limits)")
    scene.add_argument("--gravity", nargs=3, type=float, metavar=("GX", "GY", "GZ"),
                       help="world gravity in m/s² (default 0 0 -9.81)")
    scene.add_argument("--via-points", type=int, default=1, metavar="N", help="number of via points (default 1)")
    scene.add_argument("--samples", type=int, default=50, metavar="K",
                       help="samples per segment for the cost (default 50); the result is re-checked at 10x")
    opt = p.add_argument_group("optimiser")
    opt.add_argument("--method", choices=METHODS, default="hybrid",
                     help="hybrid (default): bee colony, then CMA-ES refinement of its best sources, then "
                          "the timing stretched where the dense check finds a torque over its limit; "
                          "paper: the paper's plain ABC (penalty), as it is")
    opt.add_argument("--colony", type=int, default=None, metavar="N",
                     help="ABC colony size, even (default 20 for hybrid, 10 for paper)")
    opt.add_argument("--evals", type=int, default=20_000, metavar="N", help="evaluation budget (default 20000)")
    opt.add_argument("--seed", type=int, default=0, metavar="N", help="seed of every random choice (default 0)")
    opt.add_argument("--mode", choices=MODES, default=None,
                     help="with --method paper: penalty (default) minimises f as the paper does; "
                          "feasibility applies Deb's rules on the violation")
    opt.add_argument("--update", choices=("batch", "sequential"), default="batch",
                     help="with --method paper: ABC update, batch (one vectorised call per phase, "
                          "default) or sequential")
    opt.add_argument("--polish", action="store_true",
                     help="with --method paper: spend the last 10%% of --evals on a bounded "
                          "Nelder-Mead search from the best point")
    out = p.add_argument_group("output")
    out.add_argument("--out", type=Path, default=Path("out"), metavar="DIR", help="output folder (default out/)")
    out.add_argument("--no-replay", action="store_true",
                     help="do not serve the live replay on 127.0.0.1 (replay.html is written anyway)")
    out.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _finite(values, what: str) -> None:
    if values is not None and not np.all(np.isfinite(values)):
        raise _BadInput(f"{what} must be finite numbers, got {' '.join(str(v) for v in values)}")


def _build_problem(args: argparse.Namespace) -> tuple[PlanarArm, PlanningProblem, list[str]]:
    """Load the robot and set up the problem; every failure is a _BadInput line."""
    for name in ("start", "start_q", "goal", "goal_q", "weights", "torque_limits", "gravity"):
        _finite(getattr(args, name), "--" + name.replace("_", "-"))
    for obstacle in args.obstacle:
        _finite(obstacle, "--obstacle")
    _finite([args.margin], "--margin")
    if args.colony is not None and (args.colony < 4 or args.colony % 2):
        raise _BadInput(f"--colony must be an even number of at least 4, got {args.colony}")
    colony = args.colony or default_colony_size(args.method)
    if args.evals < colony // 2:
        raise _BadInput(f"--evals must be at least colony/2 = {colony // 2}, got {args.evals}")
    if args.method != "paper" and (args.mode or args.update != "batch" or args.polish):
        raise _BadInput("--mode, --update and --polish choose variants of the paper's ABC: add --method paper")
    notes = []
    try:
        arm = PlanarArm(args.urdf, tip=args.tip, gravity=args.gravity)
    except RobotModelError as exc:
        raise _BadInput(str(exc)) from None
    n = arm.n
    for name in ("start_q", "goal_q", "torque_limits"):
        values = getattr(args, name)
        if values is not None and len(values) != n:
            raise _BadInput(f"--{name.replace('_', '-')} needs {n} numbers for the {n} joints, got {len(values)}")
    if args.elbow and n != 2:
        raise _BadInput(f"--elbow applies to 2-link arms; '{args.urdf}' has {n} joints")
    reach = arm.reach_m[1]
    start, goal = args.start, args.goal
    if start is None and args.start_q is None:
        start = (0.0, -reach)
        notes.append(f"start: (0, {-reach:.4g}) m, straight down at full reach (the paper's start direction)")
    if goal is None and args.goal_q is None:
        goal = (reach, 0.0)
        notes.append(f"goal: ({reach:.4g}, 0) m, straight out along +x at full reach (the paper's goal direction)")
    limits = args.torque_limits
    if limits is None:
        missing = [name for name, t in zip(arm.joint_names, arm.torque_limits_Nm) if np.isnan(t)]
        if missing:
            notes.append(
                f"no torque limit is given for joint(s) {', '.join(missing)} in the URDF; "
                "running without one (pass --torque-limits to set them)"
            )
    if np.allclose(arm.link_lengths_m[-1], 0.0):
        notes.append(
            f"the tip frame '{arm.tip_name}' lies on the last joint's axis, so the last link adds no "
            "length; pass --tip to choose another frame"
        )
    try:
        problem = PlanningProblem(
            arm,
            start=start,
            goal=goal,
            start_q=args.start_q,
            goal_q=args.goal_q,
            obstacles=args.obstacle,
            weights=args.weights,
            torque_limits_Nm=limits,
            via_points=args.via_points,
            samples_per_segment=args.samples,
            margin_m=args.margin,
            elbow={"up": -1, "down": 1, None: None}[args.elbow],
        )
    except (UnreachableError, ValueError) as exc:
        raise _BadInput(str(exc)) from None
    return arm, problem, notes


def _prepare_out_dir(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise _BadInput(f"--out '{out}' exists and is not a folder")
    parent = out.resolve().parent
    if not parent.is_dir():
        raise _BadInput(f"--out '{out}': its parent folder '{parent}' does not exist")


def format_report(result: PlanResult) -> str:
    """A short table of the result: f and each term, feasibility, clearance, torques, effort."""
    s, problem, arm = result.solution, result.problem, result.problem.arm
    t = s.terms
    lines = [
        f"  f      {t.f:12.6g}      (f_f {t.f_f:.6g} / f_ob {t.f_ob:.6g})",
        f"  f_ot   {t.f_ot:12.6g} N·m  peak excess torque",
        f"  f_q    {t.f_q:12.6g} rad  joint travel",
        f"  f_c    {t.f_c:12.6g} m    tip path length",
        f"  t_T    {t.t_T:12.6g} s    motion time  (segments {', '.join(f'{v:.4g}' for v in s.segment_times_s)} s)",
        f"  feasible       {'yes' if s.feasible else 'NO'}  (dense check, 10x samples)",
    ]
    for broken in s.infeasibility:
        lines.append(f"    {_reason(broken)}")
    if problem.obstacles:
        lines.append(f"  min clearance  {s.min_clearance_m * 1000:.2f} mm  (true radii; margin {problem.margin_m * 1000:g} mm)")
    else:
        lines.append("  min clearance  - (no obstacles)")
    torques = []
    for name, peak, limit in zip(arm.joint_names, s.peak_torque_Nm, problem.torque_limits_Nm):
        torques.append(f"{name} {peak:.3g}" + (f" / {limit:g} N·m" if np.isfinite(limit) else " N·m (no limit)"))
    lines.append("  peak torque    " + ", ".join(torques))
    opt = result.optimizer
    local = "CMA-ES refinement" if result.method == "hybrid" else "polish"
    polish = f", {opt.polish_nfev} in the {local}" if opt.polish_nfev else ""
    if result.time_scale != 1.0:
        lines.append(f"  timing         stretched x{result.time_scale:.6g} so that the dense check keeps the torque limits")
    lines.append(f"  evaluations    {opt.nfev} in {result.wall_time_s:.2f} s  "
                 f"(method {result.method}: {opt.nit} ABC cycles, {opt.nscout} scouts{polish})")
    return "\n".join(lines)


def _reason(broken: dict) -> str:
    """One broken constraint of the dense check, in words."""
    what = {"torque": "torque over its limit", "joint_limit": "joint outside its limit",
            "obstacle": "link inside an obstacle"}[broken["constraint"]]
    scale = 1000.0 if broken["unit"] == "m" else 1.0
    unit = "mm" if broken["unit"] == "m" else broken["unit"]
    return (f"{what}: {broken['where']}, by {broken['amount'] * scale:.4g} {unit} at t = {broken['time_s']:.4g} s "
            f"(limit {broken['limit']:g} {broken['unit']})")


def _replay_scene(result: PlanResult) -> dict:
    """What the replay shows besides the arm: obstacles, start and goal markers, tip path."""
    start, goal = endpoints(result)
    return {"obstacles": result.problem.obstacles, "start": start, "goal": goal,
            "tip_path": result.solution.dense.chain_m[0, :, -1]}


def _write_outputs(result: PlanResult, out: Path) -> list[Path]:
    """Write every output into a temporary folder, then move the files into ``out``."""
    from . import plots, replay

    problem, solution, arm = result.problem, result.solution, result.problem.arm
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".abc-traj-", dir=out))
    try:
        document = result_dict(result)
        (staging / "result.json").write_text(json.dumps(document, indent=1))
        write_trajectory_csv(solution, arm.joint_names, staging / "trajectory.csv")
        dense = solution.dense
        run = plots.Run(
            label=Path(arm.urdf_path).stem,
            t_s=dense.samples.t[0],
            q_rad=dense.samples.q[0],
            tau_Nm=dense.tau_Nm[0],
            chain_m=dense.chain_m[0],
        )
        scene = _replay_scene(result)
        plots.plot_joint_angles([run], arm.joint_names, staging / "joint_angles.png")
        plots.plot_torques([run], arm.joint_names, problem.torque_limits_Nm, staging / "torques.png")
        plots.plot_convergence(
            [(run.label, np.array(document["history"]["nfev"]), np.array(document["history"]["best_f"]))],
            staging / "convergence.png",
        )
        plots.plot_motion(run, staging / "motion.png", obstacles=problem.obstacles,
                          margin_m=problem.margin_m, start=scene["start"], goal=scene["goal"])
        replay.write_replay_html(staging / "replay.html", arm, run.t_s, run.q_rad, **scene)
        written = []
        for item in sorted(staging.iterdir()):
            target = out / item.name
            item.replace(target)
            written.append(target)
        return written
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        arm, problem, notes = _build_problem(args)
        _prepare_out_dir(args.out)
    except _BadInput as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT

    print(f"robot: {arm.urdf_path} ({arm.n} joints: {', '.join(arm.joint_names)}; tip '{arm.tip_name}'; "
          f"reach {arm.reach_m[1]:.4g} m)")
    for note in notes:
        print(note)
    colony = args.colony or default_colony_size(args.method)
    print(f"decision vector: {problem.dim} parameters; method {args.method}, ABC colony {colony}, "
          f"{args.evals} evaluations, seed {args.seed}")

    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=args.evals, unit="eval", desc="ABC", file=sys.stderr, dynamic_ncols=True)

    def progress(nfev: int, best: float) -> None:
        bar.update(nfev - bar.n)
        bar.set_postfix_str(f"best f {best:.6g}", refresh=False)

    try:
        result = plan(problem, method=args.method, colony_size=args.colony, max_evals=args.evals,
                      seed=args.seed, mode=args.mode, update=args.update, polish=args.polish,
                      progress=progress if bar else None)
        if bar is not None:
            bar.update(result.optimizer.nfev - bar.n)  # the polish, if any, reports no cycles
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted before the optimisation finished; nothing written", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()

    print(format_report(result))
    written = _write_outputs(result, args.out)
    print(f"wrote {', '.join(p.name for p in written)} to {args.out}/")
    print(f"replay: open {args.out / 'replay.html'} in a browser (works from disk, no server)")
    if not args.no_replay:
        from . import replay

        samples = result.solution.dense.samples
        replay.serve_until_interrupted(arm, samples.t[0], samples.q[0], **_replay_scene(result))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
