"""A scene as a plan to run: its robot, its :class:`~abc_traj.planning.problem.PlanningProblem`, the
planner's settings and the notes worth printing, from one function, :func:`problem_from_scene`.

The command line, scene files, saved results and batch tasks all become a
:class:`~abc_traj.io.scenes.Scene` first, so they are all set up here, alike. Every failure is a
:class:`~abc_traj.io.inputs.BadInput` sentence.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..io.inputs import MAX_URDF_BYTES, BadInput, InputFileError, check_input_file, check_obstacle_count
from ..io.scenes import Scene
from ..model.robot import PlanarArm, RobotModelError, UnreachableError, resolve_urdf
from ..optimize.abc import DEFAULT_POLISH_SHARE
from . import methods
from .planner import default_colony_size
from .problem import PlanningProblem

__all__ = ["PlanSettings", "ScenePlan", "problem_from_scene"]


@dataclass(frozen=True)
class PlanSettings:
    """The planner's settings of a scene: the arguments of :func:`abc_traj.planning.planner.plan`
    besides the problem (``colony`` None: the method's default)."""

    method: str
    evals: int
    seed: int
    colony: int | None = None
    mode: str | None = None
    update: str = "batch"
    polish: bool = False

    @property
    def colony_size(self) -> int:
        """The bees of the colony the method runs (its default where none is given)."""
        return self.colony or default_colony_size(self.method)

    def plan_arguments(self) -> dict[str, Any]:
        """The keyword arguments of :func:`~abc_traj.planning.planner.plan`."""
        return {"method": self.method, "colony_size": self.colony, "max_evals": self.evals, "seed": self.seed,
                "mode": self.mode, "update": self.update, "polish": self.polish}


@dataclass(frozen=True)
class ScenePlan:
    """What :func:`problem_from_scene` makes of a scene."""

    arm: PlanarArm
    problem: PlanningProblem
    settings: PlanSettings
    notes: tuple[str, ...]  # what the robot and the defaults chosen are worth saying


def _check_settings(scene: Scene) -> PlanSettings:
    method = scene.method
    if method not in methods.names():
        raise BadInput(f"--method must be one of {', '.join(methods.names())}, got '{method}'")
    if methods.requirement(method):
        raise BadInput(f"--method {method} needs the Python module {methods.requirement(method)}, "
                       "which is not installed (it comes with the bench extra)")
    if not methods.runs_colony(method) and scene.colony is not None:
        raise BadInput(f"--colony sets the bee colony of --method hybrid, paper and its variants, not of "
                       f"--method {method}")
    if scene.colony is not None and scene.colony % 2:
        raise BadInput(f"--colony must be an even number, got {scene.colony}")
    colony = scene.colony or default_colony_size(method)
    if scene.evals < colony // 2:
        raise BadInput(f"--evals must be at least colony/2 = {colony // 2}, got {scene.evals}")
    if method != "paper" and (scene.mode or scene.update != "batch" or scene.polish):
        raise BadInput("--mode, --update and --polish choose variants of the paper's ABC: add --method paper")
    polish = scene.polish or methods.plan_arguments(method).get("polish", False)
    evals = scene.evals
    if polish and evals - round(DEFAULT_POLISH_SHARE * evals) < colony // 2:
        needed = next(e for e in range(evals, 2 * colony) if e - round(DEFAULT_POLISH_SHARE * e) >= colony // 2)
        raise BadInput(f"--polish leaves {1 - DEFAULT_POLISH_SHARE:.0%} of --evals to the ABC, which needs at least "
                       f"colony/2 = {colony // 2}: give --evals {needed} or more")
    return PlanSettings(method=method, evals=evals, seed=scene.seed, colony=scene.colony, mode=scene.mode,
                        update=scene.update, polish=scene.polish)


def _plane_is_vertical(arm: PlanarArm) -> bool:
    """True when the motion plane contains world up, so that its ŷ is up and gravity acts in it."""
    return abs(float(arm.plane.y_axis[2])) > 1 - 1e-9


def problem_from_scene(scene: Scene, *, arm: PlanarArm | None = None) -> ScenePlan:
    """Load the scene's robot (unless ``arm`` is given: a batch worker's, loaded once) and set up
    its problem and the planner's settings; every failure is a BadInput sentence.

    A scene without a start or goal takes the paper's free-workspace end points for the robot:
    from (0, -R) to (R, 0), R its reach.
    """
    settings = _check_settings(scene)
    check_obstacle_count(len(scene.obstacles), "the scene")
    if arm is None:
        if scene.robot is None:
            raise BadInput("give the robot: a URDF file, or erd:NAME (see --list-robots)")
        try:
            check_input_file(resolve_urdf(scene.robot), MAX_URDF_BYTES)  # a regular file: Pinocchio reads it
            gravity = None if scene.gravity_m_s2 is None else list(scene.gravity_m_s2)
            arm = PlanarArm(scene.robot, tip=scene.tip, gravity=gravity)
        except RobotModelError as exc:
            raise BadInput(str(exc)) from exc  # the cause: what a batch row names
        except InputFileError as exc:
            raise BadInput(f"cannot read URDF '{scene.robot}': {exc}") from exc
    notes = list(arm.notes)
    n = arm.n
    velocity = scene.velocity_limits_rad_s
    per_joint = (("start_q", "start_q", scene.start_q), ("goal_q", "goal_q", scene.goal_q),
                 ("torque_limits", "torque_limits_Nm", scene.torque_limits_Nm),
                 ("velocity_limits", "velocity_limits_rad_s", None if isinstance(velocity, str) else velocity))
    for key, name, values in per_joint:
        if values is not None and len(values) != n:
            where = scene.named(name, key, f"--{key.replace('_', '-')}")
            raise BadInput(f"{where} needs {n} numbers for the {n} joints, got {len(values)}")
    if scene.elbow and n != 2:
        elbow = scene.named("elbow", "elbow", "--elbow")
        raise BadInput(f"{elbow} applies to 2-link arms; '{scene.robot}' has {n} joints")
    reach = arm.reach_m[1]
    start, goal = scene.start, scene.goal
    vertical = _plane_is_vertical(arm)
    if start is None and scene.start_q is None:
        start = (0.0, -reach)
        where = "straight down" if vertical else "along -y (the plane is not vertical: -y is not down)"
        notes.append(f"start: (0, {-reach:.4g}) m, {where} at full reach (the paper's start direction)")
    if goal is None and scene.goal_q is None:
        goal = (reach, 0.0)
        where = "straight out along +x" if vertical else "along +x"
        notes.append(f"goal: ({reach:.4g}, 0) m, {where} at full reach (the paper's goal direction)")
    limits = None if scene.torque_limits_Nm is None else list(scene.torque_limits_Nm)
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
    weights = scene.weights
    try:
        problem = PlanningProblem(
            arm,
            start=start,
            goal=goal,
            start_q=None if scene.start_q is None else list(scene.start_q),
            goal_q=None if scene.goal_q is None else list(scene.goal_q),
            obstacles=list(scene.obstacles),
            weights=None if weights is None else (dict(weights) if isinstance(weights, dict) else list(weights)),
            torque_limits_Nm=limits,
            via_points=scene.via_points,
            samples_per_segment=scene.samples_per_segment,
            margin_m=scene.margin_m,
            link_radius=scene.link_radius,
            joint_margin_rad=scene.joint_margin_rad,
            elbow={"up": -1, "down": 1, None: None}[scene.elbow],
            velocity_limits_rad_s=velocity if velocity is None or isinstance(velocity, str) else list(velocity),
        )
    except (UnreachableError, ValueError) as exc:
        raise BadInput(str(exc)) from exc  # the cause: what a batch row names
    return ScenePlan(arm=arm, problem=problem, settings=settings, notes=tuple(notes))
