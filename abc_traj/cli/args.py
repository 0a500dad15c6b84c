"""The arguments of ``abc-traj plan``: the parser, each number's allowed range, a scene file's
values put first, and the planning problem they describe (its robot, its notes).

Every failure is a :class:`~abc_traj.io.inputs.BadInput` sentence. Only the standard library and
:mod:`abc_traj.io.inputs` at import time (see :mod:`abc_traj.cli`); the rest is imported inside.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.inputs import (
    MAX_URDF_BYTES,
    ArgumentParser,
    BadInput,
    InputFileError,
    check_input_file,
    check_obstacle_count,
    output_folder,
    real,
    shape_values,
    whole,
)

if TYPE_CHECKING:
    from ..model.robot import PlanarArm
    from ..planning.problem import PlanningProblem

PROG = "abc-traj-plan"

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
COORDINATE_LIMIT = 1e3  # m for points and lengths, degrees for a shape's angles
COORDINATE_M = real(-COORDINATE_LIMIT, COORDINATE_LIMIT, unit="m")
ANGLE_RAD = real(-100.0, 100.0, unit="rad")
MARGIN_M = real(0.0, 100.0, unit="m")
JOINT_MARGIN = real(0.0, 1.0, unit="rad")
WEIGHT = real(0.0, 1e6)
TORQUE_LIMIT_NM = real(0.0, 1e6, low_open=True, unit="N·m")
GRAVITY_M_S2 = real(-1e3, 1e3, unit="m/s²")
_SPEED_RAD_S = real(0.0, 1e6, low_open=True, unit="rad/s")


def VELOCITY_LIMIT_RAD_S(text: str) -> float:  # noqa: N802 - an argparse type, named as the others
    """A velocity limit in rad/s, or NaN for "none" (no limit)."""
    return math.nan if text.strip().lower() == "none" else _SPEED_RAD_S(text)


VELOCITY_LIMIT_RAD_S.__name__ = "number"
VIA_POINTS = whole(1, 20)
SAMPLES = whole(2, 1000)
COLONY = whole(4, 1000)
EVALS = whole(2, 10_000_000)
SEED = whole(0, 2**32 - 1)
TIME_LIMIT_S = real(0.0, 1e6, low_open=True, unit="s")


def shape_number(unit: str) -> Callable[[str], float]:
    """The argparse ``type`` of an obstacle shape's numbers: within ±COORDINATE_LIMIT in ``unit``
    (m; "" where lengths in m and angles in degrees mix)."""
    return COORDINATE_M if unit == "m" else real(-COORDINATE_LIMIT, COORDINATE_LIMIT, unit=unit)


def build_parser() -> argparse.ArgumentParser:
    from ..config import DEFAULTS
    from ..motion.cost import PAPER_WEIGHTS
    from ..motion.obstacles import SHAPES
    from ..optimize.abc import DEFAULT_POLISH_SHARE
    from ..planning import methods
    from ..planning.planner import MODES, default_colony_size
    from ..planning.problem import DENSE_FACTOR, LINK_RADII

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
    for shape in SHAPES.values():
        option = shape.cli_option
        numbers = [spec.numbers for spec in shape.json_fields]
        scene.add_argument(option.flag, nargs="+" if None in numbers else sum(numbers), type=shape_number(option.unit),
                           action="append", default=[], metavar=option.metavar, help=f"{option.help}; repeatable")
    scene.add_argument("--margin", type=MARGIN_M, default=DEFAULTS.margin_m, metavar="M",
                       help="safety margin in m by which every obstacle grows while optimising (default "
                            f"{DEFAULTS.margin_m:g}); the reported clearance is against the true obstacle")
    scene.add_argument("--link-radius", choices=LINK_RADII, default=DEFAULTS.link_radius,
                       help="how thick the links are to the obstacles: urdf makes each link a capsule as thick as "
                            "its collision geometry in the URDF (a link without one is a line); none makes every "
                            "link a line, as the paper does, the margin standing for their thickness (default "
                            f"{DEFAULTS.link_radius})")
    scene.add_argument("--joint-margin", type=JOINT_MARGIN, default=DEFAULTS.joint_margin_rad, metavar="RAD",
                       help="joint limits are kept this far inside while optimising (default "
                            f"{DEFAULTS.joint_margin_rad:g}); the dense re-check is against the true limits")
    scene.add_argument("--weights", nargs="+", metavar="W",
                       help="weights of f_ot (N·m), f_q (rad), f_c (m), t_T (s) as four numbers (default "
                            f"{' '.join(f'{w:g}' for w in PAPER_WEIGHTS)}), or NAME=VALUE pairs for any cost term "
                            "(they change the defaults)")
    scene.add_argument("--torque-limits", nargs="+", type=TORQUE_LIMIT_NM, metavar="T",
                       help="torque limits in N·m, one per joint (default: the URDF's effort limits)")
    scene.add_argument("--velocity-limits", nargs="+", type=VELOCITY_LIMIT_RAD_S, metavar="V",
                       help="joint velocity limits in rad/s, one per joint, or 'none' (one for all, or per joint) "
                            "for no limit (default: the URDF's velocity limits)")
    scene.add_argument("--gravity", nargs=3, type=GRAVITY_M_S2, metavar=("GX", "GY", "GZ"),
                       help="world gravity in m/s² (default 0 0 -9.81)")
    scene.add_argument("--via-points", type=VIA_POINTS, default=DEFAULTS.via_points, metavar="N",
                       help=f"number of via points (default {DEFAULTS.via_points})")
    scene.add_argument("--samples", type=SAMPLES, default=DEFAULTS.samples_per_segment, metavar="K",
                       help=f"samples per segment for the cost (default {DEFAULTS.samples_per_segment}); the result "
                            f"is re-checked at {DENSE_FACTOR}x")
    opt = p.add_argument_group("optimiser")
    others = [name for name in methods.names() if name not in methods.PRESETS]
    opt.add_argument("--method", choices=methods.names(), default=DEFAULTS.method,
                     help="hybrid: bee colony, then CMA-ES refinement of its best sources, then the timing "
                          "stretched where the dense check finds a torque over its limit; paper: the paper's plain "
                          "ABC (penalty), as it is; feasibility, polish, sequential: the paper's ABC with --mode "
                          "feasibility, --polish or --update sequential; or any optimiser of "
                          f"abc_traj.optimize.registry ({', '.join(others)}) on the paper's penalised fitness "
                          f"(default {DEFAULTS.method})")
    opt.add_argument("--colony", type=COLONY, default=None, metavar="N",
                     help=f"ABC colony size, even (default {default_colony_size('hybrid')} for hybrid, "
                          f"{default_colony_size('paper')} for paper)")
    opt.add_argument("--evals", type=EVALS, default=DEFAULTS.max_evals, metavar="N",
                     help=f"evaluation budget (default {DEFAULTS.max_evals})")
    opt.add_argument("--time-limit", type=TIME_LIMIT_S, metavar="S",
                     help="a budget in seconds beside --evals: the search stops when either is spent, with the best "
                          "plan so far (give a large --evals for the time alone)")
    opt.add_argument("--seed", type=SEED, default=DEFAULTS.seed, metavar="N",
                     help=f"seed of every random choice (default {DEFAULTS.seed})")
    opt.add_argument("--mode", choices=MODES, default=None,
                     help="with --method paper: penalty (default) minimises f as the paper does; "
                          "feasibility applies Deb's rules on the violation")
    opt.add_argument("--update", choices=("batch", "sequential"), default="batch",
                     help="with --method paper: ABC update, batch (one vectorised call per phase, "
                          "default) or sequential")
    opt.add_argument("--polish", action="store_true",
                     help=f"with --method paper: spend the last {100 * DEFAULT_POLISH_SHARE:g}%% of --evals on a "
                          "bounded Nelder-Mead search from the best point")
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


def build_problem(args: argparse.Namespace) -> tuple[PlanarArm, PlanningProblem, list[str]]:
    """Load the robot and set up the problem; every failure is a BadInput line."""
    import numpy as np

    from ..model.robot import PlanarArm, RobotModelError, UnreachableError, resolve_urdf
    from ..optimize.abc import DEFAULT_POLISH_SHARE as POLISH_SHARE
    from ..planning import methods
    from ..planning.planner import default_colony_size
    from ..planning.problem import PlanningProblem

    if methods.requirement(args.method):
        raise BadInput(f"--method {args.method} needs the Python module {methods.requirement(args.method)}, "
                       "which is not installed (it comes with the bench extra)")
    if not methods.runs_colony(args.method) and args.colony is not None:
        raise BadInput(f"--colony sets the bee colony of --method hybrid, paper and its variants, not of "
                       f"--method {args.method}")
    if args.colony is not None and args.colony % 2:
        raise BadInput(f"--colony must be an even number, got {args.colony}")
    colony = args.colony or default_colony_size(args.method)
    if args.evals < colony // 2:
        raise BadInput(f"--evals must be at least colony/2 = {colony // 2}, got {args.evals}")
    if args.method != "paper" and (args.mode or args.update != "batch" or args.polish):
        raise BadInput("--mode, --update and --polish choose variants of the paper's ABC: add --method paper")
    polish = args.polish or methods.plan_arguments(args.method).get("polish", False)
    if polish and args.evals - round(POLISH_SHARE * args.evals) < colony // 2:
        needed = next(e for e in range(args.evals, 2 * colony) if e - round(POLISH_SHARE * e) >= colony // 2)
        raise BadInput(f"--polish leaves {1 - POLISH_SHARE:.0%} of --evals to the ABC, which needs at least "
                       f"colony/2 = {colony // 2}: give --evals {needed} or more")
    try:
        check_input_file(resolve_urdf(args.urdf), MAX_URDF_BYTES)
        arm = PlanarArm(args.urdf, tip=args.tip, gravity=args.gravity)
    except RobotModelError as exc:
        raise BadInput(str(exc)) from None
    except InputFileError as exc:
        raise BadInput(f"cannot read URDF '{args.urdf}': {exc}") from None
    notes = list(arm.notes)
    n = arm.n
    if args.velocity_limits is not None and len(args.velocity_limits) == 1 and math.isnan(args.velocity_limits[0]):
        args.velocity_limits = [math.nan] * n  # 'none' for every joint
    for name in ("start_q", "goal_q", "torque_limits", "velocity_limits"):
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
            velocity_limits_rad_s=args.velocity_limits,
            via_points=args.via_points,
            samples_per_segment=args.samples,
            margin_m=args.margin,
            link_radius=args.link_radius,
            joint_margin_rad=args.joint_margin,
            elbow={"up": -1, "down": 1, None: None}[args.elbow],
        )
    except (UnreachableError, ValueError) as exc:
        raise BadInput(str(exc)) from None
    return arm, problem, notes


def _obstacles(args: argparse.Namespace) -> list:
    """The obstacles of every shape's option (--obstacle, --rectangle, ...), shape by shape in the
    order of :data:`~abc_traj.motion.obstacles.SHAPES`; a bad shape is a BadInput line naming its option."""
    from ..motion.obstacles import SHAPES

    made = []
    for shape in SHAPES.values():
        flag = shape.cli_option.flag
        for numbers in getattr(args, flag.lstrip("-").replace("-", "_")):
            try:
                made.append(shape(**shape_values(shape, list(numbers), flag)))
            except ValueError as exc:
                raise BadInput(f"{flag} {' '.join(f'{v:g}' for v in numbers)}: {exc}") from None
    check_obstacle_count(len(made), "the command line and its scene file")
    return made


def _plane_is_vertical(arm: PlanarArm) -> bool:
    """True when the motion plane contains world up, so that its ŷ is up and gravity acts in it."""
    return abs(float(arm.plane.y_axis[2])) > 1 - 1e-9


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


def with_scene_file(parser: argparse.ArgumentParser, args: argparse.Namespace, argv: list[str]) -> argparse.Namespace:
    """The arguments with the scene file's put first (docs in :mod:`abc_traj.io.scenes`)."""
    from ..io.scenes import SceneError, with_scene

    try:
        merged = with_scene(args.scene, argv, _options_given(parser, argv), args.urdf is not None)
    except SceneError as exc:
        raise BadInput(str(exc)) from None
    try:  # the file's own values, checked alone, so that a bad one is named as the file's
        parser.parse_args(merged[: len(merged) - len(argv)])
    except BadInput as exc:
        raise BadInput(f"scene file '{args.scene}': {exc}") from None
    return parser.parse_args(merged)
