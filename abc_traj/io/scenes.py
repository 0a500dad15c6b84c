"""Scene files: a robot, its start and goal, obstacles, weights, limits and optimiser settings.

A scene is a TOML file (read with the standard library's ``tomllib``)::

    robot = "../robots/planar_2r.urdf"    # relative to this file, or "erd:NAME"
    start = [0.0, -0.6096]                # m, plane coordinates; or start_q = [...] in rad
    goal = [0.6096, 0.0]                  # or goal_q
    margin = 0.01                         # and link_radius ("urdf" or "none"), joint_margin,
                                          # weights (four numbers, or a table
                                          # by term name), torque_limits,
                                          # velocity_limits (or "none"), gravity,
                                          # via_points, samples, elbow, tip
    [optimizer]                           # method, evals, seed, colony, mode, update, polish
    seed = 3

    [[obstacles]]
    shape = "circle"                      # the JSON form of a shape (abc_traj.motion.obstacles.SHAPES):
    center = [0.30, -0.30]                # circle: center, radius; rectangle: center, width, height,
    radius = 0.05                         # angle_deg; polygon: vertices; capsule: start, end, radius

or a ``result.json`` written by a plan, whose robot and scenario are planned again (its start
and goal angles, so that the same seed gives the same plan). Either becomes command-line
arguments placed before the user's own, so every value goes through the command line's checks
and the command line overrides the file: an option given there replaces the file's (any
obstacle option replaces all of the file's obstacles).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from ..motion.obstacles import SHAPES
from .inputs import MAX_RESULT_BYTES, MAX_SCENE_BYTES, read_input_file

__all__ = ["SceneError", "scene_arguments", "with_scene"]

ROBOT_KEY = "robot"
SCENE_OPTIONS = {  # TOML key → command-line option
    "start": "--start", "start_q": "--start-q", "goal": "--goal", "goal_q": "--goal-q", "elbow": "--elbow",
    "tip": "--tip", "margin": "--margin", "link_radius": "--link-radius", "joint_margin": "--joint-margin",
    "weights": "--weights", "torque_limits": "--torque-limits",
    "velocity_limits": "--velocity-limits", "gravity": "--gravity", "via_points": "--via-points",
    "samples": "--samples",
}
OPTIMIZER_OPTIONS = {"method": "--method", "evals": "--evals", "seed": "--seed", "colony": "--colony",
                     "mode": "--mode", "update": "--update", "polish": "--polish"}
# Options that stand for one another: the command line giving one drops the file's others (and
# any obstacle option all of the file's obstacles, see _alternatives).
ALTERNATIVES = {"--start": ("--start", "--start-q"), "--start-q": ("--start", "--start-q"),
                "--goal": ("--goal", "--goal-q"), "--goal-q": ("--goal", "--goal-q")}


class SceneError(ValueError):
    """A scene file that cannot be read (the message is one sentence naming the file)."""


def _numbers(value, where: str) -> list[str]:
    values = value if isinstance(value, list) else [value]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise SceneError(f"{where} must be a number or a list of numbers, got {value!r}")
    return [repr(float(v)) if isinstance(v, float) else str(v) for v in values]


def _value(option: str, value, where: str) -> list[tuple[str, list[str]]]:
    if isinstance(value, dict):  # weights by term name
        numbers = _numbers(list(value.values()), where)
        return [(option, [f"{name}={number}" for name, number in zip(value, numbers, strict=True)])]
    if isinstance(value, bool):
        return [(option, [])] if value else []
    if isinstance(value, str):
        return [(option, [value])]
    return [(option, _numbers(value, where))]


def _obstacle(item: dict, where: str) -> tuple[str, list[str]]:
    """An obstacle's JSON or TOML form → its command-line option and numbers."""
    if not isinstance(item, dict):
        raise SceneError(f"{where} must be a table with a shape, got {item!r}")
    shape = item.get("shape", "circle")  # result files from before the shapes have no shape key
    if shape not in SHAPES:
        *others, last = SHAPES
        raise SceneError(f"{where}: unknown shape {shape!r} ({', '.join(others)} or {last})")
    fields = SHAPES[shape].json_fields
    missing = [spec.name for spec in fields if spec.name not in item and spec.default is None]
    if missing:
        raise SceneError(f"{where}: a {shape} needs {', '.join(spec.name for spec in fields)}; "
                         f"{', '.join(missing)} missing")
    values = []
    for spec in fields:
        value = item.get(spec.name, spec.default)
        if isinstance(value, list):
            value = [v for row in value for v in (row if isinstance(row, list) else [row])]
        values += _numbers(value, f"{where}: {spec.name}")
    return SHAPES[shape].cli_option.flag, values


def _from_toml(path: Path, document: dict) -> tuple[str | None, list[tuple[str, list[str]]]]:
    known = {ROBOT_KEY, "obstacles", "optimizer", *SCENE_OPTIONS}
    unknown = sorted(set(document) - known)
    if unknown:
        raise SceneError(f"scene file '{path}': unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
    robot = document.get(ROBOT_KEY)
    if robot is not None and not isinstance(robot, str):
        raise SceneError(f"scene file '{path}': robot must be a URDF path or erd:NAME, got {robot!r}")
    if robot is not None and not robot.startswith("erd:") and not Path(robot).is_absolute():
        robot = str((path.parent / robot).resolve())
    arguments = []
    for key, option in SCENE_OPTIONS.items():
        if key in document:
            arguments += _value(option, document[key], f"scene file '{path}': {key}")
    optimizer = document.get("optimizer", {})
    if not isinstance(optimizer, dict) or set(optimizer) - set(OPTIMIZER_OPTIONS):
        raise SceneError(f"scene file '{path}': [optimizer] takes {', '.join(OPTIMIZER_OPTIONS)}")
    for key, option in OPTIMIZER_OPTIONS.items():
        if key in optimizer:
            arguments += _value(option, optimizer[key], f"scene file '{path}': optimizer.{key}")
    obstacles = document.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise SceneError(f"scene file '{path}': obstacles must be an array of tables ([[obstacles]])")
    arguments += [_obstacle(item, f"scene file '{path}': obstacle {i + 1}") for i, item in enumerate(obstacles)]
    return robot, arguments


def _from_result(path: Path, document: dict) -> tuple[str | None, list[tuple[str, list[str]]]]:
    try:
        robot, scenario, solution = document["robot"], document["scenario"], document["solution"]
        optimizer = document.get("optimizer", {})
        arguments = [("--start-q", _numbers(solution["q_start"], "q_start"))]
        if solution.get("z"):  # the goal posture was free: plan to the point again
            arguments.append(("--goal", _numbers(scenario["goal"], "goal")))
        else:
            arguments.append(("--goal-q", _numbers(solution["q_goal"], "q_goal")))
        limits = scenario.get("torque_limits")
        if limits is not None:
            arguments.append(("--torque-limits", ["nan" if v is None else repr(float(v)) for v in limits]))
        # files from before the velocity limits were kept were planned without them
        speeds = scenario.get("velocity_limits") or [None] * len(solution["q_start"])
        arguments.append(("--velocity-limits", ["none" if v is None else repr(float(v)) for v in speeds]))
        weights = scenario.get("term_weights") or scenario.get("weights")
        if weights is not None:
            arguments += _value("--weights", weights, "weights")
        # files from before the links had thickness were planned with line links
        arguments.append(("--link-radius", [scenario.get("link_radius", "none")]))
        for key, option in (("margin_m", "--margin"), ("joint_margin_rad", "--joint-margin"), ("gravity", "--gravity"),
                            ("via_points", "--via-points"), ("samples_per_segment", "--samples")):
            if scenario.get(key) is not None:
                arguments.append((option, _numbers(scenario[key], key)))
        if robot.get("tip") and not robot.get("tip_from_geometry", False):
            arguments.append(("--tip", [robot["tip"]]))
        method = optimizer.get("method", "paper")  # files from before the default planner
        arguments.append(("--method", [method]))
        for key, option in (("seed", "--seed"), ("max_evals", "--evals"), ("colony_size", "--colony")):
            if optimizer.get(key) not in (None, 0):  # colony 0: a method without a bee colony
                arguments.append((option, _numbers(optimizer[key], key)))
        if method == "paper":
            arguments += [("--mode", [scenario.get("mode", "penalty")]),
                          ("--update", [optimizer.get("update", "batch")])]
            if optimizer.get("polish"):
                arguments.append(("--polish", []))
        obstacles = scenario.get("obstacles", [])
        arguments += [_obstacle(item, f"'{path}': obstacle {i + 1}") for i, item in enumerate(obstacles)]
        return robot["urdf"], arguments
    except (KeyError, TypeError) as exc:
        raise SceneError(f"'{path}' is not a scene file nor a result.json of a plan (missing {exc})") from None


def scene_arguments(path: str | Path) -> tuple[str | None, list[tuple[str, list[str]]]]:
    """(robot or None, [(option, values), ...]) of a scene file (``.toml``) or a ``result.json``."""
    path = Path(path)
    try:
        text = read_input_file(path, MAX_RESULT_BYTES if path.suffix.lower() == ".json" else MAX_SCENE_BYTES
                               ).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"cannot read the scene file '{path}': {getattr(exc, 'strerror', None) or exc}") from None
    if path.suffix.lower() == ".json":
        try:
            document = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SceneError(f"'{path}' is not valid JSON: {exc.msg} (line {exc.lineno})") from None
        if not isinstance(document, dict):
            raise SceneError(f"'{path}' is not a result.json of a plan")
        return _from_result(path, document)
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"scene file '{path}' is not valid TOML: {exc}") from None
    return _from_toml(path, document)


def _alternatives() -> dict[str, tuple[str, ...]]:
    """:data:`ALTERNATIVES` and every obstacle shape's option standing for all of them."""
    obstacle_options = tuple(shape.cli_option.flag for shape in SHAPES.values())
    return {**ALTERNATIVES, **dict.fromkeys(obstacle_options, obstacle_options)}


def with_scene(scene: str | Path, user_argv: list[str], given: set[str], robot_given: bool) -> list[str]:
    """The command line with the scene's arguments put first: those of options in ``given``
    (the options on the user's command line) and their alternatives are left out, and so is the
    robot where the user names one."""
    robot, arguments = scene_arguments(scene)
    alternatives = _alternatives()
    dropped = {alternative for option in given for alternative in alternatives.get(option, (option,))}
    argv = [] if robot is None or robot_given else [robot]
    for option, values in arguments:
        if option not in dropped:
            argv += [option, *values]
    return argv + list(user_argv)
