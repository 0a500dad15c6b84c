"""The arguments of ``abc-traj plan``: the parser, the scene they give (a scene file's values
under the command line's) and the planning problem it describes (its robot, its notes).

Every failure is a :class:`~abc_traj.io.inputs.BadInput` sentence. Only the standard library and
:mod:`abc_traj.io.inputs` at import time (see :mod:`abc_traj.cli`); the rest is imported inside.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.inputs import (  # noqa: F401 - the ranges, importable from here as before
    ANGLE_RAD,
    COLONY,
    COORDINATE_LIMIT,
    COORDINATE_M,
    EVALS,
    GRAVITY_M_S2,
    JOINT_MARGIN,
    MARGIN_M,
    SAMPLES,
    SEED,
    SPEED_RAD_S,
    TORQUE_LIMIT_NM,
    VIA_POINTS,
    WEIGHT,
    ArgumentParser,
    BadInput,
    check_obstacle_count,
    output_folder,
    real,
    shape_number,
    shape_values,
)

if TYPE_CHECKING:
    from ..io.scenes import Scene
    from ..model.robot import PlanarArm
    from ..motion.obstacles import Obstacle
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
outputs in --out: result.json, trajectory.csv, joint_angles.png, velocities.png,
torques.png, convergence.png, motion.png and replay.html (open it in a browser from disk).
example: %(prog)s robots/planar_2r.urdf --obstacle 0.30 -0.30 0.05 --no-replay
"""


# The allowed range of every number: abc_traj.io.inputs holds them, for scene files too.
def VELOCITY_LIMIT_RAD_S(text: str) -> float:  # noqa: N802 - an argparse type, named as the others
    """A velocity limit in rad/s, or NaN for "none" (no limit)."""
    return math.nan if text.strip().lower() == "none" else SPEED_RAD_S(text)


VELOCITY_LIMIT_RAD_S.__name__ = "number"
TIME_LIMIT_S = real(0.0, 1e6, low_open=True, unit="s")  # --time-limit: the command line's alone
_OBSTACLES_IN_ORDER = "obstacles_in_order"  # (option, numbers) of every obstacle option, as typed


class _Obstacle(argparse.Action):
    """Appends an obstacle option's numbers to its own list and, with its option, to the list of
    every obstacle in the order typed (a problem's obstacles keep that order)."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # argparse API
        setattr(namespace, self.dest, [*(getattr(namespace, self.dest, None) or []), values])
        typed = getattr(namespace, _OBSTACLES_IN_ORDER, None) or []
        setattr(namespace, _OBSTACLES_IN_ORDER, [*typed, (self.option_strings[0], values)])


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
                        "scenes/ and docs/SCENES.md) or a result.json to plan again; options given here override it")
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
                           action=_Obstacle, default=[], metavar=option.metavar, help=f"{option.help}; repeatable")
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
                          "times 1 + 1000·violation, keeping its best point under Deb's rules "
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


def build_problem(args: argparse.Namespace | Scene) -> tuple[PlanarArm, PlanningProblem, list[str]]:
    """Load the robot and set up the problem of parsed arguments or of a scene; every failure is
    a BadInput line. (:func:`abc_traj.planning.scene_problem.problem_from_scene` gives the
    planner's settings too.)"""
    from ..io.scenes import Scene
    from ..planning.scene_problem import problem_from_scene

    made = problem_from_scene(args if isinstance(args, Scene) else scene_from_arguments(args))
    return made.arm, made.problem, list(made.notes)


def scene_from_arguments(args: argparse.Namespace) -> Scene:
    """The scene of the parsed command line alone (its defaults where an option is not given)."""
    from ..io.scenes import Scene

    return Scene.from_arguments(args, obstacles=_obstacles(args), weights=_weights(args.weights))


def _obstacles(args: argparse.Namespace) -> list[Obstacle]:
    """The obstacles of every shape's option (--obstacle, --rectangle, ...) in the order typed; a
    bad shape is a BadInput line naming its option."""
    from ..motion.obstacles import SHAPES

    by_flag = {shape.cli_option.flag: shape for shape in SHAPES.values()}
    typed = getattr(args, _OBSTACLES_IN_ORDER, None)
    if typed is None:  # a Namespace not made by this parser: shape by shape
        typed = [(flag, numbers) for flag in by_flag for numbers in getattr(args, flag.lstrip("-").replace("-", "_"))]
    made = []
    for flag, numbers in typed:
        shape = by_flag[flag]
        try:
            made.append(shape(**shape_values(shape, list(numbers), flag)))
        except ValueError as exc:
            raise BadInput(f"{flag} {' '.join(f'{v:g}' for v in numbers)}: {exc}") from None
    check_obstacle_count(len(made), "the command line")
    return made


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


# The Scene field that each option's destination sets (the obstacle options: all obstacles).
_SCENE_FIELDS = {
    "start": "start", "start_q": "start_q", "goal": "goal", "goal_q": "goal_q", "elbow": "elbow", "tip": "tip",
    "margin": "margin_m", "link_radius": "link_radius", "joint_margin": "joint_margin_rad", "weights": "weights",
    "torque_limits": "torque_limits_Nm", "velocity_limits": "velocity_limits_rad_s", "gravity": "gravity_m_s2",
    "via_points": "via_points", "samples": "samples_per_segment", "method": "method", "evals": "evals",
    "seed": "seed", "colony": "colony", "mode": "mode", "update": "update", "polish": "polish",
    _OBSTACLES_IN_ORDER: "obstacles",
}


def _fields_given(parser: argparse.ArgumentParser, argv: Sequence[str]) -> set[str]:
    """The Scene fields that ``argv`` gives: it is parsed again with no defaults, so that only
    the options it names are set (abbreviations and ``--opt=value`` alike)."""
    import copy

    bare = copy.deepcopy(parser)
    for action in bare._actions:
        action.default = argparse.SUPPRESS
    given = vars(bare.parse_args(list(argv)))
    return {_SCENE_FIELDS[dest] for dest in given if dest in _SCENE_FIELDS}


def scene_of(parser: argparse.ArgumentParser, args: argparse.Namespace, argv: Sequence[str]) -> Scene:
    """The scene to plan: the command line's, over the ``--scene`` file's when one is given (an
    option given replaces the file's value; docs/SCENES.md)."""
    from ..io.scenes import SceneError, read_scene
    from ..planning import methods

    command_line = scene_from_arguments(args)
    if args.scene is None:
        return command_line
    try:
        from_file = read_scene(args.scene, methods=methods.names)
    except SceneError as exc:
        raise BadInput(str(exc)) from None
    robot = from_file.robot
    if args.urdf is None and robot is not None and not robot.startswith("erd:") and not Path(robot).is_file():
        raise BadInput(f"{from_file.origin}: its robot '{robot}' is not found (give the robot's URDF as an argument)")
    given = _fields_given(parser, argv) | ({"robot"} if args.urdf is not None else set())
    return from_file.overridden_by(command_line, given)
