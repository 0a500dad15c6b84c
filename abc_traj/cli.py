"""The command line: ``abc-traj plan|replay|plot ...``; ``abc-traj-plan URDF [options]`` (also
``python scripts/plan.py``) is ``abc-traj plan``, ``python scripts/replay.py`` is ``abc-traj replay``.

Bad input ends with exit code 2 and one line on stderr, before anything is written.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

# Only the standard library and these two at import time: the signal guard must be in place
# before the slow imports (numpy, Pinocchio), which happen inside main().
from .inputs import (
    EXIT_BAD_INPUT,
    ArgumentParser,
    BadInput,
    output_folder,
    points,
    real,
    tolerate_terminal_encoding,
    whole,
)
from .outputs import Interrupted, SignalGuard, check_output_folder, strict_json, write_folder

if TYPE_CHECKING:
    import numpy as np

    from .planner import PlanResult
    from .plots import Run
    from .problem import PlanningProblem
    from .retime import RetimeError, TimeOptimal
    from .robot import PlanarArm

PROG = "abc-traj-plan"
EXIT_FAILED = 1  # the run could not finish: writing the results or serving the replay failed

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


# The allowed range of every number (SI units). Wide enough for any real arm, tight enough that
# no value overflows the cost, exhausts memory up front or runs for hours.
COORDINATE_M = real(-1e3, 1e3, unit="m")
SHAPE_NUMBER = real(-1e3, 1e3)  # lengths in m, angles in degrees
ANGLE_RAD = real(-100.0, 100.0, unit="rad")
MARGIN_M = real(0.0, 100.0, unit="m")
JOINT_MARGIN = real(0.0, 1.0, unit="rad")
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
    p.add_argument("urdf", nargs="?",
                   help="URDF of a planar serial arm (revolute/continuous joints, parallel axes), or erd:NAME "
                        "for a robot of example-robot-data (see --list-robots)")
    p.add_argument("--scene", metavar="FILE",
                   help="a scene file (.toml: robot, start, goal, obstacles, weights, limits, optimiser; see "
                        "scenes/) or a result.json to plan again; options given here override it")
    p.add_argument("--list-robots", action="store_true",
                   help="list the planar arms of example-robot-data, usable as erd:NAME, and exit")
    where = p.add_argument_group("start and goal (plane coordinates, m; or joint angles, rad)")
    start = where.add_mutually_exclusive_group()
    start.add_argument("--start", nargs=2, type=COORDINATE_M, metavar=("X", "Y"),
                       help="start tip point in m (default: (0, -reach)). On a 2-link arm the start "
                            "takes the non-negative elbow bend unless --elbow; on 3 or more links "
                            "the posture of z = 0: the last link in line with the shoulder-to-point "
                            "line, elbow bend non-negative")
    start.add_argument("--start-q", nargs="+", type=ANGLE_RAD, metavar="Q",
                       help="start joint angles in rad, one per joint")
    goal = where.add_mutually_exclusive_group()
    goal.add_argument("--goal", nargs=2, type=COORDINATE_M, metavar=("X", "Y"),
                      help="goal tip point in m (default: (reach, 0)). On 3 or more links the goal "
                           "posture is optimised (n - 2 parameters z)")
    goal.add_argument("--goal-q", nargs="+", type=ANGLE_RAD, metavar="Q",
                      help="goal joint angles in rad, one per joint")
    where.add_argument("--elbow", choices=("up", "down"),
                       help="2-link arms: elbow branch for start and goal; up = elbow counter-clockwise "
                            "of the shoulder-to-tip line (above it when reaching right). Default: start "
                            "down (non-negative elbow angle), goal the branch nearer the start")
    where.add_argument("--tip", metavar="NAME", help="frame used as the tip (default: the last frame of the URDF)")
    scene = p.add_argument_group("scene and cost")
    scene.add_argument("--obstacle", nargs=3, type=COORDINATE_M, action="append", default=[],
                       metavar=("CX", "CY", "R"), help="circular obstacle: centre (m) and radius (m, > 0); repeatable")
    scene.add_argument("--rectangle", nargs=5, type=SHAPE_NUMBER, action="append", default=[],
                       metavar=("CX", "CY", "W", "H", "ANGLE"),
                       help="rectangular obstacle: centre (m), width and height (m, > 0), turned ANGLE degrees "
                            "counter-clockwise from x; repeatable")
    scene.add_argument("--polygon", nargs="+", type=COORDINATE_M, action="append", default=[],
                       metavar="X Y", help="convex polygon obstacle: its vertices x1 y1 x2 y2 x3 y3 ... (m, "
                                           "at least three, in order round it); repeatable")
    scene.add_argument("--capsule", nargs=5, type=COORDINATE_M, action="append", default=[],
                       metavar=("X1", "Y1", "X2", "Y2", "R"),
                       help="capsule obstacle: the points within R (m, > 0) of the segment (X1, Y1)-(X2, Y2) (m); "
                            "repeatable")
    scene.add_argument("--margin", type=MARGIN_M, default=0.01, metavar="M",
                       help="safety margin in m by which every obstacle grows while optimising (default 0.01); "
                            "the reported clearance is against the true obstacle")
    scene.add_argument("--joint-margin", type=JOINT_MARGIN, metavar="RAD",
                       help="joint limits are kept this far inside while optimising (default 0.01, "
                            "abc_traj.problem.JOINT_MARGIN_RAD); the dense re-check is against the true limits")
    scene.add_argument("--weights", nargs="+", metavar="W",
                       help="weights of f_ot (N·m), f_q (rad), f_c (m), t_T (s) as four numbers (default "
                            f"{' '.join(f'{w:g}' for w in PAPER_WEIGHTS)}), or NAME=VALUE pairs for any cost term "
                            "(they change the defaults)")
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
    opt.add_argument("--retime", action="store_true",
                     help="replace the plan's timing by the fastest one of its path under the same torque "
                          "limits (toppra), re-checked at the dense check; the outputs show that motion")
    out = p.add_argument_group("output")
    out.add_argument("--out", type=output_folder, default=Path("out"), metavar="DIR",
                     help="output folder (default out/)")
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
        missing = [name for name, t in zip(arm.joint_names, arm.torque_limits_Nm, strict=False) if np.isnan(t)]
        if missing:
            notes.append(
                f"no torque limit is given for joint(s) {', '.join(missing)} in the URDF; "
                "running without one (pass --torque-limits to set them)"
            )
    if arm.tip_from_geometry:
        notes.append(
            f"the tip frame '{arm.tip_name}' lies on the last joint's axis; the tip is the far end of the "
            f"last link's geometry, {arm.link_lengths_m[-1]:.4f} m from that joint (pass --tip to choose a frame)"
        )
    elif np.allclose(arm.link_lengths_m[-1], 0.0):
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
            obstacles=_obstacles(args),
            weights=_weights(args.weights),
            torque_limits_Nm=limits,
            via_points=args.via_points,
            samples_per_segment=args.samples,
            margin_m=args.margin,
            **({} if args.joint_margin is None else {"joint_margin_rad": args.joint_margin}),
            elbow={"up": -1, "down": 1, None: None}[args.elbow],
        )
    except (UnreachableError, ValueError) as exc:
        raise BadInput(str(exc)) from None
    return arm, problem, notes


def _obstacles(args: argparse.Namespace) -> list:
    """The obstacles of --obstacle, --rectangle, --polygon and --capsule, in that order; a bad
    shape is a BadInput line naming its option."""
    from .obstacles import Capsule, Circle, ConvexPolygon, Rectangle

    shapes = (
        ("--obstacle", args.obstacle, lambda cx, cy, r: Circle((cx, cy), r)),
        ("--rectangle", args.rectangle, lambda cx, cy, w, h, angle: Rectangle((cx, cy), w, h, angle)),
        ("--polygon", args.polygon, lambda *xy: ConvexPolygon(tuple(points(list(xy), "--polygon", 3)))),
        ("--capsule", args.capsule, lambda x1, y1, x2, y2, r: Capsule((x1, y1), (x2, y2), r)),
    )
    made = []
    for option, given, make in shapes:
        for numbers in given:
            try:
                made.append(make(*numbers))
            except ValueError as exc:
                raise BadInput(f"{option} {' '.join(f'{v:g}' for v in numbers)}: {exc}") from None
    return made


def _plane_is_vertical(arm: PlanarArm) -> bool:
    """True when the motion plane contains world up, so that its ŷ is up and gravity acts in it."""
    return abs(float(arm.plane.y_axis[2])) > 1 - 1e-9


def _angles(names: Sequence[str], q: np.ndarray) -> str:
    return ", ".join(f"{name} {value:.4f}" for name, value in zip(names, q, strict=False)) + " rad"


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
    from .retime import RetimeError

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


def _weights(values: list[str] | None) -> list[float] | dict[str, float] | None:
    """--weights: four numbers, or NAME=VALUE pairs; each number in WEIGHT's range."""
    if values is None:
        return None
    if all("=" in v for v in values):
        pairs = [v.split("=", 1) for v in values]
        return {name: _checked(WEIGHT, value, f"--weights {name}") for name, value in pairs}
    if len(values) != 4 or any("=" in v for v in values):
        raise BadInput(f"--weights takes four numbers (f_ot f_q f_c t_T) or NAME=VALUE pairs, got {' '.join(values)}")
    return [_checked(WEIGHT, value, "--weights") for value in values]


def _checked(kind: Callable[[str], float], text: str, option: str) -> float:
    try:
        return kind(text)
    except argparse.ArgumentTypeError as exc:
        raise BadInput(f"argument {option}: {exc}") from None


def format_report(result: PlanResult) -> str:
    """A short table of the result: f and each term, feasibility, clearance, torques, effort."""
    import numpy as np

    s, problem, arm = result.solution, result.problem, result.problem.arm
    t = s.terms
    from .cost import TERMS

    lines = [f"  f      {t.f:12.6g}      (f_f {t.f_f:.6g} / f_ob {t.f_ob:.6g})"]
    for name, value in t.values.items():
        term = TERMS[name]
        lines.append(f"  {name:6s} {value:12.6g} {term.unit:4s} {term.description}"
                     f"  (weight {problem.term_weights[name]:g})")
    lines.append(f"  segments       {', '.join(f'{v:.4g}' for v in s.segment_times_s)} s")
    lines.append(f"  feasible       {'yes' if s.feasible else 'NO'}  (dense check, 10x samples)")
    for broken in s.infeasibility:
        lines.append(f"    {_reason(broken)}")
    if problem.obstacles:
        lines.append(f"  min clearance  {s.min_clearance_m * 1000:.2f} mm  "
                     f"(true obstacles; margin {problem.margin_m * 1000:g} mm)")
    else:
        lines.append("  min clearance  - (no obstacles)")
    torques = []
    for name, peak, limit in zip(arm.joint_names, s.peak_torque_Nm, problem.torque_limits_Nm, strict=False):
        torques.append(f"{name} {peak:.3g}" + (f" / {limit:g} N·m" if np.isfinite(limit) else " N·m (no limit)"))
    lines.append("  peak torque    " + ", ".join(torques))
    opt = result.optimizer
    local = "CMA-ES refinement" if result.method == "hybrid" else "polish"
    polish = f", {opt.polish_nfev} in the {local}" if opt.polish_nfev else ""
    if result.time_scale != 1.0:
        lines.append(f"  timing         stretched x{result.time_scale:.6g} "
                     "so that the dense check keeps the torque limits")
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


def _write_outputs(
    result: PlanResult, staging: Path, check: Callable[[], None], reference: TimeOptimal | RetimeError, retime: bool
) -> tuple[Run, dict]:
    """Write every output file into ``staging``, calling ``check()`` before each and after the
    last (it raises :class:`~abc_traj.outputs.Interrupted` after SIGINT or SIGTERM); return the
    motion they show and the result document.

    With ``retime`` the trajectory, figures and replay are those of the time-optimal motion and
    ``result.json`` holds its samples as ``retimed_samples`` beside the plan's ``samples``.
    """
    import numpy as np

    check()
    from . import plots, replay  # matplotlib and meshcat: a second or more to import
    from .planner import result_dict, write_samples_csv, write_trajectory_csv
    from .retime import TimeOptimal
    from .saved import panel_lines

    problem, solution, arm = result.problem, result.solution, result.problem.arm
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

        def write_trajectory() -> None:
            write_samples_csv(r.t_s, r.q_rad, r.qd_rad_s, r.qdd_rad_s2, r.tau_Nm, r.chain_m[:, -1],
                              arm.joint_names, staging / "trajectory.csv")

        segment_times = []  # the segments' times are those of the plan's timing, not this one's
    else:
        def write_trajectory() -> None:
            write_trajectory_csv(solution, arm.joint_names, staging / "trajectory.csv")

    scene = {**_replay_scene(result), "tip_path": run.chain_m[:, -1]}
    steps = [
        lambda: (staging / "result.json").write_text(strict_json(document), encoding="utf-8"),
        write_trajectory,
        lambda: plots.plot_plan(
            run, staging, joint_names=arm.joint_names, torque_limits_Nm=problem.torque_limits_Nm,
            limits_rad=(arm.position_lower_rad, arm.position_upper_rad), segment_times_s=segment_times,
            history=(np.array(document["history"]["nfev"]), np.array(document["history"]["best_f"])),
            obstacles=problem.obstacles, margin_m=problem.margin_m, start=scene["start"], goal=scene["goal"],
            robot=Path(arm.urdf_path).stem,
        ),
        lambda: replay.write_replay_html(staging / "replay.html", arm, run.t_s, run.q_rad, label=run.label,
                                         panel=panel_lines(document), **scene),
    ]
    for step in steps:
        check()
        step()
    check()
    return run, document


def _plan_and_write(args: argparse.Namespace, guard: SignalGuard) -> tuple[PlanResult, list[Path], Run, dict]:
    """Everything from the URDF to the files in --out (returned with the motion they show and the
    result document); after SIGINT or SIGTERM the next ``guard.check()`` (between steps, in
    every optimiser cycle) raises Interrupted."""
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
    print(format_report(result))
    print(format_joint_angles(result), flush=True)
    from .retime import RetimeError, TimeOptimal, time_optimal

    guard.check()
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
    sys.stdout.flush()
    shown: list[tuple[Run, dict]] = []  # the motion the files show and the result document

    def fill(staging: Path) -> None:
        shown.append(_write_outputs(result, staging, guard.check, reference, retime))

    written = write_folder(args.out, fill)
    (run, document), = shown
    return result, written, run, document


def _serve(prog: str, serve: Callable[[], object]) -> int:
    """Run ``serve()`` (a live replay that waits for Ctrl-C) until Ctrl-C or SIGTERM; either
    stops the server cleanly."""
    from . import replay

    previous = {}
    try:
        for signum in SignalGuard.SIGNALS:  # as KeyboardInterrupt, which the replay server handles
            previous[signum] = signal.signal(signum, signal.default_int_handler)
        serve()
    except KeyboardInterrupt:  # while the server was starting
        print("Stopping the replay server.")
    except replay.ReplayError as exc:
        print(f"{prog}: error: the live replay could not be served: {exc}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return 0


def _options_given(parser: argparse.ArgumentParser, argv: Sequence[str]) -> set[str]:
    """The options (their first spelling) that ``argv`` gives, abbreviations resolved."""
    actions = {o: a for a in parser._actions for o in a.option_strings if o.startswith("--")}
    given = set()
    for token in argv:
        if not token.startswith("--"):
            continue
        name = token.split("=", 1)[0]
        matches = [o for o in actions if o == name] or [o for o in actions if o.startswith(name)]
        if len({actions[o].dest for o in matches}) == 1:
            given.add(actions[matches[0]].option_strings[0])
    return given


def _with_scene_file(parser: argparse.ArgumentParser, args: argparse.Namespace, argv: list[str]) -> argparse.Namespace:
    """The arguments with the scene file's put first (docs in :mod:`abc_traj.scenes`)."""
    from .scenes import SceneError, with_scene

    try:
        merged = with_scene(args.scene, argv, _options_given(parser, argv), args.urdf is not None)
    except SceneError as exc:
        raise BadInput(str(exc)) from None
    try:  # the file's own values, checked alone, so that a bad one is named as the file's
        parser.parse_args(merged[: len(merged) - len(argv)])
    except BadInput as exc:
        raise BadInput(f"scene file '{args.scene}': {exc}") from None
    return parser.parse_args(merged)


def _list_robots() -> int:
    from .robot import ERD_PREFIX, PlanarArm, example_robot_data_dir, example_robot_data_planar_arms

    root = example_robot_data_dir()
    for name, path in example_robot_data_planar_arms().items():
        arm = PlanarArm(path)
        print(f"{ERD_PREFIX}{name:28s} {arm.n} joints, tip '{arm.tip_name}', reach {arm.reach_m[1]:.3f} m  "
              f"({path.relative_to(root)})")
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
            parser = build_parser()
            args = parser.parse_args(argv)
            if args.scene is not None:
                args = _with_scene_file(parser, args, list(sys.argv[1:] if argv is None else argv))
            if args.list_robots:
                return _list_robots()
            if args.urdf is None:
                raise BadInput("give the robot: a URDF file, or erd:NAME (see --list-robots)")
            result, written, run, document = _plan_and_write(args, guard)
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
        from . import replay
        from .saved import panel_lines

        scene = {**_replay_scene(result), "tip_path": run.chain_m[:, -1]}
        return _serve(PROG, lambda: replay.serve_until_interrupted(
            result.problem.arm, run.t_s, run.q_rad, label=run.label, panel=panel_lines(document), **scene))


# ------------------------------------------------------------------ saved results: replay, plot
def _saved_parser(prog: str, description: str) -> argparse.ArgumentParser:
    p = ArgumentParser(prog=prog, description=description)
    p.add_argument("--urdf", type=Path, metavar="URDF",
                   help="the robot's URDF, when the path recorded in a result does not lead to it")
    p.add_argument("--out", type=output_folder, metavar="DIR", help="output folder")
    return p


def _load_all(paths: Sequence[Path], urdf: Path | None):
    from .saved import SavedResultError, load_result

    try:
        return [load_result(path, urdf) for path in paths]
    except SavedResultError as exc:
        raise BadInput(str(exc)) from None


def replay_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj replay RESULT.json [MORE.json ...]``: replay saved results without planning."""
    tolerate_terminal_encoding()
    prog = "abc-traj replay"
    parser = _saved_parser(prog, "Replay saved results (result.json) in the browser; several play together "
                                 "on one time axis, each arm in its own colour, to compare them.")
    parser.add_argument("results", type=Path, nargs="+", metavar="RESULT.json")
    parser.add_argument("--no-serve", action="store_true", help="write the page and exit (no live server)")
    try:
        args = parser.parse_args(argv)
        out = args.out or Path("replay")
        check_output_folder(out)
        saved = _load_all(args.results, args.urdf)
    except BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from . import replay
    from .saved import panel_lines

    motions = []
    for r in saved:
        panel = tuple(panel_lines(r.document, r.arm.joint_names))
        motions.append(replay.Motion(r.arm, r.t_s, r.q_rad, label=r.label, obstacles=r.obstacles, start=r.start,
                                     goal=r.goal, tip_path=r.chain_m[:, -1], panel=panel))
        print(f"{r.path}: {r.label}, {r.t_s[-1] - r.t_s[0]:.4g} s motion")
        print("\n".join("  " + line for line in panel))
    page = replay.write_motions_html(out / "replay.html", motions)
    print(f"wrote {page} (open it in a browser; works from disk, no server)", flush=True)
    if args.no_serve:
        return 0
    return _serve(prog, lambda: replay.wait_until_interrupted(replay.serve_motions(motions)))


def plot_main(argv: Sequence[str] | None = None) -> int:
    """``abc-traj plot RESULT.json``: redraw the figures of a saved result."""
    tolerate_terminal_encoding()
    prog = "abc-traj plot"
    parser = _saved_parser(prog, "Redraw the figures of a saved result (joint_angles.png, torques.png, "
                                 "convergence.png, motion.png); by default next to the result.")
    parser.add_argument("result", type=Path, metavar="RESULT.json")
    try:
        args = parser.parse_args(argv)
        (r,) = _load_all([args.result], args.urdf)
        out = args.out or r.path.parent
        check_output_folder(out)
    except BadInput as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    import numpy as np

    from . import plots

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
