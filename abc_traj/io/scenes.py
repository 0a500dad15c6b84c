"""Scenes: a robot, its start and goal, obstacles, weights, limits and optimiser settings, as one
checked value, :class:`Scene`.

A scene comes from the command line (:meth:`Scene.from_arguments`), a scene file or a saved
``result.json`` (:func:`read_scene`), or a batch task (:meth:`abc_traj.batch.PlanTask.scene`);
:func:`abc_traj.planning.scene_problem.problem_from_scene` turns it into the planning problem and
the planner's settings. A scene file is TOML (read with the standard library's ``tomllib``)::

    robot = "../robots/planar_2r.urdf"    # relative to this file, or "erd:NAME"
    start = [0.0, -0.6096]                # m, plane coordinates; or start_q = [...] in rad
    goal = [0.6096, 0.0]                  # or goal_q
    margin = 0.01                         # and link_radius ("urdf" or "none"), joint_margin,
                                          # weights (four numbers, or a table
                                          # by term name), torque_limits, velocity_limits,
                                          # gravity, via_points, samples, elbow, tip
    [optimizer]                           # method, evals, seed, colony, mode, update, polish
    seed = 3

    [[obstacles]]
    shape = "circle"                      # the JSON form of a shape (abc_traj.motion.obstacles.SHAPES):
    center = [0.30, -0.30]                # circle: center, radius; rectangle: center, width, height,
    radius = 0.05                         # angle_deg; polygon: vertices; capsule: start, end, radius

A ``result.json`` written by a plan is read as the scene it was planned in (its start and goal
angles, so that the same seed gives the same plan). Every value is checked against the schema of
docs/SCENES.md before anything runs: a wrong one is a :class:`SceneError`, one sentence that
names the file, the field, the type wanted and the type found. On the command line an option
given replaces the file's value (:meth:`Scene.overridden_by`).
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar

from ..config import DEFAULTS
from ..motion.obstacles import Obstacle
from . import inputs
from .inputs import MAX_RESULT_BYTES, MAX_SCENE_BYTES, read_input_file
from .saved import OBSTACLE, angles_spec, check_result, cost_term_names, found_urdf, point_spec
from .schema import Array, Either, Field, Flag, Number, SchemaError, Table, Text, Whole, check_document

__all__ = ["Scene", "SceneError", "read_scene", "scene_schema"]

NO_VELOCITY_LIMITS = "none"  # velocity_limits = "none": the joints' speeds are not limited


class SceneError(ValueError):
    """A scene file that cannot be read (the message is one sentence naming the file)."""


Numbers = tuple[float, ...]


@dataclass(frozen=True)
class Scene:
    """Everything a plan is made from: the robot, start and goal, obstacles (in the order given),
    the cost and its limits, and the optimiser's settings. Its readers (:func:`read_scene`, the
    command line's parser) check every value before they make one; what depends on the robot
    (one angle per joint, ...) is checked when the plan is set up.

    ``robot`` is a URDF path or ``erd:NAME`` (None: not given yet). The start is a tip point
    ``start`` (m, plane coordinates) or joint angles ``start_q`` (rad), likewise the goal; None
    for both: the paper's default for the robot. ``weights`` are four numbers (β1..β4) or weights
    by cost term name; ``torque_limits_Nm`` None: the URDF's (NaN: no limit for that joint);
    ``velocity_limits_rad_s`` None: the URDF's, ``"none"``: no limits (NaN: none for that joint);
    ``gravity_m_s2`` None: the world's (0, 0, -9.81). ``colony`` None: the method's default.
    """

    robot: str | None = None
    start: tuple[float, float] | None = None
    start_q: Numbers | None = None
    goal: tuple[float, float] | None = None
    goal_q: Numbers | None = None
    obstacles: tuple[Obstacle, ...] = ()
    margin_m: float = DEFAULTS.margin_m
    link_radius: str = DEFAULTS.link_radius
    joint_margin_rad: float = DEFAULTS.joint_margin_rad
    weights: Numbers | Mapping[str, float] | None = None
    torque_limits_Nm: Numbers | None = None
    velocity_limits_rad_s: Numbers | str | None = None
    gravity_m_s2: tuple[float, float, float] | None = None
    via_points: int = DEFAULTS.via_points
    samples_per_segment: int = DEFAULTS.samples_per_segment
    elbow: str | None = None  # "up" or "down" (2-link arms)
    tip: str | None = None  # the tip frame; None: the URDF's last
    method: str = DEFAULTS.method
    evals: int = DEFAULTS.max_evals
    seed: int = DEFAULTS.seed
    colony: int | None = None
    mode: str | None = None
    update: str = "batch"
    polish: bool = False
    # where the values came from, for messages: ``origin`` ("scene file 'a.toml'") gave the
    # fields ``from_origin``, the command line the others
    origin: str | None = field(default=None, compare=False)
    from_origin: frozenset[str] = field(default=frozenset(), compare=False)

    def __post_init__(self) -> None:
        if self.start is not None and self.start_q is not None:
            raise SceneError("a scene has its start as a point (start) or as joint angles (start_q), not both")
        if self.goal is not None and self.goal_q is not None:
            raise SceneError("a scene has its goal as a point (goal) or as joint angles (goal_q), not both")
        if isinstance(self.weights, Mapping):  # frozen: a mapping of its own, not the caller's
            object.__setattr__(self, "weights", _FrozenDict(self.weights))

    # Which fields stand for one another: the command line giving one drops the file's others.
    ALTERNATIVES: ClassVar[dict[str, tuple[str, ...]]] = {
        "start": ("start", "start_q"), "start_q": ("start", "start_q"),
        "goal": ("goal", "goal_q"), "goal_q": ("goal", "goal_q"),
    }

    def overridden_by(self, other: Scene, given: Iterable[str]) -> Scene:
        """This scene with the fields ``given`` taken from ``other`` (the command line over a
        file): a start or goal given either way replaces both of this scene's forms, and
        ``obstacles`` all of this scene's obstacles."""
        changes: dict[str, Any] = {}
        for name in given:
            for alternative in self.ALTERNATIVES.get(name, (name,)):
                changes[alternative] = getattr(other, alternative)
        return replace(self, **changes, from_origin=frozenset(self.from_origin - set(changes)))

    def named(self, name: str, key: str, option: str) -> str:
        """How a message names the field ``name``: by its ``key`` in the file it came from
        ("scene file 'a.toml': start_q"), else by its command-line ``option`` ("--start-q")."""
        return f"{self.origin}: {key}" if self.origin and name in self.from_origin else option

    @classmethod
    def from_arguments(cls, args: Any, obstacles: Sequence[Obstacle] = (),
                       weights: Numbers | Mapping[str, float] | None = None) -> Scene:
        """The scene of ``abc-traj plan``'s parsed arguments (an argparse Namespace), its
        ``obstacles`` (in the order typed) and ``weights`` already made from their options."""
        return cls(
            robot=None if args.urdf is None else str(args.urdf),
            start=_tuple(args.start), start_q=_tuple(args.start_q),
            goal=_tuple(args.goal), goal_q=_tuple(args.goal_q),
            obstacles=tuple(obstacles), margin_m=args.margin, link_radius=args.link_radius,
            joint_margin_rad=args.joint_margin, weights=_tuple(weights) if isinstance(weights, list) else weights,
            torque_limits_Nm=_tuple(args.torque_limits),
            velocity_limits_rad_s=_speeds(args.velocity_limits), gravity_m_s2=_tuple(args.gravity),
            via_points=args.via_points, samples_per_segment=args.samples, elbow=args.elbow, tip=args.tip,
            method=args.method, evals=args.evals, seed=args.seed, colony=args.colony, mode=args.mode,
            update=args.update, polish=args.polish,
        )


class _FrozenDict(dict):
    """A dict that cannot change after it is made (a Scene's weights by name)."""

    def _refuse(self, *args, **kwargs):
        raise TypeError("a Scene's weights cannot change; make a new Scene with dataclasses.replace")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _refuse

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(self.items()))


def _tuple(values: Sequence[float] | None) -> tuple | None:
    return None if values is None else tuple(values)


def _speeds(value: Any) -> Numbers | str | None:
    """Velocity limits as a Scene holds them: None (the URDF's), "none" (no limits), or one per
    joint with NaN for a joint without one (given as NaN, null or "none"); a single NaN is "none"."""
    if value is None or value == NO_VELOCITY_LIMITS:
        return value
    speeds = tuple(math.nan if v is None or v == NO_VELOCITY_LIMITS else float(v) for v in value)
    return NO_VELOCITY_LIMITS if len(speeds) == 1 and math.isnan(speeds[0]) else speeds


# --------------------------------------------------------------------------- the scene file's schema
def scene_schema(methods: Sequence[str] | Callable[[], Sequence[str]] | None = None) -> Table:
    """The schema of a scene file (docs/SCENES.md); ``methods``: the planning methods' names, or
    None to take any name (checked when the plan is set up)."""
    optimizer = Table({
        "method": Field(Text(methods)),
        "evals": Field(Whole(inputs.EVALS)),
        "seed": Field(Whole(inputs.SEED)),
        "colony": Field(Whole(inputs.COLONY)),
        "mode": Field(Text(inputs.MODES)),
        "update": Field(Text(inputs.UPDATES)),
        "polish": Field(Flag()),
    })
    return Table({
        "robot": Field(Text()),
        "start": Field(point_spec()),
        "start_q": Field(angles_spec()),
        "goal": Field(point_spec()),
        "goal_q": Field(angles_spec()),
        "margin": Field(Number(inputs.MARGIN_M)),
        "link_radius": Field(Text(inputs.LINK_RADII)),
        "joint_margin": Field(Number(inputs.JOINT_MARGIN)),
        "weights": Field(Either((Array(Number(inputs.WEIGHT), length=4),
                                 Table(other=Number(inputs.WEIGHT), names=cost_term_names,
                                       what="weights by term name")))),
        "torque_limits": Field(Array(Number(inputs.TORQUE_LIMIT_NM), min_length=1, max_length=64)),
        "velocity_limits": Field(Either((Text((NO_VELOCITY_LIMITS,)), Array(
            Either((Number(inputs.SPEED_RAD_S), Text((NO_VELOCITY_LIMITS,)))), min_length=1, max_length=64)))),
        "gravity": Field(Array(Number(inputs.GRAVITY_M_S2), length=3)),
        "via_points": Field(Whole(inputs.VIA_POINTS)),
        "samples": Field(Whole(inputs.SAMPLES)),
        "elbow": Field(Text(inputs.ELBOWS)),
        "tip": Field(Text(max_length=256)),
        "optimizer": Field(optimizer),
        "obstacles": Field(Array(OBSTACLE, max_length=inputs.MAX_OBSTACLES)),
    })


def _from_toml(path: Path, document: dict, methods) -> Scene:
    values = check_document(scene_schema(methods), document, "table")
    robot = values.get("robot")
    if robot is not None and not robot.startswith("erd:") and not Path(robot).is_absolute():
        robot = str((path.parent / robot).resolve())  # relative to the file, not to where it is run
    optimizer = values.get("optimizer", {})
    weights = values.get("weights")
    return Scene(
        robot=robot, start=values.get("start"), start_q=values.get("start_q"), goal=values.get("goal"),
        goal_q=values.get("goal_q"), obstacles=values.get("obstacles", ()),
        margin_m=values.get("margin", DEFAULTS.margin_m), link_radius=values.get("link_radius", DEFAULTS.link_radius),
        joint_margin_rad=values.get("joint_margin", DEFAULTS.joint_margin_rad),
        weights=weights, torque_limits_Nm=values.get("torque_limits"),
        velocity_limits_rad_s=_speeds(values.get("velocity_limits")), gravity_m_s2=values.get("gravity"),
        via_points=values.get("via_points", DEFAULTS.via_points),
        samples_per_segment=values.get("samples", DEFAULTS.samples_per_segment),
        elbow=values.get("elbow"), tip=values.get("tip"),
        method=optimizer.get("method", DEFAULTS.method), evals=optimizer.get("evals", DEFAULTS.max_evals),
        seed=optimizer.get("seed", DEFAULTS.seed), colony=optimizer.get("colony"), mode=optimizer.get("mode"),
        update=optimizer.get("update", "batch"), polish=optimizer.get("polish", False),
    )


def _needed(document: dict, *keys: str):
    value = document
    for depth, key in enumerate(keys):
        if key not in value:
            raise SchemaError(f"{'.'.join(keys[:depth + 1])} is missing: a result.json to plan again needs it")
        value = value[key]
    return value


def _from_result(path: Path, document: dict, methods) -> Scene:
    values = check_result(document, methods=methods)
    robot, scenario, solution = _needed(values, "robot"), _needed(values, "scenario"), _needed(values, "solution")
    optimizer = values.get("optimizer", {})
    q_start, q_goal = _needed(values, "solution", "q_start"), _needed(values, "solution", "q_goal")
    if len(q_start) != len(q_goal):
        raise SchemaError(f"solution.q_start has {len(q_start)} angles but solution.q_goal {len(q_goal)}")
    goal, goal_q = None, q_goal
    if solution.get("z"):  # the goal posture was free: plan to the point again
        goal, goal_q = _needed(values, "scenario", "goal"), None
        if goal is None:
            raise SchemaError("scenario.goal must be an array of 2 numbers when solution.z is not empty, got null")
    limits = scenario.get("torque_limits")
    weights = scenario.get("term_weights") or scenario.get("weights")
    method = optimizer.get("method", "paper")  # files from before the default planner
    paper = method == "paper"
    recorded = robot["urdf"]
    urdf = found_urdf(recorded, path)
    tip = robot.get("tip") if robot.get("tip") and not robot.get("tip_from_geometry", False) else None
    return Scene(
        robot=str(urdf.resolve()) if urdf is not None else recorded,
        start_q=q_start, goal=goal, goal_q=goal_q,
        obstacles=scenario.get("obstacles", ()),
        margin_m=_given(scenario, "margin_m", DEFAULTS.margin_m),
        # files from before the links had thickness were planned with line links
        link_radius=scenario.get("link_radius", "none"),
        joint_margin_rad=_given(scenario, "joint_margin_rad", DEFAULTS.joint_margin_rad),
        weights=weights,
        torque_limits_Nm=None if limits is None else tuple(math.nan if v is None else v for v in limits),
        # files from before the velocity limits were kept were planned without them
        velocity_limits_rad_s=_speeds(scenario.get("velocity_limits", NO_VELOCITY_LIMITS)),
        gravity_m_s2=scenario.get("gravity"),
        via_points=_given(scenario, "via_points", DEFAULTS.via_points),
        samples_per_segment=_given(scenario, "samples_per_segment", DEFAULTS.samples_per_segment),
        tip=tip, method=method,
        evals=optimizer.get("max_evals") or DEFAULTS.max_evals,
        seed=DEFAULTS.seed if optimizer.get("seed") is None else optimizer["seed"],
        colony=optimizer.get("colony_size") or None,  # 0: a method without a bee colony
        mode=scenario.get("mode", "penalty") if paper else None,
        update=optimizer.get("update", "batch") if paper else "batch",
        polish=bool(optimizer.get("polish")) if paper else False,
    )


def _given(table: dict, key: str, default):
    return default if table.get(key) is None else table[key]


def _with_origin(scene: Scene, origin: str) -> Scene:
    every = frozenset(f.name for f in fields(Scene) if f.compare)
    return replace(scene, origin=origin, from_origin=every)


def read_scene(path: str | Path, methods: Sequence[str] | Callable[[], Sequence[str]] | None = None) -> Scene:
    """The scene of a scene file (``.toml``) or a ``result.json`` of a plan, checked against its
    schema before any value is used; ``methods`` the planning methods' names (None: any).

    Raises
    ------
    SceneError
        One sentence that names the file and, for a bad value, the field, the type wanted and
        the type found.
    """
    path = Path(path)
    is_json = path.suffix.lower() == ".json"
    name = f"result file '{path}'" if is_json else f"scene file '{path}'"
    try:
        text = read_input_file(path, MAX_RESULT_BYTES if path.suffix.lower() == ".json" else MAX_SCENE_BYTES
                               ).decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"cannot read the scene file '{path}': {getattr(exc, 'strerror', None) or exc}") from None
    try:
        document = json.loads(text) if is_json else tomllib.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{name} is not valid JSON: {exc.msg} (line {exc.lineno})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{name} is not valid TOML: {exc}") from None
    except RecursionError:
        raise SceneError(f"{name} nests arrays or {'objects' if is_json else 'tables'} too deeply to be read") from None
    except ValueError:  # Python refuses to read a whole number of more than 4300 digits
        raise SceneError(f"{name} holds a whole number too long to read (more than 4300 digits)") from None
    try:
        return _with_origin((_from_result if is_json else _from_toml)(path, document, methods), name)
    except (SchemaError, SceneError) as exc:
        raise SceneError(f"{name}: {exc}") from None
