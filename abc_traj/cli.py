"""The command line: ``abc-traj plan|replay|plot ...``; ``abc-traj-plan URDF [options]`` (also
``python scripts/plan.py``) is ``abc-traj plan``, ``python scripts/replay.py`` is ``abc-traj replay``.

Bad input ends with exit code 2 and one line on stderr, before anything is written.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .cost import PAPER_WEIGHTS
from .planner import (
    METHODS, MODES, PlanResult, default_colony_size, endpoints, plan, result_dict, write_samples_csv,
    write_trajectory_csv,
)
from .problem import PlanningProblem
from .retime import RetimeError, TimeOptimal, time_optimal
from .robot import PlanarArm, RobotModelError, UnreachableError
from .saved import SavedResultError, load_result, panel_lines

if TYPE_CHECKING:  # matplotlib is imported only when figures are drawn
    from .plots import Run

PROG = "abc-traj-plan"
EXIT_BAD_INPUT = 2

DESCRIPTION = """\
Plan an optimal point-to-point motion for a planar arm with the Artificial Bee Colony.

All points are in the arm's plane (metres): origin at the first joint, y world up when the
plane is vertical (else world +Y projected onto the plane), x = y x normal. With no start or
goal it runs the paper's free-workspace case for the robot: from (0, -R) to (R, 0), R the arm's
reach (in a vertical plane: from straight down to straight out along +x, at full reach).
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
    opt.add_argument("--retime", action="store_true",
                     help="replace the plan's timing by the fastest one of its path under the same torque "
                          "limits (toppra), re-checked at the dense check; the outputs show that motion")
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
    vertical = _plane_is_vertical(arm)
    if start is None and args.start_q is None:
        start = (0.0, -reach)
        where = "straight down" if vertical else "along -y (the plane is not vertical: -y is not down)"
        notes.append(f"start: (0, {-reach:.4g}) m, {where} at full reach (the paper's start direction)")
    if goal is None and args.goal_q is None:
        goal = (reach, 0.0)
        where = "straight out along +x" if vertical else "along +x"
        notes.append(f"goal: ({reach:.4g}, 0) m, {where} at full reach (the paper's goal direction)")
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


def _plane_is_vertical(arm: PlanarArm) -> bool:
    """True when the motion plane contains world up, so that its ŷ is up and gravity acts in it."""
    return abs(float(arm.plane.y_axis[2])) > 1 - 1e-9


def _angles(names: Sequence[str], q: np.ndarray) -> str:
    return ", ".join(f"{name} {value:.4f}" for name, value in zip(names, q)) + " rad"


def format_joint_angles(result: PlanResult) -> str:
    """The start and goal joint angles the plan used, also when points were given."""
    problem, arm = result.problem, result.problem.arm
    start_from = "as given" if problem.start_point is None else "from the start point"
    if problem.goal_point is None:
        goal_from = "as given"
    elif problem.num_posture_params:
        goal_from = "from the goal point, posture optimised"
    else:
        goal_from = "from the goal point"
    return "\n".join([
        f"  start q        {_angles(arm.joint_names, result.solution.q_start)}  ({start_from})",
        f"  goal q         {_angles(arm.joint_names, result.solution.q_goal)}  ({goal_from})",
    ])


def format_time_optimal(reference: TimeOptimal | RetimeError, plan_duration_s: float) -> str:
    """What the time-optimal timing of the plan's path leaves on the table, or why there is none."""
    if isinstance(reference, RetimeError):
        return f"  time-optimal   - ({reference})"
    check = "feasible" if reference.feasible else "NOT feasible"
    if not reference.within_torque_limits:
        check += ", torques over the limits"
    if reference.speed_bound_reached:
        check += f", joint speed at its {reference.speed_bound_rad_s:g} rad/s bound"
    return (f"  time-optimal   {reference.duration_s:.4g} s on the same path and torque limits (toppra): "
            f"{reference.saved_s:.4g} s, {100 * reference.saved_fraction:.0f} % of the plan's "
            f"{plan_duration_s:.4g} s, left on the table  (dense check: {check})")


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


def _write_outputs(
    result: PlanResult, out: Path, reference: TimeOptimal | RetimeError, retime: bool
) -> tuple[list[Path], "Run", dict]:
    """Write every output into a temporary folder, then move the files into ``out``; return the
    files, the motion they show and the result document.

    With ``retime`` the trajectory, figures and replay are those of the time-optimal motion and
    ``result.json`` holds its samples as ``retimed_samples`` beside the plan's ``samples``.
    """
    from . import plots, replay

    problem, solution, arm = result.problem, result.solution, result.problem.arm
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".abc-traj-", dir=out))
    try:
        document = result_dict(result)
        # the dense check's reasons for infeasibility, for the page's panel
        document["fitness"].setdefault("infeasibility", list(getattr(solution, "infeasibility", ())))
        if isinstance(reference, TimeOptimal):
            document["time_optimal"] = {**reference.as_dict(), "applied": retime}
        else:
            document["time_optimal"] = {"error": str(reference), "applied": False}
        dense = solution.dense
        run = plots.Run(
            label=Path(arm.urdf_path).stem,
            t_s=dense.samples.t[0],
            q_rad=dense.samples.q[0],
            tau_Nm=dense.tau_Nm[0],
            chain_m=dense.chain_m[0],
        )
        segment_times = solution.segment_times_s
        if retime:
            r = reference
            run = plots.Run(label=f"{run.label}, time-optimal", t_s=r.t_s, q_rad=r.q_rad, tau_Nm=r.tau_Nm,
                            chain_m=r.chain_m)
            document["retimed_samples"] = {"t": r.t_s.tolist(), "q": r.q_rad.tolist(), "qd": r.qd_rad_s.tolist(),
                                           "qdd": r.qdd_rad_s2.tolist(), "tau": r.tau_Nm.tolist(),
                                           "tip": r.chain_m[:, -1].tolist()}
            write_samples_csv(r.t_s, r.q_rad, r.qd_rad_s, r.qdd_rad_s2, r.tau_Nm, r.chain_m[:, -1],
                              arm.joint_names, staging / "trajectory.csv")
            segment_times = []  # the segments' times are those of the plan's timing, not this one's
        else:
            write_trajectory_csv(solution, arm.joint_names, staging / "trajectory.csv")
        (staging / "result.json").write_text(json.dumps(document, indent=1))
        scene = _replay_scene(result)
        scene["tip_path"] = run.chain_m[:, -1]
        plots.plot_plan(
            run, staging, joint_names=arm.joint_names, torque_limits_Nm=problem.torque_limits_Nm,
            limits_rad=(arm.position_lower_rad, arm.position_upper_rad), segment_times_s=segment_times,
            history=(np.array(document["history"]["nfev"]), np.array(document["history"]["best_f"])),
            obstacles=problem.obstacles, margin_m=problem.margin_m, start=scene["start"], goal=scene["goal"],
            robot=Path(arm.urdf_path).stem,
        )
        replay.write_replay_html(staging / "replay.html", arm, run.t_s, run.q_rad, label=run.label,
                                 panel=panel_lines(document), **scene)
        written = []
        for item in sorted(staging.iterdir()):
            target = out / item.name
            item.replace(target)
            written.append(target)
        return written, run, document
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
    print(format_joint_angles(result))
    try:
        reference: TimeOptimal | RetimeError = time_optimal(problem, result.solution)
    except RetimeError as exc:
        reference = exc
    print(format_time_optimal(reference, float(result.solution.terms.t_T)))
    if args.retime and isinstance(reference, RetimeError):
        print(f"{PROG}: --retime: {reference}; the outputs keep the plan's timing", file=sys.stderr)
    retime = args.retime and isinstance(reference, TimeOptimal)
    if retime:
        print(f"retimed: the outputs show the time-optimal motion ({reference.duration_s:.4g} s), "
              f"{'feasible' if reference.feasible else 'NOT feasible'} at the dense check")
    written, run, document = _write_outputs(result, args.out, reference, retime)
    print(f"wrote {', '.join(p.name for p in written)} to {args.out}/")
    print(f"replay: open {args.out / 'replay.html'} in a browser (works from disk, no server)")
    if not args.no_replay:
        from . import replay

        scene = {**_replay_scene(result), "tip_path": run.chain_m[:, -1]}
        replay.serve_until_interrupted(arm, run.t_s, run.q_rad, label=run.label, panel=panel_lines(document),
                                       **scene)
    return 0


# ------------------------------------------------------------------ saved results: replay, plot
def _saved_parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = _Parser(prog=prog, description=description)
    p.add_argument("--urdf", type=Path, metavar="URDF",
                   help="the robot's URDF, when the path recorded in a result does not lead to it")
    p.add_argument("--out", type=Path, metavar="DIR", help="output folder")
    return p


def _load_all(paths: Sequence[Path], urdf: Path | None):
    try:
        return [load_result(path, urdf) for path in paths]
    except SavedResultError as exc:
        raise _BadInput(str(exc)) from None


def replay_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj replay RESULT.json [MORE.json ...]``: replay saved results without planning."""
    from . import replay

    prog = "abc-traj replay"
    parser = _saved_parser(prog, "Replay saved results (result.json) in the browser; several play together "
                                 "on one time axis, each arm in its own colour, to compare them.")
    parser.add_argument("results", type=Path, nargs="+", metavar="RESULT.json")
    parser.add_argument("--no-serve", action="store_true", help="write the page and exit (no live server)")
    try:
        args = parser.parse_args(argv)
        out = args.out or Path("replay")
        _prepare_out_dir(out)
        saved = _load_all(args.results, args.urdf)
    except _BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    motions = []
    for r in saved:
        panel = tuple(panel_lines(r.document, r.arm.joint_names))
        motions.append(replay.Motion(r.arm, r.t_s, r.q_rad, label=r.label, obstacles=r.obstacles, start=r.start,
                                     goal=r.goal, tip_path=r.chain_m[:, -1], panel=panel))
        print(f"{r.path}: {r.label}, {r.t_s[-1] - r.t_s[0]:.4g} s motion")
        print("\n".join("  " + line for line in panel))
    page = replay.write_motions_html(out / "replay.html", motions)
    print(f"wrote {page} (open it in a browser; works from disk, no server)")
    if not args.no_serve:
        replay.wait_until_interrupted(replay.serve_motions(motions))
    return 0


def plot_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj plot RESULT.json``: redraw the figures of a saved result."""
    from . import plots

    prog = "abc-traj plot"
    parser = _saved_parser(prog, "Redraw the figures of a saved result (joint_angles.png, torques.png, "
                                 "convergence.png, motion.png); by default next to the result.")
    parser.add_argument("result", type=Path, metavar="RESULT.json")
    try:
        args = parser.parse_args(argv)
        (r,) = _load_all([args.result], args.urdf)
        out = args.out or r.path.parent
        _prepare_out_dir(out)
    except _BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out.mkdir(parents=True, exist_ok=True)
    history = r.document.get("history", {})
    arm = r.arm
    written = plots.plot_plan(
        plots.Run(r.label, r.t_s, r.q_rad, r.tau_Nm, r.chain_m), out, joint_names=arm.joint_names,
        torque_limits_Nm=r.torque_limits_Nm, limits_rad=(arm.position_lower_rad, arm.position_upper_rad),
        segment_times_s=[] if r.retimed else r.segment_times_s,
        history=(np.asarray(history.get("nfev", []), float), np.asarray(history.get("best_f", []), float)),
        obstacles=r.obstacles, margin_m=r.margin_m, start=r.start, goal=r.goal, robot=arm.urdf_path.stem,
    )
    print(f"wrote {', '.join(p.name for p in written)} to {out}/")
    return 0


def _batch_main(argv: Sequence[str]) -> int:
    from .batch import main as batch_main

    return batch_main(argv)


_COMMANDS = {"plan": main, "replay": replay_main, "plot": plot_main, "batch": _batch_main}
_TOOL_USAGE = """usage: abc-traj {plan,replay,plot,batch} ...

  plan URDF [options]            plan a motion (the same as abc-traj-plan)
  replay RESULT.json [MORE ...]  replay saved results in the browser, several on one time axis
  plot RESULT.json               redraw the figures of a saved result
  batch TASKS.csv [options]      plan many motions on Dask, one table row and result.json each

abc-traj COMMAND --help describes each."""


def tool_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj COMMAND ...``: plan, replay, plot or batch."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("-h", "--help"):
        print(_TOOL_USAGE)
        return 0
    if not argv or argv[0] not in _COMMANDS:
        given = f"unknown command '{argv[0]}'" if argv else "a command is needed"
        print(f"abc-traj: error: {given}; choose plan, replay, plot or batch (see --help)", file=sys.stderr)
        return EXIT_BAD_INPUT
    return _COMMANDS[argv[0]](argv[1:])


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
