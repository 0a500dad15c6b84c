"""The command line: ``abc-traj-plan URDF [options]`` (also ``python scripts/plan.py``).

Bad input ends with exit code 2 and one line on stderr, before anything is written.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

# Only the standard library and these two at import time: the signal guard must be in place
# before the slow imports (numpy, Pinocchio), which happen inside main().
from .inputs import EXIT_BAD_INPUT, ArgumentParser, BadInput, output_folder, real, tolerate_terminal_encoding, whole
from .outputs import Interrupted, SignalGuard, check_output_folder, strict_json, write_folder

if TYPE_CHECKING:
    from .planner import PlanResult
    from .problem import PlanningProblem
    from .robot import PlanarArm

PROG = "abc-traj-plan"
EXIT_FAILED = 1  # the run could not finish: writing the results or serving the replay failed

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


# The allowed range of every number (SI units). Wide enough for any real arm, tight enough that
# no value overflows the cost, exhausts memory up front or runs for hours.
COORDINATE_M = real(-1e3, 1e3, unit="m")
ANGLE_RAD = real(-100.0, 100.0, unit="rad")
MARGIN_M = real(0.0, 100.0, unit="m")
WEIGHT = real(0.0, 1e6)
TORQUE_LIMIT_NM = real(0.0, 1e6, low_open=True, unit="N·m")
GRAVITY_M_S2 = real(-1e3, 1e3, unit="m/s²")
VIA_POINTS = whole(1, 20)
SAMPLES = whole(2, 1000)
COLONY = whole(4, 1000)
EVALS = whole(2, 10_000_000)
SEED = whole(0, 2**32 - 1)


def build_parser() -> argparse.ArgumentParser:
    from .cost import PAPER_WEIGHTS
    from .planner import METHODS, MODES

    p = ArgumentParser(
        prog=PROG,
        description=DESCRIPTION,
        epilog=EPILOG,
    )
    p.add_argument("urdf", type=Path, help="URDF of a planar serial arm (revolute/continuous joints, parallel axes)")
    where = p.add_argument_group("start and goal (plane coordinates, m; or joint angles, rad)")
    start = where.add_mutually_exclusive_group()
    start.add_argument("--start", nargs=2, type=COORDINATE_M, metavar=("X", "Y"),
                       help="start tip point in m (default: (0, -reach)). On a 2-link arm the start "
                            "takes the non-negative elbow bend unless --elbow; on 3 or more links "
                            "the posture of z = 0: the last link in line with the shoulder-to-point "
                            "line, elbow bend non-negative")
    start.add_argument("--start-q", nargs="+", type=ANGLE_RAD, metavar="Q", help="start joint angles in rad, one per joint")
    goal = where.add_mutually_exclusive_group()
    goal.add_argument("--goal", nargs=2, type=COORDINATE_M, metavar=("X", "Y"),
                      help="goal tip point in m (default: (reach, 0)). On 3 or more links the goal "
                           "posture is optimised (n - 2 parameters z)")
    goal.add_argument("--goal-q", nargs="+", type=ANGLE_RAD, metavar="Q", help="goal joint angles in rad, one per joint")
    where.add_argument("--elbow", choices=("up", "down"),
                       help="2-link arms: elbow branch for start and goal; up = elbow counter-clockwise "
                            "of the shoulder-to-tip line (above it when reaching right). Default: start "
                            "down (non-negative elbow angle), goal the branch nearer the start")
    where.add_argument("--tip", metavar="NAME", help="frame used as the tip (default: the last frame of the URDF)")
    scene = p.add_argument_group("scene and cost")
    scene.add_argument("--obstacle", nargs=3, type=COORDINATE_M, action="append", default=[],
                       metavar=("CX", "CY", "R"), help="circular obstacle: centre (m) and radius (m, > 0); repeatable")
    scene.add_argument("--margin", type=MARGIN_M, default=0.01, metavar="M",
                       help="safety margin in m added to every radius while optimising (default 0.01); "
                            "the reported clearance is against the true radius")
    scene.add_argument("--weights", nargs=4, type=WEIGHT, default=list(PAPER_WEIGHTS),
                       metavar=("B1", "B2", "B3", "B4"),
                       help="weights of f_ot (N·m), f_q (rad), f_c (m), t_T (s); default 1 2 2 1")
    scene.add_argument("--torque-limits", nargs="+", type=TORQUE_LIMIT_NM, metavar="T",
                       help="torque limits in N·m, one per joint (default: the URDF's effort limits)")
    scene.add_argument("--gravity", nargs=3, type=GRAVITY_M_S2, metavar=("GX", "GY", "GZ"),
                       help="world gravity in m/s² (default 0 0 -9.81)")
    scene.add_argument("--via-points", type=VIA_POINTS, default=1, metavar="N", help="number of via points (default 1)")
    scene.add_argument("--samples", type=SAMPLES, default=50, metavar="K",
                       help="samples per segment for the cost (default 50); the result is re-checked at 10x")
    opt = p.add_argument_group("optimiser")
    opt.add_argument("--method", choices=METHODS, default="hybrid",
                     help="hybrid (default): bee colony, then CMA-ES refinement of its best sources, then "
                          "the timing stretched where the dense check finds a torque over its limit; "
                          "paper: the paper's plain ABC (penalty), as it is")
    opt.add_argument("--colony", type=COLONY, default=None, metavar="N",
                     help="ABC colony size, even (default 20 for hybrid, 10 for paper)")
    opt.add_argument("--evals", type=EVALS, default=20_000, metavar="N", help="evaluation budget (default 20000)")
    opt.add_argument("--seed", type=SEED, default=0, metavar="N", help="seed of every random choice (default 0)")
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
    out.add_argument("--out", type=output_folder, default=Path("out"), metavar="DIR", help="output folder (default out/)")
    out.add_argument("--no-replay", action="store_true",
                     help="do not serve the live replay on 127.0.0.1 (replay.html is written anyway)")
    out.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _build_problem(args: argparse.Namespace) -> tuple[PlanarArm, PlanningProblem, list[str]]:
    """Load the robot and set up the problem; every failure is a BadInput line."""
    import numpy as np

    from .abc import DEFAULT_POLISH_SHARE as POLISH_SHARE
    from .planner import default_colony_size
    from .problem import PlanningProblem
    from .robot import PlanarArm, RobotModelError, UnreachableError

    if args.colony is not None and args.colony % 2:
        raise BadInput(f"--colony must be an even number, got {args.colony}")
    colony = args.colony or default_colony_size(args.method)
    if args.evals < colony // 2:
        raise BadInput(f"--evals must be at least colony/2 = {colony // 2}, got {args.evals}")
    if args.method != "paper" and (args.mode or args.update != "batch" or args.polish):
        raise BadInput("--mode, --update and --polish choose variants of the paper's ABC: add --method paper")
    if args.polish and args.evals - round(POLISH_SHARE * args.evals) < colony // 2:
        needed = next(e for e in range(args.evals, 2 * colony) if e - round(POLISH_SHARE * e) >= colony // 2)
        raise BadInput(f"--polish leaves {1 - POLISH_SHARE:.0%} of --evals to the ABC, which needs at least "
                       f"colony/2 = {colony // 2}: give --evals {needed} or more")
    try:
        arm = PlanarArm(args.urdf, tip=args.tip, gravity=args.gravity)
    except RobotModelError as exc:
        raise BadInput(str(exc)) from None
    notes = list(arm.notes)
    n = arm.n
    for name in ("start_q", "goal_q", "torque_limits"):
        values = getattr(args, name)
        if values is not None and len(values) != n:
            raise BadInput(f"--{name.replace('_', '-')} needs {n} numbers for the {n} joints, got {len(values)}")
    if args.elbow and n != 2:
        raise BadInput(f"--elbow applies to 2-link arms; '{args.urdf}' has {n} joints")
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
        raise BadInput(str(exc)) from None
    return arm, problem, notes


def format_report(result: PlanResult) -> str:
    """A short table of the result: f and each term, feasibility, clearance, torques, effort."""
    import numpy as np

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
    from .planner import endpoints

    start, goal = endpoints(result)
    return {"obstacles": result.problem.obstacles, "start": start, "goal": goal,
            "tip_path": result.solution.dense.chain_m[0, :, -1]}


def _write_outputs(result: PlanResult, staging: Path, check: Callable[[], None]) -> None:
    """Write every output file into ``staging``, calling ``check()`` before each and after the
    last (it raises :class:`~abc_traj.outputs.Interrupted` after SIGINT or SIGTERM)."""
    import numpy as np

    check()
    from . import plots, replay  # matplotlib and meshcat: a second or more to import
    from .planner import result_dict, write_trajectory_csv

    problem, solution, arm = result.problem, result.solution, result.problem.arm
    document = result_dict(result)
    dense = solution.dense
    run = plots.Run(
        label=Path(arm.urdf_path).stem,
        t_s=dense.samples.t[0],
        q_rad=dense.samples.q[0],
        tau_Nm=dense.tau_Nm[0],
        chain_m=dense.chain_m[0],
    )
    scene = _replay_scene(result)
    history = [(run.label, np.array(document["history"]["nfev"]), np.array(document["history"]["best_f"]))]
    steps = [
        lambda: (staging / "result.json").write_text(strict_json(document), encoding="utf-8"),
        lambda: write_trajectory_csv(solution, arm.joint_names, staging / "trajectory.csv"),
        lambda: plots.plot_joint_angles([run], arm.joint_names, staging / "joint_angles.png"),
        lambda: plots.plot_torques([run], arm.joint_names, problem.torque_limits_Nm, staging / "torques.png"),
        lambda: plots.plot_convergence(history, staging / "convergence.png"),
        lambda: plots.plot_motion(run, staging / "motion.png", obstacles=problem.obstacles,
                                  margin_m=problem.margin_m, start=scene["start"], goal=scene["goal"]),
        lambda: replay.write_replay_html(staging / "replay.html", arm, run.t_s, run.q_rad, **scene),
    ]
    for step in steps:
        check()
        step()
    check()


def _plan_and_write(args: argparse.Namespace, guard: SignalGuard) -> tuple[PlanResult, list[Path]]:
    """Everything from the URDF to the files in --out; after SIGINT or SIGTERM the next
    ``guard.check()`` (between steps, in every optimiser cycle) raises Interrupted."""
    guard.check()
    arm, problem, notes = _build_problem(args)
    check_output_folder(args.out)
    from .planner import default_colony_size, plan

    guard.check()
    print(f"robot: {arm.urdf_path} ({arm.n} joints: {', '.join(arm.joint_names)}; tip '{arm.tip_name}'; "
          f"reach {arm.reach_m[1]:.4g} m)")
    for note in notes:
        print(note)
    colony = args.colony or default_colony_size(args.method)
    print(f"decision vector: {problem.dim} parameters; method {args.method}, ABC colony {colony}, "
          f"{args.evals} evaluations, seed {args.seed}", flush=True)

    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=args.evals, unit="eval", desc="ABC", file=sys.stderr, dynamic_ncols=True)

    def progress(nfev: int, best: float) -> None:
        guard.check()
        if bar is not None:
            bar.update(nfev - bar.n)
            bar.set_postfix_str(f"best f {best:.6g}", refresh=False)

    try:
        result = plan(problem, method=args.method, colony_size=args.colony, max_evals=args.evals,
                      seed=args.seed, mode=args.mode, update=args.update, polish=args.polish, progress=progress)
        if bar is not None:
            bar.update(result.optimizer.nfev - bar.n)  # the polish, if any, reports no cycles
    finally:
        if bar is not None:
            bar.close()
    print(format_report(result), flush=True)
    written = write_folder(args.out, lambda staging: _write_outputs(result, staging, guard.check))
    return result, written


def _serve(result: PlanResult) -> int:
    """Serve the replay live until Ctrl-C or SIGTERM (either stops the server cleanly)."""
    from . import replay

    samples = result.solution.dense.samples
    previous = {}
    try:
        for signum in SignalGuard.SIGNALS:  # as KeyboardInterrupt, which the replay server handles
            previous[signum] = signal.signal(signum, signal.default_int_handler)
        replay.serve_until_interrupted(result.problem.arm, samples.t[0], samples.q[0], **_replay_scene(result))
    except KeyboardInterrupt:  # while the server was starting
        print("Stopping the replay server.")
    except replay.ReplayError as exc:
        print(f"{PROG}: error: the live replay could not be served: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    Bad input: one line on stderr, exit code 2, nothing written. SIGINT or SIGTERM before the
    results are in place: one line, exit code 130 or 143, nothing written; an earlier result in
    --out is left as it was. While the live replay is served, Ctrl-C or SIGTERM stops it (exit 0).
    """
    tolerate_terminal_encoding()
    with SignalGuard() as guard:
        try:
            args = build_parser().parse_args(argv)
            result, written = _plan_and_write(args, guard)
        except BadInput as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except Interrupted as exc:
            print(f"{PROG}: interrupted ({exc}); nothing written", file=sys.stderr)
            return exc.exit_code
        except OSError as exc:  # the folder was checked, but a disk can fill or a file be locked
            print(f"{PROG}: error: cannot write the results to '{args.out}': {exc.strerror or exc}; "
                  "earlier files there are as they were", file=sys.stderr)
            return EXIT_FAILED
        print(f"wrote {', '.join(p.name for p in written)} to {args.out}/")
        print(f"replay: open {args.out / 'replay.html'} in a browser (works from disk, no server)", flush=True)
        if args.no_replay or guard.received:  # a signal as the files were moved: they are complete
            return 0
        return _serve(result)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
